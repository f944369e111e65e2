//! atan2 in f64 without a call into libm: the uncertainty pass takes the
//! phase of every sample at every frequency, and libm's atan2 was a third of
//! its time. Within 3 ulp of libm's over the whole plane (tested below).
//!
//! Reduction: |y|/|x| or its inverse into [0, 1]; above tan(π/12), the angle
//! addition atan t = π/6 + atan((t√3 − 1)/(t + √3)) brings it into
//! [−tan(π/12), tan(π/12)], where atan's odd series to u²⁷ is exact to below
//! half an ulp (tan²(π/12)¹⁴/29 < 2⁻⁵⁴).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI};

const TAN_PI_12: f64 = 0.267_949_192_431_122_7;
const SQRT_3: f64 = 1.732_050_807_568_877_2;

/// d_j = (−1)^(j+1) / (2j + 3), j = 0 … 12: atan u = u + u v Σ d_j v^j, v = u².
const SERIES: [f64; 13] = {
    let mut d = [0.0; 13];
    let mut j = 0;
    while j < 13 {
        let sign = if j % 2 == 0 { -1.0 } else { 1.0 };
        d[j] = sign / (2 * j + 3) as f64;
        j += 1;
    }
    d
};

/// atan u for |u| ≤ tan(π/12): u − u³/3 + u⁵/5 − … − u²⁷/27, the sum in
/// Estrin's form (a few multiply-adds deep rather than thirteen).
#[inline(always)]
fn atan_small(u: f64) -> f64 {
    let d = &SERIES;
    let v = u * u;
    let (v2, v4) = (v * v, v * v * (v * v));
    let v8 = v4 * v4;
    let pair = |j: usize| d[j] + d[j + 1] * v;
    let q0 = pair(0) + pair(2) * v2;
    let q1 = pair(4) + pair(6) * v2;
    let q2 = pair(8) + pair(10) * v2;
    let s = (q0 + q1 * v4) + (q2 + d[12] * v4) * v8;
    u + u * v * s
}

/// The angle of (x, y) in (−π, π], as `f64::atan2(y, x)`: the same signs of
/// zero and the same infinities and NaN. Every branch is a select (both
/// sides computed), so that a loop over lanes vectorizes.
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (num, den) = if steep { (ax, ay) } else { (ay, ax) };
    // Equal sides (the origin and ∞/∞ among them) are 45°; the origin is set below.
    let t = if ax == ay { 1.0 } else { num / den };
    // atan t = π/6 + atan((t√3 − 1)/(t + √3)) above tan(π/12).
    let far = t > TAN_PI_12;
    let u = if far {
        (t * SQRT_3 - 1.0) / (t + SQRT_3)
    } else {
        t
    };
    let small = atan_small(u);
    let r = if far { FRAC_PI_6 + small } else { small };
    let r = if ax == 0.0 && ay == 0.0 { 0.0 } else { r };
    let r = if steep { FRAC_PI_2 - r } else { r };
    let r = if x.is_sign_negative() { PI - r } else { r };
    let r = r.copysign(y);
    if x.is_nan() || y.is_nan() {
        x + y
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::atan2;

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let (ia, ib) = (a.to_bits() as i64, b.to_bits() as i64);
        (ia - ib).unsigned_abs()
    }

    #[test]
    fn within_three_ulp_of_libm_over_the_plane() {
        // A deterministic spread of magnitudes and angles, and the small
        // phases the uncertainty pass mostly sees (y ≪ x, x near 1).
        let mut worst = 0;
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..1_000_000 {
            let scale = 10f64.powf(next() * 40.0 - 20.0);
            let angle = (next() * 2.0 - 1.0) * std::f64::consts::PI;
            let (x, y) = (scale * angle.cos(), scale * angle.sin());
            worst = worst.max(ulps(atan2(y, x), y.atan2(x)));
            let small = (next() - 0.5) * 10f64.powf(-next() * 12.0);
            worst = worst.max(ulps(atan2(small, 1.0 + small), small.atan2(1.0 + small)));
        }
        assert!(worst <= 3, "{worst} ulp");
    }

    #[test]
    fn signs_zeros_and_infinities_as_libm() {
        let inf = f64::INFINITY;
        let cases = [
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (inf, 1.0),
            (1.0, inf),
            (1.0, -inf),
            (inf, inf),
            (-inf, -inf),
            (inf, -inf),
            (1.0, 1.0),
            (-1.0, -1.0),
        ];
        for (y, x) in cases {
            let (ours, theirs) = (atan2(y, x), y.atan2(x));
            assert!(
                ours.to_bits() == theirs.to_bits() || ulps(ours, theirs) <= 1,
                "atan2({y}, {x}) = {ours}, libm {theirs}"
            );
        }
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }
}
