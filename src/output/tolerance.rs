//! The files of an allocation study: the tolerance table, the indices by
//! frequency, a JSON summary, and two charts.

use super::files::via_temp;
use super::plots::{self, Figure, Panel, Series};
use super::table::{Column, Table};
use crate::analysis::allocate::AllocationSummary;
use crate::analysis::provenance::PARQUET_KEY;
use crate::analysis::sensitivity::SensitivityResult;
use crate::analysis::tolerance::ToleranceRow;
use crate::engine::plan::Plan;
use crate::error::Result;
use plotters::prelude::*;
use std::path::Path;

pub const FILES: [&str; 5] = [
    "tolerance_table.parquet",
    "sensitivity_by_frequency.parquet",
    "allocation.json",
    "tornado.png",
    "sensitivity_vs_frequency.png",
];

pub fn write(
    dir: &Path,
    plan: &Plan,
    sens: &SensitivityResult,
    rows: &[ToleranceRow],
    summary: &AllocationSummary,
) -> Result<()> {
    let provenance = summary.provenance.for_tables();
    table(rows)
        .with_metadata(PARQUET_KEY, provenance.clone())
        .write_parquet(&dir.join(FILES[0]))?;
    by_frequency(plan, sens)
        .with_metadata(PARQUET_KEY, provenance)
        .write_parquet(&dir.join(FILES[1]))?;
    super::files::write_json(&dir.join(FILES[2]), summary)?;
    tornado(&dir.join(FILES[3]), rows, &summary.study)?;
    let series = plan
        .random
        .iter()
        .enumerate()
        .map(|(i, r)| Series {
            label: r.factor.key().to_string(),
            points: plan
                .freqs
                .iter()
                .zip(&sens.by_frequency[0])
                .map(|(&f, e)| (f, e[i].st))
                .collect(),
        })
        .collect();
    let figure = Figure {
        title: format!(
            "Total Sobol' index ST against frequency — {}",
            summary.study
        ),
        panels: vec![Panel {
            caption: {
                let spec = &plan.specs[0];
                let metric = spec.metric.name();
                let what = if spec.name == metric {
                    format!("{metric} error")
                } else {
                    format!("{} ({metric})", spec.name)
                };
                format!("{what}, {} base samples", sens.base_samples)
            },
            x_label: "frequency f, Hz".into(),
            y_label: "ST (share of the variance, with interactions)".into(),
            series,
            log_x: false,
            // Indices span many decades when one factor dominates.
            log_y: true,
            notes: vec!["log scale; estimates at or below 0 are not drawn".into()],
        }],
    };
    plots::draw(&dir.join(FILES[4]), &figure)
}

