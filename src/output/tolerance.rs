//! The files of an allocation study: the tolerance table, the indices by
//! frequency, a JSON summary, and two charts.

use super::files::via_temp;
use super::plots::{self, Figure, Panel, Series};
use super::table::{Column, Table};
use crate::analysis::allocation::AllocationSummary;
use crate::analysis::provenance::PARQUET_KEY;
use crate::analysis::sensitivity::SensitivityResult;
use crate::analysis::tolerance::ToleranceRow;
use crate::engine::plan::Plan;
use crate::error::Result;
use crate::units::sig;
use plotters::prelude::*;
use std::path::Path;

pub const FILES: [&str; 5] = [
    "tolerance_table.parquet",
    "sensitivity_by_frequency.parquet",
    "allocation.json",
    "tornado.png",
    "sensitivity_vs_frequency.png",
];

/// The captions of FILES' figures (tornado.png, sensitivity_vs_frequency.png)
/// in the report.
pub const FIGURE_CAPTIONS: [(&str, &str); 2] = [
    (
        FILES[3],
        "Which factors each spec's band-worst error depends on: each factor's total Sobol' \
         index ST (with its interactions) and its first-order index S1. The longest bars \
         are the tolerances worth holding tightest.",
    ),
    (
        FILES[4],
        "Where in frequency each factor matters: its total index ST against frequency, per spec.",
    ),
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
    plots::draw(
        &dir.join(FILES[4]),
        &st_by_frequency(plan, sens, &summary.study),
    )
}

/// The smallest index worth stating among the factors of one output: the
/// largest 95 % half-width of their estimates, the precision to which the
/// leading contributions are known. An index below it cannot change which
/// factors matter, so it is printed as "< X" and drawn as no bar.
pub fn resolution(estimates: impl Iterator<Item = (f64, f64)>) -> f64 {
    estimates
        .map(|(lo, hi)| 0.5 * (hi - lo))
        .filter(|h| h.is_finite() && *h > 0.0)
        .fold(0.0, f64::max)
        .max(1e-12)
}

/// Each row's resolution: that of the rows whose indices are of the same
/// spec (`indices_of`), since resolutions of different outputs differ.
pub fn row_resolutions(rows: &[ToleranceRow]) -> Vec<f64> {
    rows.iter()
        .map(|r| {
            resolution(
                rows.iter()
                    .filter(|x| x.indices_of == r.indices_of)
                    .map(|x| (x.st_lo, x.st_hi)),
            )
        })
        .collect()
}

/// ST of each factor against frequency, a panel per spec with its band
/// shaded, values below the estimator's resolution drawn along the axis floor.
fn st_by_frequency(plan: &Plan, sens: &SensitivityResult, study: &str) -> Figure {
    let panels = plan
        .specs
        .iter()
        .zip(&sens.by_frequency)
        .map(|(spec, per)| st_panel(plan, spec, per, sens.base_samples))
        .collect();
    Figure {
        title: format!("Total Sobol' index ST against frequency — {study}"),
        panels,
    }
}

fn st_panel(
    plan: &Plan,
    spec: &crate::engine::plan::PlanSpec,
    per: &[Vec<crate::stats::sobol_indices::SobolEstimate>],
    base_samples: u64,
) -> Panel {
    // Per frequency its resolution; the axis floor is their median.
    let mut each: Vec<f64> = per
        .iter()
        .map(|row| resolution(row.iter().map(|e| (e.st_lo, e.st_hi))))
        .collect();
    each.sort_by(f64::total_cmp);
    let floor = each.get(each.len() / 2).copied().unwrap_or(1e-6);
    let top = per
        .iter()
        .flatten()
        .map(|e| e.st)
        .filter(|x| x.is_finite())
        .fold(floor * 10.0, f64::max)
        .min(1.0);
    let series = plan
        .random
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Series::line(
                r.factor.key(),
                plan.freqs
                    .iter()
                    .zip(per)
                    .map(|(&f, e)| (f, e[i].st.max(floor / 2.0)))
                    .collect(),
            )
        })
        .collect();
    let metric = spec.metric.name();
    let what = if spec.name == metric {
        format!("{metric} error")
    } else {
        format!("{} ({metric})", spec.name)
    };
    Panel {
        caption: format!("{what}, {base_samples} base samples"),
        x_label: "frequency f, Hz".into(),
        y_label: "ST, share of the variance (with interactions)".into(),
        series,
        // Indices span decades when one factor dominates.
        log_y: true,
        y_range: Some((floor / 2.0, top * 1.5)),
        levels: vec![plots::Level {
            label: format!(
                "resolution {} (below it, drawn at the floor)",
                sig(floor, 2)
            ),
            value: floor,
            vertical: false,
        }],
        shade: Some(plots::Shade::band(spec.band_hz.0, spec.band_hz.1)),
        ..Default::default()
    }
}

