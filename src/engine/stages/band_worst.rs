//! The CPU twin of `shaders/band_worst.wgsl`: each sample's worst m² over a
//! spec's band into the band-worst accumulator (|m| = √(max m²)), and the
//! joint pass/fail masks of every spec together.

use super::evaluate::kernel::lanes_sum;
use super::evaluate::{counted, LANES};
use crate::engine::TILE;
use crate::stats::accumulator::MetricAccumulator;
use crate::stats::histogram::{bin_of_square, BINS};

/// The per-sample maximum of two bands.
pub(crate) fn band_max(mut x: Vec<f64>, y: Vec<f64>) -> Vec<f64> {
    for (a, b) in x.iter_mut().zip(y) {
        *a = a.max(b);
    }
    x
}

/// The band-worst values: |m| = √(max m²) per sample; unstable samples of a
/// lot (`stable[i]` false; empty: all stable) are left out.
pub(crate) fn band_worst(
    band: &[f64],
    stable: &[bool],
    threshold_square: f64,
    acc: &mut MetricAccumulator,
) {
    counted(acc, |acc, counts| {
        band_worst_into(band, stable, threshold_square, acc, counts)
    })
}

pub(crate) fn band_worst_into(
    band: &[f64],
    stable: &[bool],
    threshold_square: f64,
    acc: &mut MetricAccumulator,
    counts: &mut [u64; BINS],
) {
    let tile_len = TILE as usize;
    for (t, tile) in band.chunks(tile_len).enumerate() {
        let mut sum = [0.0; LANES];
        let mut sum_sq = [0.0; LANES];
        let mut n = 0;
        for (i, &m2) in tile.iter().enumerate() {
            if stable.get(t * tile_len + i).is_some_and(|&s| !s) {
                continue;
            }
            n += 1;
            sum[i % LANES] += m2.sqrt();
            sum_sq[i % LANES] += m2;
            counts[bin_of_square(m2)] += 1;
            acc.pass += (m2 <= threshold_square) as u64;
            acc.max_square = acc.max_square.max(m2);
        }
        acc.sum.add(lanes_sum(&sum));
        acc.sum_sq.add(lanes_sum(&sum_sq));
        acc.n += n;
    }
}
