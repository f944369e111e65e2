//! The files of a Monte Carlo study: frequency_stats.parquet, samples.parquet,
//! summary.json.

use super::table::{Column, Table};
use crate::analysis::monte_carlo::{McResult, Summary};
use crate::analysis::noise_share::NoiseShare;
use crate::analysis::provenance::PARQUET_KEY;
use crate::analysis::samples::SampleBatch;
use crate::engine::plan::Plan;
use crate::error::Result;
use crate::model::metrics::Metric;
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
use std::path::Path;

pub const TABLES: [&str; 3] = ["frequency_stats.parquet", "samples.parquet", "summary.json"];

/// The files of a Monte Carlo run: TABLES and the figures (`noisy`: with the
/// noise's share).
pub fn files(noisy: bool) -> Vec<&'static str> {
    TABLES
        .into_iter()
        .chain(super::mc_figures::files(noisy))
        .collect()
}

/// The quantiles every table reports.
pub const QUANTILES: [(&str, f64); 5] = [
    ("p50", 0.5),
    ("p90", 0.9),
    ("p95", 0.95),
    ("p99", 0.99),
    ("p99_73", 0.9973),
];

/// One row per (spec, frequency), spec by spec in the study's order: the
/// metric's statistics at that frequency, in the spec's unit (`metric_unit`).
/// With noise, `noise_share`: the noise's share of e's variance at the
/// row's frequency (null for a drift spec, which the noise does not enter).
pub fn frequency_stats(plan: &Plan, acc: &Accumulators, noise: Option<&NoiseShare>) -> Table {
    let rows: Vec<(usize, usize, &MetricAccumulator)> = acc
        .specs
        .iter()
        .enumerate()
        .flat_map(|(s, a)| {
            a.frequencies
                .iter()
                .enumerate()
                .map(move |(k, m)| (s, k, m))
        })
        .collect();
    let per = |f: &dyn Fn(&MetricAccumulator) -> f64| {
        Column::F64(rows.iter().map(|(_, _, a)| f(a)).collect())
    };
    // Null where nothing was measured (every sample of a lot unstable).
    let measured = |f: &dyn Fn(&MetricAccumulator) -> f64| {
        Column::F64Opt(
            rows.iter()
                .map(|(_, _, a)| (a.n > 0).then(|| f(a)))
                .collect(),
        )
    };
    let units: Vec<&str> = plan.specs.iter().map(|s| s.metric.unit()).collect();
    // A column's unit where every spec shares it; else per row in metric_unit.
    let unit = if units.iter().all(|u| *u == units[0]) {
        units[0]
    } else {
        super::table::PER_ROW_UNIT
    };
    let mut t = Table::new();
    t.push(
        "spec",
        "",
        Column::Str(
            rows.iter()
                .map(|(s, _, _)| plan.specs[*s].name.clone())
                .collect(),
        ),
    )
    .push(
        "metric",
        "",
        Column::Str(
            rows.iter()
                .map(|(s, _, _)| plan.specs[*s].metric.name().to_string())
                .collect(),
        ),
    )
    .push(
        "metric_unit",
        "",
        Column::Str(rows.iter().map(|(s, _, _)| units[*s].to_string()).collect()),
    )
    .push(
        "freq_hz",
        "Hz",
        Column::F64(rows.iter().map(|(_, k, _)| plan.freqs[*k]).collect()),
    )
    .push(
        "in_band",
        "",
        Column::Bool(
            rows.iter()
                .map(|(s, k, _)| plan.specs[*s].in_band[*k])
                .collect(),
        ),
    )
    .push(
        "w_y0_abs",
        "1",
        Column::F64(rows.iter().map(|(_, k, _)| plan.w_y0[*k].norm()).collect()),
    )
    .push("mean", unit, measured(&|a| a.mean()))
    .push("std", unit, measured(&|a| a.std()));
    let known = |q: f64| Column::F64Opt(rows.iter().map(|(_, _, a)| a.quantile_known(q)).collect());
    for (name, q) in QUANTILES {
        t.push(name, unit, known(q));
    }
    t.push("max", unit, measured(&|a| a.max()))
        .push("yield", "1", per(&|a| a.yield_interval().0))
        .push("yield_lo", "1", per(&|a| a.yield_interval().1))
        .push("yield_hi", "1", per(&|a| a.yield_interval().2));
    if let Some(n) = noise {
        t.push(
            "noise_share",
            "1",
            Column::F64Opt(
                rows.iter()
                    .map(|(s, k, _)| (plan.specs[*s].metric != Metric::Drift).then(|| n.share[*k]))
                    .collect(),
            ),
        );
    }
    t
}

