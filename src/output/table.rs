//! A small columnar table and its parquet (polars) and CSV writers.

use super::files::write_atomically;
use crate::error::{Error, Result};
use polars::prelude::{
    Column as PlColumn, CompatLevel, DataFrame, KeyValueMetadata, ParquetWriter, SchemaExt,
};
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

/// The unit of a column whose rows are in different units: the row's
/// `metric_unit` column gives each (several specs of different metrics).
pub const PER_ROW_UNIT: &str = "metric_unit";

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

    /// The units as JSON and the provenance, as the file's key-value
    /// metadata, and again in the Arrow schema of `frame` (`arrow_schema_entry`).
    fn metadata(&self, frame: &DataFrame) -> KeyValueMetadata {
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
        let schema = self.arrow_schema_entry(frame, &pairs);
        pairs.push(schema);
        KeyValueMetadata::from_static(pairs)
    }

    /// Write as parquet; the units go into the key-value metadata as JSON.
    pub fn write_parquet(&self, path: &Path) -> Result<()> {
        let mut frame = self.frame(path)?;
        let metadata = self.metadata(&frame);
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
        let first_frame = first.frame(path)?;
        let metadata = first.metadata(&first_frame);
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

    /// The "ARROW:schema" entry of a parquet file's metadata, which Arrow readers
    /// take the columns' types and the schema's metadata from. Strings are
    /// `large_string`: polars would write `string_view` (Arrow 15), which older
    /// readers refuse (pyarrow 14 fails on the whole file, "Unrecognized type:
    /// 24"); the pages are the same UTF-8 byte arrays either way. The schema
    /// carries `pairs` and each column's `unit` (but `PER_ROW_UNIT`), so that pyarrow's
    /// `schema.metadata` shows them (polars' entry has none). An entry of our own
    /// keeps polars from adding its.
    fn arrow_schema_entry(
        &self,
        frame: &DataFrame,
        pairs: &[(String, String)],
    ) -> (String, String) {
        use base64::Engine as _;
        use polars_arrow::datatypes::Metadata;
        let mut schema = frame.schema().to_arrow(CompatLevel::oldest());
        for (field, (_, unit, _)) in schema.iter_values_mut().zip(&self.columns) {
            // A per-row unit is no unit of the field's own.
            if !unit.is_empty() && unit != PER_ROW_UNIT {
                let unit = Metadata::from([("unit".into(), unit.as_str().into())]);
                field.metadata = Some(std::sync::Arc::new(unit));
            }
        }
        let custom: Metadata = pairs
            .iter()
            .map(|(k, v)| (k.as_str().into(), v.as_str().into()))
            .collect();
        let fields = polars_arrow::io::ipc::write::default_ipc_fields(schema.iter_values());
        let message =
            polars_arrow::io::ipc::write::schema_to_bytes(&schema, &fields, Some(&custom));
        // The legacy IPC framing Arrow expects here: a continuation marker, the length.
        let length = u32::try_from(message.len()).expect("a schema message under 4 GiB");
        let mut bytes = Vec::with_capacity(message.len() + 8);
        bytes.extend_from_slice(&[0xff; 4]);
        bytes.extend_from_slice(&length.to_le_bytes());
        bytes.extend_from_slice(&message);
        let value = base64::engine::general_purpose::STANDARD.encode(bytes);
        ("ARROW:schema".to_string(), value)
    }

    pub fn write_csv(&self, path: &Path) -> Result<()> {
        self.write_csv_commented(path, &[])
    }

    /// As `write_csv`, with `# LINE` comment lines before the column names.
    pub fn write_csv_commented(&self, path: &Path, comments: &[String]) -> Result<()> {
        self.check(path)?;
        write_atomically(path, |file| {
            let mut w = std::io::BufWriter::new(file);
            for c in comments {
                writeln!(w, "# {c}")?;
            }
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
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("parquet") => self.write_parquet(path),
            Some("csv") => self.write_csv(path),
            _ => Err(Error::OutputPath {
                path: path.to_path_buf(),
                reason: "the output file must end in .parquet or .csv".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use polars::prelude::{ArrowDataType, ParquetReader, SerReader};

    /// The Arrow schema in a file's footer, decoded as an Arrow reader
    /// (pyarrow) decodes it: base64, a legacy IPC prefix of 8 bytes, then the
    /// schema message. polars' own reader would turn strings into views.
    fn footer_types(path: &Path) -> Vec<(String, ArrowDataType)> {
        use base64::Engine as _;
        let mut file = std::fs::File::open(path).expect("the file just written");
        let metadata = polars_parquet::read::read_metadata(&mut file).expect("a parquet footer");
        let entry = metadata
            .key_value_metadata()
            .as_ref()
            .and_then(|kv| kv.iter().find(|kv| kv.key == "ARROW:schema"))
            .and_then(|kv| kv.value.clone())
            .expect("an ARROW:schema entry");
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(entry)
            .expect("base64");
        assert_eq!(bytes[..4], [0xff; 4], "the IPC continuation marker");
        let (schema, _, custom) =
            polars_arrow::io::ipc::read::deserialize_schema(&bytes[8..]).expect("an IPC schema");
        let custom = custom.expect("the schema's metadata");
        let units: serde_json::Value =
            serde_json::from_str(&custom["gyrotol.units"]).expect("the units as JSON");
        assert_eq!(units["freq_hz"], "Hz");
        assert_eq!(custom["gyrotol.provenance"], "{}");
        schema
            .iter_values()
            .map(|f| {
                let unit = f.metadata.as_ref().and_then(|m| m.get("unit"));
                assert_eq!(
                    unit.map(|u| u.as_str()),
                    units[f.name.as_str()]
                        .as_str()
                        .filter(|u| !u.is_empty() && *u != PER_ROW_UNIT)
                );
                (f.name.to_string(), f.dtype.clone())
            })
            .collect()
    }

    /// Strings are `large_string` in the footer's Arrow schema, not Arrow 15's
    /// `string_view` (pyarrow 14 refuses a file holding one), on both writers;
    /// the schema holds the units and the provenance (and each column its
    /// unit), the file's own entries stay, and polars reads the strings back.
    #[test]
    fn strings_are_large_utf8_in_the_footer() {
        let dir = std::env::temp_dir().join(format!("gyrotol-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary directory");
        let mut table = Table::new().with_metadata("gyrotol.provenance", "{}".into());
        table
            .push(
                "spec",
                "",
                Column::Str(vec!["complex".into(), "drift".into()]),
            )
            .push("freq_hz", "Hz", Column::F64(vec![10.0, 20.0]))
            .push("n", "", Column::U64(vec![1, 2]))
            .push("p99", PER_ROW_UNIT, Column::F64(vec![0.1, 2.0]));
        let expected = vec![
            ("spec".to_string(), ArrowDataType::LargeUtf8),
            ("freq_hz".to_string(), ArrowDataType::Float64),
            ("n".to_string(), ArrowDataType::UInt64),
            ("p99".to_string(), ArrowDataType::Float64),
        ];
        let one = dir.join("one.parquet");
        table.write_parquet(&one).expect("written");
        assert_eq!(footer_types(&one), expected);
        let batches = dir.join("batches.parquet");
        Table::write_parquet_batches(&batches, table.clone(), std::iter::once(Ok(table.clone())))
            .expect("written");
        assert_eq!(footer_types(&batches), expected);
        for path in [&one, &batches] {
            let mut file = std::fs::File::open(path).expect("the file just written");
            let metadata = polars_parquet::read::read_metadata(&mut file).expect("a footer");
            let keys: Vec<String> = metadata
                .key_value_metadata()
                .as_ref()
                .expect("key-value metadata")
                .iter()
                .map(|kv| kv.key.clone())
                .collect();
            assert!(keys.contains(&"gyrotol.units".to_string()), "{keys:?}");
            assert_eq!(keys.iter().filter(|k| *k == "ARROW:schema").count(), 1);
            let frame = ParquetReader::new(std::fs::File::open(path).expect("file"))
                .finish()
                .expect("polars reads it back");
            let spec = frame.column("spec").expect("spec").str().expect("strings");
            assert_eq!(spec.get(1), Some("drift"));
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
