//! The files of a Monte Carlo study: frequency_stats.parquet, samples.parquet,
//! summary.json.

use super::table::{Column, Table};
use crate::analysis::monte_carlo::{McResult, Summary};
use crate::analysis::provenance::PARQUET_KEY;
use crate::analysis::samples::SampleBatch;
use crate::engine::plan::Plan;
use crate::error::Result;
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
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
    let known = |q: f64| {
        Column::F64Opt(
            acc.frequencies
                .iter()
                .map(|a| a.quantile_known(q))
                .collect(),
        )
    };
    for (name, q) in QUANTILES {
        t.push(name, unit, known(q));
    }
    t.push("max", unit, per(&|a| a.max()))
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
    frequency_stats(&r.plan, &r.acc)
        .with_metadata(PARQUET_KEY, provenance.clone())
        .write_parquet(&dir.join(FILES[0]))?;
    write_samples(&dir.join(FILES[1]), &r.plan, kept, &provenance)?;
    write_summary(&dir.join(FILES[2]), summary)
}
