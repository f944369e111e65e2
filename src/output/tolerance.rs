//! The files of an allocation study: the tolerance table, the indices by
//! frequency, a JSON summary, and two charts.

use super::files::write_atomically;
use super::plots::{self, Figure, Panel, Series};
use crate::analysis::allocation::Allocation;
use crate::analysis::sensitivity::SensitivityResult;
use crate::analysis::tolerance::{self, LinearizedComparison, ToleranceRow};
use crate::engine::plan::Plan;
use crate::error::{Error, Result};
use crate::output::monte_carlo::BandWorst;
use plotters::prelude::*;
use std::path::Path;

pub const FILES: [&str; 5] = [
    "tolerance_table.parquet",
    "sensitivity_by_frequency.parquet",
    "allocation.json",
    "tornado.png",
    "sensitivity_vs_frequency.png",
];

#[derive(Debug, Clone, serde::Serialize)]
pub struct AllocationSummary {
    pub study: String,
    pub backend: String,
    pub adapter: String,
    pub metric: String,
    pub max_error: f64,
    pub band_hz: [f64; 2],
    pub probability: f64,
    /// The Monte Carlo run at the study's tolerances.
    pub baseline: BandWorst,
    pub baseline_samples: u64,
    pub sensitivity_base_samples: u64,
    pub linearized: LinearizedComparison,
    pub allocation: Allocation,
    pub table: Vec<ToleranceRow>,
    pub elapsed_s: f64,
}

pub fn write(
    dir: &Path,
    plan: &Plan,
    sens: &SensitivityResult,
    rows: &[ToleranceRow],
    summary: &AllocationSummary,
) -> Result<()> {
    tolerance::table(rows).write_parquet(&dir.join(FILES[0]))?;
    tolerance::by_frequency(plan, sens).write_parquet(&dir.join(FILES[1]))?;
    let text =
        serde_json::to_string_pretty(summary).map_err(|e| Error::output(dir.join(FILES[2]), e))?;
    write_atomically(&dir.join(FILES[2]), |f| {
        std::io::Write::write_all(f, text.as_bytes())
    })?;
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
                .zip(&sens.by_frequency)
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
            caption: format!("complex error, {} base samples", sens.base_samples),
            x_label: "frequency f, Hz".into(),
            y_label: "ST (share of the variance, with interactions)".into(),
            series,
            log_x: false,
            log_y: false,
            notes: Vec::new(),
        }],
    };
    plots::draw(&dir.join(FILES[4]), &figure)
}

/// Horizontal bars of each factor's contribution (ST, with its interval) and S1.
fn tornado(path: &Path, rows: &[ToleranceRow], study: &str) -> Result<()> {
    plots::register_font();
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| rows[a].st.total_cmp(&rows[b].st));
    let n = rows.len().max(1);
    let top = rows
        .iter()
        .map(|r| r.st_hi.max(r.st).max(r.s1_hi))
        .filter(|x| x.is_finite())
        .fold(0.05, f64::max)
        * 1.1;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}.png", std::process::id()));
    let draw = || -> std::result::Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(&tmp, (1000, 120 + 70 * n as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Contributions to the band-worst error — {study}"),
                ("sans-serif", 24),
            )
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(110)
            .build_cartesian_2d(0.0..top, (0..n).into_segmented())?;
        chart
            .configure_mesh()
            .x_desc("Sobol' index (share of the variance)")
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
        let st_color = RGBColor(200, 60, 60);
        let s1_color = RGBColor(60, 90, 200);
        for (slot, &k) in order.iter().enumerate() {
            let r = &rows[k];
            let y0 = SegmentValue::Exact(slot);
            let y1 = SegmentValue::Exact(slot + 1);
            let st = if r.st.is_finite() { r.st.max(0.0) } else { 0.0 };
            let s1 = if r.s1.is_finite() { r.s1.max(0.0) } else { 0.0 };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(0.0, y0), (st, y1.clone())],
                st_color.mix(0.45).filled(),
            )))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(0.0, SegmentValue::CenterOf(slot)), (s1, y1)],
                s1_color.mix(0.7).filled(),
            )))?;
            if r.st_lo.is_finite() && r.st_hi.is_finite() {
                let c = SegmentValue::CenterOf(slot);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(r.st_lo.max(0.0), c.clone()), (r.st_hi, c)],
                    BLACK.stroke_width(2),
                )))?;
            }
            chart.draw_series(std::iter::once(Text::new(
                format!("{:.1} %", r.contribution_pct),
                (
                    (st + 0.01 * top).min(top * 0.9),
                    SegmentValue::CenterOf(slot),
                ),
                ("sans-serif", 16).into_font(),
            )))?;
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, SegmentValue::Exact(0)), (0.0, SegmentValue::Exact(0))],
                st_color.mix(0.45).filled(),
            )))?
            .label("ST, total (bar) with 95 % interval (line)")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], st_color.mix(0.45).filled())
            });
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, SegmentValue::Exact(0)), (0.0, SegmentValue::Exact(0))],
                s1_color.mix(0.7).filled(),
            )))?
            .label("S1, first order")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], s1_color.mix(0.7).filled())
            });
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()?;
        root.present()?;
        Ok(())
    };
    let result = draw()
        .map_err(|e| Error::output(path, e))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| Error::output(path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
