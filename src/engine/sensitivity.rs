//! The pick-and-freeze plan of a sensitivity study: base sample j draws matrix A
//! from design dimensions 0..k and B from k..2k of one 2k-dimensional design
//! (with Sobol', one sequence), AB_i is A with factor i from B. The CPU pass here
//! is the reference that `shaders/sensitivity.wgsl` mirrors.

use super::plan::Plan;
use crate::error::Result;
use crate::model::factors::Factors;
use crate::sampling::design::Design;
use crate::stats::sobol_indices::{self, accumulate, quantities, SobolSums};
use crate::study::{DesignName, Study};
use rayon::prelude::*;
use std::ops::Range;

#[derive(Debug, Clone)]
pub struct SensitivityPlan {
    pub plan: Plan,
    /// k, the random factors.
    pub factors: usize,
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

/// Matrix 0 is A, 1 is B, 2 + i is AB_i.
pub fn matrices(factors: usize) -> usize {
    factors + 2
}

/// Whether factor i of `matrix` is drawn from B's dimensions.
pub fn from_b(matrix: usize, factor: usize) -> bool {
    matrix == 1 || matrix == 2 + factor
}

impl SensitivityPlan {
    pub fn new(study: &Study, base_samples: u64, seed: u64, design: DesignName) -> Result<Self> {
        let mut plan = Plan::new(study, base_samples, seed, design)?;
        let k = plan.random.len();
        plan.design = Design::new(design, seed, base_samples, 2 * k)?;
        Ok(SensitivityPlan {
            plan,
            factors: k,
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
        SobolSums::new(self.factors, self.outputs(), self.batches)
    }

    /// The random factors' values of base sample `index` in `matrix`.
    pub fn values_for(&self, index: u64, matrix: usize) -> Vec<f64> {
        let p = &self.plan;
        p.random
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let dim = if from_b(matrix, i) {
                    self.factors + i
                } else {
                    i
                };
                r.distribution.quantile(&p.design.draw(index, dim))
            })
            .collect()
    }

    /// The model's factors of base sample `index` in `matrix` (nominal gyro).
    pub fn factors_for(&self, index: u64, matrix: usize) -> Factors {
        self.plan
            .factors_of(&self.values_for(index, matrix), &self.plan.gyro)
    }
}

/// The pick-and-freeze driver every CPU sensitivity goes through (the gyro model
/// and the tests' Ishigami function alike): base samples in tiles, in parallel;
/// `evaluate(j, values)` fills values[matrix][output] for base sample j; each
/// tile's partial sums are added exactly into its batch.
pub fn pick_and_freeze(
    factors: usize,
    outputs: usize,
    range: Range<u64>,
    sums: &mut SobolSums,
    evaluate: &(dyn Fn(u64, &mut [Vec<f64>]) + Sync),
) {
    let tile = sobol_indices::TILE;
    let q = quantities(factors);
    let m = matrices(factors);
    let partials: Vec<(u64, u64, Vec<f64>)> = (range.start / tile..range.end.div_ceil(tile))
        .into_par_iter()
        .map(|t| {
            let lo = (t * tile).max(range.start);
            let hi = ((t + 1) * tile).min(range.end);
            let mut partial = vec![0.0; outputs * q];
            let mut values = vec![vec![0.0; outputs]; m];
            for j in lo..hi {
                evaluate(j, &mut values);
                for (o, slot) in partial.chunks_mut(q).enumerate() {
                    let ab: Vec<f64> = (2..m).map(|x| values[x][o]).collect();
                    accumulate(slot, values[0][o], values[1][o], &ab);
                }
            }
            (t, hi - lo, partial)
        })
        .collect();
    for (t, n, partial) in partials {
        let batch = (t % sums.batches as u64) as usize;
        sums.add_count(batch, n);
        for (o, chunk) in partial.chunks(q).enumerate() {
            sums.add(batch, o, chunk);
        }
    }
}

/// The gyro model's outputs (`SensitivityPlan::outputs`): per spec |metric| at
/// each frequency, each spec's band-worst, the joint failure.
pub fn evaluate_cpu(sp: &SensitivityPlan, range: Range<u64>, sums: &mut SobolSums) {
    let p = &sp.plan;
    let model = |j: u64, values: &mut [Vec<f64>]| {
        for (x, out) in values.iter_mut().enumerate() {
            // A lot sample's metrics come from its own gyro; an unstable one's
            // are its (unphysical) frequency response, and it fails jointly.
            let sample = p.sample_of(&sp.values_for(j, x));
            let c = &sample.coefficients;
            let mut worst = [0.0f64; crate::study::MAX_SPECS];
            for k in 0..p.freqs.len() {
                // One evaluation of e serves every spec at this frequency.
                let fb = p.basis_at(sample.gyro.as_ref(), k);
                let e = p.error_in(c, &fb, k);
                for (s, spec) in p.specs.iter().enumerate() {
                    let v = p.spec_value_in(e, c, &fb, s).abs();
                    if spec.in_band[k] {
                        worst[s] = worst[s].max(v);
                    }
                    out[sp.frequency_output(s, k)] = v;
                }
            }
            let mut failed = !sample.stable;
            for (s, spec) in p.specs.iter().enumerate() {
                out[sp.band_worst_output(s)] = worst[s];
                failed |= worst[s] > spec.max_error || worst[s].is_nan();
            }
            out[sp.joint_output()] = failed as u8 as f64;
        }
    };
    pick_and_freeze(sp.factors, sp.outputs(), range, sums, &model);
}
