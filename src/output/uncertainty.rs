//! An uncertainty study's files: `uncertainty.parquet` (one row per
//! frequency), `budget.parquet` (one row per frequency and input),
//! `summary.json`, and the figures `uncertainty.png` (the magnitude and phase
//! errors' coverage bands against frequency, Monte Carlo and GUM) and
//! `plane.png` (the complex plane at a few frequencies: the sample cloud and
//! both ellipses).

use super::plots::{self, Band, Dash, Figure, Panel, Series, Style};
use super::table::{Column, Table};
use crate::analysis::provenance::{Provenance, PARQUET_KEY};
use crate::analysis::uncertainty::{Plane, UncertaintyResult};
use crate::error::Result;
use crate::study::Study;
use std::path::Path;

pub const FILES: [&str; 5] = [
    "uncertainty.parquet",
    "budget.parquet",
    "summary.json",
    "uncertainty.png",
    "plane.png",
];

/// The figures and what the report says they show.
pub const FIGURE_CAPTIONS: [(&str, &str); 2] = [
    (
        "uncertainty.png",
        "The magnitude and phase errors against frequency: the Monte Carlo mean and \
         coverage interval (band), the GUM's y ± k·u (dashed)",
    ),
    (
        "plane.png",
        "The complex error e at three frequencies: the samples, the Monte Carlo \
         coverage region and the GUM's Gaussian ellipse",
    ),
];

/// One row per frequency.
pub fn table(r: &UncertaintyResult) -> Table {
    let f = &r.frequencies;
    let col = |g: &dyn Fn(&crate::analysis::uncertainty::FrequencyResult) -> f64| {
        Column::F64(f.iter().map(g).collect())
    };
    let mut t = Table::new();
    t.push("freq_hz", "Hz", col(&|x| x.freq_hz))
        .push("bias_re", "1", col(&|x| x.bias.re))
        .push("bias_im", "1", col(&|x| x.bias.im))
        .push("correction_re", "1", col(&|x| -x.bias.re))
        .push("correction_im", "1", col(&|x| -x.bias.im))
        .push("u_re", "1", col(&|x| x.u_re))
        .push("u_im", "1", col(&|x| x.u_im))
        .push("r_re_im", "1", col(&|x| x.r_re_im))
        .push("magnitude_mean", "1", col(&|x| x.magnitude.mean))
        .push("u_magnitude", "1", col(&|x| x.magnitude.u))
        .push("magnitude_lo", "1", col(&|x| x.magnitude.symmetric.0))
        .push("magnitude_hi", "1", col(&|x| x.magnitude.symmetric.1))
        .push(
            "magnitude_shortest_lo",
            "1",
            col(&|x| x.magnitude.shortest.0),
        )
        .push(
            "magnitude_shortest_hi",
            "1",
            col(&|x| x.magnitude.shortest.1),
        )
        .push("phase_mean_deg", "deg", col(&|x| x.phase.mean))
        .push("u_phase_deg", "deg", col(&|x| x.phase.u))
        .push("phase_lo_deg", "deg", col(&|x| x.phase.symmetric.0))
        .push("phase_hi_deg", "deg", col(&|x| x.phase.symmetric.1))
        .push("phase_shortest_lo_deg", "deg", col(&|x| x.phase.shortest.0))
        .push("phase_shortest_hi_deg", "deg", col(&|x| x.phase.shortest.1))
        .push("region_k", "1", col(&|x| x.region_k))
        .push("region_k_gaussian", "1", col(&|x| x.region_k_gaussian))
        .push("guf_re", "1", col(&|x| x.gum.at_estimate.e.re))
        .push("guf_im", "1", col(&|x| x.gum.at_estimate.e.im))
        .push("guf_u_re", "1", col(&|x| x.gum.u_re))
        .push("guf_u_im", "1", col(&|x| x.gum.u_im))
        .push("guf_r_re_im", "1", col(&|x| x.gum.r_re_im))
        .push("guf_magnitude", "1", col(&|x| x.gum.at_estimate.magnitude))
        .push("guf_u_magnitude", "1", col(&|x| x.gum.u_magnitude))
        .push(
            "guf_phase_deg",
            "deg",
            col(&|x| x.gum.at_estimate.phase_deg),
        )
        .push("guf_u_phase_deg", "deg", col(&|x| x.gum.u_phase_deg))
        .push(
            "guf_d_low_magnitude",
            "1",
            col(&|x| x.validation_magnitude.d_low),
        )
        .push(
            "guf_d_high_magnitude",
            "1",
            col(&|x| x.validation_magnitude.d_high),
        )
        .push(
            "guf_tolerance_magnitude",
            "1",
            col(&|x| x.validation_magnitude.tolerance),
        )
        .push(
            "guf_d_low_phase_deg",
            "deg",
            col(&|x| x.validation_phase.d_low),
        )
        .push(
            "guf_d_high_phase_deg",
            "deg",
            col(&|x| x.validation_phase.d_high),
        )
        .push(
            "guf_tolerance_phase_deg",
            "deg",
            col(&|x| x.validation_phase.tolerance),
        )
        .push(
            "guf_valid",
            "",
            Column::Bool(f.iter().map(|x| x.gum_valid()).collect()),
        )
        .push(
            "guf_why_not",
            "",
            Column::Str(
                f.iter()
                    .map(|x| x.why_not.clone().unwrap_or_default())
                    .collect(),
            ),
        )
        .push(
            "no_spread",
            "",
            Column::Bool(f.iter().map(|x| x.no_spread).collect()),
        )
        .push(
            "settled_after_samples",
            "",
            Column::U64(f.iter().map(|x| x.settled_after.unwrap_or(0)).collect()),
        );
    t
}

