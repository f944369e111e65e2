//! What the accumulators cost in memory, and the check that refuses a run that
//! cannot fit before anything large is allocated.
//!
//! A Monte Carlo run keeps one log-binned histogram per grid frequency
//! ([`BYTES_PER_FREQUENCY`], about 82 KB), so memory grows with the grid, not
//! with the samples. Without a check, a grid of 100 000 frequencies asks for
//! gigabytes in small pieces until an allocation fails and the process aborts.

use super::accumulator::MetricAccumulator;
use super::histogram::BINS;
use crate::error::{Error, Result};

/// Bytes of one frequency's accumulator: its histogram counts and its sums.
pub const BYTES_PER_FREQUENCY: u64 =
    (BINS * std::mem::size_of::<u64>() + std::mem::size_of::<MetricAccumulator>()) as u64;

/// The copies of the per-frequency accumulators a run holds at its peak: the
/// run's own, a scratch set for recomputed samples or the GPU's pilot, and the
/// GPU's read-back of its counts.
pub const PEAK_COPIES: u64 = 3;

/// Memory the per-frequency accumulators of a run over `frequencies` need at
/// their peak, bytes.
pub fn run_bytes(frequencies: usize) -> u64 {
    PEAK_COPIES * frequencies as u64 * BYTES_PER_FREQUENCY
}

/// Memory the system can give this process now, bytes: `MemAvailable` of
/// /proc/meminfo, or None where that is not known (then only the allocation
/// itself can fail, and it does so with an error, not an abort).
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb.saturating_mul(1024))
}

/// Refuse `needed` bytes for `what` when more than this share of the available
/// memory: the rest is for the process, the files and the other programs.
const USABLE_SHARE: f64 = 0.8;

/// Err when `needed` bytes do not fit in the memory available now.
pub fn check(what: &str, needed: u64) -> Result<()> {
    let Some(available) = available_bytes() else {
        return Ok(());
    };
    if needed as f64 <= USABLE_SHARE * available as f64 {
        return Ok(());
    }
    Err(Error::TooLarge {
        what: what.to_string(),
        needed: human_bytes(needed),
        available: human_bytes(available),
    })
}

/// A vector of `len` copies of `value`, or an error naming `what` when the
/// memory cannot be had (instead of the allocator's abort).
pub fn try_vec<T: Clone>(what: &str, len: usize, value: T) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| Error::TooLarge {
        what: what.to_string(),
        needed: human_bytes((len * std::mem::size_of::<T>()) as u64),
        available: available_bytes().map_or("less".into(), human_bytes),
    })?;
    v.resize(len, value);
    Ok(v)
}

/// 82 KB, 1.6 GB: two or three significant figures, decimal units.
pub fn human_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    let (value, unit) = if b >= 1e9 {
        (b / 1e9, "GB")
    } else if b >= 1e6 {
        (b / 1e6, "MB")
    } else if b >= 1e3 {
        (b / 1e3, "KB")
    } else {
        return format!("{bytes} B");
    };
    if value >= 100.0 {
        format!("{value:.0} {unit}")
    } else {
        format!("{value:.1} {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // 80 octaves × 128 bins + 2, eight bytes a count, plus the sums.
    const _: () = assert!(BYTES_PER_FREQUENCY >= 10_242 * 8);
    const _: () = assert!(BYTES_PER_FREQUENCY < 10_242 * 8 + 1024);

    #[test]
    fn human_units() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(81_936), "81.9 KB");
        assert_eq!(human_bytes(1_800_000_000), "1.8 GB");
        assert_eq!(human_bytes(246_000_000_000), "246 GB");
    }

    #[test]
    fn more_than_the_machine_is_refused() {
        if let Some(available) = available_bytes() {
            let e = check("a test", available.saturating_mul(2)).unwrap_err();
            assert!(e.to_string().contains("a test"), "{e}");
            assert!(check("a test", 1024).is_ok());
        }
    }

    #[test]
    fn an_impossible_vector_is_an_error_not_an_abort() {
        assert!(try_vec("huge", usize::MAX / 16, 0u64).is_err());
    }
}
