//! An exact, order-independent sum of f64 values: a 256-bit fixed-point integer
//! with 2⁻¹²⁸ resolution. Adding is exact (below 2⁻¹²⁸ the value is truncated
//! toward zero, the same way every time), so any grouping of the same values,
//! across tiles, threads, chunks or shards, gives the same bits.

/// Two's complement, little-endian 64-bit limbs; value = N · 2⁻¹²⁸.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct ExactSum {
    limbs: [u64; 4],
}

const FRACTION_BITS: i32 = 128;

impl ExactSum {
    pub fn new() -> Self {
        ExactSum::default()
    }

    /// Add a finite value; non-finite values are the caller's to avoid.
    pub fn add(&mut self, x: f64) {
        if x == 0.0 || !x.is_finite() {
            return;
        }
        let bits = x.to_bits();
        let exponent = ((bits >> 52) & 0x7ff) as i32;
        let fraction = bits & ((1u64 << 52) - 1);
        // x = mantissa · 2^(e), mantissa < 2^53.
        let (mantissa, e) = if exponent == 0 {
            (fraction, -1074)
        } else {
            (fraction | (1u64 << 52), exponent - 1075)
        };
        let shift = e + FRACTION_BITS;
        let magnitude = if shift >= 0 {
            shifted_left(mantissa, shift as u32)
        } else if shift > -64 {
            [mantissa >> (-shift) as u32, 0, 0, 0]
        } else {
            return;
        };
        let term = if x < 0.0 {
            negate(magnitude)
        } else {
            magnitude
        };
        self.limbs = add(self.limbs, term);
    }

    pub fn merge(&mut self, other: &ExactSum) {
        self.limbs = add(self.limbs, other.limbs);
    }

    /// The sum, rounded to f64 (a pure function of the exact value).
    pub fn value(&self) -> f64 {
        let negative = (self.limbs[3] as i64) < 0;
        let m = if negative {
            negate(self.limbs)
        } else {
            self.limbs
        };
        let scale = |i: usize| 2f64.powi(64 * i as i32 - FRACTION_BITS);
        let v = (m[3] as f64) * scale(3)
            + (m[2] as f64) * scale(2)
            + (m[1] as f64) * scale(1)
            + (m[0] as f64) * scale(0);
        if negative {
            -v
        } else {
            v
        }
    }
}

/// mantissa · 2^shift as 256 bits; values beyond 2^127 saturate (never reached by
/// sums of metrics, which are far below).
fn shifted_left(mantissa: u64, shift: u32) -> [u64; 4] {
    if shift > 255 - 53 {
        return [u64::MAX, u64::MAX, u64::MAX, i64::MAX as u64];
    }
    let word = (shift / 64) as usize;
    let bit = shift % 64;
    let wide = (mantissa as u128) << bit;
    let mut out = [0u64; 4];
    out[word] = wide as u64;
    if word + 1 < 4 {
        out[word + 1] = (wide >> 64) as u64;
    }
    out
}

fn negate(x: [u64; 4]) -> [u64; 4] {
    add([!x[0], !x[1], !x[2], !x[3]], [1, 0, 0, 0])
}

fn add(a: [u64; 4], b: [u64; 4]) -> [u64; 4] {
    let mut out = [0u64; 4];
    let mut carry = false;
    for i in 0..4 {
        let (s1, c1) = a[i].overflowing_add(b[i]);
        let (s2, c2) = s1.overflowing_add(carry as u64);
        out[i] = s2;
        carry = c1 || c2;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_values_that_f64_addition_loses() {
        let mut s = ExactSum::new();
        for x in [1e20, 1.0, -1e20, 1e-20, 3.5] {
            s.add(x);
        }
        // Sequential f64 addition gives 3.5; the exact value is 4.5 + 1e-20.
        assert_eq!(s.value(), 4.5);
    }

    #[test]
    fn order_and_grouping_do_not_matter() {
        let xs: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 1013) as f64 * 1.37e-3 - 0.6)
            .collect();
        let mut forward = ExactSum::new();
        xs.iter().for_each(|&x| forward.add(x));
        let mut a = ExactSum::new();
        let mut b = ExactSum::new();
        xs.iter()
            .rev()
            .enumerate()
            .for_each(|(i, &x)| if i % 3 == 0 { a.add(x) } else { b.add(x) });
        a.merge(&b);
        assert_eq!(a, forward);
        let exact: f64 = xs.iter().sum();
        assert!((forward.value() - exact).abs() < 1e-9);
    }

    #[test]
    fn negative_and_tiny_values() {
        let mut s = ExactSum::new();
        s.add(-2.5);
        s.add(1e-30);
        assert!((s.value() + 2.5).abs() < 1e-29);
        let mut t = ExactSum::new();
        t.add(-1e-12);
        assert_eq!(t.value(), -1e-12);
    }
}
