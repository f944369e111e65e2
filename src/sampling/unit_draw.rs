//! A draw u ∈ (0, 1) carried in three forms, each computed exactly from the
//! integers it comes from: u, 1 − u and 2u − 1. Inverse CDFs pick the form that
//! keeps precision (the lower tail, the upper tail, values near the centre), so
//! the f32 GPU path and the f64 CPU path see the same numbers.

/// 2⁻³².
const TWO_POW_M32: f64 = 1.0 / 4_294_967_296.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitDraw {
    /// u.
    pub lower: f64,
    /// 1 − u.
    pub upper: f64,
    /// 2u − 1.
    pub centered: f64,
}

impl UnitDraw {
    /// u = (x + ½)·2⁻³² for a 32-bit random or quasi-random integer x.
    pub fn from_bits(x: u32) -> Self {
        UnitDraw {
            lower: (x as f64 + 0.5) * TWO_POW_M32,
            upper: (!x as f64 + 0.5) * TWO_POW_M32,
            // x − 2³¹ as a signed integer; (2x + 1 − 2³²)·2⁻³².
            centered: ((x ^ 0x8000_0000) as i32 as f64 + 0.5) * (2.0 * TWO_POW_M32),
        }
    }

    /// u = (stratum + v)/n, a Latin-hypercube draw with jitter v in its stratum.
    pub fn from_stratum(stratum: u64, n: u64, jitter: u32) -> Self {
        let v = UnitDraw::from_bits(jitter);
        let n_f = n as f64;
        UnitDraw {
            lower: (stratum as f64 + v.lower) / n_f,
            upper: ((n - 1 - stratum) as f64 + v.upper) / n_f,
            centered: ((2 * stratum + 1) as f64 - n_f + v.centered) / n_f,
        }
    }

    /// A draw at a given probability (tests, closed forms).
    pub fn from_probability(p: f64) -> Self {
        UnitDraw {
            lower: p,
            upper: 1.0 - p,
            centered: 2.0 * p - 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_forms_agree() {
        for x in [0u32, 1, 12345, 0x7fff_ffff, 0x8000_0000, u32::MAX] {
            let u = UnitDraw::from_bits(x);
            assert!((u.lower + u.upper - 1.0).abs() < 1e-15);
            assert!((2.0 * u.lower - 1.0 - u.centered).abs() < 1e-15);
            assert!(u.lower > 0.0 && u.upper > 0.0);
        }
        let s = UnitDraw::from_stratum(3, 10, 0x8000_0000);
        assert!((s.lower - 0.35).abs() < 1e-10);
        assert!((s.upper - 0.65).abs() < 1e-10);
        assert!((s.centered + 0.3).abs() < 1e-10);
    }
}
