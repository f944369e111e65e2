//! One combination of factors across a frequency grid: the `point` command and
//! each line of a sweep.

use crate::error::{format_hz, Error, Result};
use crate::model::bench::Bench;
use crate::model::estimate::estimate_x;
use crate::model::factors::Factors;
use crate::model::gyro::Gyro;
pub use crate::model::metrics::DEG_PER_HOUR;
use crate::model::metrics::{complex_error, drift_deg_h, magnitude_error, phase_error_deg};
use crate::model::reduction::{phi_hat_of, reduced_error};
use crate::model::transfer::ClosedLoop;
use crate::model::C64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointRow {
    pub freq_hz: f64,
    pub w_xx: C64,
    pub w_y0: C64,
    /// x̂, the x output at ν over the bench reference (docs/model.md §9).
    pub x: C64,
    /// e, the error of the estimate per unit input rate, under the study's
    /// reduction (the direct ŷ − W_y0, or the axis-corrected e^c).
    pub e: C64,
    pub err_complex: f64,
    pub err_magnitude: f64,
    pub err_phase_deg: f64,
    /// |e|, per unit input rate (the `absolute` metric).
    pub err_absolute: f64,
    /// φ̂ of the axis-corrected reduction, rad (None for the direct one).
    pub phi_hat: Option<f64>,
    /// |e_drift|·Ω0, °/h.
    pub drift_deg_h: f64,
    /// σ of the real and of the imaginary part of the y output's measurement
    /// noise over the frequency's dwell, per unit input rate (0: noiseless).
    pub noise_sigma: f64,
}

/// What `point` leaves out of a study, for a note: the distributions (it takes
/// their nominal values) and the sweep cases.
pub fn unused_inputs(study: &crate::study::Study) -> Vec<String> {
    let mut notes = Vec::new();
    let random: Vec<&str> = study
        .defects
        .random()
        .iter()
        .map(|d| d.factor.key())
        .collect();
    if !random.is_empty() {
        notes.push(format!(
            "{} {} in the study; point uses {} nominal value{}",
            random.join(", "),
            if random.len() == 1 { "varies" } else { "vary" },
            if random.len() == 1 { "its" } else { "their" },
            if random.len() == 1 { "" } else { "s" }
        ));
    }
    if !study.sweeps.is_empty() {
        notes.push(format!(
            "point evaluates the study's [defects] only; its {} [[sweep]] case(s) are not evaluated (use gyrotol run)",
            study.sweeps.len()
        ));
    }
    notes
}

/// The rows of the direct estimate.
pub fn evaluate(gyro: &Gyro, bench: &Bench, factors: &Factors, grid: &[f64]) -> Vec<PointRow> {
    evaluate_reduced(gyro, bench, factors, grid, &[])
}

/// φ̂ of a combination under a reduction: None for the direct one (no
/// calibration frequencies).
pub fn phi_hat(
    gyro: &Gyro,
    bench: &Bench,
    factors: &Factors,
    calibration_hz: &[f64],
) -> Option<f64> {
    (!calibration_hz.is_empty()).then(|| phi_hat_of(gyro, bench, factors, calibration_hz))
}

/// The rows of the estimate under a reduction: the direct one for an empty
/// `calibration_hz`, else the axis-corrected one calibrated there.
pub fn evaluate_reduced(
    gyro: &Gyro,
    bench: &Bench,
    factors: &Factors,
    grid: &[f64],
    calibration_hz: &[f64],
) -> Vec<PointRow> {
    let phi = phi_hat(gyro, bench, factors, calibration_hz);
    grid.iter()
        .map(|&f| {
            let cl = ClosedLoop::at(gyro, f);
            let err = reduced_error(bench, factors, &cl, f, phi);
            let w = cl.dynamic_error();
            PointRow {
                phi_hat: phi,
                freq_hz: f,
                w_xx: cl.w_xx,
                w_y0: w,
                x: estimate_x(bench, factors, &cl, f),
                e: err.total,
                err_complex: complex_error(err.total, w),
                err_magnitude: magnitude_error(err.total, w),
                err_phase_deg: phase_error_deg(err.total, w),
                err_absolute: err.total.norm(),
                drift_deg_h: drift_deg_h(err.drift, bench.amplitude),
                noise_sigma: 0.0,
            }
        })
        .collect()
}

/// Refuse rows that are not all finite: a table never carries NaN or inf silently.
/// Validated inputs keep every row finite; this is the net under that promise.
pub fn check_finite(rows: &[PointRow]) -> Result<()> {
    let finite = |r: &PointRow| {
        [
            r.w_xx.re,
            r.w_xx.im,
            r.w_y0.re,
            r.w_y0.im,
            r.x.re,
            r.x.im,
            r.e.re,
            r.e.im,
            r.err_complex,
            r.err_magnitude,
            r.err_phase_deg,
            r.err_absolute,
            r.drift_deg_h,
        ]
        .iter()
        .all(|v| v.is_finite())
    };
    let bad: Vec<&PointRow> = rows.iter().filter(|r| !finite(r)).collect();
    match bad.first() {
        None => Ok(()),
        Some(first) => Err(Error::NonFinite {
            samples: "the combination of factors".into(),
            freq: format_hz(first.freq_hz),
            elsewhere: if bad.len() > 1 {
                format!(" (and at {} other frequencies)", bad.len() - 1)
            } else {
                String::new()
            },
            on_gpu: false,
        }),
    }
}

/// The rows of a study's one combination (its nominal factors), under its reduction.
pub fn of_study(study: &crate::study::Study) -> Vec<PointRow> {
    let factors = study.defects.nominal(&study.gyro);
    let m = &study.measurement;
    let mut rows = evaluate_reduced(
        &study.gyro,
        &study.bench,
        &factors,
        &study.grid,
        study.reduction.calibration(),
    );
    with_noise(&mut rows, study, &|f| m.dwell_at(f));
    rows
}

/// Each row's `noise_sigma`: the study's noise over the dwell `dwell(f)`.
pub fn with_noise(rows: &mut [PointRow], study: &crate::study::Study, dwell: &dyn Fn(f64) -> f64) {
    let m = &study.measurement;
    for r in rows {
        let t = dwell(r.freq_hz);
        r.noise_sigma = m.sigma(r.freq_hz, t, study.bench.amplitude, r.w_y0.norm());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_with_nan_or_inf_are_refused_naming_the_frequency() {
        let rows = evaluate(
            &Gyro::mg4(),
            &Bench::paper(),
            &Factors::default(),
            &[10.0, 20.0, 30.0],
        );
        assert!(check_finite(&rows).is_ok());
        let mut bad = rows.clone();
        bad[1].err_complex = f64::NAN;
        bad[2].drift_deg_h = f64::INFINITY;
        let e = check_finite(&bad).unwrap_err().to_string();
        assert!(e.contains("at 20 Hz") && e.contains("1 other"), "{e}");
    }
}
