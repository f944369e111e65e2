//! The figures of a sweep study, as its `[[plot]]` sections ask.

use super::plots::{Figure, Panel, Series};
use crate::analysis::point::PointRow;
use crate::analysis::sweep::SweepLine;
use crate::study::{PlotQuantity, PlotSpec};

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
            vec![Series {
                label: "|W_y0 / W_xx|".into(),
                points: curve(transfer_rows, |r| (r.w_y0 / r.w_xx).norm()),
            }],
        )],
        PlotQuantity::DynamicError => vec![
            panel(
                plot,
                "(a) absolute value",
                &freq,
                "|W_y0|, fraction of the input rate",
                vec![Series {
                    label: "|W_y0|".into(),
                    points: curve(transfer_rows, |r| r.w_y0.norm()),
                }],
            ),
            panel(
                plot,
                "(b) real and imaginary parts",
                &freq,
                "W_y0, fraction of the input rate",
                vec![
                    Series {
                        label: "Re W_y0".into(),
                        points: curve(transfer_rows, |r| r.w_y0.re),
                    },
                    Series {
                        label: "Im W_y0".into(),
                        points: curve(transfer_rows, |r| r.w_y0.im),
                    },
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
                _ => ("drift amplitude |e_drift| Ω0, deg/h", |r| r.drift_deg_h),
            };
            let series = lines
                .iter()
                .filter(|l| plot.cases.contains(&l.case))
                .map(|l| Series {
                    label: format!("{}: {}", l.case, l.value_label()),
                    points: curve(&l.rows, f),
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
    for s in &series {
        for &mark in &plot.mark_hz {
            if let Some(&(f, v)) = s
                .points
                .iter()
                .min_by(|a, b| (a.0 - mark).abs().total_cmp(&(b.0 - mark).abs()))
            {
                notes.push(format!("{}: {} at {} Hz", s.label, value(v), trim(f)));
            }
        }
        if plot.mark_max {
            if let Some(&(f, v)) = s.points.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
                notes.push(format!("{}: max {} at {} Hz", s.label, value(v), trim(f)));
            }
        }
    }
    Panel {
        caption: caption.to_string(),
        x_label: x.to_string(),
        y_label: y.to_string(),
        series,
        log_x: false,
        log_y: plot.log_y,
        notes,
    }
}

/// A marked value: four decimals, or scientific where plain digits would not fit.
fn value(v: f64) -> String {
    if v.abs() >= 1e6 {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}

fn trim(f: f64) -> String {
    let s = format!("{f:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
