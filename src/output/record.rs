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
    let mut t = table(record);
    if path.extension().and_then(|e| e.to_str()) == Some("csv") {
        // In HEADER_KEYS' order: the format first.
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
