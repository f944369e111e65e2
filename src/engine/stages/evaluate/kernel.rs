//! The lane kernel: a block of samples through one spec at one frequency,
//! eight samples at a time, each tile's sums in a fixed lane order, compiled
//! for every SIMD level with the same bits.

use super::error::{error_at, errors, Bases, Parts};
use super::metric::MetricKind;
use super::{Block, Frequency, LANES};
use crate::engine::cpu::SimdLevel;
use crate::engine::TILE;
use crate::stats::accumulator::MetricAccumulator;
use crate::stats::histogram::{bin_of_square, BINS};

/// Where one sample's value goes, in `kernel`'s order: the lane sums of its
/// tile, the lane counters, its band-worst slot and the histogram (the scalar
/// tail and the lot path share it).
pub(crate) struct Lanes<'a> {
    pub(crate) sum: &'a mut [f64; LANES],
    pub(crate) sum_sq: &'a mut [f64; LANES],
    pub(crate) max_square: &'a mut [f64; LANES],
    pub(crate) pass: &'a mut [u64; LANES],
    pub(crate) counts: &'a mut [u64; BINS],
}

impl Lanes<'_> {
    /// The metric from e at one sample, added at `lane`; returns its m².
    #[inline(always)]
    pub(crate) fn add<M: MetricKind>(
        &mut self,
        lane: usize,
        (re, im): (f64, f64),
        f: &Frequency,
        band: Option<&mut f64>,
    ) -> f64 {
        let (value, m2) = M::eval(&[re; LANES], &[im; LANES], f);
        let (value, m2) = (value[0], m2[0]);
        self.sum[lane] += value;
        self.sum_sq[lane] += m2;
        self.max_square[lane] = if m2 > self.max_square[lane] {
            m2
        } else {
            self.max_square[lane]
        };
        self.pass[lane] += (m2 <= f.threshold_square) as u64;
        if let Some(slot) = band {
            *slot = slot.max(m2);
        }
        self.counts[bin_of_square(m2)] += 1;
        m2
    }
}

/// A fixed pairwise order, so that the tile sum does not depend on SIMD width.
#[inline(always)]
pub(crate) fn lanes_sum(s: &[f64; LANES]) -> f64 {
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))
}

