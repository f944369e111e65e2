//! The CPU backend: rayon over frequencies within blocks of samples, f64.
//!
//! For each block: the per-sample coefficients are computed in parallel; then each
//! task takes a run of frequencies and streams the block through them, so a
//! frequency's histogram (82 KB) and the block's coefficients stay in cache. The
//! band-worst value of a sample is the maximum over tasks, which is exact. Sums are
//! formed per tile in a fixed lane order and added to exact accumulators, so the
//! result is bit-identical for any thread count and block size.
//!
//! Each spec is its own pass over the block (its metric from the same
//! coefficients); a sample's joint pass/fail is the OR of the specs' failures.

use super::plan::Plan;
use super::stages::band_worst::{band_max, band_worst};
use super::stages::evaluate::{evaluate, lot_bands, Columns};
use super::{Backend, BackendInfo, TILE};
use crate::error::{Error, Result};
use crate::stats::accumulator::Accumulators;
use rayon::prelude::*;
use std::ops::Range;

pub struct CpuBackend {
    pool: rayon::ThreadPool,
    threads: usize,
    /// Samples per block if set, else `default_block`'s.
    block: Option<usize>,
    simd: SimdLevel,
}

/// The vector unit the frequency passes are compiled for. Every level gives the
/// same bits (no FMA contraction, IEEE sqrt, a fixed lane order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdLevel {
    /// No target features beyond the build's baseline.
    Portable,
    Avx2,
    /// AVX-512 F, DQ and VL with AVX2: what `run_avx512` enables.
    Avx512,
}

