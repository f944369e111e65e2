//! Accumulators of one metric's values: histogram counts, the yield count, exact
//! sums and the maximum. They merge exactly, so chunks, threads and shards combine
//! to the same numbers as one sequential run.

use super::exact_sum::ExactSum;
use super::histogram::{self, BINS};
use super::interval::{wilson, Z95};

#[derive(Debug, Clone, PartialEq)]
pub struct MetricAccumulator {
    /// Counts of |m| by the bins of `histogram`.
    pub counts: Vec<u64>,
    pub n: u64,
    /// Values with |m| ≤ max_error.
    pub pass: u64,
    /// Σ m (signed) and Σ m².
    pub sum: ExactSum,
    pub sum_sq: ExactSum,
    /// The largest m².
    pub max_square: f64,
}

impl Default for MetricAccumulator {
    fn default() -> Self {
        MetricAccumulator::new()
    }
}

impl MetricAccumulator {
    pub fn new() -> Self {
        MetricAccumulator {
            counts: vec![0; BINS],
            n: 0,
            pass: 0,
            sum: ExactSum::new(),
            sum_sq: ExactSum::new(),
            max_square: 0.0,
        }
    }

    /// One value at a time (tests, small runs); the kernels batch this.
    pub fn add(&mut self, value: f64, threshold: f64) {
        let m2 = value * value;
        self.counts[histogram::bin_of_square(m2)] += 1;
        self.n += 1;
        self.pass += (m2 <= threshold * threshold) as u64;
        self.sum.add(value);
        self.sum_sq.add(m2);
        self.max_square = self.max_square.max(m2);
    }

    pub fn merge(&mut self, other: &MetricAccumulator) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.n += other.n;
        self.pass += other.pass;
        self.sum.merge(&other.sum);
        self.sum_sq.merge(&other.sum_sq);
        self.max_square = self.max_square.max(other.max_square);
    }

    pub fn mean(&self) -> f64 {
        self.sum.value() / self.n as f64
    }

    /// Sample standard deviation.
    pub fn std(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let n = self.n as f64;
        let mean = self.mean();
        ((self.sum_sq.value() - n * mean * mean) / (n - 1.0))
            .max(0.0)
            .sqrt()
    }

    pub fn max(&self) -> f64 {
        self.max_square.sqrt()
    }

    /// Quantile of |m|, never above the exact maximum.
    pub fn quantile(&self, q: f64) -> f64 {
        histogram::quantile(&self.counts, q).min(self.max())
    }

    /// P(|m| ≤ max_error) with its Wilson 95 % interval.
    pub fn yield_interval(&self) -> (f64, f64, f64) {
        wilson(self.pass, self.n, Z95)
    }
}

/// Everything a Monte Carlo run accumulates.
#[derive(Debug, Clone, PartialEq)]
pub struct Accumulators {
    pub frequencies: Vec<MetricAccumulator>,
    /// The per-sample maximum of |m| over the band.
    pub band_worst: MetricAccumulator,
}

impl Accumulators {
    pub fn new(frequencies: usize) -> Self {
        Accumulators {
            frequencies: vec![MetricAccumulator::new(); frequencies],
            band_worst: MetricAccumulator::new(),
        }
    }

    /// As `new`, but an error instead of an abort when the memory is not there.
    pub fn try_new(frequencies: usize) -> crate::Result<Self> {
        super::memory::check(
            &format!("the histograms of {frequencies} frequencies"),
            frequencies as u64 * super::memory::BYTES_PER_FREQUENCY,
        )?;
        Ok(Accumulators::new(frequencies))
    }

    pub fn samples(&self) -> u64 {
        self.band_worst.n
    }

    pub fn merge(&mut self, other: &Accumulators) {
        for (a, b) in self.frequencies.iter_mut().zip(&other.frequencies) {
            a.merge(b);
        }
        self.band_worst.merge(&other.band_worst);
    }
}
