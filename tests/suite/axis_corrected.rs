//! The axis-corrected data reduction of MODEL.md §9 in the model (f64).

use crate::common::*;
use gyrotol::model::estimate::{estimate_error, estimate_x};
use gyrotol::model::factors::Factors;
use gyrotol::model::reduction::{corrected_error, phi_hat};
use gyrotol::model::transfer::ClosedLoop;

/// Only φ, equal loops, one calibration frequency: φ̂ = φ − δ and the corrected
/// error is W_y0 (cos δ − 1) − W_xx sin δ, whatever φ.
#[test]
fn the_corrected_error_is_the_closed_form_and_independent_of_phi() {
    let gyro = mg4();
    let bench = paper_bench();
    for f_c in [0.2, 1.0, 3.0] {
        let cal = ClosedLoop::at(&gyro, f_c);
        let delta = (cal.w_yx.re / cal.w_xx.re).atan();
        for phi_deg in [-10.0, -3.0, 0.5, 5.0, 10.0] {
            let factors = Factors {
                spin_axis_rotation: deg(phi_deg),
                ..Factors::default()
            };
            let y_c = cal.w_yx + estimate_error(&bench, &factors, &cal, f_c).total;
            let x_c = estimate_x(&bench, &factors, &cal, f_c);
            let estimate = phi_hat(&[y_c], &[x_c]);
            assert!(
                (estimate - (deg(phi_deg) - delta)).abs() < 1e-12,
                "φ̂ at φ = {phi_deg}°, f_c = {f_c} Hz"
            );
            for f in [1.0, 10.0, 30.0, 41.15, 100.0] {
                let cl = ClosedLoop::at(&gyro, f);
                let e = estimate_error(&bench, &factors, &cl, f).total;
                let x = estimate_x(&bench, &factors, &cl, f);
                let ec = corrected_error(e, x, cl.w_yx, estimate);
                let closed = cl.w_yx * (delta.cos() - 1.0) - cl.w_xx * delta.sin();
                assert!(
                    (ec - closed).norm() <= 1e-9 * closed.norm(),
                    "φ = {phi_deg}°, f_c = {f_c} Hz, f = {f} Hz: {ec} vs {closed}"
                );
            }
        }
    }
}
