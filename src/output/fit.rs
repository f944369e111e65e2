//! The files of a fit (docs/record.md, "Fitting the unit"): fit.json for
//! programs, fit_residuals.parquet per frequency, fit.png for people, and
//! fitted.toml (src/output/fitted_study.rs).

use super::plots::{Figure, Level, Panel, Series, Style};
use super::table::{Column, Table};
use crate::analysis::fit::{Fit, FitRow};
use std::collections::BTreeMap;

pub const JSON: &str = "fit.json";
pub const RESIDUALS: &str = "fit_residuals.parquet";
pub const FIGURE: &str = "fit.png";

/// Every file a fit writes.
pub const FILES: [&str; 4] = [JSON, RESIDUALS, FIGURE, super::fitted_study::FILE];

#[derive(serde::Serialize)]
struct Parameter {
    value: f64,
    u: f64,
    unit: &'static str,
    /// The study key it sets.
    study_key: String,
    /// The study's nominal value, where the fit started.
    start: f64,
}

#[derive(serde::Serialize)]
struct Correlation {
    names: Vec<&'static str>,
    matrix: Vec<Vec<f64>>,
}

#[derive(serde::Serialize)]
struct Held {
    value: f64,
    unit: &'static str,
}

#[derive(serde::Serialize)]
struct FitJson {
    record: String,
    record_sha256: String,
    study: String,
    study_sha256: String,
    method: &'static str,
    parameters: BTreeMap<&'static str, Parameter>,
    correlation: Correlation,
    chi2: f64,
    dof: usize,
    chi2_per_dof: f64,
    weights: crate::analysis::fit::Weights,
    /// What (JᵀJ)⁻¹ was multiplied by, and the rule.
    covariance_scale: f64,
    covariance_scaling: &'static str,
    condition_number: f64,
    iterations: usize,
    frequencies: usize,
    /// The study's random factors not fitted, at the values the fit held them.
    held: BTreeMap<&'static str, Held>,
    warnings: Vec<String>,
}

const METHOD: &str = "weighted complex least squares on both outputs (Levenberg–Marquardt), \
     residuals along and across each measured ratio; u from (JᵀJ)⁻¹ at the optimum";

/// fit.json's value.
pub fn json(
    fit: &Fit,
    record: &str,
    record_sha256: &str,
    study: &crate::study::Study,
) -> impl serde::Serialize {
    let p = fit.parameters.len();
    FitJson {
        record: record.into(),
        record_sha256: record_sha256.into(),
        study: study.source.clone(),
        study_sha256: study.sha256.clone(),
        method: METHOD,
        parameters: fit
            .parameters
            .iter()
            .map(|f| {
                (
                    f.parameter.key(),
                    Parameter {
                        value: f.value,
                        u: f.u,
                        unit: f.parameter.unit(),
                        study_key: f.parameter.study_key(),
                        start: f.start,
                    },
                )
            })
            .collect(),
        correlation: Correlation {
            names: fit.parameters.iter().map(|f| f.parameter.key()).collect(),
            matrix: (0..p)
                .map(|a| fit.correlation[a * p..(a + 1) * p].to_vec())
                .collect(),
        },
        chi2: fit.chi2,
        dof: fit.dof,
        chi2_per_dof: fit.chi2_per_dof(),
        weights: fit.weights,
        covariance_scale: fit.covariance_scale,
        covariance_scaling: match fit.weights {
            crate::analysis::fit::Weights::Unit => "chi2/dof (no weights stated)",
            _ => "max(1, chi2/dof)",
        },
        condition_number: fit.condition_number,
        iterations: fit.iterations,
        frequencies: fit.rows.len(),
        held: fit
            .held
            .iter()
            .map(|&(k, value, unit)| (k, Held { value, unit }))
            .collect(),
        warnings: fit.warnings.clone(),
    }
}