impl SimdLevel {
    pub const ALL: [SimdLevel; 3] = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512];

    /// Whether this CPU has every feature the level's code is compiled with.
    pub fn supported(self) -> bool {
        match self {
            SimdLevel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => {
                is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512dq")
                    && is_x86_feature_detected!("avx512vl")
                    && is_x86_feature_detected!("avx2")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest level this CPU supports.
    pub fn detect() -> SimdLevel {
        SimdLevel::ALL
            .into_iter()
            .rev()
            .find(|l| l.supported())
            .unwrap_or(SimdLevel::Portable)
    }

    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Portable => "baseline",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }
}

impl CpuBackend {
    /// `threads`: None for all cores. `block`: samples per block, rounded up to
    /// tiles (None: `default_block`'s).
    pub fn new(threads: Option<usize>, block: Option<usize>) -> Result<Self> {
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(t) = threads {
            if t == 0 {
                return Err(Error::invalid(
                    "CPU backend",
                    "threads",
                    "0",
                    "needs at least one thread",
                ));
            }
            builder = builder.num_threads(t);
        }
        let pool = builder
            .build()
            .map_err(|e| Error::Unsupported(format!("cannot start CPU threads: {e}")))?;
        let tile = TILE as usize;
        let block = block.map(|b| b.max(1).div_ceil(tile) * tile);
        Ok(CpuBackend {
            threads: pool.current_num_threads(),
            pool,
            block,
            simd: SimdLevel::detect(),
        })
    }

    /// Use `level`'s code path instead of the widest one; refused if this CPU
    /// lacks one of its features. For tests that compare the paths.
    pub fn with_simd(mut self, level: SimdLevel) -> Result<Self> {
        if !level.supported() {
            return Err(Error::Unsupported(format!(
                "this CPU lacks the {} instructions",
                level.name()
            )));
        }
        self.simd = level;
        Ok(self)
    }

    pub fn simd(&self) -> SimdLevel {
        self.simd
    }

    /// Evaluate one block; returns, per spec, the band-worst m² of each sample.
    pub fn evaluate_block(
        &self,
        plan: &Plan,
        start: u64,
        len: usize,
        acc: &mut Accumulators,
    ) -> Vec<Vec<f64>> {
        self.pool
            .install(|| evaluate_block(plan, start, len, acc, self.threads, self.simd))
    }
}

impl Backend for CpuBackend {
    fn info(&self) -> BackendInfo {
        BackendInfo {
            kind: "cpu".into(),
            name: cpu_name(),
            device_type: crate::units::count(self.threads, "thread", "threads"),
            driver: format!("f64, {}", self.simd.name()),
            choice: String::new(),
        }
    }

    fn evaluate(
        &self,
        plan: &Plan,
        range: Range<u64>,
        acc: &mut Accumulators,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<()> {
        if !range.start.is_multiple_of(TILE) {
            return Err(Error::Unsupported(format!(
                "sample ranges start on a multiple of {TILE} (got {}); split runs at tile boundaries",
                range.start
            )));
        }
        let block = self.block.unwrap_or_else(|| default_block(plan));
        let mut start = range.start;
        while start < range.end {
            let len = (block as u64).min(range.end - start) as usize;
            self.evaluate_block(plan, start, len, acc);
            progress(len as u64);
            start += len as u64;
        }
        Ok(())
    }

    fn evaluate_sensitivity(
        &self,
        plan: &super::sensitivity::SensitivityPlan,
        range: Range<u64>,
        sums: &mut crate::stats::sobol_indices::SobolSums,
    ) -> Result<()> {
        super::sensitivity::check_start(&range)?;
        self.pool
            .install(|| super::sensitivity::sensitivity(plan, range, sums));
        Ok(())
    }
}

/// Samples per block: each frequency pass over a block touches some 3000 bins
/// of that frequency's histogram (82 KB, 26 octaves of m²), which come from
/// memory, 1000 frequencies' worth being far beyond the caches; a block of
/// SPAN samples spreads those misses over 64 times more evaluations than one
/// of 8 tiles, and runs the main shape about 1.4 times as fast (BENCHMARKS.md).
/// A lot's passes hold each sample's bases at one frequency (352 bytes a
/// sample and task), so its blocks stay at 8 tiles.
fn default_block(plan: &Plan) -> usize {
    if plan.per_sample_gyro {
        8 * TILE as usize
    } else {
        super::SPAN as usize
    }
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

fn evaluate_block(
    plan: &Plan,
    start: u64,
    len: usize,
    acc: &mut Accumulators,
    threads: usize,
    simd: SimdLevel,
) -> Vec<Vec<f64>> {
    let samples: Vec<_> = (0..len as u64)
        .into_par_iter()
        .map(|i| plan.sample(start + i))
        .collect();
    let (gyros, stable): (Vec<_>, Vec<bool>) = if plan.per_sample_gyro {
        samples
            .iter()
            .map(|s| {
                let g = s
                    .gyro
                    .clone()
                    .expect("a lot plan gives each sample its gyro");
                (g, s.stable)
            })
            .unzip()
    } else {
        (Vec::new(), Vec::new())
    };
    let unstable = stable.iter().filter(|&&s| !s).count() as u64;
    let rows: Vec<_> = samples.into_iter().map(|s| s.coefficients).collect();
    let columns = Columns::of(plan, start, &rows);
    drop(rows);
    let block = columns.block(&gyros, &stable);
    let freqs = plan.freqs.len();
    let chunk = freqs.div_ceil(threads * 4).max(1);
    let bands: Vec<Vec<f64>> = if plan.per_sample_gyro {
        lot_bands(plan, &block, acc, chunk, simd)
    } else {
        (0..plan.specs.len())
            .map(|s| {
                acc.specs[s]
                    .frequencies
                    .par_chunks_mut(chunk)
                    .enumerate()
                    .map(|(c, accs)| {
                        let mut band = vec![0.0; len];
                        for (j, a) in accs.iter_mut().enumerate() {
                            evaluate(plan, s, c * chunk + j, &block, &[], a, &mut band, simd);
                        }
                        band
                    })
                    .reduce(|| vec![0.0; len], band_max)
            })
            .collect()
    };
    let mut failed = vec![0u32; len];
    for (s, (spec, band)) in plan.specs.iter().zip(&bands).enumerate() {
        let sa = &mut acc.specs[s];
        let threshold = spec.threshold_square();
        band_worst(band, &stable, threshold, &mut sa.band_worst);
        sa.band_worst.unstable += unstable;
        for (i, (f, &m2)) in failed.iter_mut().zip(band).enumerate() {
            // A NaN fails, and so does an unstable sample.
            let unstable = stable.get(i).is_some_and(|&s| !s);
            *f |= ((m2 > threshold || m2.is_nan() || unstable) as u32) << s;
        }
    }
    acc.joint.add(start, &failed);
    acc.joint.unstable += unstable;
    bands
}