/// One row per frequency and input.
pub fn budget_table(r: &UncertaintyResult) -> Table {
    let rows: Vec<(f64, &crate::analysis::uncertainty::budget::BudgetLine)> = r
        .frequencies
        .iter()
        .flat_map(|f| f.gum.lines.iter().map(move |l| (f.freq_hz, l)))
        .collect();
    let col = |g: &dyn Fn(&crate::analysis::uncertainty::budget::BudgetLine) -> f64| {
        Column::F64(rows.iter().map(|(_, l)| g(l)).collect())
    };
    let mut t = Table::new();
    t.push(
        "freq_hz",
        "Hz",
        Column::F64(rows.iter().map(|(f, _)| *f).collect()),
    )
    .push(
        "factor",
        "",
        Column::Str(rows.iter().map(|(_, l)| l.factor.clone()).collect()),
    )
    .push(
        "distribution",
        "",
        Column::Str(
            rows.iter()
                .map(|(_, l)| l.distribution.to_string())
                .collect(),
        ),
    )
    .push("estimate", "", col(&|l| l.estimate))
    .push("standard_uncertainty", "", col(&|l| l.standard_uncertainty))
    .push(
        "unit",
        "",
        Column::Str(rows.iter().map(|(_, l)| l.unit.to_string()).collect()),
    )
    .push("sensitivity_re", "1/unit", col(&|l| l.sensitivity.re))
    .push("sensitivity_im", "1/unit", col(&|l| l.sensitivity.im))
    .push("contribution", "1", col(&|l| l.contribution))
    .push("share", "1", col(&|l| l.share))
    .push(
        "sensitivity_magnitude",
        "1/unit",
        col(&|l| l.sensitivity_magnitude),
    )
    .push(
        "sensitivity_phase_deg",
        "deg/unit",
        col(&|l| l.sensitivity_phase_deg),
    )
    .push(
        "second_order_magnitude",
        "1",
        col(&|l| l.second_order_magnitude),
    )
    .push(
        "second_order_phase_deg",
        "deg",
        col(&|l| l.second_order_phase_deg),
    );
    t
}

/// What summary.json states of the run.
pub fn summary(study: &Study, r: &UncertaintyResult) -> serde_json::Value {
    let valid = r.frequencies.iter().filter(|f| f.gum_valid()).count();
    serde_json::json!({
        "study": study.name,
        "kind": study.kind.name(),
        "samples": r.samples,
        "coverage_probability": r.probability,
        "significant_digits": r.digits,
        "design": format!("{:?}", study.sampling.design).to_lowercase(),
        "seed": study.sampling.seed,
        "backend": "cpu",
        "frequencies": r.frequencies.len(),
        "gum_validated_frequencies": valid,
        "unstable_samples": r.unstable,
        "correlations": r.correlations,
        "elapsed_s": r.elapsed_s,
        "adaptive": r.adaptive.as_ref().map(|a| serde_json::json!({
            "batch": a.batch,
            "settled_last_hz": a.settled_last.map(|s| s.0),
            "settled_last_samples": a.settled_last.map(|s| s.1),
            "unsettled_hz": a.unsettled_hz,
        })),
        "provenance": Provenance::of(study, None),
    })
}

/// Write the tables, the summary and the figures into `dir`.
pub fn write(dir: &Path, study: &Study, r: &UncertaintyResult) -> Result<()> {
    let provenance = Provenance::of(study, None).for_tables();
    table(r)
        .with_metadata(PARQUET_KEY, provenance.clone())
        .write_parquet(&dir.join("uncertainty.parquet"))?;
    budget_table(r)
        .with_metadata(PARQUET_KEY, provenance)
        .write_parquet(&dir.join("budget.parquet"))?;
    super::files::write_json(&dir.join("summary.json"), &summary(study, r))?;
    plots::draw(&dir.join("uncertainty.png"), &bands_figure(r))?;
    plots::draw(&dir.join("plane.png"), &plane_figure(r))?;
    Ok(())
}

fn log_x(r: &UncertaintyResult) -> bool {
    let f = &r.frequencies;
    f.len() > 1 && f[f.len() - 1].freq_hz / f[0].freq_hz > 20.0
}

