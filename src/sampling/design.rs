//! Designs: how sample `index`, dimension `dim` gets its unit draw, in O(1)
//! memory per index so that N = 1e9 needs no tables.
//! - `mc`: Philox draws;
//! - `lhs`: stratum π_dim(index) of N, jittered by a Philox draw;
//! - `sobol`: Owen-scrambled Sobol' points, one seed per dimension.

use super::philox::{self, stream};
use super::unit_draw::UnitDraw;
use super::{lhs, sobol};
use crate::error::{Error, Result};

/// Which design draws the unit samples: Philox Monte Carlo, a Latin hypercube
/// or scrambled Sobol' points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DesignName {
    #[default]
    Mc,
    Lhs,
    Sobol,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub kind: DesignName,
    pub key: [u32; 2],
    /// N, the number of samples (LHS strata).
    pub samples: u64,
    /// Per-dimension keys: LHS permutation keys or Sobol scramble seeds.
    pub dimension_keys: Vec<u32>,
}

impl Design {
    pub fn new(kind: DesignName, seed: u64, samples: u64, dimensions: usize) -> Result<Design> {
        let (limit, name) = match kind {
            DesignName::Mc => (u64::MAX, "mc"),
            DesignName::Lhs => (lhs::MAX_SAMPLES, "lhs"),
            DesignName::Sobol => (sobol::MAX_SAMPLES, "sobol"),
        };
        if samples > limit {
            return Err(Error::invalid(
                "study",
                "study.samples",
                samples.to_string(),
                format!("the {name} design indexes at most {limit} samples; use design = \"mc\" for more"),
            ));
        }
        if kind == DesignName::Sobol && dimensions > sobol::DIMENSIONS {
            return Err(Error::invalid(
                "study",
                "study.design",
                "\"sobol\"",
                format!(
                    "{dimensions} random dimensions; the Sobol' tables hold {}",
                    sobol::DIMENSIONS
                ),
            ));
        }
        let key = philox::key(seed);
        let dimension_keys = (0..dimensions as u64)
            .map(|d| philox::draw(key, d, 0, stream::DIMENSION_KEYS))
            .collect();
        Ok(Design {
            kind,
            key,
            samples,
            dimension_keys,
        })
    }

    /// The 32-bit integer behind a draw: a Philox word (mc, lhs jitter) or a
    /// scrambled Sobol' point.
    pub fn bits(&self, index: u64, dim: usize) -> u32 {
        match self.kind {
            DesignName::Mc | DesignName::Lhs => {
                philox::draw(self.key, index, dim as u32, stream::DESIGN)
            }
            DesignName::Sobol => {
                sobol::scramble(sobol::point(index as u32, dim), self.dimension_keys[dim])
            }
        }
    }

    pub fn draw(&self, index: u64, dim: usize) -> UnitDraw {
        match self.kind {
            DesignName::Mc | DesignName::Sobol => UnitDraw::from_bits(self.bits(index, dim)),
            DesignName::Lhs => {
                let stratum =
                    lhs::permute(index as u32, self.samples as u32, self.dimension_keys[dim]);
                UnitDraw::from_stratum(stratum as u64, self.samples, self.bits(index, dim))
            }
        }
    }
}
