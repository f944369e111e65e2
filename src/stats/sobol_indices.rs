//! Sobol' sensitivity indices from pick-and-freeze matrices A, B and AB_i (A with
//! column i from B): first order by Saltelli (2010), total by Jansen (1999),
//!
//!   V = mean of f_A² and f_B² − (mean of f_A and f_B)²,
//!   S1_i = (1/N) Σ f_B (f_ABi − f_A) / V,   ST_i = (1/2N) Σ (f_A − f_ABi)² / V.
//!
//! The sums stream into batches of samples and merge exactly; 95 % intervals come
//! from a bootstrap over the batches (resampled with replacement by Philox), so
//! memory is O(batches × outputs × factors), never O(N).

use super::exact_sum::{ExactSum, SumStatus};
use crate::sampling::philox::{self, stream};

/// Samples per tile; a batch is a set of tiles (tile index mod batches).
pub const TILE: u64 = 256;
pub const MAX_BATCHES: usize = 64;

/// Sums of one output for one batch: f_A, f_A², f_B, f_B², then per factor the
/// first-order and total numerators.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolSums {
    pub factors: usize,
    pub outputs: usize,
    pub batches: usize,
    /// [batch][output][quantity], quantity = 4 + 2 · factor.
    sums: Vec<ExactSum>,
    pub counts: Vec<u64>,
}

/// The sums kept per output, in order: Σ f_A, Σ f_A², Σ f_B, Σ f_B², then per
/// factor i the pair Σ f_B (f_ABi − f_A), Σ (f_A − f_ABi)² from FIRST_FACTOR
/// + 2i. Shared with `shaders/sensitivity.wgsl` by these names (SOBOL_F_A, …).
pub struct Quantity;
impl Quantity {
    pub const F_A: usize = 0;
    pub const F_A_SQUARE: usize = 1;
    pub const F_B: usize = 2;
    pub const F_B_SQUARE: usize = 3;
    pub const FIRST_FACTOR: usize = 4;
}

/// Quantities per output.
pub fn quantities(factors: usize) -> usize {
    Quantity::FIRST_FACTOR + 2 * factors
}

/// Batches for N base samples: one per tile, at most MAX_BATCHES.
pub fn batches_for(samples: u64) -> usize {
    (samples.div_ceil(TILE) as usize).clamp(1, MAX_BATCHES)
}

impl SobolSums {
    pub fn new(factors: usize, outputs: usize, batches: usize) -> Self {
        SobolSums {
            factors,
            outputs,
            batches,
            sums: vec![ExactSum::new(); batches * outputs * quantities(factors)],
            counts: vec![0; batches],
        }
    }

    fn index(&self, batch: usize, output: usize, q: usize) -> usize {
        (batch * self.outputs + output) * quantities(self.factors) + q
    }

    /// Add one tile's partial sums (in f64) for one output.
    pub fn add(&mut self, batch: usize, output: usize, partial: &[f64]) {
        let base = self.index(batch, output, 0);
        for (s, &p) in self.sums[base..base + partial.len()]
            .iter_mut()
            .zip(partial)
        {
            s.add(p);
        }
    }

    /// The first output (frequency index; `outputs − 1` is the band-worst) whose
    /// sums met a non-finite value or overflowed, and how.
    pub fn first_inexact(&self) -> Option<(usize, SumStatus)> {
        let per_output = quantities(self.factors);
        self.sums.iter().enumerate().find_map(|(i, s)| {
            let status = s.status();
            (status != SumStatus::Exact).then_some(((i / per_output) % self.outputs, status))
        })
    }

    pub fn add_count(&mut self, batch: usize, samples: u64) {
        self.counts[batch] += samples;
    }

