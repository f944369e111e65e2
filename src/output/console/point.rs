//! A point's and a sweep's tables, and φ̂ of the axis-corrected reduction.

use super::table;
use crate::analysis::point::PointRow;
use crate::analysis::sweep::SweepLine;
use crate::units::sig;
use crate::units::Compact;

/// The case rotation the axis-corrected reduction estimates, for people.
pub fn phi_hat_line(phi_hat: f64, calibration_hz: &[f64]) -> String {
    let at: Vec<String> = calibration_hz
        .iter()
        .map(|f| format!("{} Hz", Compact(*f)))
        .collect();
    format!(
        "axis-corrected reduction: φ̂ = {:.4} arcmin from the outputs at {}",
        phi_hat.to_degrees() * 60.0,
        at.join(", ")
    )
}

pub fn point_table(rows: &[PointRow], max_rows: usize) -> String {
    let step = rows.len().div_ceil(max_rows).max(1);
    let mut picked: Vec<&PointRow> = rows.iter().step_by(step).collect();
    if let Some(last) = rows.last() {
        if !std::ptr::eq(*picked.last().unwrap_or(&last), last) {
            picked.push(last);
        }
    }
    // The noise's column where the study has noise: σ/|W_y0|, the complex
    // metric's scale of one part of the noise.
    let noisy = rows.iter().any(|r| r.noise_sigma > 0.0);
    let cells: Vec<Vec<String>> = picked
        .iter()
        .map(|r| {
            let mut cells = vec![
                // A log grid's points (3.16227766 Hz) read to 6 digits.
                crate::units::Rounded(r.freq_hz).to_string(),
                sig(r.w_y0.norm(), 4),
                sig(r.err_complex, 4),
                sig(r.err_magnitude, 4),
                sig(r.err_phase_deg, 4),
                sig(r.err_absolute, 4),
                sig(r.drift_deg_h, 4),
            ];
            if noisy {
                cells.push(sig(r.noise_sigma / r.w_y0.norm(), 3));
            }
            cells
        })
        .collect();
    let mut headers = vec![
        "freq Hz",
        "|W_y0|",
        "err_complex",
        "err_magnitude",
        "err_phase deg",
        "err_absolute",
        "drift deg/h",
    ];
    if noisy {
        headers.push("noise σ/|W_y0|");
    }
    let mut out = table(&headers, &cells);
    if picked.len() < rows.len() {
        out.push_str(&format!(
            "\n({} of {} frequencies shown; --out FILE writes all)",
            picked.len(),
            rows.len()
        ));
    }
    out
}

/// The sweep's lines: each one's worst complex error and largest drift.
pub fn sweep_table(lines: &[SweepLine]) -> String {
    let rows: Vec<Vec<String>> = lines
        .iter()
        .map(|l| {
            let worst = l
                .rows
                .iter()
                .max_by(|a, b| a.err_complex.total_cmp(&b.err_complex));
            let drift = l.rows.iter().map(|r| r.drift_deg_h).fold(0.0, f64::max);
            vec![
                l.case.clone(),
                l.value_label(),
                worst.map_or("-".into(), |r| sig(r.err_complex, 4)),
                // A line that is 0 everywhere has no frequency of its maximum.
                worst
                    .filter(|r| r.err_complex > 0.0)
                    .map_or("-".into(), |r| crate::units::Rounded(r.freq_hz).to_string()),
                sig(drift, 4),
            ]
        })
        .collect();
    table(
        &[
            "case",
            "value",
            "max err_complex",
            "at Hz",
            "max drift deg/h",
        ],
        &rows,
    )
}
