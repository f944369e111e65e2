//! Distributions of factor values, each drawn by its inverse CDF so that LHS and
//! scrambled Sobol designs keep their stratification. One file per distribution,
//! each with a validating constructor.

mod constant;
mod lognormal;
pub mod normal;
mod triangular;
mod truncated_normal;
mod uniform;

pub use constant::Constant;
pub use lognormal::LogNormal;
pub use normal::Normal;
pub use triangular::Triangular;
pub use truncated_normal::TruncatedNormal;
pub use uniform::{Anchor, Uniform};

use super::unit_draw::UnitDraw;

/// Why a distribution's parameters were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DistributionError {
    #[error("{0} must be finite")]
    NotFinite(&'static str),
    #[error("{0} must not be negative")]
    Negative(&'static str),
    #[error("{0} must be positive")]
    NotPositive(&'static str),
    #[error("min must not exceed max")]
    MinAboveMax,
    #[error("mode must lie within [min, max]")]
    ModeOutside,
    #[error("the truncation interval [min, max] has no probability under this normal")]
    EmptyTruncation,
}

pub(crate) fn finite(name: &'static str, x: f64) -> Result<f64, DistributionError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(DistributionError::NotFinite(name))
    }
}

/// A factor's distribution, SI units.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    Constant(Constant),
    Uniform(Uniform),
    Normal(Normal),
    TruncatedNormal(TruncatedNormal),
    Triangular(Triangular),
    LogNormal(LogNormal),
}

impl Distribution {
    pub fn constant(value: f64) -> Self {
        Distribution::Constant(Constant::new(value))
    }

    pub fn is_random(&self) -> bool {
        !matches!(self, Distribution::Constant(_))
    }

