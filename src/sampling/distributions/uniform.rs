//! Uniform on [min, max], drawn from whichever of min, centre or max lies nearest
//! zero, so that values near zero keep their relative precision in f32 as in f64:
//! centre + h·(2u − 1), min + 2h·u, or max − 2h·(1 − u).

use super::{finite, DistributionError};
use crate::sampling::unit_draw::UnitDraw;

/// The point a draw is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    Center,
    Min,
    Max,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uniform {
    center: f64,
    half_width: f64,
    anchor: Anchor,
}

fn anchor(min: f64, center: f64, max: f64) -> Anchor {
    if center.abs() <= min.abs() && center.abs() <= max.abs() {
        Anchor::Center
    } else if min.abs() <= max.abs() {
        Anchor::Min
    } else {
        Anchor::Max
    }
}

impl Uniform {
    pub fn new(min: f64, max: f64) -> Result<Self, DistributionError> {
        let (min, max) = (finite("min", min)?, finite("max", max)?);
        if min > max {
            return Err(DistributionError::MinAboveMax);
        }
        let center = 0.5 * (min + max);
        Ok(Uniform {
            center,
            half_width: 0.5 * (max - min),
            anchor: anchor(min, center, max),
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
        match self.anchor {
            Anchor::Center => self.center + self.half_width * u.centered,
            Anchor::Min => self.min() + 2.0 * self.half_width * u.lower,
            Anchor::Max => self.max() - 2.0 * self.half_width * u.upper,
        }
    }

    pub fn anchor(&self) -> Anchor {
        self.anchor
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
        let half_width = self.half_width * lambda;
        Uniform {
            center: self.center,
            half_width,
            anchor: anchor(
                self.center - half_width,
                self.center,
                self.center + half_width,
            ),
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
        // From zero the draw keeps its relative precision: min + 2h·u.
        let d = Uniform::new(0.0, 5e-3).unwrap();
        assert_eq!(d.anchor(), Anchor::Min);
        let tiny = d.quantile(&UnitDraw::from_bits(3));
        assert!((tiny - 5e-3 * 3.5 / 4_294_967_296.0).abs() < 1e-30);
    }
}
