//! One combination of factors across a frequency grid: the `point` command and
//! each line of a sweep.

use crate::model::bench::Bench;
use crate::model::estimate::estimate_error;
use crate::model::factors::Factors;
use crate::model::gyro::Gyro;
use crate::model::metrics::{complex_error, magnitude_error, phase_error_deg};
use crate::model::transfer::ClosedLoop;
use crate::model::C64;

/// rad/s → °/h.
pub const DEG_PER_HOUR: f64 = 180.0 / std::f64::consts::PI * 3600.0;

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
    /// |e_drift|·Ω0, °/h.
    pub drift_deg_h: f64,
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
                drift_deg_h: err.drift.norm() * bench.amplitude * DEG_PER_HOUR,
            }
        })
        .collect()
}