    pub fn name(&self) -> &'static str {
        match self {
            Distribution::Constant(_) => "constant",
            Distribution::Uniform(_) => "uniform",
            Distribution::Normal(_) => "normal",
            Distribution::TruncatedNormal(_) => "truncated_normal",
            Distribution::Triangular(_) => "triangular",
            Distribution::LogNormal(_) => "lognormal",
        }
    }

    /// The value whose normal score is z, where the inverse CDF is a function
    /// of the score (normal: mean + sd·z; lognormal: median·e^{σz}): the same
    /// value as `quantile(Φ(z))` without the round trip through Φ.
    pub fn at_normal_score(&self, z: f64) -> Option<f64> {
        match self {
            Distribution::Normal(d) => Some(d.mean() + d.sd() * z),
            Distribution::LogNormal(d) => Some(d.median() * (d.sigma() * z).exp()),
            _ => None,
        }
    }

    /// The value at a unit draw u.
    pub fn quantile(&self, u: &UnitDraw) -> f64 {
        match self {
            Distribution::Constant(d) => d.value(),
            Distribution::Uniform(d) => d.quantile(u),
            Distribution::Normal(d) => d.quantile(u),
            Distribution::TruncatedNormal(d) => d.quantile(u),
            Distribution::Triangular(d) => d.quantile(u),
            Distribution::LogNormal(d) => d.quantile(u),
        }
    }

    /// The nominal value: the centre about which the tolerance scales.
    pub fn center(&self) -> f64 {
        match self {
            Distribution::Constant(d) => d.value(),
            Distribution::Uniform(d) => d.center(),
            Distribution::Normal(d) => d.mean(),
            Distribution::TruncatedNormal(d) => d.mean(),
            Distribution::Triangular(d) => d.mode(),
            Distribution::LogNormal(_) => 0.0,
        }
    }

    /// The tolerance: half-width (uniform, triangular), 3σ (normal, truncated
    /// normal), the 3σ point median·e^{3σ} (lognormal); 0 for a constant.
    pub fn tolerance(&self) -> f64 {
        match self {
            Distribution::Constant(_) => 0.0,
            Distribution::Uniform(d) => d.half_width(),
            Distribution::Normal(d) => 3.0 * d.sd(),
            Distribution::TruncatedNormal(d) => 3.0 * d.sd(),
            Distribution::Triangular(d) => d.half_width(),
            Distribution::LogNormal(d) => d.three_sigma_point(),
        }
    }

    /// The same shape with every value moved to center + λ(x − center).
    /// Under common random numbers, a draw u maps to center + λ(x(u) − center).
    pub fn scaled(&self, lambda: f64) -> Distribution {
        if lambda == 0.0 {
            return Distribution::constant(self.center());
        }
        match self {
            Distribution::Constant(d) => Distribution::Constant(*d),
            Distribution::Uniform(d) => Distribution::Uniform(d.scaled(lambda)),
            Distribution::Normal(d) => Distribution::Normal(d.scaled(lambda)),
            Distribution::TruncatedNormal(d) => Distribution::TruncatedNormal(d.scaled(lambda)),
            Distribution::Triangular(d) => Distribution::Triangular(d.scaled(lambda)),
            Distribution::LogNormal(d) => Distribution::LogNormal(d.scaled(lambda)),
        }
    }

    /// Every value multiplied by λ: the scaling of a non-negative quantity (a
    /// distance), whose tolerance is its largest value rather than a half-width.
    pub fn scaled_from_zero(&self, lambda: f64) -> Distribution {
        if lambda == 0.0 {
            return Distribution::constant(0.0);
        }
        let l = lambda;
        let rebuilt = match self {
            Distribution::Constant(d) => Ok(Distribution::constant(d.value() * l)),
            Distribution::Uniform(d) => {
                Uniform::new(d.min() * l, d.max() * l).map(Distribution::Uniform)
            }
            Distribution::Normal(d) => {
                Normal::new(d.mean() * l, d.sd() * l).map(Distribution::Normal)
            }
            Distribution::TruncatedNormal(d) => {
                TruncatedNormal::new(d.mean() * l, d.sd() * l, d.min() * l, d.max() * l)
                    .map(Distribution::TruncatedNormal)
            }
            Distribution::Triangular(d) => Triangular::new(d.min() * l, d.mode() * l, d.max() * l)
                .map(Distribution::Triangular),
            Distribution::LogNormal(d) => Ok(Distribution::LogNormal(d.scaled(l))),
        };
        // λ > 0 keeps every constraint of the parameters.
        rebuilt.unwrap_or_else(|_| self.clone())
    }

    /// Exact variance, for the linearized RSS analysis.
    pub fn variance(&self) -> f64 {
        match self {
            Distribution::Constant(_) => 0.0,
            Distribution::Uniform(d) => d.half_width().powi(2) / 3.0,
            Distribution::Normal(d) => d.sd().powi(2),
            Distribution::TruncatedNormal(d) => d.variance(),
            Distribution::Triangular(d) => d.variance(),
            Distribution::LogNormal(d) => d.variance(),
        }
    }

    /// The mean, for the linearized analyses.
    pub fn mean(&self) -> f64 {
        match self {
            Distribution::Constant(d) => d.value(),
            Distribution::Uniform(d) => d.center(),
            Distribution::Normal(d) => d.mean(),
            Distribution::TruncatedNormal(d) => d.distribution_mean(),
            Distribution::Triangular(d) => d.mean(),
            Distribution::LogNormal(d) => d.distribution_mean(),
        }
    }

    /// Bounds of the support where finite (for the worst-case analysis); a
    /// normal's 3σ range and a lognormal's up to its 3σ point otherwise.
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            Distribution::Constant(d) => (d.value(), d.value()),
            Distribution::Uniform(d) => (d.min(), d.max()),
            Distribution::Normal(d) => (d.mean() - 3.0 * d.sd(), d.mean() + 3.0 * d.sd()),
            Distribution::TruncatedNormal(d) => (d.min(), d.max()),
            Distribution::Triangular(d) => (d.min(), d.max()),
            Distribution::LogNormal(d) => (0.0, d.three_sigma_point()),
        }
    }

    /// A short description in SI units for people: "uniform(-0.01, 0.01)",
    /// five significant figures.
    pub fn describe(&self) -> String {
        let v = |x: f64| crate::units::sig(x, 5);
        match self {
            Distribution::Constant(d) => crate::units::sig(d.value(), 7),
            Distribution::Uniform(d) => format!("uniform({}, {})", v(d.min()), v(d.max())),
            Distribution::Normal(d) => format!("normal({}, sd {})", v(d.mean()), v(d.sd())),
            Distribution::TruncatedNormal(d) => format!(
                "truncated_normal({}, sd {}, [{}, {}])",
                v(d.mean()),
                v(d.sd()),
                v(d.min()),
                v(d.max())
            ),
            Distribution::Triangular(d) => format!(
                "triangular({}, {}, {})",
                v(d.min()),
                v(d.mode()),
                v(d.max())
            ),
            Distribution::LogNormal(d) => {
                format!(
                    "lognormal(median {}, sigma {})",
                    v(d.median()),
                    v(d.sigma())
                )
            }
        }
    }
}
