//! Measurement noise draws: two standard normal pairs per (sample, frequency)
//! from one Philox block (counter: the sample's index, the frequency's slot,
//! the stream), by Box–Muller, so that any sample's noise at any frequency is
//! drawn alone, whatever the chunking, threads or shards.
//!
//! The logarithm and the sine and cosine of the transform are written out here
//! (fdlibm's log; Taylor polynomials on an exact reduction in turns), not taken
//! from libm: so that the kernel's eight lanes compile to vector code, and the
//! lanes, the scalar tail and the reference paths give the same bits.

use super::philox::block;
use std::f64::consts::{SQRT_2, TAU};

/// 2⁻³².
const UNIT: f64 = 1.0 / 4_294_967_296.0;

/// (y_re, y_im, x_re, x_im): independent standard normals for the y and x
/// outputs' noise. Box–Muller on 32-bit uniforms: u₁ = (w + ½)·2⁻³² never 0,
/// so |z| ≤ √(2 ln 2³³) = 6.76 (a truncation at probability 1e-11).
#[inline(always)]
pub fn standard_normals(key: [u32; 2], index: u64, slot: u32, stream: u32) -> [f64; 4] {
    let w = block([index as u32, (index >> 32) as u32, slot, stream], key);
    let (y_re, y_im) = pair(w[0], w[1]);
    let (x_re, x_im) = pair(w[2], w[3]);
    [y_re, y_im, x_re, x_im]
}

/// `standard_normals` of the L samples from `start`, lane by lane, bit for bit.
#[inline(always)]
pub fn standard_normal_lanes<const L: usize>(
    key: [u32; 2],
    start: u64,
    slot: u32,
    stream: u32,
) -> [[f64; L]; 4] {
    let mut c0 = [0u32; L];
    let mut c1 = [0u32; L];
    for l in 0..L {
        let index = start + l as u64;
        (c0[l], c1[l]) = (index as u32, (index >> 32) as u32);
    }
    let w = block_lanes(c0, c1, slot, stream, key);
    let mut z = [[0.0; L]; 4];
    for l in 0..L {
        (z[0][l], z[1][l]) = pair(w[0][l], w[1][l]);
        (z[2][l], z[3][l]) = pair(w[2][l], w[3][l]);
    }
    z
}

/// Philox4x32-10 (`philox::block`) on L counters that differ in their first
/// two words: the same rounds, one lane per counter.
#[inline(always)]
fn block_lanes<const L: usize>(
    c0: [u32; L],
    c1: [u32; L],
    c2: u32,
    c3: u32,
    key: [u32; 2],
) -> [[u32; L]; 4] {
    const M0: u64 = 0xD251_1F53;
    const M1: u64 = 0xCD9E_8D57;
    const LOW: u64 = 0xFFFF_FFFF;
    // Each 32-bit word in a 64-bit lane: the products are one vector multiply
    // of the lanes' low halves, and nothing is packed or unpacked per round.
    let mut c: [[u64; L]; 4] = [
        c0.map(u64::from),
        c1.map(u64::from),
        [c2 as u64; L],
        [c3 as u64; L],
    ];
    let mut k = [key[0] as u64, key[1] as u64];
    for round in 0..10 {
        if round > 0 {
            k[0] = (k[0] + 0x9E37_79B9) & LOW;
            k[1] = (k[1] + 0xBB67_AE85) & LOW;
        }
        let mut next = [[0u64; L]; 4];
        for l in 0..L {
            let p0 = M0 * (c[0][l] & LOW);
            let p1 = M1 * (c[2][l] & LOW);
            next[0][l] = (p1 >> 32) ^ c[1][l] ^ k[0];
            next[1][l] = p1 & LOW;
            next[2][l] = (p0 >> 32) ^ c[3][l] ^ k[1];
            next[3][l] = p0 & LOW;
        }
        c = next;
    }
    c.map(|w| w.map(|x| x as u32))
}

/// One Box–Muller pair: √(−2 ln u₁) (cos 2πu₂, sin 2πu₂).
#[inline(always)]
fn pair(a: u32, b: u32) -> (f64, f64) {
    let r = (-2.0 * ln((a as f64 + 0.5) * UNIT)).sqrt();
    let (s, c) = sin_cos_turns(b);
    (r * c, r * s)
}

/// ln x for a positive, finite, normal x: fdlibm's e_log.c (x = 2^k m with
/// m in [√½, √2), f = m − 1, s = f/(2 + f), ln m = f − s(f − R(s²)) in its
/// arrangement), within 1 ulp; branch-free, so that lanes vectorize.
#[inline(always)]
#[allow(clippy::excessive_precision)] // fdlibm's constants, digit for digit as published
fn ln(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const LG1: f64 = 6.666_666_666_666_735_130e-01;
    const LG2: f64 = 3.999_999_999_940_941_908e-01;
    const LG3: f64 = 2.857_142_874_366_239_149e-01;
    const LG4: f64 = 2.222_219_843_214_978_396e-01;
    const LG5: f64 = 1.818_357_216_161_805_012e-01;
    const LG6: f64 = 1.531_383_769_920_937_332e-01;
    const LG7: f64 = 1.479_819_860_511_658_591e-01;
    // The exponent as f64 by the 2⁵² trick (integer lanes, no conversion).
    const TWO_52: u64 = 0x4330_0000_0000_0000;
    let bits = x.to_bits();
    let k = f64::from_bits(TWO_52 | (bits >> 52)) - (4_503_599_627_370_496.0 + 1023.0);
    let m = f64::from_bits((bits & 0x000F_FFFF_FFFF_FFFF) | 0x3FF0_0000_0000_0000);
    let big = m > SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let k = if big { k + 1.0 } else { k };
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    k * LN2_HI - ((hfsq - (s * (hfsq + r) + k * LN2_LO)) - f)
}