/// One batch of samples as rows: the sample index, each factor's value in its SI
/// unit, whether the sample meets every spec (`pass`), and each spec's
/// band-worst metric (`band_worst`; with several specs `band_worst_<spec>` and
/// `pass_<spec>` for each).
pub fn samples_table(plan: &Plan, batch: &SampleBatch) -> Table {
    let mut t = Table::new();
    let rows = batch.start..batch.start + batch.len() as u64;
    t.push("sample", "", Column::U64(rows.collect()));
    for (factor, column) in &batch.values {
        t.push(
            factor.key(),
            factor.kind().si_unit(),
            Column::F64(column.clone()),
        );
    }
    let stable = |i: usize| batch.stable.as_ref().is_none_or(|st| st[i]);
    let passes = |s: usize| -> Vec<bool> {
        let threshold = plan.specs[s].max_error;
        batch.band_worst[s]
            .iter()
            .enumerate()
            .map(|(i, &w)| stable(i) && w <= threshold)
            .collect()
    };
    let joint: Vec<bool> = (0..batch.len())
        .map(|i| {
            stable(i)
                && plan
                    .specs
                    .iter()
                    .zip(&batch.band_worst)
                    .all(|(s, w)| w[i] <= s.max_error)
        })
        .collect();
    // An unstable sample of a lot has no band-worst metric: null.
    let worst = |s: usize| match &batch.stable {
        None => Column::F64(batch.band_worst[s].clone()),
        Some(st) => Column::F64Opt(
            batch.band_worst[s]
                .iter()
                .zip(st)
                .map(|(&w, &ok)| ok.then_some(w))
                .collect(),
        ),
    };
    if let Some(phi) = &batch.phi_hat {
        t.push("phi_hat", "rad", Column::F64(phi.clone()));
    }
    if let Some(st) = &batch.stable {
        t.push("stable", "", Column::Bool(st.clone()));
    }
    t.push("pass", "", Column::Bool(joint));
    if plan.specs.len() == 1 {
        t.push("band_worst", plan.specs[0].metric.unit(), worst(0));
    } else {
        for (s, spec) in plan.specs.iter().enumerate() {
            t.push(&format!("pass_{}", spec.name), "", Column::Bool(passes(s)));
            t.push(
                &format!("band_worst_{}", spec.name),
                spec.metric.unit(),
                worst(s),
            );
        }
    }
    t
}

/// Write `samples.parquet`, batch by batch.
pub fn write_samples(
    path: &Path,
    plan: &Plan,
    mut batches: impl Iterator<Item = Result<SampleBatch>>,
    provenance: &str,
) -> Result<()> {
    let first = batches
        .next()
        .expect("there is always a first batch, empty when no sample is kept")?;
    Table::write_parquet_batches(
        path,
        samples_table(plan, &first).with_metadata(PARQUET_KEY, provenance.to_string()),
        batches.map(|b| b.map(|b| samples_table(plan, &b))),
    )
}

/// Write `summary.json`.
pub fn write_summary(path: &Path, summary: &Summary) -> Result<()> {
    super::files::write_json(path, summary)
}

/// Write the three files of a Monte Carlo run into `dir`; `kept` are the samples
/// `samples.parquet` keeps, computed as they are written.
pub fn write(
    dir: &Path,
    r: &McResult,
    summary: &Summary,
    kept: impl Iterator<Item = Result<SampleBatch>>,
) -> Result<()> {
    let provenance = summary.provenance.for_tables();
    frequency_stats(&r.plan, &r.acc, r.noise_share.as_ref())
        .with_metadata(PARQUET_KEY, provenance.clone())
        .write_parquet(&dir.join(TABLES[0]))?;
    write_samples(&dir.join(TABLES[1]), &r.plan, kept, &provenance)?;
    write_summary(&dir.join(TABLES[2]), summary)?;
    write_figures(dir, r, summary.probability, &summary.study)
}

/// The figures of a run (`mc_figures`), into `dir`.
pub fn write_figures(dir: &Path, r: &McResult, probability: f64, study: &str) -> Result<()> {
    let figures = super::mc_figures::figures(&r.plan, &r.acc, probability, study);
    for (name, figure) in super::mc_figures::FILES.iter().zip(&figures) {
        super::plots::draw(&dir.join(name), figure)?;
    }
    if let Some(share) = &r.noise_share {
        let figure = super::mc_figures::noise_share(&r.plan, share, study);
        super::plots::draw(&dir.join(super::mc_figures::NOISE_SHARE), &figure)?;
    }
    Ok(())
}