/// Run the kernel compiled for `simd`; all variants compute the same bits.
pub(crate) fn run<const K: usize, M: MetricKind, const DELAY: bool, const CORR: bool>(
    simd: SimdLevel,
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    acc: &mut MetricAccumulator,
    counts: &mut [u64; BINS],
    band: Option<&mut [f64]>,
) {
    match simd {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: a CpuBackend holds only a level whose `supported` detected at run
        // time every feature run_avx512 enables (avx512f, avx512dq, avx512vl, avx2).
        SimdLevel::Avx512 => unsafe {
            run_avx512::<K, M, DELAY, CORR>(basis, f, block, acc, counts, band)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above, avx2 was detected at run time.
        SimdLevel::Avx2 => unsafe {
            run_avx2::<K, M, DELAY, CORR>(basis, f, block, acc, counts, band)
        },
        _ => kernel::<K, M, DELAY, CORR>(basis, f, block, acc, counts, band),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
pub(crate) unsafe fn run_avx512<
    const K: usize,
    M: MetricKind,
    const DELAY: bool,
    const CORR: bool,
>(
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    acc: &mut MetricAccumulator,
    counts: &mut [u64; BINS],
    band: Option<&mut [f64]>,
) {
    kernel::<K, M, DELAY, CORR>(basis, f, block, acc, counts, band)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn run_avx2<
    const K: usize,
    M: MetricKind,
    const DELAY: bool,
    const CORR: bool,
>(
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    acc: &mut MetricAccumulator,
    counts: &mut [u64; BINS],
    band: Option<&mut [f64]>,
) {
    kernel::<K, M, DELAY, CORR>(basis, f, block, acc, counts, band)
}

/// How many samples of `range` give a non-finite m²: the cold path of a tile whose
/// sum came out non-finite, recomputed so that the hot loop carries no counter.
#[cold]
#[inline(never)]
pub(crate) fn count_non_finite<
    const K: usize,
    M: MetricKind,
    const DELAY: bool,
    const CORR: bool,
>(
    cols: &[&[f64]; K],
    b: &Parts<K>,
    range: std::ops::Range<usize>,
    f: &Frequency,
    block: &Block,
) -> u64 {
    range
        .filter(|&i| {
            let (re, im) = error_at::<K, DELAY, CORR>(cols, b, i, f, block);
            !M::eval(&[re; LANES], &[im; LANES], f).1[0].is_finite()
        })
        .count() as u64
}

#[inline(always)]
pub(crate) fn kernel<const K: usize, M: MetricKind, const DELAY: bool, const CORR: bool>(
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    acc: &mut MetricAccumulator,
    counts: &mut [u64; BINS],
    mut band: Option<&mut [f64]>,
) {
    let len = block.len;
    let cols: [&[f64]; K] = std::array::from_fn(|t| &block.coefficients[t * len..(t + 1) * len]);
    let parts = Parts::<K>::of(basis, CORR);
    // Lane-wise counters and maxima keep the loop in vector registers.
    let mut pass = [0u64; LANES];
    let mut max_square = [acc.max_square; LANES];
    let tile = TILE as usize;
    let mut bins = [0u32; TILE as usize];
    let mut tile_start = 0;
    while tile_start < len {
        let tile_end = (tile_start + tile).min(len);
        let mut sum = [0.0; LANES];
        let mut sum_sq = [0.0; LANES];
        let mut i = tile_start;
        while i + LANES <= tile_end {
            let (re, im) = errors::<K, DELAY, CORR>(&cols, &parts, i, f, block);
            let (value, m2) = M::eval(&re, &im, f);
            for l in 0..LANES {
                sum[l] += value[l];
                sum_sq[l] += m2[l];
                max_square[l] = if m2[l] > max_square[l] {
                    m2[l]
                } else {
                    max_square[l]
                };
                pass[l] += (m2[l] <= f.threshold_square) as u64;
            }
            if let Some(band) = band.as_deref_mut() {
                let slot = &mut band[i..i + LANES];
                for l in 0..LANES {
                    slot[l] = slot[l].max(m2[l]);
                }
            }
            // Bins go through a buffer: vector stores, then scalar increments fed by loads.
            let offset = i - tile_start;
            for l in 0..LANES {
                bins[offset + l] = crate::stats::histogram::bin_index(m2[l]);
            }
            i += LANES;
        }
        for &b in &bins[..(i - tile_start)] {
            counts[b as usize] += 1;
        }
        while i < tile_end {
            let e = error_at::<K, DELAY, CORR>(&cols, &parts, i, f, block);
            let mut lanes = Lanes {
                sum: &mut sum,
                sum_sq: &mut sum_sq,
                max_square: &mut max_square,
                pass: &mut pass,
                counts,
            };
            let slot = band.as_deref_mut().map(|b| &mut b[i]);
            lanes.add::<M>((i - tile_start) % LANES, e, f, slot);
            i += 1;
        }
        // One check per tile: a NaN or ∞ anywhere in it makes the tile sum non-finite.
        let tile_sum_sq = lanes_sum(&sum_sq);
        if !tile_sum_sq.is_finite() {
            acc.non_finite += count_non_finite::<K, M, DELAY, CORR>(
                &cols,
                &parts,
                tile_start..tile_end,
                f,
                block,
            );
        }
        acc.sum.add(lanes_sum(&sum));
        acc.sum_sq.add(tile_sum_sq);
        tile_start = tile_end;
    }
    acc.n += len as u64;
    acc.pass += pass.iter().sum::<u64>();
    acc.max_square = max_square
        .iter()
        .fold(acc.max_square, |m, &x| if x > m { x } else { m });
}

/// Where `stream` sends a block's errors: eight samples at a time, then the
/// tail one by one, in sample order. `Lanes` is what the sink reads and sums
/// through the block, held by the kernel (in registers, where no store
/// through the sink's references can reach it) from `begin` to `end`.
pub(crate) trait ErrorSink {
    type Lanes;
    fn begin(&mut self) -> Self::Lanes;
    fn lanes(&mut self, sums: &mut Self::Lanes, re: &[f64; LANES], im: &[f64; LANES]);
    fn one(&mut self, sums: &mut Self::Lanes, re: f64, im: f64);
    fn end(&mut self, sums: Self::Lanes);
}

/// e at every sample of a block, through `sink` (a pass that keeps more of e
/// than one metric: the uncertainty kind), compiled for `simd` as `run` is.
pub(crate) fn stream<const K: usize, const DELAY: bool, const CORR: bool, S: ErrorSink>(
    simd: SimdLevel,
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    sink: &mut S,
) {
    match simd {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `run`: the level was detected at run time.
        SimdLevel::Avx512 => unsafe { stream_avx512::<K, DELAY, CORR, S>(basis, f, block, sink) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above, avx2 was detected at run time.
        SimdLevel::Avx2 => unsafe { stream_avx2::<K, DELAY, CORR, S>(basis, f, block, sink) },
        _ => stream_lanes::<K, DELAY, CORR, S>(basis, f, block, sink),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
unsafe fn stream_avx512<const K: usize, const DELAY: bool, const CORR: bool, S: ErrorSink>(
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    sink: &mut S,
) {
    stream_lanes::<K, DELAY, CORR, S>(basis, f, block, sink)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn stream_avx2<const K: usize, const DELAY: bool, const CORR: bool, S: ErrorSink>(
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    sink: &mut S,
) {
    stream_lanes::<K, DELAY, CORR, S>(basis, f, block, sink)
}

#[inline(always)]
fn stream_lanes<const K: usize, const DELAY: bool, const CORR: bool, S: ErrorSink>(
    basis: &Bases,
    f: &Frequency,
    block: &Block,
    sink: &mut S,
) {
    let len = block.len;
    let cols: [&[f64]; K] = std::array::from_fn(|t| &block.coefficients[t * len..(t + 1) * len]);
    let parts = Parts::<K>::of(basis, CORR);
    let mut sums = sink.begin();
    let mut i = 0;
    while i + LANES <= len {
        let (re, im) = errors::<K, DELAY, CORR>(&cols, &parts, i, f, block);
        sink.lanes(&mut sums, &re, &im);
        i += LANES;
    }
    while i < len {
        let (re, im) = error_at::<K, DELAY, CORR>(&cols, &parts, i, f, block);
        sink.one(&mut sums, re, im);
        i += 1;
    }
    sink.end(sums);
}
