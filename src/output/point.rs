//! `point.parquet` and the point columns of `sweep.parquet`: one row per frequency.

use super::table::{Column, Table};
use crate::analysis::point::PointRow;

/// The point columns, in order, with units.
pub fn push_columns(table: &mut Table, rows: &[PointRow]) {
    let col = |f: fn(&PointRow) -> f64| Column::F64(rows.iter().map(f).collect());
    table
        .push("freq_hz", "Hz", col(|r| r.freq_hz))
        .push("w_xx_re", "1", col(|r| r.w_xx.re))
        .push("w_xx_im", "1", col(|r| r.w_xx.im))
        .push("w_y0_re", "1", col(|r| r.w_y0.re))
        .push("w_y0_im", "1", col(|r| r.w_y0.im))
        .push("x_re", "1", col(|r| r.x.re))
        .push("x_im", "1", col(|r| r.x.im))
        .push("e_re", "1", col(|r| r.e.re))
        .push("e_im", "1", col(|r| r.e.im))
        .push("err_complex", "1", col(|r| r.err_complex))
        .push("err_magnitude", "1", col(|r| r.err_magnitude))
        .push("err_phase_deg", "deg", col(|r| r.err_phase_deg))
        .push("err_absolute", "1", col(|r| r.err_absolute))
        .push("drift_deg_h", "deg/h", col(|r| r.drift_deg_h))
        .push("noise_sigma", "1", col(|r| r.noise_sigma))
        .push(
            "phi_hat",
            "rad",
            Column::F64Opt(rows.iter().map(|r| r.phi_hat).collect()),
        );
}

pub fn table(rows: &[PointRow]) -> Table {
    let mut t = Table::new();
    push_columns(&mut t, rows);
    t
}
