//! A bench record's file (CSV with `# key = value` header lines, or parquet
//! with the header as metadata) and `simulate`'s truth beside it.

use super::table::{Column, Table};
use crate::analysis::simulate::Truth;
use crate::error::Result;
use crate::record::{BenchRecord, HEADER_KEYS, OPTIONAL, REQUIRED};
use std::path::{Path, PathBuf};

/// `RECORD.truth.json` beside `RECORD`.
pub fn truth_path(record: &Path) -> PathBuf {
    let mut name = record.file_name().unwrap_or_default().to_os_string();
    name.push(".truth.json");
    record.with_file_name(name)
}

/// The record as a table: the required columns, and each optional one that
/// has a value in some row.
pub fn table(record: &BenchRecord) -> Table {
    let mut t = Table::new();
    let units = ["Hz", "deg/s", "deg/s", "deg", "deg/s", "deg"];
    for (c, name) in REQUIRED.iter().enumerate() {
        let values = record
            .rows
            .iter()
            .map(|r| r.values()[c].expect("a required value"));
        t.push(name, units[c], Column::F64(values.collect()));
    }
    let optional_units = ["deg/s", "deg", "deg/s", "deg", "s"];
    for (k, name) in OPTIONAL.iter().enumerate() {
        let c = REQUIRED.len() + k;
        if record.rows.iter().any(|r| r.values()[c].is_some()) {
            let values = record.rows.iter().map(|r| r.values()[c]);
            t.push(name, optional_units[k], Column::F64Opt(values.collect()));
        }
    }
    t
}

/// Write `record` to `path` (.csv or .parquet).
pub fn write(path: &Path, record: &BenchRecord) -> Result<()> {
    write_with_header(path, table(record), record)
}

/// `t` with the record's header: `# key = value` lines before a CSV's
/// columns (in HEADER_KEYS' order, the format first), or parquet metadata.
fn write_with_header(path: &Path, mut t: Table, record: &BenchRecord) -> Result<()> {
    // `.CSV` is `.csv`, as reading takes it.
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if extension.as_deref() == Some("csv") {
        let lines: Vec<String> = HEADER_KEYS
            .iter()
            .filter_map(|k| record.header.get(*k).map(|v| format!("{k} = {v}")))
            .collect();
        return t.write_csv_commented(path, &lines);
    }
    for (k, v) in &record.header {
        t = t.with_metadata(k, v.clone());
    }
    t.write(path)
}

/// Write the truth (`truth_path(record)`) first, then the record, each
/// through a temporary name: a record never appears without its truth.
pub fn write_simulated(path: &Path, record: &BenchRecord, truth: &Truth) -> Result<()> {
    super::files::write_json(&truth_path(path), truth)?;
    write(path, record)
}

/// The time series a bench would have sampled for `record` at `sample_rate`
/// (Hz): per row, its dwell of whole periods, the reference R cos(ντ) and
/// each output |r| R cos(ντ + arg r) for its ratio r, τ from the segment's
/// start and t running on from segment to segment. None where a row has no dwell.
pub fn series_table(record: &BenchRecord, sample_rate: f64) -> Option<Table> {
    let (mut t, mut f, mut reference, mut x, mut y) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut start = 0.0;
    for row in &record.rows {
        let dwell = row.dwell_s?;
        let n = (dwell * sample_rate).round() as usize;
        let nu = std::f64::consts::TAU * row.freq_hz;
        let r = row.ref_amplitude_deg_s;
        let (yr, xr) = (row.y_ratio(), row.x_ratio());
        for k in 0..n {
            let tau = k as f64 / sample_rate;
            t.push(start + tau);
            f.push(row.freq_hz);
            reference.push(r * (nu * tau).cos());
            x.push(xr.norm() * r * (nu * tau + xr.arg()).cos());
            y.push(yr.norm() * r * (nu * tau + yr.arg()).cos());
        }
        start += n as f64 / sample_rate;
    }
    let mut table = Table::new();
    table
        .push("t_s", "s", Column::F64(t))
        .push("freq_hz", "Hz", Column::F64(f))
        .push("reference_deg_s", "deg/s", Column::F64(reference))
        .push("x_deg_s", "deg/s", Column::F64(x))
        .push("y_deg_s", "deg/s", Column::F64(y));
    Some(table)
}

/// Write `series_table` to `path` (.csv with the record's header lines, or .parquet).
pub fn write_series(path: &Path, record: &BenchRecord, sample_rate: f64) -> Result<()> {
    let t = series_table(record, sample_rate)
        .expect("simulate refuses a time series without a dwell before it draws");
    write_with_header(path, t, record)
}