/// Horizontal bars of each factor's contribution (ST, with its interval) and S1,
/// on a logarithmic axis when the indices span more than three decades.
fn tornado(path: &Path, rows: &[ToleranceRow], study: &str) -> Result<()> {
    plots::register_font();
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| rows[a].st.total_cmp(&rows[b].st));
    let n = rows.len().max(1);
    let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
    let top = rows
        .iter()
        .map(|r| finite(r.st_hi).max(finite(r.st)).max(finite(r.s1_hi)))
        .fold(0.05, f64::max)
        * 1.1;
    let smallest = rows
        .iter()
        .map(|r| r.st)
        .filter(|&x| x.is_finite() && x > 0.0)
        .fold(f64::INFINITY, f64::min);
    let log = smallest < 1e-3 * top;
    let floor = if log {
        (smallest / 3.0).max(1e-16)
    } else {
        0.0
    };
    let longest = rows
        .iter()
        .map(|r| r.factor.chars().count())
        .max()
        .unwrap_or(0);
    let label_area = (30 + 9 * longest as u32).max(110);
    let draw = |tmp: &Path| -> std::result::Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(tmp, (1000, 140 + 70 * n as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut builder = ChartBuilder::on(&root);
        builder
            .caption(
                if rows.iter().all(|r| r.indices_of == rows[0].indices_of) {
                    format!("Contributions to the band-worst error — {study}")
                } else {
                    format!("Contributions to each spec's band-worst error — {study}")
                },
                ("sans-serif", 24),
            )
            .margin(20)
            .x_label_area_size(50)
            // Wide enough for the longest factor key (a lot's `angular_momentum`).
            .y_label_area_size(label_area);
        let st_color = RGBColor(200, 60, 60);
        let s1_color = RGBColor(60, 90, 200);
        let clamp = |x: f64| if x.is_finite() { x.max(floor) } else { floor };
        // Labels sit just past short bars and inside long ones, so they stay on the chart.
        let label_at = |x: f64| {
            let x = clamp(x);
            let long = if log {
                x.ln() - floor.ln() > 0.7 * (top.ln() - floor.ln())
            } else {
                x > 0.7 * top
            };
            if long {
                if log {
                    (floor.ln() + 0.55 * (top.ln() - floor.ln())).exp()
                } else {
                    0.55 * top
                }
            } else {
                x
            }
        };
        macro_rules! bars {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(if log {
                        "Sobol' index (share of the variance), log scale"
                    } else {
                        "Sobol' index (share of the variance)"
                    })
                    .x_label_formatter(&|v: &f64| plots::tick(*v, log))
                    .y_labels(n)
                    .y_label_formatter(&|v| match v {
                        SegmentValue::CenterOf(i) => order
                            .get(*i)
                            .map(|&k| rows[k].factor.clone())
                            .unwrap_or_default(),
                        _ => String::new(),
                    })
                    .label_style(("sans-serif", 18))
                    .axis_desc_style(("sans-serif", 18))
                    .draw()?;
                for (slot, &k) in order.iter().enumerate() {
                    let r = &rows[k];
                    let c = SegmentValue::CenterOf(slot);
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(floor, SegmentValue::Exact(slot)), (clamp(r.st), c.clone())],
                        st_color.mix(0.5).filled(),
                    )))?;
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [
                            (floor, c.clone()),
                            (clamp(r.s1), SegmentValue::Exact(slot + 1)),
                        ],
                        s1_color.mix(0.6).filled(),
                    )))?;
                    if r.st_lo.is_finite() && r.st_hi.is_finite() {
                        chart.draw_series(std::iter::once(PathElement::new(
                            vec![(clamp(r.st_lo), c.clone()), (clamp(r.st_hi), c.clone())],
                            BLACK.stroke_width(2),
                        )))?;
                    }
                    chart.draw_series(std::iter::once(Text::new(
                        if r.contribution_pct >= 0.01 || r.contribution_pct == 0.0 {
                            format!("{:.2} %", r.contribution_pct)
                        } else {
                            format!("{:.1e} %", r.contribution_pct)
                        },
                        (label_at(r.st.max(r.s1)), c),
                        ("sans-serif", 16).into_font(),
                    )))?;
                }
                // Legend entries: empty rectangles that carry a label and a swatch.
                for (label, color) in [
                    ("ST, total, with its 95 % interval", st_color.mix(0.5)),
                    ("S1, first order", s1_color.mix(0.6)),
                ] {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [
                                (floor, SegmentValue::Exact(0)),
                                (floor, SegmentValue::Exact(0)),
                            ],
                            color.filled(),
                        )))?
                        .label(label)
                        .legend(move |(x, y)| {
                            Rectangle::new([(x, y - 6), (x + 20, y + 6)], color.filled())
                        });
                }
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::LowerRight)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 16))
                    .draw()?;
            }};
        }
        if log {
            bars!(builder.build_cartesian_2d((floor..top).log_scale(), (0..n).into_segmented())?);
        } else {
            bars!(builder.build_cartesian_2d(0.0..top, (0..n).into_segmented())?);
        }
        root.present()?;
        Ok(())
    };
    // The encoder picks PNG from the extension, so the temporary name ends in .png.
    via_temp(path, ".png", draw)
}

