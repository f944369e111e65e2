//! Per-frequency basis B_1..B_8 (MODEL.md §6, §7): e = Σ β_k B_k.

use super::coefficients::TERMS;
use super::transfer::ClosedLoop;
use super::{angular_frequency, C64};

pub fn error_basis(cl: &ClosedLoop, freq_hz: f64) -> [C64; TERMS] {
    let nu = angular_frequency(freq_hz);
    let jnu = C64::new(0.0, nu);
    [
        cl.w_yx,
        cl.w_yy,
        jnu * cl.t_yx,
        jnu * cl.t_yy,
        over_jnu(cl.t_yx, nu),
        over_jnu(cl.t_yy, nu),
        over_jnu(cl.w_yx, nu),
        over_jnu(cl.w_yy, nu),
    ]
}

/// z/(jν) = −j z/ν, without a complex division.
fn over_jnu(z: C64, nu: f64) -> C64 {
    C64::new(z.im / nu, -z.re / nu)
}

/// The x output's basis B^x_1..B^x_8 (MODEL.md §9): x̂ = W_xx + Σ β_k B^x_k,
/// with the same per-sample coefficients as the y output.
pub fn x_basis(cl: &ClosedLoop, freq_hz: f64) -> [C64; TERMS] {
    let nu = angular_frequency(freq_hz);
    let jnu = C64::new(0.0, nu);
    [
        cl.w_xx,
        cl.w_xy,
        jnu * cl.t_xx,
        jnu * cl.t_xy,
        over_jnu(cl.t_xx, nu),
        over_jnu(cl.t_xy, nu),
        over_jnu(cl.w_xx, nu),
        over_jnu(cl.w_xy, nu),
    ]
}

/// Indices of the drift terms (β_3..β_6): the part the seed's Fig. 7 plots.
pub const DRIFT_TERMS: std::ops::Range<usize> = 2..6;
