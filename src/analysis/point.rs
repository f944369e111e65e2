//! One combination of factors across a frequency grid: the `point` command and
//! each line of a sweep.

use crate::error::{format_hz, Error, Result};
use crate::model::bench::Bench;
use crate::model::estimate::estimate_error;
use crate::model::factors::Factors;
use crate::model::gyro::Gyro;
pub use crate::model::metrics::DEG_PER_HOUR;
use crate::model::metrics::{complex_error, drift_deg_h, magnitude_error, phase_error_deg};
use crate::model::transfer::ClosedLoop;
use crate::model::C64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointRow {
    pub freq_hz: f64,
    pub w_xx: C64,
    pub w_y0: C64,
    /// e, the estimate error per unit input rate.
    pub e: C64,
    pub err_complex: f64,
    pub err_magnitude: f64,
    pub err_phase_deg: f64,
    /// |e|, per unit input rate (the `absolute` metric).
    pub err_absolute: f64,
    /// |e_drift|·Ω0, °/h.
    pub drift_deg_h: f64,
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
            "{} vary in the study; point uses their nominal values",
            random.join(", ")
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

pub fn evaluate(gyro: &Gyro, bench: &Bench, factors: &Factors, grid: &[f64]) -> Vec<PointRow> {
    grid.iter()
        .map(|&f| {
            let cl = ClosedLoop::at(gyro, f);
            let err = estimate_error(bench, factors, &cl, f);
            let w = cl.dynamic_error();
            PointRow {
                freq_hz: f,
                w_xx: cl.w_xx,
                w_y0: w,
                e: err.total,
                err_complex: complex_error(err.total, w),
                err_magnitude: magnitude_error(err.total, w),
                err_phase_deg: phase_error_deg(err.total, w),
                err_absolute: err.total.norm(),
                drift_deg_h: drift_deg_h(err.drift, bench.amplitude),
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
        }),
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