/// Magnitude and phase errors against frequency, with both methods' intervals.
pub fn bands_figure(r: &UncertaintyResult) -> Figure {
    let p = crate::units::plain(r.probability);
    let f = &r.frequencies;
    let panel =
        |caption: String,
         y_label: &str,
         scale: f64,
         mc: &dyn Fn(&crate::analysis::uncertainty::FrequencyResult) -> (f64, f64, f64),
         gum: &dyn Fn(&crate::analysis::uncertainty::FrequencyResult) -> (f64, f64)| {
            let at = |g: &dyn Fn(&crate::analysis::uncertainty::FrequencyResult) -> f64| {
                f.iter()
                    .map(|x| (x.freq_hz, scale * g(x)))
                    .collect::<Vec<_>>()
            };
            Panel {
                caption,
                x_label: "frequency, Hz".into(),
                y_label: y_label.into(),
                log_x: log_x(r),
                series: vec![
                    Series::line("Monte Carlo mean", at(&|x| mc(x).0)).styled(Style {
                        colour: 0,
                        dash: Dash::Solid,
                        width: 2,
                    }),
                    Series::line("GUM y − k·u", at(&|x| gum(x).0)).styled(Style {
                        colour: 1,
                        dash: Dash::Dashed,
                        width: 2,
                    }),
                    Series::line("GUM y + k·u", at(&|x| gum(x).1)).styled(Style {
                        colour: 1,
                        dash: Dash::Dashed,
                        width: 2,
                    }),
                ],
                bands: vec![Band {
                    label: format!("Monte Carlo {p} interval (probabilistically symmetric)"),
                    lower: at(&|x| mc(x).1),
                    upper: at(&|x| mc(x).2),
                    colour: 0,
                }],
                ..Default::default()
            }
        };
    Figure {
        title: format!(
            "Uncertainty of the measured dynamic error, coverage probability {p}, {} samples",
            r.samples
        ),
        panels: vec![
            panel(
                "relative magnitude error (|Ŵ| − |W|)/|W|".into(),
                "magnitude error, %",
                100.0,
                &|x| {
                    (
                        x.magnitude.mean,
                        x.magnitude.symmetric.0,
                        x.magnitude.symmetric.1,
                    )
                },
                &|x| x.gum_magnitude,
            ),
            panel(
                "phase error arg(Ŵ/W)".into(),
                "phase error, °",
                1.0,
                &|x| (x.phase.mean, x.phase.symmetric.0, x.phase.symmetric.1),
                &|x| x.gum_phase,
            ),
        ],
    }
}

/// The points of the ellipse {z: (z − c)ᵀ S⁻¹ (z − c) = k²}.
pub fn ellipse(centre: crate::model::C64, s: [f64; 3], k: f64) -> Vec<(f64, f64)> {
    // S = L Lᵀ (Cholesky, regularized as the region's distance is): z = c + k L (cos t, sin t).
    let trace = (s[0] + s[2]).max(0.0);
    let eps = 1e-12 * trace;
    let l11 = (s[0] + eps).max(0.0).sqrt();
    let l21 = if l11 > 0.0 { s[1] / l11 } else { 0.0 };
    let l22 = (s[2] + eps - l21 * l21).max(0.0).sqrt();
    (0..=128)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 128.0;
            let (a, b) = (t.cos(), t.sin());
            (centre.re + k * l11 * a, centre.im + k * (l21 * a + l22 * b))
        })
        .collect()
}

/// The complex plane at each plane frequency.
pub fn plane_figure(r: &UncertaintyResult) -> Figure {
    let p = crate::units::plain(r.probability);
    let panels = r
        .planes
        .iter()
        .map(|plane: &Plane| {
            let f = &r.frequencies[plane.freq_index];
            Panel {
                caption: format!("e at {} Hz", crate::units::plain(f.freq_hz)),
                x_label: "Re e (per unit input rate)".into(),
                y_label: "Im e".into(),
                series: vec![
                    Series::line(
                        format!("the first {} samples", plane.cloud.len()),
                        plane.cloud.iter().map(|z| (z.re, z.im)).collect(),
                    )
                    .styled(Style {
                        colour: 6,
                        dash: Dash::Points,
                        width: 1,
                    }),
                    Series::line(
                        format!("Monte Carlo {p} region, k = {:.3}", plane.region_k),
                        ellipse(plane.centre, plane.shape, plane.region_k),
                    )
                    .styled(Style {
                        colour: 0,
                        dash: Dash::Solid,
                        width: 2,
                    }),
                    Series::line(
                        format!("GUM ellipse, k = {:.3}", plane.gum_k),
                        ellipse(plane.gum_centre, plane.gum_cov, plane.gum_k),
                    )
                    .styled(Style {
                        colour: 1,
                        dash: Dash::Dashed,
                        width: 2,
                    }),
                ],
                notes: vec![if f.gum_valid() {
                    "the GUM framework is validated here".into()
                } else {
                    "the GUM framework is not validated here".into()
                }],
                ..Default::default()
            }
        })
        .collect();
    Figure {
        title: format!("The complex error and its coverage regions, p = {p}"),
        panels,
    }
}
