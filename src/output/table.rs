//! A small columnar table and its parquet (polars) and CSV writers.

use super::files::write_atomically;
use crate::error::{Error, Result};
use polars::prelude::{Column as PlColumn, DataFrame, KeyValueMetadata, ParquetWriter};
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    F64(Vec<f64>),
    /// A float column with documented nulls (a value that does not exist).
    F64Opt(Vec<Option<f64>>),
    U64(Vec<u64>),
    Bool(Vec<bool>),
    Str(Vec<String>),
}

impl Column {
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::F64Opt(v) => v.len(),
            Column::U64(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn cell(&self, i: usize) -> String {
        match self {
            Column::F64(v) => csv_number(v[i]),
            Column::F64Opt(v) => v[i].map_or(String::new(), csv_number),
            Column::U64(v) => v[i].to_string(),
            Column::Bool(v) => v[i].to_string(),
            Column::Str(v) => csv_quote(&v[i]),
        }
    }
}

/// Every digit a program needs to read the value back (the shortest
/// round-trip form), written as a person writes it: 0.1 and 0, not 1e-1 and
/// 0e0; an exponent only for very small or large magnitudes.
fn csv_number(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Named columns of equal length, each with its unit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, String, Column)>,
    /// Key-value metadata beyond the units (the provenance), written as given.
    pub metadata: Vec<(String, String)>,
}

impl Table {
    pub fn new() -> Self {
        Table::default()
    }

    /// Add a column; `unit` is recorded in the file's metadata ("" for none).
    pub fn push(&mut self, name: &str, unit: &str, column: Column) -> &mut Self {
        self.columns
            .push((name.to_string(), unit.to_string(), column));
        self
    }

    /// Add a key-value pair to the parquet file's metadata.
    pub fn with_metadata(mut self, key: &str, value: String) -> Self {
        self.metadata.push((key.to_string(), value));
        self
    }

    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.2.len())
    }

    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.0 == name).map(|c| &c.2)
    }

    fn check(&self, path: &Path) -> Result<()> {
        let n = self.rows();
        if let Some(c) = self.columns.iter().find(|c| c.2.len() != n) {
            return Err(Error::output(
                path,
                format!("column {} has {} rows, expected {n}", c.0, c.2.len()),
            ));
        }
        Ok(())
    }

    fn frame(&self, path: &Path) -> Result<DataFrame> {
        self.check(path)?;
        let columns: Vec<PlColumn> = self
            .columns
            .iter()
            .map(|(name, _, c)| match c {
                Column::F64(v) => PlColumn::new(name.as_str().into(), v.as_slice()),
                Column::F64Opt(v) => PlColumn::new(name.as_str().into(), v.as_slice()),
                Column::U64(v) => PlColumn::new(name.as_str().into(), v.as_slice()),
                Column::Bool(v) => PlColumn::new(name.as_str().into(), v.as_slice()),
                Column::Str(v) => PlColumn::new(name.as_str().into(), v.as_slice()),
            })
            .collect();
        DataFrame::new(self.rows(), columns).map_err(|e| Error::output(path, e))
    }

    /// The units, as the file's key-value metadata (JSON).
    fn metadata(&self) -> KeyValueMetadata {
        let units: serde_json::Map<String, serde_json::Value> = self
            .columns
            .iter()
            .map(|(n, u, _)| (n.clone(), serde_json::Value::String(u.clone())))
            .collect();
        let mut pairs = vec![(
            "gyrotol.units".to_string(),
            serde_json::Value::Object(units).to_string(),
        )];
        pairs.extend(self.metadata.iter().cloned());
        KeyValueMetadata::from_static(pairs)
    }

    /// Write as parquet; the units go into the key-value metadata as JSON.
    pub fn write_parquet(&self, path: &Path) -> Result<()> {
        let mut frame = self.frame(path)?;
        let metadata = self.metadata();
        write_atomically(path, |file| {
            ParquetWriter::new(file)
                .with_key_value_metadata(Some(metadata))
                .finish(&mut frame)
                .map(|_| ())
                .map_err(std::io::Error::other)
        })
    }

    /// Write tables of the same columns as one parquet file, one row group each,
    /// holding one table in memory at a time. `first` gives the columns and units.
    pub fn write_parquet_batches(
        path: &Path,
        first: Table,
        rest: impl Iterator<Item = Result<Table>>,
    ) -> Result<()> {
        let metadata = first.metadata();
        let first_frame = first.frame(path)?;
        // The iterator's own errors are kept apart from the writer's I/O errors.
        let mut failed: Option<Error> = None;
        let written = write_atomically(path, |file| {
            let mut writer = ParquetWriter::new(file)
                .with_key_value_metadata(Some(metadata))
                .batched(first_frame.schema())
                .map_err(std::io::Error::other)?;
            writer
                .write_batch(&first_frame)
                .map_err(std::io::Error::other)?;
            for table in rest {
                let frame = match table.and_then(|t| t.frame(path)) {
                    Ok(frame) => frame,
                    Err(e) => {
                        failed = Some(e);
                        return Err(std::io::Error::other("a batch could not be computed"));
                    }
                };
                writer.write_batch(&frame).map_err(std::io::Error::other)?;
            }
            writer.finish().map(|_| ()).map_err(std::io::Error::other)
        });
        match failed {
            Some(e) => Err(e),
            None => written,
        }
    }

    pub fn write_csv(&self, path: &Path) -> Result<()> {
        self.check(path)?;
        write_atomically(path, |file| {
            let mut w = std::io::BufWriter::new(file);
            let header: Vec<String> = self.columns.iter().map(|c| csv_quote(&c.0)).collect();
            writeln!(w, "{}", header.join(","))?;
            for i in 0..self.rows() {
                let row: Vec<String> = self.columns.iter().map(|c| c.2.cell(i)).collect();
                writeln!(w, "{}", row.join(","))?;
            }
            w.flush()
        })
    }

    /// By extension: `.parquet` or `.csv`.
    pub fn write(&self, path: &Path) -> Result<()> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("parquet") => self.write_parquet(path),
            Some("csv") => self.write_csv(path),
            _ => Err(Error::invalid(
                "command line",
                "--out",
                path.display().to_string(),
                "the output file must end in .parquet or .csv",
            )),
        }
    }
}