    pub fn merge(&mut self, other: &SobolSums) {
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            a.merge(b);
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    fn batch_values(&self, batch: usize, output: usize) -> Vec<f64> {
        let base = self.index(batch, output, 0);
        self.sums[base..base + quantities(self.factors)]
            .iter()
            .map(|s| s.value())
            .collect()
    }

    /// Point estimates and bootstrap 95 % intervals for one output.
    pub fn estimate(&self, output: usize, resamples: u64, seed: u64) -> Vec<SobolEstimate> {
        let per_batch: Vec<Vec<f64>> = (0..self.batches)
            .map(|b| self.batch_values(b, output))
            .collect();
        let all = combine(&per_batch, &self.counts, &vec![1; self.batches]);
        let point = indices(&all.0, all.1, self.factors);
        let key = philox::key(seed);
        let mut boot: Vec<Vec<(f64, f64)>> = vec![Vec::new(); self.factors];
        for r in 0..resamples {
            let mut weights = vec![0u64; self.batches];
            for draw in 0..self.batches {
                let x = philox::draw(
                    key,
                    r * MAX_BATCHES as u64 + draw as u64,
                    output as u32,
                    stream::BOOTSTRAP,
                );
                weights[((x as u64 * self.batches as u64) >> 32) as usize] += 1;
            }
            let (sums, n) = combine(&per_batch, &self.counts, &weights);
            for (i, est) in indices(&sums, n, self.factors).into_iter().enumerate() {
                if est.0.is_finite() && est.1.is_finite() {
                    boot[i].push(est);
                }
            }
        }
        point
            .into_iter()
            .zip(boot)
            .map(|((s1, st), b)| {
                let (s1_lo, s1_hi) = percentile_interval(b.iter().map(|x| x.0).collect());
                let (st_lo, st_hi) = percentile_interval(b.iter().map(|x| x.1).collect());
                SobolEstimate {
                    s1,
                    s1_lo,
                    s1_hi,
                    st,
                    st_lo,
                    st_hi,
                }
            })
            .collect()
    }
}

/// Add one sample's terms to a partial sum vector.
#[inline]
pub fn accumulate(partial: &mut [f64], f_a: f64, f_b: f64, f_ab: &[f64]) {
    partial[Quantity::F_A] += f_a;
    partial[Quantity::F_A_SQUARE] += f_a * f_a;
    partial[Quantity::F_B] += f_b;
    partial[Quantity::F_B_SQUARE] += f_b * f_b;
    for (i, &f) in f_ab.iter().enumerate() {
        let at = Quantity::FIRST_FACTOR + 2 * i;
        partial[at] += f_b * (f - f_a);
        partial[at + 1] += (f_a - f) * (f_a - f);
    }
}

fn combine(per_batch: &[Vec<f64>], counts: &[u64], weights: &[u64]) -> (Vec<f64>, f64) {
    let q = per_batch.first().map_or(0, |v| v.len());
    let mut sums = vec![0.0; q];
    let mut n = 0.0;
    for ((v, &c), &w) in per_batch.iter().zip(counts).zip(weights) {
        if w == 0 {
            continue;
        }
        for (s, x) in sums.iter_mut().zip(v) {
            *s += w as f64 * x;
        }
        n += (w * c) as f64;
    }
    (sums, n)
}

/// (S1_i, ST_i) from the sums over n samples.
fn indices(sums: &[f64], n: f64, factors: usize) -> Vec<(f64, f64)> {
    let mean = (sums[0] + sums[2]) / (2.0 * n);
    let variance = (sums[1] + sums[3]) / (2.0 * n) - mean * mean;
    (0..factors)
        .map(|i| {
            if variance <= 0.0 || n == 0.0 {
                return (f64::NAN, f64::NAN);
            }
            (
                sums[4 + 2 * i] / n / variance,
                sums[5 + 2 * i] / (2.0 * n) / variance,
            )
        })
        .collect()
}

fn percentile_interval(mut v: Vec<f64>) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    (at(0.025), at(0.975))
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SobolEstimate {
    pub s1: f64,
    pub s1_lo: f64,
    pub s1_hi: f64,
    pub st: f64,
    pub st_lo: f64,
    pub st_hi: f64,
}
