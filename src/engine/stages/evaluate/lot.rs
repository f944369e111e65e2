//! A production lot's frequency passes (docs/model.md §10): each sample's
//! bases from its own gyro, then the kernel's arithmetic one sample at a time.

use super::error::{error_at, Bases, Parts};
use super::kernel::{lanes_sum, Lanes};
use super::metric::MetricKind;
use super::{evaluate, frequency, Block, LANES};
use crate::engine::cpu::SimdLevel;
use crate::engine::plan::Plan;
use crate::engine::stages::band_worst::band_max;
use crate::engine::stages::lot::{FrequencyBasis, LotLanes};
use crate::engine::TILE;
use crate::model::metrics::Metric;
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
use crate::stats::histogram::BINS;
use rayon::prelude::*;

/// A lot's frequency passes: per task a run of frequencies, each sample's
/// bases computed once per frequency for every spec. Returns each spec's band.
pub(crate) fn lot_bands(
    plan: &Plan,
    block: &Block,
    acc: &mut Accumulators,
    chunk: usize,
    simd: SimdLevel,
) -> Vec<Vec<f64>> {
    let len = block.len;
    let specs = plan.specs.len();
    // Per run of frequencies, every spec's accumulators of those frequencies.
    let mut runs: Vec<Vec<&mut [MetricAccumulator]>> = Vec::new();
    for sa in acc.specs.iter_mut() {
        for (c, part) in sa.frequencies.chunks_mut(chunk).enumerate() {
            if runs.len() <= c {
                runs.push(Vec::with_capacity(specs));
            }
            runs[c].push(part);
        }
    }
    let zero = plan.basis_at(None, 0);
    let lanes = LotLanes::new(block.gyros, block.stable);
    runs.into_par_iter()
        .enumerate()
        .map(|(c, mut accs)| {
            let mut bands = vec![vec![0.0; len]; specs];
            let mut bases = vec![zero; len];
            for j in 0..accs[0].len() {
                let fi = c * chunk + j;
                plan.bases_into(&lanes, fi, &mut bases, simd != SimdLevel::Portable);
                for (s, band) in bands.iter_mut().enumerate() {
                    let a = &mut accs[s][j];
                    evaluate(plan, s, fi, block, &bases, a, band, SimdLevel::Portable);
                }
            }
            bands
        })
        .reduce(
            || vec![vec![0.0; len]; specs],
            |x, y| x.into_iter().zip(y).map(|(a, b)| band_max(a, b)).collect(),
        )
}

/// A lot's pass at one frequency (docs/model.md §10): each sample's bases from its
/// own gyro (`Plan::basis_at`, in `bases`), then `kernel`'s arithmetic one sample at a
/// time with its sums in the same lanes, so that a lot of identical gyros
/// gives `kernel`'s bits. Unstable samples are left out, counted in `unstable`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn lot_kernel<const K: usize, M: MetricKind, const DELAY: bool, const CORR: bool>(
    plan: &Plan,
    s: usize,
    fi: usize,
    block: &Block,
    bases: &[FrequencyBasis],
    acc: &mut MetricAccumulator,
    counts: &mut [u64; BINS],
    mut band: Option<&mut [f64]>,
) {
    let len = block.len;
    let drift = plan.specs[s].metric == Metric::Drift;
    let cols: [&[f64]; K] = std::array::from_fn(|t| &block.coefficients[t * len..(t + 1) * len]);
    let mut pass = [0u64; LANES];
    let mut max_square = [acc.max_square; LANES];
    let tile = TILE as usize;
    let mut tile_start = 0;
    let mut measured = 0;
    while tile_start < len {
        let tile_end = (tile_start + tile).min(len);
        let mut sum = [0.0; LANES];
        let mut sum_sq = [0.0; LANES];
        for i in tile_start..tile_end {
            if !block.stable[i] {
                acc.unstable += 1;
                continue;
            }
            measured += 1;
            let fb = &bases[i];
            // Borrowed, not copied: a basis is 352 bytes, per evaluation.
            let parts = if drift {
                let (y, x) = (plan.drift_only(&fb.y), plan.drift_only(&fb.x));
                Parts::<K>::of(&Bases { y: &y, x: &x }, CORR)
            } else {
                Parts::<K>::of(&Bases { y: &fb.y, x: &fb.x }, CORR)
            };
            let f = frequency(
                plan,
                s,
                fi,
                fb.w_y0,
                fb.w_xx,
                plan.scale_square_for(s, fb.w_y0),
            );
            let e = error_at::<K, DELAY, CORR>(&cols, &parts, i, &f, block);
            let mut lanes = Lanes {
                sum: &mut sum,
                sum_sq: &mut sum_sq,
                max_square: &mut max_square,
                pass: &mut pass,
                counts,
            };
            let slot = band.as_deref_mut().map(|b| &mut b[i]);
            let m2 = lanes.add::<M>((i - tile_start) % LANES, e, &f, slot);
            acc.non_finite += (!m2.is_finite()) as u64;
        }
        acc.sum.add(lanes_sum(&sum));
        acc.sum_sq.add(lanes_sum(&sum_sq));
        tile_start = tile_end;
    }
    acc.n += measured;
    acc.pass += pass.iter().sum::<u64>();
    acc.max_square = max_square
        .iter()
        .fold(acc.max_square, |m, &x| if x > m { x } else { m });
}
