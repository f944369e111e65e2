//! The figures of a sweep study, as its `[[plot]]` sections ask.

use super::plots::{Figure, Panel, Series};
use crate::analysis::point::PointRow;
use crate::analysis::sweep::SweepLine;
use crate::study::{PlotQuantity, PlotSpec};
use crate::units::{plain, sig};

pub fn figure(plot: &PlotSpec, lines: &[SweepLine]) -> Figure {
    let freq = "frequency f, Hz".to_string();
    let curve = |rows: &[PointRow], f: fn(&PointRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r.freq_hz, f(r))).collect()
    };
    // Transfer functions do not depend on the factors: any line has them.
    let transfer_rows = lines.first().map(|l| l.rows.as_slice()).unwrap_or(&[]);
    let panels = match plot.quantity {
        PlotQuantity::TransferRatio => vec![panel(
            plot,
            "",
            &freq,
            "|W_y0 / W_xx|",
            vec![Series::line(
                "|W_y0 / W_xx|",
                curve(transfer_rows, |r| (r.w_y0 / r.w_xx).norm()),
            )],
        )],
        PlotQuantity::DynamicError => vec![
            panel(
                plot,
                "(a) absolute value",
                &freq,
                "|W_y0|, fraction of the input rate",
                vec![Series::line(
                    "|W_y0|",
                    curve(transfer_rows, |r| r.w_y0.norm()),
                )],
            ),
            panel(
                plot,
                "(b) real and imaginary parts",
                &freq,
                "W_y0, fraction of the input rate",
                vec![
                    Series::line("Re W_y0", curve(transfer_rows, |r| r.w_y0.re)),
                    Series::line("Im W_y0", curve(transfer_rows, |r| r.w_y0.im)),
                ],
            ),
        ],
        q => {
            let (y_label, f): (&str, fn(&PointRow) -> f64) = match q {
                PlotQuantity::ErrComplex => ("|e| / |W_y0|", |r| r.err_complex),
                PlotQuantity::ErrMagnitude => {
                    ("(|W_y0 + e| − |W_y0|) / |W_y0|", |r| r.err_magnitude)
                }
                PlotQuantity::ErrPhaseDeg => ("arg(1 + e / W_y0), deg", |r| r.err_phase_deg),
                PlotQuantity::ErrAbsolute => {
                    ("|e|, fraction of the input rate", |r| r.err_absolute)
                }
                PlotQuantity::NoiseRelative => ("noise σ / |W_y0| (each of Re, Im)", |r| {
                    r.noise_sigma / r.w_y0.norm()
                }),
                _ => ("drift amplitude |e_drift| Ω0, deg/h", |r| r.drift_deg_h),
            };
            let series = lines
                .iter()
                .filter(|l| plot.cases.contains(&l.case))
                .map(|l| {
                    Series::line(
                        format!("{}: {}", l.case, l.value_label()),
                        curve(&l.rows, f),
                    )
                })
                .collect();
            vec![panel(plot, "", &freq, y_label, series)]
        }
    };
    Figure {
        title: plot.title.clone(),
        panels,
    }
}

fn panel(plot: &PlotSpec, caption: &str, x: &str, y: &str, series: Vec<Series>) -> Panel {
    let mut notes = Vec::new();
    let largest = |s: &Series| s.points.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    let panel_max = series.iter().map(largest).fold(0.0, f64::max);
    for s in &series {
        // A line of rounding noise (a tilt's phase error of 1e-20°) is zero:
        // said once, with no peak or grid advice drawn from its noise.
        if largest(s) <= 1e-12 * panel_max.max(1e-3) {
            notes.push(format!(
                "{}: 0 at every frequency (within rounding){}",
                s.label,
                if plot.log_y {
                    ", so not drawn on the logarithmic axis"
                } else {
                    ""
                }
            ));
            continue;
        }
        for &mark in &plot.mark_hz {
            if let Some(&(f, v)) = s
                .points
                .iter()
                .min_by(|a, b| (a.0 - mark).abs().total_cmp(&(b.0 - mark).abs()))
            {
                notes.push(format!("{}: {} at {} Hz", s.label, sig(v, 4), plain(f)));
            }
        }
        if plot.mark_max {
            if let Some((i, &(f, v))) = s
                .points
                .iter()
                .enumerate()
                .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
            {
                notes.push(format!("{}: max {} at {} Hz", s.label, sig(v, 4), plain(f)));
                if let Some(why) = coarse_peak(&s.points, i) {
                    notes.push(format!("{}: {why}", s.label));
                }
            }
        }
    }
    Panel {
        caption: caption.to_string(),
        x_label: x.to_string(),
        y_label: y.to_string(),
        series,
        log_y: plot.log_y,
        notes,
        ..Default::default()
    }
}

/// Why the largest value of a line, at grid point `i`, may understate its
/// peak: the peak is sharper than the grid, so that a neighbour lies more than
/// 5 % below it (the curve then changes too much between grid points for any
/// interpolation to be trusted), or a parabola through it and its neighbours
/// peaks more than 1 % higher between them.
pub fn coarse_peak(points: &[(f64, f64)], i: usize) -> Option<String> {
    if i == 0 || i + 1 >= points.len() {
        return None;
    }
    let ((x0, y0), (x1, y1), (x2, y2)) = (points[i - 1], points[i], points[i + 1]);
    if !(y1.is_finite() && y1 > 0.0) {
        return None;
    }
    let drop = 1.0 - y0.min(y2) / y1;
    if drop > 0.05 {
        return Some(format!(
            "the peak is sharper than the grid (a neighbouring point is {} % lower), so the \
             curve's maximum may be well above the grid's; refine the grid near {} Hz",
            sig(100.0 * drop, 2),
            plain(x1)
        ));
    }
    // The vertex of the parabola through the three points.
    let d = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d;
    if a.is_nan() || a >= 0.0 {
        return None;
    }
    let xv = -b / (2.0 * a);
    let yv = y1 + a * (xv - x1) * (xv - x1) + (2.0 * a * x1 + b) * (xv - x1);
    let short = yv / y1 - 1.0;
    (short > 0.01 && xv > x0 && xv < x2).then(|| {
        format!(
            "the peak falls between grid points near {} Hz and may be {} % higher than the \
             grid's maximum; refine the grid there",
            sig(xv, 4),
            sig(100.0 * short, 2)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peak_between_grid_points_is_flagged() {
        // A resonance 1 / ((f − 40.3)² + 0.2²) on a 1 Hz grid: the grid's
        // maximum, at 40 Hz, is well below the true peak.
        let line: Vec<(f64, f64)> = (30..=50)
            .map(|f| (f as f64, 1.0 / ((f as f64 - 40.3).powi(2) + 0.04)))
            .collect();
        let i = 10;
        assert_eq!(line[i].0, 40.0);
        let why = coarse_peak(&line, i).expect("flagged");
        assert!(why.contains("40 Hz"), "{why}");
        // A smooth maximum is not.
        let smooth: Vec<(f64, f64)> = (0..=20)
            .map(|f| (f as f64, 100.0 - (f as f64 - 10.0).powi(2)))
            .collect();
        assert!(coarse_peak(&smooth, 10).is_none());
    }
}
