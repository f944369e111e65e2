//! Measurement noise draws: two standard normal pairs per (sample, frequency)
//! from one Philox block (counter: the sample's index, the frequency's slot,
//! the stream), by Box–Muller, so that any sample's noise at any frequency is
//! drawn alone, whatever the chunking, threads or shards.

use super::philox::block;
use std::f64::consts::TAU;

/// 2⁻³².
const UNIT: f64 = 1.0 / 4_294_967_296.0;

/// (y_re, y_im, x_re, x_im): independent standard normals for the y and x
/// outputs' noise. Box–Muller on 32-bit uniforms: u₁ = (w + ½)·2⁻³² never 0,
/// so |z| ≤ √(2 ln 2³³) = 6.76 (a truncation at probability 1e-11).
#[inline(always)]
pub fn standard_normals(key: [u32; 2], index: u64, slot: u32, stream: u32) -> [f64; 4] {
    let w = block([index as u32, (index >> 32) as u32, slot, stream], key);
    let pair = |a: u32, b: u32| {
        let r = (-2.0 * ((a as f64 + 0.5) * UNIT).ln()).sqrt();
        let (s, c) = (TAU * (b as f64 * UNIT)).sin_cos();
        (r * c, r * s)
    };
    let (y_re, y_im) = pair(w[0], w[1]);
    let (x_re, x_im) = pair(w[2], w[3]);
    [y_re, y_im, x_re, x_im]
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
    fn a_draw_depends_on_its_counter_only() {
        let a = standard_normals([1, 2], 12345, 6, 3);
        assert_eq!(a, standard_normals([1, 2], 12345, 6, 3));
        assert_ne!(a, standard_normals([1, 2], 12345, 7, 3));
        assert_ne!(a, standard_normals([1, 2], 12346, 6, 3));
        assert_ne!(a, standard_normals([1, 2], 12345, 6, 4));
    }
}
