//! The fit for people: each parameter's value and uncertainty beside the
//! study's nominal, the fit's quality and its strongest correlation.

use super::table;
use crate::analysis::fit::Fit;
use crate::units::sig;

/// A parameter's value for people: angles in arcmin, the rest in SI.
fn shown(unit: &str, v: f64) -> (String, &'static str) {
    match unit {
        "rad" => (sig(v.to_degrees() * 60.0, 6), "arcmin"),
        _ => (sig(v, 6), ""),
    }
}

pub fn fit_report(fit: &Fit) -> String {
    let headers = [
        "parameter",
        "value",
        "u",
        "unit",
        "study's nominal",
        "(value − nominal)/u",
    ];
    let rows: Vec<Vec<String>> = fit
        .parameters
        .iter()
        .map(|f| {
            let (key, unit) = (f.parameter.key(), f.parameter.unit());
            let (v, shown_unit) = shown(unit, f.value);
            let (u, _) = shown(unit, f.u);
            let (start, _) = shown(unit, f.start);
            vec![
                key.to_string(),
                v,
                u,
                if shown_unit.is_empty() {
                    unit
                } else {
                    shown_unit
                }
                .to_string(),
                start,
                format!("{:+.1}", (f.value - f.start) / f.u),
            ]
        })
        .collect();
    let mut out = format!(
        "fitted {} to {} frequencies in {} (weights: {})\n",
        crate::units::count(fit.parameters.len(), "parameter", "parameters"),
        fit.rows.len(),
        crate::units::count(fit.iterations, "iteration", "iterations"),
        fit.weights.describe()
    );
    out += &table(&headers, &rows);
    out += &format!(
        "\nχ²/ν = {} (ν = {}); the uncertainties are scaled by {}; condition number {}",
        sig(fit.chi2_per_dof(), 4),
        fit.dof,
        sig(fit.covariance_scale.sqrt(), 4),
        sig(fit.condition_number, 2)
    );
    let p = fit.parameters.len();
    let strongest =
        (0..p)
            .flat_map(|a| (a + 1..p).map(move |b| (a, b)))
            .max_by(|&(a, b), &(c, d)| {
                fit.correlation[a * p + b]
                    .abs()
                    .total_cmp(&fit.correlation[c * p + d].abs())
            });
    if let Some((a, b)) = strongest {
        out += &format!(
            "\nstrongest correlation: {} and {}, r = {}",
            fit.parameters[a].parameter.key(),
            fit.parameters[b].parameter.key(),
            sig(fit.correlation[a * p + b], 3)
        );
    }
    out
}
