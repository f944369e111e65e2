//! What the accumulators cost in memory, and the check that refuses a run that
//! cannot fit before anything large is allocated.
//!
//! A Monte Carlo run keeps one log-binned histogram per grid frequency
//! ([`BYTES_PER_FREQUENCY`], about 82 KB), so memory grows with the grid, not
//! with the samples. Without a check, a grid of 100 000 frequencies asks for
//! gigabytes in small pieces until an allocation fails and the process aborts.

use super::accumulator::MetricAccumulator;
use super::histogram::BINS;

/// Bytes of one frequency's accumulator: its histogram counts and its sums.
pub const BYTES_PER_FREQUENCY: u64 =
    (BINS * std::mem::size_of::<u64>() + std::mem::size_of::<MetricAccumulator>()) as u64;

/// The copies of the per-frequency accumulators a Monte Carlo run holds at its peak: the
/// run's own, and a shard being merged into it or the GPU's counts (u32, with
/// a read-back of at most 8 MB; on a CPU adapter both in host memory). The
/// GPU's pilot and the samples file keep no histograms.
pub const PEAK_COPIES: u64 = 2;

/// What an uncertainty study keeps per frequency: three linear histograms
/// (magnitude, phase, Mahalanobis distance²), its sums and its budget.
pub const UNCERTAINTY_BYTES_PER_FREQUENCY: u64 =
    3 * crate::stats::coverage::LINEAR_BINS as u64 * 8 + 4096;

/// The same for an allocate study: its baseline run's accumulators stay while
/// each yield it tries evaluates into another set on the in-band grid.
pub const ALLOCATE_PEAK_COPIES: u64 = 3;

/// Memory a point or sweep holds per row (one line at one frequency) while it
/// computes and writes its table: measured at about 460 bytes.
pub const BYTES_PER_ROW: u64 = 512;

/// Memory the per-frequency accumulators of a run need at their peak, bytes;
/// `rows` is frequencies × specs, `copies` PEAK_COPIES or ALLOCATE_PEAK_COPIES.
pub fn run_bytes(rows: usize, copies: u64) -> u64 {
    copies * rows as u64 * BYTES_PER_FREQUENCY
}

#[cfg(test)]
mod tests {
    use super::*;

    // 80 octaves × 128 bins + 2, eight bytes a count, plus the sums.
    const _: () = assert!(BYTES_PER_FREQUENCY >= 10_242 * 8);
    const _: () = assert!(BYTES_PER_FREQUENCY < 10_242 * 8 + 1024);
}
