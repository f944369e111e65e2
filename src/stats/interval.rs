//! Confidence intervals for a proportion.

/// z of a two-sided 95 % interval, Φ⁻¹(0.975).
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval for k successes in n trials: (estimate, low, high).
pub fn wilson(k: u64, n: u64, z: f64) -> (f64, f64, f64) {
    if n == 0 {
        return (f64::NAN, 0.0, 1.0);
    }
    let n_f = n as f64;
    let p = k as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let center = (p + z2 / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    // At k = 0 or k = n the bound is exactly 0 or 1; rounding must not move it.
    let lo = if k == 0 {
        0.0
    } else {
        (center - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (center + half).min(1.0)
    };
    (p, lo, hi)
}

/// The difference a − b of two independent proportions, each given as
/// (estimate, lo, hi) of its Wilson interval, with the 95 % interval of the
/// difference by Newcombe's method 10 (hybrid score): the half-widths of each
/// side combined in quadrature.
pub fn newcombe(a: (f64, f64, f64), b: (f64, f64, f64)) -> (f64, f64, f64) {
    let d = a.0 - b.0;
    let lo = d - ((a.0 - a.1).powi(2) + (b.2 - b.0).powi(2)).sqrt();
    let hi = d + ((a.2 - a.0).powi(2) + (b.0 - b.1).powi(2)).sqrt();
    (d, lo.max(-1.0), hi.min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_wilson_interval() {
        // 81 of 263, 95 %: (0.2553, 0.3662) (Wilson 1927 / standard tables).
        let (p, lo, hi) = wilson(81, 263, Z95);
        assert!((p - 0.307_984_790_874_524_7).abs() < 1e-15);
        assert!(
            (lo - 0.2553).abs() < 1e-4 && (hi - 0.3662).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (_, lo, hi) = wilson(100, 100, Z95);
        assert!(hi == 1.0 && (lo - 0.963).abs() < 1e-3);
    }
}