/// (sin 2πt, cos 2πt) for t = b·2⁻³² turns: b less its nearest quarter turn
/// (exact in integers) leaves |θ| ≤ π/4, where the Taylor polynomials to θ¹⁵
/// and θ¹⁶ are within 5e-17; the quarter turns are a swap and signs.
#[inline(always)]
fn sin_cos_turns(b: u32) -> (f64, f64) {
    let quarter = b.wrapping_add(1 << 29) >> 30;
    let theta = b.wrapping_sub(quarter << 30) as i32 as f64 * (TAU * UNIT);
    let t2 = theta * theta;
    let s = theta
        * (1.0
            + t2 * (-1.0 / 6.0
                + t2 * (1.0 / 120.0
                    + t2 * (-1.0 / 5040.0
                        + t2 * (1.0 / 362_880.0
                            + t2 * (-1.0 / 39_916_800.0
                                + t2 * (1.0 / 6_227_020_800.0
                                    + t2 * (-1.0 / 1_307_674_368_000.0))))))));
    let c = 1.0
        + t2 * (-0.5
            + t2 * (1.0 / 24.0
                + t2 * (-1.0 / 720.0
                    + t2 * (1.0 / 40_320.0
                        + t2 * (-1.0 / 3_628_800.0
                            + t2 * (1.0 / 479_001_600.0
                                + t2 * (-1.0 / 87_178_291_200.0
                                    + t2 * (1.0 / 20_922_789_888_000.0))))))));
    let odd = quarter & 1 == 1;
    let (sin, cos) = if odd { (c, s) } else { (s, c) };
    let sin = if quarter & 2 != 0 { -sin } else { sin };
    let cos = if (quarter + 1) & 2 != 0 { -cos } else { cos };
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_draws_are_standard_normal_and_independent() {
        let key = [7, 11];
        let n = 200_000u64;
        let mut sum = [0.0; 4];
        let mut square = [0.0; 4];
        let mut cross = 0.0;
        let mut beyond_2 = 0u64;
        for i in 0..n {
            let z = standard_normals(key, i, 3, crate::sampling::philox::stream::NOISE);
            for k in 0..4 {
                sum[k] += z[k];
                square[k] += z[k] * z[k];
            }
            cross += z[0] * z[2];
            beyond_2 += (z[1].abs() > 2.0) as u64;
        }
        let n_f = n as f64;
        for k in 0..4 {
            // Mean within 5 s.e. (1/√n), variance within 5 s.e. (√(2/n)).
            assert!((sum[k] / n_f).abs() < 5.0 / n_f.sqrt(), "{k}");
            assert!(
                (square[k] / n_f - 1.0).abs() < 5.0 * (2.0 / n_f).sqrt(),
                "{k}"
            );
        }
        assert!((cross / n_f).abs() < 5.0 / n_f.sqrt());
        // P(|z| > 2) = 0.0455003.
        let p = beyond_2 as f64 / n_f;
        assert!(
            (p - 0.0455003).abs() < 5.0 * (0.0455 * 0.9545 / n_f).sqrt(),
            "{p}"
        );
    }

    #[test]
    fn ln_and_sin_cos_are_libms_to_an_ulp_or_two() {
        // Every exponent a uniform meets, and mantissas across [1, 2).
        let mut worst_ln = 0.0f64;
        for a in (0..=u32::MAX)
            .step_by(65_537)
            .chain([0, 1, 2, u32::MAX - 1, u32::MAX])
        {
            let x = (a as f64 + 0.5) * UNIT;
            let d = (ln(x) - x.ln()).abs() / (x.ln().abs() * f64::EPSILON);
            worst_ln = worst_ln.max(d);
        }
        assert!(worst_ln <= 2.0, "ln within {worst_ln} ulp");
        let mut worst = 0.0f64;
        for b in (0..=u32::MAX)
            .step_by(65_521)
            .chain([0, 1 << 29, 1 << 30, 3 << 30, u32::MAX])
        {
            let (s, c) = sin_cos_turns(b);
            let (s0, c0) = (TAU * (b as f64 * UNIT)).sin_cos();
            // Absolute: the angle itself carries an ulp of 2π.
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst < 2e-15, "sin, cos within {worst}");
    }

    #[test]
    fn the_lanes_are_the_scalar_draws_bit_for_bit() {
        let key = [3, 9];
        for start in [0u64, 7, (1 << 32) - 3] {
            let z = standard_normal_lanes::<8>(key, start, 5, 3);
            for l in 0..8 {
                let one = standard_normals(key, start + l as u64, 5, 3);
                for (k, lanes) in z.iter().enumerate() {
                    assert_eq!(lanes[l].to_bits(), one[k].to_bits(), "{start} {l} {k}");
                }
            }
        }
    }

    #[test]
    fn a_draw_depends_on_its_counter_only() {
        let a = standard_normals([1, 2], 12345, 6, 3);
        assert_eq!(a, standard_normals([1, 2], 12345, 6, 3));
        assert_ne!(a, standard_normals([1, 2], 12345, 7, 3));
        assert_ne!(a, standard_normals([1, 2], 12346, 6, 3));
        assert_ne!(a, standard_normals([1, 2], 12345, 6, 4));
    }
}
