//! Lognormal for positive quantities: x = median·e^{σz}, given {median, sigma}
//! or {mean, sd} of x itself.

use super::normal::standard_quantile;
use super::{finite, DistributionError};
use crate::sampling::unit_draw::UnitDraw;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogNormal {
    median: f64,
    sigma: f64,
}

impl LogNormal {
    pub fn new(median: f64, sigma: f64) -> Result<Self, DistributionError> {
        let (median, sigma) = (finite("median", median)?, finite("sigma", sigma)?);
        if median <= 0.0 {
            return Err(DistributionError::NotPositive("median"));
        }
        if sigma < 0.0 {
            return Err(DistributionError::Negative("sigma"));
        }
        Ok(LogNormal { median, sigma })
    }

    /// From the mean and standard deviation of x: σ² = ln(1 + sd²/mean²).
    pub fn from_mean_sd(mean: f64, sd: f64) -> Result<Self, DistributionError> {
        let (mean, sd) = (finite("mean", mean)?, finite("sd", sd)?);
        if mean <= 0.0 {
            return Err(DistributionError::NotPositive("mean"));
        }
        if sd < 0.0 {
            return Err(DistributionError::Negative("sd"));
        }
        let ratio = 1.0 + (sd / mean).powi(2);
        LogNormal::new(mean / ratio.sqrt(), ratio.ln().sqrt())
    }

    pub fn quantile(&self, u: &UnitDraw) -> f64 {
        self.median * (self.sigma * standard_quantile(0.5 * u.centered, u.lower, u.upper)).exp()
    }

    pub fn median(&self) -> f64 {
        self.median
    }

    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    pub fn three_sigma_point(&self) -> f64 {
        self.median * (3.0 * self.sigma).exp()
    }

    pub fn distribution_mean(&self) -> f64 {
        self.median * (0.5 * self.sigma * self.sigma).exp()
    }

    pub fn variance(&self) -> f64 {
        let s2 = self.sigma * self.sigma;
        s2.exp_m1() * self.median * self.median * s2.exp()
    }

    pub fn scaled(&self, lambda: f64) -> Self {
        LogNormal {
            median: self.median * lambda,
            sigma: self.sigma,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_sd_round_trip() {
        let d = LogNormal::from_mean_sd(2.0, 0.5).unwrap();
        assert!((d.distribution_mean() - 2.0).abs() < 1e-14);
        assert!((d.variance().sqrt() - 0.5).abs() < 1e-14);
        assert!(LogNormal::new(-1.0, 0.1).is_err());
        assert!(LogNormal::new(1.0, -0.1).is_err());
    }
}
