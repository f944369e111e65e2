//! The log-binned histogram of a metric's absolute value m, binned on m² by the
//! bits of its floating-point form: 128 bins per octave of m², from 2⁻⁶⁰ to 2²⁰
//! (m from 9.3e-10 to 1024), plus an underflow and an overflow bin.
//!
//! A bin spans a factor (1 + 1/128)^½ ≤ 1.0039 in m, so a quantile reported at the
//! bin's geometric centre is within 0.2 % of the sample quantile (resolution 0.39 %
//! relative). The edges 2^e (1 + k/128) are exact in f32 and f64, so the GPU (f32)
//! and the CPU (f64) bin with the same edges (`shaders/evaluate.wgsl`).

/// Octaves of m² covered: [2^OCTAVE_MIN, 2^OCTAVE_MAX).
pub const OCTAVE_MIN: i32 = -60;
pub const OCTAVE_MAX: i32 = 20;
/// log2 of the bins per octave of m².
pub const SUB_BITS: u32 = 7;
pub const PER_OCTAVE: usize = 1 << SUB_BITS;
/// Regular bins plus underflow (bin 0) and overflow (the last).
pub const BINS: usize = (OCTAVE_MAX - OCTAVE_MIN) as usize * PER_OCTAVE + 2;
pub const OVERFLOW: usize = BINS - 1;

/// Offset subtracted from (bits >> (52 − SUB_BITS)) of an f64 m², minus one.
const F64_OFFSET: i64 = (((1023 + OCTAVE_MIN) as i64) << SUB_BITS) - 1;
pub const F32_OFFSET: i64 = (((127 + OCTAVE_MIN) as i64) << SUB_BITS) - 1;

/// The bin of m² (f64): exponent and top mantissa bits, clamped to the ends.
/// 0 and values below 2^OCTAVE_MIN fall in bin 0; ∞ and NaN in the last.
#[inline(always)]
pub fn bin_of_square(m2: f64) -> usize {
    bin_index(m2) as usize
}

/// The same in 32-bit lanes, as the CPU kernel vectorizes it: the bits it
/// reads (sign, exponent, top SUB_BITS of the mantissa) are all in the high
/// word, and every index fits an i32.
#[inline(always)]
pub fn bin_index(m2: f64) -> u32 {
    let high = (m2.to_bits() >> 32) as u32;
    let raw = (high >> (20 - SUB_BITS)) as i32 - F64_OFFSET as i32;
    raw.clamp(0, OVERFLOW as i32) as u32
}

/// The same bin from an f32 m², as the GPU computes it.
#[inline(always)]
pub fn bin_of_square_f32(m2: f32) -> usize {
    let raw = (m2.to_bits() >> (23 - SUB_BITS)) as i64 - F32_OFFSET;
    raw.clamp(0, OVERFLOW as i64) as usize
}

/// Lower and upper edges of a regular bin, in m².
pub fn square_edges(bin: usize) -> (f64, f64) {
    if bin == 0 {
        return (0.0, 2f64.powi(OCTAVE_MIN));
    }
    if bin >= OVERFLOW {
        return (2f64.powi(OCTAVE_MAX), f64::INFINITY);
    }
    let i = bin - 1;
    let octave = 2f64.powi(OCTAVE_MIN + (i / PER_OCTAVE) as i32);
    let sub = (i % PER_OCTAVE) as f64;
    (
        octave * (1.0 + sub / PER_OCTAVE as f64),
        octave * (1.0 + (sub + 1.0) / PER_OCTAVE as f64),
    )
}

/// The value reported for a bin, in m: the geometric centre of its edges; the
/// upper edge for underflow and the lower edge for overflow (bounds).
pub fn representative(bin: usize) -> f64 {
    let (lo, hi) = square_edges(bin);
    if bin == 0 {
        return hi.sqrt();
    }
    if bin >= OVERFLOW {
        return lo.sqrt();
    }
    (lo * hi).sqrt().sqrt()
}

/// The q-quantile of the counted values (the ⌈qn⌉-th smallest), in m.
pub fn quantile(counts: &[u64], q: f64) -> f64 {
    quantile_bin(counts, q).map_or(f64::NAN, representative)
}

/// The bin holding the q-quantile (the ⌈qn⌉-th smallest); None with no counts.
pub fn quantile_bin(counts: &[u64], q: f64) -> Option<usize> {
    let n: u64 = counts.iter().sum();
    if n == 0 {
        return None;
    }
    let rank = ((q * n as f64).ceil() as u64).clamp(1, n);
    let mut seen = 0;
    for (bin, &c) in counts.iter().enumerate() {
        seen += c;
        if seen >= rank {
            return Some(bin);
        }
    }
    Some(OVERFLOW)
}

/// The largest |m| the histogram resolves: a quantile above it is unknown.
pub fn ceiling() -> f64 {
    representative(OVERFLOW)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 32-bit form reads the same bits as exponent and mantissa >> 45.
    #[test]
    fn the_32_bit_index_is_the_64_bit_one() {
        let wide = |m2: f64| {
            let raw = (m2.to_bits() >> (52 - SUB_BITS)) as i64 - F64_OFFSET;
            raw.clamp(0, OVERFLOW as i64) as u32
        };
        let mut values = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            2f64.powi(OCTAVE_MIN),
            2f64.powi(OCTAVE_MAX),
            -1.0,
        ];
        let mut x: f64 = 1.234e-300;
        while x < 1e300 {
            values.extend([x, x.next_up(), x.next_down()]);
            x *= 1.0137;
        }
        for v in values {
            assert_eq!(bin_index(v), wide(v), "{v:e}");
        }
    }

    #[test]
    fn edges_and_bins_agree() {
        for bin in [1usize, 2, 127, 128, 129, 5000, OVERFLOW - 1] {
            let (lo, hi) = square_edges(bin);
            assert_eq!(bin_of_square(lo), bin);
            assert_eq!(bin_of_square(hi), bin + 1);
            assert_eq!(bin_of_square_f32(lo as f32), bin, "edges are exact in f32");
            assert_eq!(bin_of_square(lo * (1.0 + 1e-12)), bin);
            assert!(hi / lo <= 1.0 + 1.0 / 128.0 + 1e-15);
        }
        assert_eq!(bin_of_square(0.0), 0);
        assert_eq!(bin_of_square(1e-300), 0);
        assert_eq!(bin_of_square(f64::INFINITY), OVERFLOW);
        assert_eq!(bin_of_square(1e10), OVERFLOW);
        assert_eq!(bin_of_square_f32(0.0), 0);
    }

    #[test]
    fn quantile_resolution_is_within_a_fifth_of_a_percent() {
        for m in [1e-6, 3.3e-3, 0.4329, 7.0, 900.0] {
            let r = representative(bin_of_square(m * m));
            assert!((r / m - 1.0).abs() < 0.002, "{m}: {r}");
        }
    }
}