/// `tolerance_table.parquet`: one row per random factor.
pub fn table(rows: &[ToleranceRow]) -> Table {
    let f = |g: fn(&ToleranceRow) -> f64| Column::F64(rows.iter().map(g).collect());
    let opt = |g: fn(&ToleranceRow) -> Option<f64>| Column::F64Opt(rows.iter().map(g).collect());
    let units: Vec<String> = rows.iter().map(|r| r.unit.clone()).collect();
    let mut t = Table::new();
    t.push(
        "factor",
        "",
        Column::Str(rows.iter().map(|r| r.factor.clone()).collect()),
    )
    .push("unit", "", Column::Str(units))
    .push(
        "distribution",
        "",
        Column::Str(rows.iter().map(|r| r.distribution.clone()).collect()),
    )
    .push(
        "allocated",
        "",
        Column::Bool(rows.iter().map(|r| r.allocated).collect()),
    )
    .push(
        "lot",
        "",
        Column::Bool(rows.iter().map(|r| r.lot).collect()),
    )
    .push("study_tolerance", "unit", f(|r| r.study_tolerance))
    .push("s1", "1", f(|r| r.s1))
    .push("s1_lo", "1", f(|r| r.s1_lo))
    .push("s1_hi", "1", f(|r| r.s1_hi))
    .push("st", "1", f(|r| r.st))
    .push("st_lo", "1", f(|r| r.st_lo))
    .push("st_hi", "1", f(|r| r.st_hi))
    .push(
        "indices_of",
        "",
        Column::Str(rows.iter().map(|r| r.indices_of.clone()).collect()),
    )
    .push("contribution_pct", "%", f(|r| r.contribution_pct))
    .push("worst_case_share", "1", opt(|r| r.worst_case_share))
    .push("rss_share", "1", opt(|r| r.rss_share))
    .push(
        "max_tolerance_alone",
        "unit",
        opt(|r| r.max_tolerance_alone),
    )
    .push("alone_conservatism", "1", opt(|r| r.alone_conservatism))
    .push(
        "alone_bounded",
        "",
        Column::Bool(rows.iter().map(|r| r.alone_bounded).collect()),
    )
    .push("tolerance_joint", "unit", opt(|r| r.tolerance_joint))
    .push("tolerance_weighted", "unit", opt(|r| r.tolerance_weighted))
    .push("verified_yield", "1", opt(|r| r.verified_yield))
    .push("verified_yield_lo", "1", opt(|r| r.verified_yield_lo))
    .push(
        "verified",
        "",
        Column::Bool(rows.iter().map(|r| r.verified).collect()),
    );
    t
}

/// One row per (spec, frequency, factor) with the indices and their intervals.
pub fn by_frequency(plan: &Plan, sens: &SensitivityResult) -> Table {
    let (mut spec, mut freq, mut factor) = (Vec::new(), Vec::new(), Vec::new());
    let mut cols: [Vec<f64>; 6] = Default::default();
    for (s, per_spec) in sens.by_frequency.iter().enumerate() {
        for (k, per) in per_spec.iter().enumerate() {
            for (i, e) in per.iter().enumerate() {
                spec.push(plan.specs[s].name.clone());
                freq.push(plan.freqs[k]);
                factor.push(plan.random[i].factor.key().to_string());
                for (c, v) in cols
                    .iter_mut()
                    .zip([e.s1, e.s1_lo, e.s1_hi, e.st, e.st_lo, e.st_hi])
                {
                    c.push(v);
                }
            }
        }
    }
    let mut t = Table::new();
    t.push("spec", "", Column::Str(spec))
        .push("freq_hz", "Hz", Column::F64(freq))
        .push("factor", "", Column::Str(factor));
    for (name, c) in ["s1", "s1_lo", "s1_hi", "st", "st_lo", "st_hi"]
        .iter()
        .zip(cols)
    {
        t.push(name, "1", Column::F64(c));
    }
    t
}
