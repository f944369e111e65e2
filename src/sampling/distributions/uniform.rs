//! Uniform on [min, max], drawn as centre + half-width·(2u − 1) so that values
//! near a zero centre keep their relative precision.

use super::{finite, DistributionError};
use crate::sampling::unit_draw::UnitDraw;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uniform {
    center: f64,
    half_width: f64,
}

impl Uniform {
    pub fn new(min: f64, max: f64) -> Result<Self, DistributionError> {
        let (min, max) = (finite("min", min)?, finite("max", max)?);
        if min > max {
            return Err(DistributionError::MinAboveMax);
        }
        Ok(Uniform {
            center: 0.5 * (min + max),
            half_width: 0.5 * (max - min),
        })
    }

    /// ± tol about a nominal value.
    pub fn tolerance(nominal: f64, tol: f64) -> Result<Self, DistributionError> {
        if tol < 0.0 {
            return Err(DistributionError::Negative("tol"));
        }
        Uniform::new(nominal - tol, nominal + tol)
    }

    pub fn quantile(&self, u: &UnitDraw) -> f64 {
        self.center + self.half_width * u.centered
    }

    pub fn center(&self) -> f64 {
        self.center
    }

    pub fn half_width(&self) -> f64 {
        self.half_width
    }

    pub fn min(&self) -> f64 {
        self.center - self.half_width
    }

    pub fn max(&self) -> f64 {
        self.center + self.half_width
    }

    pub fn scaled(&self, lambda: f64) -> Self {
        Uniform {
            center: self.center,
            half_width: self.half_width * lambda,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_min_above_max() {
        assert_eq!(Uniform::new(1.0, 0.0), Err(DistributionError::MinAboveMax));
        assert!(Uniform::tolerance(0.0, -1.0).is_err());
    }

    #[test]
    fn endpoints_and_centre() {
        let d = Uniform::new(-2.0, 6.0).unwrap();
        assert_eq!(d.quantile(&UnitDraw::from_probability(0.5)), 2.0);
        assert_eq!(d.quantile(&UnitDraw::from_probability(0.25)), 0.0);
    }
}