/// fit_residuals.parquet: per frequency, both outputs measured and fitted,
/// the σ of each residual part and the weighted residuals.
pub fn residuals(fit: &Fit) -> Table {
    let rows = &fit.rows;
    let col = |g: &dyn Fn(&FitRow) -> f64| Column::F64(rows.iter().map(g).collect());
    let mut t = Table::new();
    t.push("freq_hz", "Hz", col(&|r| r.freq_hz))
        .push("y_re", "1", col(&|r| r.y.re))
        .push("y_im", "1", col(&|r| r.y.im))
        .push("y_fit_re", "1", col(&|r| r.y_fit.re))
        .push("y_fit_im", "1", col(&|r| r.y_fit.im))
        .push("x_re", "1", col(&|r| r.x.re))
        .push("x_im", "1", col(&|r| r.x.im))
        .push("x_fit_re", "1", col(&|r| r.x_fit.re))
        .push("x_fit_im", "1", col(&|r| r.x_fit.im));
    let parts = ["y_along", "y_across", "x_along", "x_across"];
    for (k, part) in parts.iter().enumerate() {
        t.push(&format!("u_{part}"), "1", col(&|r| r.sigma[k]));
    }
    for (k, part) in parts.iter().enumerate() {
        t.push(&format!("r_{part}"), "1", col(&|r| r.normalized[k]));
    }
    t
}

/// Measured against fitted, in magnitude and phase, and the weighted residuals.
pub fn figure(fit: &Fit, study: &str) -> Figure {
    let rows = &fit.rows;
    let line = |label: &str, g: &dyn Fn(&FitRow) -> f64, style: usize| {
        Series::line(label, rows.iter().map(|r| (r.freq_hz, g(r))).collect())
            .styled(Style::nth(style))
    };
    // Unwrapped along frequency, so that a phase through ±180° draws no jump.
    let phase = |label: &str, z: fn(&FitRow) -> crate::model::C64, style: usize| {
        let mut last: Option<f64> = None;
        let points = rows
            .iter()
            .map(|r| {
                let mut p = z(r).arg().to_degrees();
                if let Some(l) = last {
                    p -= 360.0 * ((p - l) / 360.0).round();
                }
                last = Some(p);
                (r.freq_hz, p)
            })
            .collect();
        Series::line(label, points).styled(Style::nth(style))
    };
    let panel = |caption: &str, y_label: &str, series: Vec<Series>| Panel {
        caption: caption.into(),
        x_label: "frequency, Hz".into(),
        y_label: y_label.into(),
        series,
        log_x: true,
        ..Panel::default()
    };
    let mut residuals = panel(
        "the weighted residuals (measured − fitted over its standard uncertainty)",
        "residual / u",
        ["y along", "y across", "x along", "x across"]
            .iter()
            .enumerate()
            .map(|(k, name)| line(name, &|r| r.normalized[k], k))
            .collect(),
    );
    residuals.levels = [-2.0, 2.0]
        .iter()
        .map(|&v| Level {
            label: format!("{v:+} u"),
            value: v,
            vertical: false,
        })
        .collect();
    residuals.notes = vec![format!(
        "χ²/ν = {:.3} over {} residuals, ν = {}",
        fit.chi2_per_dof(),
        4 * rows.len(),
        fit.dof
    )];
    Figure {
        title: format!("{study}: the record against the fitted unit"),
        panels: vec![
            panel(
                "the outputs' magnitudes over the reference",
                "|output| / |reference|",
                vec![
                    line("y measured", &|r| r.y.norm(), 0),
                    line("y fitted", &|r| r.y_fit.norm(), 1),
                    line("x measured", &|r| r.x.norm(), 2),
                    line("x fitted", &|r| r.x_fit.norm(), 3),
                ],
            ),
            panel(
                "the outputs' phases relative to the reference",
                "phase, deg",
                vec![
                    phase("y measured", |r| r.y, 0),
                    phase("y fitted", |r| r.y_fit, 1),
                    phase("x measured", |r| r.x, 2),
                    phase("x fitted", |r| r.x_fit, 3),
                ],
            ),
            residuals,
        ],
    }
}