/// Horizontal bars of each factor's contribution (ST, with its interval) and
/// S1, on a log axis of at most four decades when the indices span more than
/// two. A factor whose ST interval reaches 0, or lies below the axis, gets no
/// bar but "< X", its upper bound: noise is not drawn as a value.
fn tornado(path: &Path, rows: &[ToleranceRow], study: &str) -> Result<()> {
    plots::register_font();
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| rows[a].st.total_cmp(&rows[b].st));
    let n = rows.len().max(1);
    let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
    let top = rows
        .iter()
        .map(|r| finite(r.st_hi).max(finite(r.st)).max(finite(r.s1_hi)))
        .fold(0.0, f64::max)
        .clamp(0.01, 1.0)
        * 1.15;
    let resolutions = row_resolutions(rows);
    // By row index: each row's resolution is of its own spec.
    let resolved = |k: usize| {
        let r = &rows[k];
        r.st.is_finite() && r.st_lo > 0.0 && r.st >= resolutions[k]
    };
    let smallest = (0..rows.len())
        .filter(|&k| resolved(k))
        .map(|k| rows[k].st)
        .fold(f64::INFINITY, f64::min);
    let log = smallest.is_finite() && smallest < 1e-2 * top;
    let floor = if log {
        (smallest / 3.0).max(top * 1e-4)
    } else {
        0.0
    };
    let shown = |k: usize| resolved(k) && rows[k].st > floor;
    let t = |v: f64| {
        if log {
            v.max(floor).log10()
        } else {
            v.max(0.0)
        }
    };
    let ticks = if log {
        super::ticks::log(floor, top)
    } else {
        super::ticks::linear(0.0, top)
    };
    let key: Vec<f64> = ticks.values.iter().map(|&v| t(v)).collect();
    let longest = rows
        .iter()
        .map(|r| r.factor.chars().count())
        .max()
        .unwrap_or(0);
    let label_area = (30 + 9 * longest as u32).max(110);
    let st_color = plots::PALETTE[1];
    let s1_color = plots::PALETTE[0];
    let draw = |tmp: &Path| -> std::result::Result<(), Box<dyn std::error::Error>> {
        let height = 150 + 60 * n as u32 + 70;
        let root = BitMapBackend::new(tmp, (1000, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let (chart_area, strip) = root.split_vertically(height - 70);
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(
                if rows.iter().all(|r| r.indices_of == rows[0].indices_of) {
                    format!("Contributions to the band-worst error — {study}")
                } else {
                    format!("Contributions to each spec's band-worst error — {study}")
                },
                ("sans-serif", 22),
            )
            .margin(20)
            // Room right of the longest bar for its label.
            .margin_right(120)
            .x_label_area_size(50)
            // Wide enough for the longest factor key (a lot's `angular_momentum`).
            .y_label_area_size(label_area)
            .build_cartesian_2d(
                super::ticks::Keyed {
                    lo: t(floor),
                    hi: t(top),
                    keys: key.clone(),
                },
                super::ticks::Keyed {
                    lo: 0.0,
                    hi: n as f64,
                    keys: (0..n).map(|k| k as f64 + 0.5).collect(),
                },
            )?;
        chart
            .configure_mesh()
            .x_desc(if log {
                "Sobol' index, share of the variance (log scale)"
            } else {
                "Sobol' index, share of the variance"
            })
            .x_label_formatter(&|v: &f64| ticks.label_of(if log { 10f64.powf(*v) } else { *v }))
            .y_label_formatter(&|v: &f64| {
                order
                    .get(v.floor().max(0.0) as usize)
                    .map(|&k| rows[k].factor.clone())
                    .unwrap_or_default()
            })
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .label_style(("sans-serif", 17))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        let x0 = t(floor);
        for (slot, &k) in order.iter().enumerate() {
            let r = &rows[k];
            let y = slot as f64;
            let label = if shown(k) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    // Clipped to [0, 1] as the table prints them (the raw
                    // estimate may pass 1; the parquet keeps it).
                    [(x0, y + 0.5), (t(r.st.min(1.0)), y + 0.88)],
                    st_color.mix(0.75).filled(),
                )))?;
                if r.s1.is_finite() && r.s1_lo > 0.0 && r.s1 > floor {
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x0, y + 0.12), (t(r.s1.min(r.st).min(1.0)), y + 0.5)],
                        s1_color.mix(0.75).filled(),
                    )))?;
                }
                if r.st_lo.is_finite() && r.st_hi.is_finite() {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![
                            (t(r.st_lo.min(1.0)), y + 0.69),
                            (t(r.st_hi.min(1.0)), y + 0.69),
                        ],
                        BLACK.stroke_width(2),
                    )))?;
                }
                format!("{} %", sig(r.contribution_pct, 2))
            } else {
                // The upper bound of what it could be.
                let bound = finite(r.st_hi).min(1.0).max(resolutions[k]);
                format!("< {} (below resolution)", sig(bound, 1))
            };
            // Right of the bar, its whisker and its S1, never over them.
            let end = if shown(k) {
                t(finite(r.st_hi).max(r.st).min(1.0))
            } else {
                x0
            } + 0.01 * (t(top) - x0);
            chart.draw_series(std::iter::once(Text::new(
                label,
                (end, y + 0.5),
                ("sans-serif", 16).into_font().color(&BLACK).pos(
                    plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Left,
                        plotters::style::text_anchor::VPos::Center,
                    ),
                ),
            )))?;
        }
        // The legend, below the chart.
        let font = ("sans-serif", 16).into_font().color(&BLACK);
        let mut x = 30;
        for (label, colour) in [
            (
                "ST, total (with interactions), and its 95 % interval",
                st_color,
            ),
            ("S1, first order", s1_color),
        ] {
            strip.draw(&Rectangle::new(
                [(x, 20), (x + 28, 34)],
                colour.mix(0.75).filled(),
            ))?;
            strip.draw(&Text::new(label, (x + 36, 19), font.clone()))?;
            x += 60 + (8.4 * label.chars().count() as f64) as i32;
        }
        strip.draw(&Text::new(
            "the percentages are each factor's share of the table's summed ST (each of its own spec)",
            (30, 44),
            font.clone(),
        ))?;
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
    .push(
        "tolerance_kind",
        "",
        Column::Str(rows.iter().map(|r| r.tolerance_kind.clone()).collect()),
    )
    .push("s1", "1", f(|r| r.s1))
    .push("s1_lo", "1", f(|r| r.s1_lo))
    .push("s1_hi", "1", f(|r| r.s1_hi))
    .push("st", "1", f(|r| r.st))
    .push("st_lo", "1", f(|r| r.st_lo))
    .push("st_hi", "1", f(|r| r.st_hi))
    .push(
        "interval_outside_unit",
        "",
        Column::Bool(rows.iter().map(|r| r.interval_outside_unit).collect()),
    )
    .push(
        "indices_of",
        "",
        Column::Str(rows.iter().map(|r| r.indices_of.clone()).collect()),
    )
    .push(
        "sobol_input",
        "",
        Column::Str(rows.iter().map(|r| r.sobol_input.clone()).collect()),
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
    let mut input = Vec::new();
    let inputs = crate::analysis::correlation::input_names(plan);
    let mut cols: [Vec<f64>; 6] = Default::default();
    for (s, per_spec) in sens.by_frequency.iter().enumerate() {
        for (k, per) in per_spec.iter().enumerate() {
            for (i, e) in per.iter().enumerate() {
                spec.push(plan.specs[s].name.clone());
                freq.push(plan.freqs[k]);
                factor.push(plan.random[i].factor.key().to_string());
                input.push(inputs[i].clone());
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
        .push("factor", "", Column::Str(factor))
        .push("sobol_input", "", Column::Str(input));
    // A metric that does not vary at a frequency (a drift with d = 0) has no
    // indices there: null, as allocation.json writes it, not NaN.
    for (name, c) in ["s1", "s1_lo", "s1_hi", "st", "st_lo", "st_hi"]
        .iter()
        .zip(cols)
    {
        let defined = c.into_iter().map(|v| v.is_finite().then_some(v)).collect();
        t.push(name, "1", Column::F64Opt(defined));
    }
    t
}
