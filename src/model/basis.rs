//! Per-frequency basis B_1..B_8 (docs/model.md §6, §7): e = Σ β_k B_k.

use super::coefficients::TERMS;
use super::lanes::Lane;
use super::transfer::{ClosedLoop, ClosedLoopOf};
use super::{angular_frequency, C64};
use nalgebra::Complex;

pub fn error_basis(cl: &ClosedLoop, freq_hz: f64) -> [C64; TERMS] {
    let nu = angular_frequency(freq_hz);
    std::array::from_fn(|i| error_term(cl, nu, i + 1))
}

/// B_k of the y output alone, k in 1..=8, at ν = 2πf, in f64 or lanes (a lot
/// folds only its plan's terms, per sample and frequency).
#[inline(always)]
pub fn error_term<T: Lane>(cl: &ClosedLoopOf<T>, nu: T, k: usize) -> Complex<T> {
    term([cl.w_yx, cl.w_yy], [cl.t_yx, cl.t_yy], nu, k)
}

/// B_k of one output from its responses to the rates about x and y (`w`) and
/// to the drift rates about x and y (`t`).
#[inline(always)]
fn term<T: Lane>(w: [Complex<T>; 2], t: [Complex<T>; 2], nu: T, k: usize) -> Complex<T> {
    let jnu = Complex::new(T::zero(), nu);
    match k {
        1 | 2 => w[k - 1],
        3 | 4 => jnu * t[k - 3],
        5 | 6 => over_jnu(t[k - 5], nu),
        7 | 8 => over_jnu(w[k - 7], nu),
        _ => unreachable!("the basis has terms 1..=8, not {k}"),
    }
}

/// z/(jν) = −j z/ν, without a complex division.
#[inline(always)]
fn over_jnu<T: Lane>(z: Complex<T>, nu: T) -> Complex<T> {
    Complex::new(z.im / nu, -z.re / nu)
}

/// The x output's basis B^x_1..B^x_8 (docs/model.md §9): x̂ = W_xx + Σ β_k B^x_k,
/// with the same per-sample coefficients as the y output.
pub fn x_basis(cl: &ClosedLoop, freq_hz: f64) -> [C64; TERMS] {
    let nu = angular_frequency(freq_hz);
    std::array::from_fn(|i| x_term(cl, nu, i + 1))
}

/// B^x_k alone, as `error_term` is for y.
#[inline(always)]
pub fn x_term<T: Lane>(cl: &ClosedLoopOf<T>, nu: T, k: usize) -> Complex<T> {
    term([cl.w_xx, cl.w_xy], [cl.t_xx, cl.t_xy], nu, k)
}

/// The drift terms are β_k for k in FIRST_DRIFT_TERM..=LAST_DRIFT_TERM (β_3..β_6,
/// docs/model.md §6): the part the seed's Fig. 7 plots. Shared with `shaders/`
/// by these names.
pub const FIRST_DRIFT_TERM: usize = 3;
pub const LAST_DRIFT_TERM: usize = 6;

/// The drift terms' indices into β (from 0).
pub const DRIFT_TERMS: std::ops::Range<usize> = FIRST_DRIFT_TERM - 1..LAST_DRIFT_TERM;

/// Whether β_k (k from 1) is a drift term.
pub fn is_drift_term(k: usize) -> bool {
    (FIRST_DRIFT_TERM..=LAST_DRIFT_TERM).contains(&k)
}
