//! Normal {mean, sd} truncated to [min, max], by inversion of the truncated CDF
//! with each tail probability formed as a sum of positive terms.

use super::normal::{cdf, standard_quantile, survival};
use super::{finite, DistributionError};
use crate::sampling::unit_draw::UnitDraw;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruncatedNormal {
    mean: f64,
    sd: f64,
    min: f64,
    max: f64,
    /// Φ(a), 1 − Φ(b) and Φ(b) − Φ(a) for the standardized bounds.
    lower_tail: f64,
    upper_tail: f64,
    width: f64,
}

impl TruncatedNormal {
    pub fn new(mean: f64, sd: f64, min: f64, max: f64) -> Result<Self, DistributionError> {
        let (mean, sd) = (finite("mean", mean)?, finite("sd", sd)?);
        let (min, max) = (finite("min", min)?, finite("max", max)?);
        if sd <= 0.0 {
            return Err(if sd < 0.0 {
                DistributionError::Negative("sd")
            } else {
                DistributionError::NotPositive("sd")
            });
        }
        if min > max {
            return Err(DistributionError::MinAboveMax);
        }
        let a = (min - mean) / sd;
        let b = (max - mean) / sd;
        let lower_tail = cdf(a);
        let upper_tail = survival(b);
        let width = if a >= 0.0 {
            survival(a) - upper_tail
        } else if b <= 0.0 {
            cdf(b) - lower_tail
        } else {
            1.0 - lower_tail - upper_tail
        };
        if width <= 0.0 || !width.is_finite() {
            return Err(DistributionError::EmptyTruncation);
        }
        Ok(TruncatedNormal {
            mean,
            sd,
            min,
            max,
            lower_tail,
            upper_tail,
            width,
        })
    }

    pub fn quantile(&self, u: &UnitDraw) -> f64 {
        // p = Φ(a) + u·w and 1 − p = (1 − Φ(b)) + (1 − u)·w, both without cancellation;
        // p − ½ from the centred draw for the central branch.
        let lower = self.lower_tail + u.lower * self.width;
        let upper = self.upper_tail + u.upper * self.width;
        let q = 0.5 * (self.lower_tail - self.upper_tail) + 0.5 * self.width * u.centered;
        let z = standard_quantile(q, lower, upper);
        (self.mean + self.sd * z).clamp(self.min, self.max)
    }

    pub fn mean(&self) -> f64 {
        self.mean
    }

    pub fn sd(&self) -> f64 {
        self.sd
    }

    pub fn min(&self) -> f64 {
        self.min
    }

    pub fn max(&self) -> f64 {
        self.max
    }

    /// Constants the GPU needs: Φ(a), 1 − Φ(b), Φ(b) − Φ(a).
    pub fn tail_constants(&self) -> (f64, f64, f64) {
        (self.lower_tail, self.upper_tail, self.width)
    }

    fn density_terms(&self) -> (f64, f64, f64, f64) {
        let a = (self.min - self.mean) / self.sd;
        let b = (self.max - self.mean) / self.sd;
        let pdf = |x: f64| (-0.5 * x * x).exp() / (std::f64::consts::TAU).sqrt();
        (a, b, pdf(a), pdf(b))
    }

    pub fn distribution_mean(&self) -> f64 {
        let (_, _, pa, pb) = self.density_terms();
        self.mean + self.sd * (pa - pb) / self.width
    }

    pub fn variance(&self) -> f64 {
        let (a, b, pa, pb) = self.density_terms();
        let ratio = (pa - pb) / self.width;
        let a_term = if a.is_finite() { a * pa } else { 0.0 };
        let b_term = if b.is_finite() { b * pb } else { 0.0 };
        self.sd * self.sd * (1.0 + (a_term - b_term) / self.width - ratio * ratio)
    }

    pub fn scaled(&self, lambda: f64) -> Self {
        // The standardized bounds, hence the tail constants, do not change.
        let m = self.mean;
        TruncatedNormal {
            sd: self.sd * lambda,
            min: m + (self.min - m) * lambda,
            max: m + (self.max - m) * lambda,
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals() {
        assert_eq!(
            TruncatedNormal::new(0.0, 1.0, 2.0, 1.0),
            Err(DistributionError::MinAboveMax)
        );
        assert!(TruncatedNormal::new(0.0, -1.0, 0.0, 1.0).is_err());
        assert_eq!(
            TruncatedNormal::new(0.0, 1.0, 50.0, 60.0),
            Err(DistributionError::EmptyTruncation)
        );
    }

    #[test]
    fn median_of_a_one_sided_truncation() {
        // Half-normal on [0, ∞): median at Φ⁻¹(0.75) = 0.6744897501960817.
        let d = TruncatedNormal::new(0.0, 1.0, 0.0, f64::MAX).unwrap();
        let m = d.quantile(&UnitDraw::from_probability(0.5));
        assert!((m - 0.674_489_750_196_081_7).abs() < 1e-13, "{m}");
    }

    #[test]
    fn deep_upper_tail_keeps_precision() {
        let d = TruncatedNormal::new(0.0, 1.0, 4.0, 5.0).unwrap();
        let x = d.quantile(&UnitDraw::from_probability(0.5));
        assert!(x > 4.0 && x < 4.3, "{x}");
    }
}
