//! The data reductions of the bench record (MODEL.md §6, §9): the paper's
//! direct estimate Ŵ_y = ŷ, or the axis-corrected one, which estimates the case
//! rotation from the calibration frequencies and turns the outputs back by it.

use super::C64;

/// φ̂ = atan2(−Σ Re ŷ(f), Σ Re x̂(f)) over the calibration frequencies, from the
/// y and x outputs (ŷ = W_y0 + e) there.
pub fn phi_hat(y_hat: &[C64], x_hat: &[C64]) -> f64 {
    let y: f64 = y_hat.iter().map(|y| y.re).sum();
    let x: f64 = x_hat.iter().map(|x| x.re).sum();
    (-y).atan2(x)
}

/// The corrected error e^c = Ŵ_y^c − W_y0 = e cos φ̂ − 2 sin²(φ̂/2) W_y0 + x̂ sin φ̂,
/// from the direct error e, the x output x̂ and W_y0 at one frequency: no
/// Ŵ_y^c − W_y0 cancellation beyond the O(φ) parts that cancel by design.
pub fn corrected_error(e: C64, x_hat: C64, w_y0: C64, phi_hat: f64) -> C64 {
    let (s, c) = phi_hat.sin_cos();
    let h = (0.5 * phi_hat).sin();
    e * c - w_y0 * (2.0 * h * h) + x_hat * s
}
