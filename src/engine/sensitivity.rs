//! The pick-and-freeze plan of a sensitivity study: base sample j draws matrix A
//! from design dimensions 0..k and B from k..2k of one 2k-dimensional design
//! (with Sobol', one sequence), AB_i is A with factor i from B. The CPU pass here
//! is the reference that `shaders/sensitivity.wgsl` mirrors.

use super::plan::Plan;
use crate::error::Result;
use crate::sampling::design::Design;
use crate::stats::sobol_indices::{self, SobolSums};
use crate::study::{DesignName, Study};
use std::ops::Range;

pub use super::stages::sensitivity::{pick_and_freeze, sensitivity};

#[derive(Debug, Clone)]
pub struct SensitivityPlan {
    pub plan: Plan,
    /// k, the random factors.
    pub factors: usize,
    /// The inputs the indices are of: the factors' groups (`Plan::groups`),
    /// one per factor where none is correlated.
    pub inputs: usize,
    pub batches: usize,
}

/// Backends take ranges of base samples that start on a tile.
pub fn check_start(range: &Range<u64>) -> crate::error::Result<()> {
    if range.start.is_multiple_of(sobol_indices::TILE) {
        Ok(())
    } else {
        Err(crate::error::Error::Unsupported(format!(
            "sensitivity ranges start on a multiple of {} samples (got {})",
            sobol_indices::TILE,
            range.start
        )))
    }
}

/// The pick-and-freeze matrices of one base sample: A, B, then AB_g (A with
/// the factors of input g from B) at FIRST_AB + g. Shared with `shaders/` by these names
/// (MATRIX_A, MATRIX_B, MATRIX_FIRST_AB).
pub struct Matrix;
impl Matrix {
    pub const A: usize = 0;
    pub const B: usize = 1;
    pub const FIRST_AB: usize = 2;
}

/// The matrices of a study with `inputs` inputs (groups of factors).
pub fn matrices(inputs: usize) -> usize {
    Matrix::FIRST_AB + inputs
}

/// Whether a factor of input `group` is drawn from B's dimensions in `matrix`.
pub fn from_b(matrix: usize, group: usize) -> bool {
    matrix == Matrix::B || matrix == Matrix::FIRST_AB + group
}

impl SensitivityPlan {
    pub fn new(study: &Study, base_samples: u64, seed: u64, design: DesignName) -> Result<Self> {
        let mut plan = Plan::new(study, base_samples, seed, design)?;
        let k = plan.random.len();
        plan.design = Design::new(design, seed, base_samples, 2 * k)?;
        let inputs = plan.groups.iter().max().map_or(0, |g| g + 1);
        Ok(SensitivityPlan {
            plan,
            factors: k,
            inputs,
            batches: sobol_indices::batches_for(base_samples),
        })
    }

    /// Outputs: each spec's metric at each frequency (spec-major), then each
    /// spec's band-worst, then the joint failure (1 when a spec fails, else 0).
    pub fn outputs(&self) -> usize {
        let s = self.plan.specs.len();
        s * self.plan.freqs.len() + s + 1
    }

    /// The output of spec `s`'s metric at frequency `k`.
    pub fn frequency_output(&self, s: usize, k: usize) -> usize {
        s * self.plan.freqs.len() + k
    }

    /// The output of spec `s`'s band-worst metric.
    pub fn band_worst_output(&self, s: usize) -> usize {
        self.plan.specs.len() * self.plan.freqs.len() + s
    }

    /// The output of the joint failure.
    pub fn joint_output(&self) -> usize {
        self.outputs() - 1
    }

    pub fn new_sums(&self) -> SobolSums {
        SobolSums::new(self.inputs, self.outputs(), self.batches)
    }

    /// The random factors' values of base sample `index` in `matrix`: each
    /// factor's draw from A's dimensions or B's, then the copula (a group is
    /// correlated within itself, so AB_g's group g is B's as B has it).
    pub fn values_for(&self, index: u64, matrix: usize) -> Vec<f64> {
        let p = &self.plan;
        let draws = (0..p.random.len())
            .map(|i| {
                let dim = if from_b(matrix, p.groups[i]) {
                    self.factors + i
                } else {
                    i
                };
                p.design.draw(index, dim)
            })
            .collect();
        p.values_of_draws(draws)
    }
}
