//! The files of a Monte Carlo study: frequency_stats.parquet, samples.parquet,
//! summary.json.

use super::files::write_atomically;
use super::table::{Column, Table};
use crate::analysis::monte_carlo::{AutoOutcome, McResult};
use crate::analysis::samples::{self, SampleBatch};
use crate::engine::plan::Plan;
use crate::engine::BackendInfo;
use crate::error::Result;
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
use crate::study::{DesignName, Study};
use serde::Serialize;
use std::path::Path;

pub const FILES: [&str; 3] = ["frequency_stats.parquet", "samples.parquet", "summary.json"];

/// The quantiles every table reports.
pub const QUANTILES: [(&str, f64); 5] = [
    ("p50", 0.5),
    ("p90", 0.9),
    ("p95", 0.95),
    ("p99", 0.99),
    ("p99_73", 0.9973),
];

pub fn frequency_stats(plan: &Plan, acc: &Accumulators) -> Table {
    let per = |f: &dyn Fn(&MetricAccumulator) -> f64| {
        Column::F64(acc.frequencies.iter().map(f).collect())
    };
    let unit = plan.metric.unit();
    let mut t = Table::new();
    t.push("freq_hz", "Hz", Column::F64(plan.freqs.clone()))
        .push(
            "w_y0_abs",
            "1",
            Column::F64(plan.w_y0.iter().map(|w| w.norm()).collect()),
        )
        .push("mean", unit, per(&|a| a.mean()))
        .push("std", unit, per(&|a| a.std()));
    for (name, q) in QUANTILES.iter().take(4) {
        t.push(name, unit, per(&|a| a.quantile(*q)));
    }
    t.push("p99_73", unit, per(&|a| a.quantile(0.9973)))
        .push("max", unit, per(&|a| a.max()))
        .push("yield", "1", per(&|a| a.yield_interval().0))
        .push("yield_lo", "1", per(&|a| a.yield_interval().1))
        .push("yield_hi", "1", per(&|a| a.yield_interval().2));
    t
}

/// One batch of samples as rows: the sample index, each factor's value in its SI
/// unit, whether the band-worst metric meets max_error, and that metric.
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
    let threshold = plan.max_error;
    t.push(
        "pass",
        "",
        Column::Bool(batch.band_worst.iter().map(|&w| w <= threshold).collect()),
    );
    t.push(
        "band_worst",
        plan.metric.unit(),
        Column::F64(batch.band_worst.clone()),
    );
    t
}

/// Write `samples.parquet`: the first `count` samples, batch by batch.
pub fn write_samples(path: &Path, plan: &Plan, count: u64) -> Result<()> {
    let mut batches = samples::batches(plan, count)?;
    let first = batches
        .next()
        .expect("there is always a first batch, empty when no sample is kept")?;
    Table::write_parquet_batches(
        path,
        samples_table(plan, &first),
        batches.map(|b| b.map(|b| samples_table(plan, &b))),
    )
}

#[derive(Debug, Clone, Serialize)]
pub struct BandWorst {
    pub p50: f64,
    pub p95: f64,
    pub p99: f64,
    pub p99_73: f64,
    pub max: f64,
    #[serde(rename = "yield")]
    pub yield_: f64,
    pub yield_lo: f64,
    pub yield_hi: f64,
}

impl BandWorst {
    pub fn of(a: &MetricAccumulator) -> Self {
        let (y, lo, hi) = a.yield_interval();
        BandWorst {
            p50: a.quantile(0.5),
            p95: a.quantile(0.95),
            p99: a.quantile(0.99),
            p99_73: a.quantile(0.9973),
            max: a.max(),
            yield_: y,
            yield_lo: lo,
            yield_hi: hi,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub study: String,
    pub samples: u64,
    pub frequencies: usize,
    pub backend: String,
    pub adapter: BackendInfo,
    pub seed: u64,
    pub design: DesignName,
    pub elapsed_s: f64,
    pub evals_per_s: f64,
    pub metric: String,
    pub metric_unit: String,
    pub band_hz: [f64; 2],
    pub max_error: f64,
    pub probability: f64,
    pub band_worst: BandWorst,
    /// The spec is met: the headline yield's 95 % lower bound reaches the probability.
    pub pass: bool,
    /// With `samples = "auto"`: the target half-width, the one achieved, whether
    /// it was reached, and the samples drawn against `max_samples`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auto: Option<AutoOutcome>,
    pub gyrotol_version: String,
}

impl Summary {
    pub fn of(study: &Study, r: &McResult) -> Self {
        let band_worst = BandWorst::of(&r.acc.band_worst);
        Summary {
            study: study.name.clone(),
            samples: r.samples,
            frequencies: r.plan.freqs.len(),
            backend: r.backend.kind.clone(),
            adapter: r.backend.clone(),
            seed: r.seed,
            design: r.design,
            elapsed_s: r.elapsed_s,
            evals_per_s: r.evals_per_s(),
            metric: r.plan.metric.name().into(),
            metric_unit: r.plan.metric.unit().into(),
            band_hz: [r.plan.band_hz.0, r.plan.band_hz.1],
            max_error: r.plan.max_error,
            probability: study.spec.probability,
            pass: band_worst.yield_lo >= study.spec.probability,
            band_worst,
            auto: r.auto,
            gyrotol_version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(|e| crate::Error::output(path, e))?;
        write_atomically(path, |f| std::io::Write::write_all(f, text.as_bytes()))
    }
}

/// Write the three files of a Monte Carlo run into `dir`.
pub fn write(dir: &Path, study: &Study, r: &McResult) -> Result<Summary> {
    frequency_stats(&r.plan, &r.acc).write_parquet(&dir.join(FILES[0]))?;
    write_samples(
        &dir.join(FILES[1]),
        &r.plan,
        study.outputs.samples.min(r.samples),
    )?;
    let summary = Summary::of(study, r);
    summary.write(&dir.join(FILES[2]))?;
    Ok(summary)
}
