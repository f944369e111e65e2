//! Triangular {min, mode, max}, inverted branch by branch from u and 1 − u.

use super::{finite, DistributionError};
use crate::sampling::unit_draw::UnitDraw;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangular {
    min: f64,
    mode: f64,
    max: f64,
}

impl Triangular {
    pub fn new(min: f64, mode: f64, max: f64) -> Result<Self, DistributionError> {
        let (min, mode, max) = (
            finite("min", min)?,
            finite("mode", mode)?,
            finite("max", max)?,
        );
        if min > max {
            return Err(DistributionError::MinAboveMax);
        }
        if mode < min || mode > max {
            return Err(DistributionError::ModeOutside);
        }
        Ok(Triangular { min, mode, max })
    }

    pub fn quantile(&self, u: &UnitDraw) -> f64 {
        let span = self.max - self.min;
        if span == 0.0 {
            return self.mode;
        }
        let left = self.mode - self.min;
        let right = self.max - self.mode;
        // F(mode) = left/span; compare u·span with left to avoid a division.
        if u.lower * span < left {
            self.min + (u.lower * span * left).sqrt()
        } else {
            self.max - (u.upper * span * right).sqrt()
        }
    }

    pub fn min(&self) -> f64 {
        self.min
    }

    pub fn mode(&self) -> f64 {
        self.mode
    }

    pub fn max(&self) -> f64 {
        self.max
    }

    pub fn half_width(&self) -> f64 {
        (self.mode - self.min).max(self.max - self.mode)
    }

    pub fn mean(&self) -> f64 {
        (self.min + self.mode + self.max) / 3.0
    }

    pub fn variance(&self) -> f64 {
        let (a, c, b) = (self.min, self.mode, self.max);
        (a * a + b * b + c * c - a * b - a * c - b * c) / 18.0
    }

    pub fn scaled(&self, lambda: f64) -> Self {
        let m = self.mode;
        Triangular {
            min: m + (self.min - m) * lambda,
            mode: m,
            max: m + (self.max - m) * lambda,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals() {
        assert_eq!(
            Triangular::new(0.0, 2.0, 1.0),
            Err(DistributionError::ModeOutside)
        );
        assert_eq!(
            Triangular::new(1.0, 1.0, 0.0),
            Err(DistributionError::MinAboveMax)
        );
    }

    #[test]
    fn quartiles_of_a_symmetric_triangle() {
        // On [−1, 1] with mode 0, F(x) = (1 + x)²/2 for x ≤ 0: F⁻¹(1/8) = −1/2.
        let d = Triangular::new(-1.0, 0.0, 1.0).unwrap();
        assert!((d.quantile(&UnitDraw::from_probability(0.125)) + 0.5).abs() < 1e-15);
        assert!((d.quantile(&UnitDraw::from_probability(0.875)) - 0.5).abs() < 1e-15);
    }
}
