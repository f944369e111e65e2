//! The CPU twin of `shaders/sensitivity.wgsl`: the pick-and-freeze sums of a
//! sensitivity study (`sensitivity`, through `pick_and_freeze`, which the
//! tests' Ishigami function goes through too).

use crate::engine::sensitivity::{matrices, Matrix, SensitivityPlan};
use crate::stats::sobol_indices::{self, accumulate, quantities, SobolSums};
use rayon::prelude::*;
use std::ops::Range;

/// The pick-and-freeze driver every CPU sensitivity goes through (the gyro model
/// and the tests' Ishigami function alike): base samples in tiles, in parallel;
/// `evaluate(j, values)` fills values[matrix][output] for base sample j; each
/// tile's partial sums are added exactly into its batch.
pub fn pick_and_freeze(
    inputs: usize,
    outputs: usize,
    range: Range<u64>,
    sums: &mut SobolSums,
    evaluate: &(dyn Fn(u64, &mut [Vec<f64>]) + Sync),
) {
    let tile = sobol_indices::TILE;
    let q = quantities(inputs);
    let m = matrices(inputs);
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
                    let ab: Vec<f64> = (Matrix::FIRST_AB..m).map(|x| values[x][o]).collect();
                    accumulate(slot, values[Matrix::A][o], values[Matrix::B][o], &ab);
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
pub fn sensitivity(sp: &SensitivityPlan, range: Range<u64>, sums: &mut SobolSums) {
    let p = &sp.plan;
    let model = |j: u64, values: &mut [Vec<f64>]| {
        for (x, out) in values.iter_mut().enumerate() {
            // A lot sample's metrics come from its own gyro; an unstable one's
            // are its (unphysical) frequency response, and it fails jointly.
            // The noise is common to every matrix row of base sample j (the
            // GPU's sensitivity.wgsl draws it at j too): the factors' indices
            // are of the installation, and noise's share is what they leave.
            let sample = p.sample_at(&sp.values_for(j, x), Some(j));
            let c = &sample.coefficients;
            let mut worst = [0.0f64; crate::limits::MAX_SPECS];
            for k in 0..p.freqs.len() {
                // One evaluation of e serves every spec at this frequency.
                let fb = p.basis_at(sample.gyro.as_ref(), k);
                let e = p.measured_error(c, &fb, k, sample.index);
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
    pick_and_freeze(sp.inputs, sp.outputs(), range, sums, &model);
}
