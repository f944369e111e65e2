//! A bench record (docs/record.md): per frequency, the reference channel's
//! rate amplitude and both outputs' amplitude and phase relative to it, as the
//! bench's correlation over each dwell gives them, with optional standard
//! uncertainties and the dwell; and a header naming the bench and the sensor.
//!
//! Its columns carry their units in their names (`y_amplitude_deg_s`), so a
//! file in other units is refused by its column's name, not misread. CSV takes
//! the header as `# key = value` lines before the column names; parquet as
//! key-value metadata under the same keys.

pub mod csv;
pub mod series;

use crate::error::{Error, Result};
use crate::model::C64;
use std::collections::BTreeMap;
use std::path::Path;

/// The columns every record has, in order.
pub const REQUIRED: [&str; 6] = [
    "freq_hz",
    "ref_amplitude_deg_s",
    "y_amplitude_deg_s",
    "y_phase_deg",
    "x_amplitude_deg_s",
    "x_phase_deg",
];

/// Optional columns: the standard uncertainties of the outputs' amplitudes
/// and phases, and the dwell.
pub const OPTIONAL: [&str; 5] = [
    "u_y_amplitude_deg_s",
    "u_y_phase_deg",
    "u_x_amplitude_deg_s",
    "u_x_phase_deg",
    "dwell_s",
];

/// The header's keys: what a record says of the bench and the sensor.
pub const HEADER_KEYS: [&str; 6] = ["format", "sensor", "axis", "amplitude", "latitude", "study"];

/// The `format` a record states (and one without it is taken to be).
pub const FORMAT: &str = "gyrotol bench record 1";

/// The largest record read: 200 frequencies take about 30 KB, a time series
/// of 200 dwells of 10 s at 1 kHz about 60 MB as parquet.
pub const MAX_RECORD_BYTES: u64 = 256 << 20;

/// The largest ratio of an output to the reference read: a rate sensor's
/// output is of the order of its input (|W| ≲ 1.5 for the MG-4); one a
/// thousand times the reference is a column in other units or a spike.
pub const MAX_RATIO: f64 = 1e3;

/// The smallest output read beside zero, as a ratio to the reference: no
/// output channel resolves 1e-12 of its input; a value that small is a
/// typing error (and its phase's weight in a fit would overflow).
pub const MIN_RATIO: f64 = 1e-12;

/// What every row must be, whichever form it was read from: a frequency in
/// range, and outputs within `MAX_RATIO` of the reference (naming the
/// columns the form calls y and x).
pub(crate) fn check_row(
    at: &str,
    freq_hz: f64,
    y: C64,
    x: C64,
    (y_column, x_column): (&str, &str),
) -> Result<()> {
    if !crate::model::validity::FREQUENCY.contains(freq_hz) {
        return Err(Error::invalid(
            at,
            "freq_hz",
            freq_hz.to_string(),
            crate::model::validity::FREQUENCY.refusal(),
        ));
    }
    for (ratio, column) in [(y.norm(), y_column), (x.norm(), x_column)] {
        if ratio > 0.0 && ratio < MIN_RATIO {
            return Err(Error::invalid(
                at,
                column,
                format!("{} times the reference", crate::units::sig(ratio, 3)),
                format!(
                    "is below {MIN_RATIO:e} of the reference, which no output channel \
                     resolves: a typing error? (an output that read nothing is 0)"
                ),
            ));
        }
        if ratio > MAX_RATIO {
            return Err(Error::invalid(
                at,
                column,
                format!("{} times the reference", crate::units::sig(ratio, 3)),
                format!(
                    "is not an output of a rate sensor, whose output is of the order of its \
                     input (at most {} times the reference read here)",
                    crate::units::plain(MAX_RATIO)
                ),
            ));
        }
    }
    Ok(())
}

/// The largest phase read, degrees (a hundred turns).
pub const MAX_PHASE_DEG: f64 = 36_000.0;

/// The most rows read from a parquet record (its bytes are compressed).
pub const MAX_RECORD_ROWS: usize = 10_000_000;

/// One frequency of a record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordRow {
    pub freq_hz: f64,
    /// What the reference channel read, deg/s.
    pub ref_amplitude_deg_s: f64,
    pub y_amplitude_deg_s: f64,
    /// Relative to the reference, degrees.
    pub y_phase_deg: f64,
    pub x_amplitude_deg_s: f64,
    pub x_phase_deg: f64,
    /// Standard uncertainties, in the columns' units (None: not stated).
    pub u_y_amplitude_deg_s: Option<f64>,
    pub u_y_phase_deg: Option<f64>,
    pub u_x_amplitude_deg_s: Option<f64>,
    pub u_x_phase_deg: Option<f64>,
    pub dwell_s: Option<f64>,
}

impl RecordRow {
    /// ŷ: the y output over the reference, per unit input rate (units of W).
    pub fn y_ratio(&self) -> C64 {
        C64::from_polar(
            self.y_amplitude_deg_s / self.ref_amplitude_deg_s,
            self.y_phase_deg.to_radians(),
        )
    }

    /// x̂: the x output over the reference.
    pub fn x_ratio(&self) -> C64 {
        C64::from_polar(
            self.x_amplitude_deg_s / self.ref_amplitude_deg_s,
            self.x_phase_deg.to_radians(),
        )
    }

    /// The row from ŷ and x̂ with the reference's reading `reference`, deg/s.
    pub fn of_ratios(freq_hz: f64, reference: f64, y: C64, x: C64) -> RecordRow {
        RecordRow {
            freq_hz,
            ref_amplitude_deg_s: reference,
            y_amplitude_deg_s: y.norm() * reference,
            y_phase_deg: y.arg().to_degrees(),
            x_amplitude_deg_s: x.norm() * reference,
            x_phase_deg: x.arg().to_degrees(),
            u_y_amplitude_deg_s: None,
            u_y_phase_deg: None,
            u_x_amplitude_deg_s: None,
            u_x_phase_deg: None,
            dwell_s: None,
        }
    }

    /// The values of `REQUIRED` and `OPTIONAL`, in order.
    pub fn values(&self) -> [Option<f64>; 11] {
        [
            Some(self.freq_hz),
            Some(self.ref_amplitude_deg_s),
            Some(self.y_amplitude_deg_s),
            Some(self.y_phase_deg),
            Some(self.x_amplitude_deg_s),
            Some(self.x_phase_deg),
            self.u_y_amplitude_deg_s,
            self.u_y_phase_deg,
            self.u_x_amplitude_deg_s,
            self.u_x_phase_deg,
            self.dwell_s,
        ]
    }
}

/// A bench record: its header and its frequencies, ascending.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BenchRecord {
    /// `HEADER_KEYS`' values as written (a key absent: not stated).
    pub header: BTreeMap<String, String>,
    pub rows: Vec<RecordRow>,
}

impl BenchRecord {
    /// Read a record from `.csv` or `.parquet`, checked row by row.
    pub fn read(path: &Path) -> Result<BenchRecord> {
        let shown = path.display().to_string();
        let bytes = crate::study::read::regular_file(path, MAX_RECORD_BYTES)
            .map_err(|e| Error::invalid(&shown, "record", "(the file)", e.to_string()))?;
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let table = match extension.as_deref() {
            Some("csv") => csv::parse(&bytes, &shown)?,
            Some("parquet") => parquet_table(&bytes, &shown)?,
            _ => {
                return Err(Error::invalid(
                    &shown,
                    "record",
                    "(the file)",
                    "a bench record is a .csv or a .parquet file",
                ))
            }
        };
        BenchRecord::of_table(table, &shown)
    }

    /// The frequencies, ascending.
    pub fn frequencies(&self) -> Vec<f64> {
        self.rows.iter().map(|r| r.freq_hz).collect()
    }

    fn of_table(t: RawTable, file: &str) -> Result<BenchRecord> {
        check_header(&t.header, file)?;
        let rows = if t.columns.iter().any(|c| c == series::TIME) {
            series::rows(&t, file)?
        } else {
            table_rows(&t, file)?
        };
        finish(t.header, rows, file)
    }
}

/// The header's keys and format.
fn check_header(header: &BTreeMap<String, String>, file: &str) -> Result<()> {
    {
        for (key, value) in header {
            if !HEADER_KEYS.contains(&key.as_str()) {
                return Err(Error::invalid(
                    file,
                    format!("header.{key}"),
                    value,
                    format!(
                        "is not a header key of a bench record ({})",
                        HEADER_KEYS.join(", ")
                    ),
                ));
            }
        }
        if let Some(f) = header.get("format").filter(|f| f.as_str() != FORMAT) {
            return Err(Error::invalid(
                file,
                "header.format",
                f,
                format!("this gyrotol reads \"{FORMAT}\""),
            ));
        }
    }
    Ok(())
}

/// Each row of a table record with its line, checked.
fn table_rows(t: &RawTable, file: &str) -> Result<Vec<(usize, RecordRow)>> {
    {
        let mut index = BTreeMap::new();
        for (i, name) in t.columns.iter().enumerate() {
            if !REQUIRED.contains(&name.as_str()) && !OPTIONAL.contains(&name.as_str()) {
                return Err(Error::invalid(
                    file,
                    format!("column {name}"),
                    name,
                    unknown_column(name),
                ));
            }
            if index.insert(name.clone(), i).is_some() {
                return Err(Error::invalid(
                    file,
                    format!("column {name}"),
                    name,
                    "appears twice; name each column once",
                ));
            }
        }
        if let Some(missing) = REQUIRED.iter().find(|c| !index.contains_key(**c)) {
            return Err(Error::invalid(
                file,
                format!("column {missing}"),
                "(missing)",
                format!("a bench record has the columns {}", REQUIRED.join(", ")),
            ));
        }
        if t.rows.is_empty() {
            return Err(Error::invalid(
                file,
                "record",
                "(no rows)",
                "has no frequencies",
            ));
        }
        let mut rows = Vec::with_capacity(t.rows.len());
        for (r, cells) in t.rows.iter().enumerate() {
            let line = t.lines[r];
            let at = || format!("{file}:{line}");
            let get = |name: &str| -> Result<Option<f64>> {
                let Some(&i) = index.get(name) else {
                    return Ok(None);
                };
                let Some(v) = cells[i] else {
                    return Ok(None);
                };
                if !v.is_finite() {
                    return Err(Error::invalid(
                        at(),
                        name,
                        v.to_string(),
                        "must be a finite number",
                    ));
                }
                Ok(Some(v))
            };
            let required = |name: &str| -> Result<f64> {
                get(name)?.ok_or_else(|| {
                    Error::invalid(at(), name, "(empty)", "must have a value in every row")
                })
            };
            let positive = |name: &str, v: f64| -> Result<f64> {
                if v > 0.0 {
                    Ok(v)
                } else {
                    Err(Error::invalid(
                        at(),
                        name,
                        v.to_string(),
                        "must be positive",
                    ))
                }
            };
            let non_negative = |name: &str, v: Option<f64>| -> Result<Option<f64>> {
                match v {
                    Some(v) if v < 0.0 => Err(Error::invalid(
                        at(),
                        name,
                        v.to_string(),
                        "must not be negative",
                    )),
                    v => Ok(v),
                }
            };
            // A phase is of a few turns at most (unwrapped over a sweep); one of
            // more than MAX_PHASE_DEG is a unit's or a column's mistake, and its
            // cosine would be rounding.
            let phase = |name: &str| -> Result<f64> {
                let v = required(name)?;
                if v.abs() <= MAX_PHASE_DEG {
                    Ok(v)
                } else {
                    Err(Error::invalid(
                        at(),
                        name,
                        v.to_string(),
                        format!(
                            "is not a phase in degrees (at most {} in magnitude, a hundred turns)",
                            crate::units::plain(MAX_PHASE_DEG)
                        ),
                    ))
                }
            };
            let row = RecordRow {
                freq_hz: positive("freq_hz", required("freq_hz")?)?,
                ref_amplitude_deg_s: positive(
                    "ref_amplitude_deg_s",
                    required("ref_amplitude_deg_s")?,
                )?,
                y_amplitude_deg_s: non_negative(
                    "y_amplitude_deg_s",
                    Some(required("y_amplitude_deg_s")?),
                )?
                .expect("a required value"),
                y_phase_deg: phase("y_phase_deg")?,
                x_amplitude_deg_s: positive("x_amplitude_deg_s", required("x_amplitude_deg_s")?)?,
                x_phase_deg: phase("x_phase_deg")?,
                u_y_amplitude_deg_s: non_negative(
                    "u_y_amplitude_deg_s",
                    get("u_y_amplitude_deg_s")?,
                )?,
                u_y_phase_deg: non_negative("u_y_phase_deg", get("u_y_phase_deg")?)?,
                u_x_amplitude_deg_s: non_negative(
                    "u_x_amplitude_deg_s",
                    get("u_x_amplitude_deg_s")?,
                )?,
                u_x_phase_deg: non_negative("u_x_phase_deg", get("u_x_phase_deg")?)?,
                dwell_s: match get("dwell_s")? {
                    Some(t) => Some(positive("dwell_s", t)?),
                    None => None,
                },
            };
            if !(row.y_ratio().norm().is_finite() && row.x_ratio().norm().is_finite()) {
                return Err(Error::invalid(
                    at(),
                    "ref_amplitude_deg_s",
                    row.ref_amplitude_deg_s.to_string(),
                    "is too small for the outputs' amplitudes: their ratio to it overflows",
                ));
            }
            check_row(
                &at(),
                row.freq_hz,
                row.y_ratio(),
                row.x_ratio(),
                ("y_amplitude_deg_s", "x_amplitude_deg_s"),
            )?;
            rows.push((line, row));
        }
        Ok(rows)
    }
}

/// The record of checked rows: sorted by frequency, each frequency once.
fn finish(
    header: BTreeMap<String, String>,
    mut rows: Vec<(usize, RecordRow)>,
    file: &str,
) -> Result<BenchRecord> {
    {
        rows.sort_by(|a, b| a.1.freq_hz.total_cmp(&b.1.freq_hz));
        for w in rows.windows(2) {
            if w[0].1.freq_hz == w[1].1.freq_hz {
                let (first, second) = (w[0].0.min(w[1].0), w[0].0.max(w[1].0));
                return Err(Error::invalid(
                    format!("{file}:{second}"),
                    "freq_hz",
                    crate::units::plain(w[0].1.freq_hz),
                    format!("is measured twice (also at line {first}); give each frequency once"),
                ));
            }
        }
        Ok(BenchRecord {
            header,
            rows: rows.into_iter().map(|(_, r)| r).collect(),
        })
    }
}

/// Why a column is not a record's: amplitudes in another unit are named.
fn unknown_column(name: &str) -> String {
    let known = REQUIRED.iter().chain(&OPTIONAL).copied();
    let stem = |n: &str| n.split('_').take(2).collect::<Vec<_>>().join("_");
    match known.clone().find(|k| stem(k) == stem(name)) {
        Some(k) => format!(
            "is not a column of a bench record: amplitudes are in deg/s, phases in degrees, \
             frequencies in Hz; did you mean {k}?"
        ),
        None => format!(
            "is not a column of a bench record ({})",
            known.collect::<Vec<_>>().join(", ")
        ),
    }
}

/// A record's cells before they are checked: column names, rows of numbers
/// (None: empty), the header, and the file line of the first row.
#[derive(Debug, Default)]
pub(crate) struct RawTable {
    pub(crate) header: BTreeMap<String, String>,
    pub(crate) columns: Vec<String>,
    pub(crate) rows: Vec<Vec<Option<f64>>>,
    /// The file line of each row (a parquet row's number, from 1).
    pub(crate) lines: Vec<usize>,
}

/// A parquet record: its float columns and its key-value metadata.
fn parquet_table(bytes: &[u8], file: &str) -> Result<RawTable> {
    use polars::prelude::{ParquetReader, SerReader};
    let mut reader = ParquetReader::new(std::io::Cursor::new(bytes));
    let not_parquet = |e: &dyn std::fmt::Display| {
        Error::invalid(
            file,
            "record",
            "(the file)",
            format!("is not a parquet file gyrotol can read: {e}"),
        )
    };
    let metadata = reader.get_metadata().map_err(|e| not_parquet(&e))?.clone();
    let mut header = BTreeMap::new();
    // Other writers' metadata (Arrow's schema, gyrotol's units) is not the header.
    for kv in metadata.key_value_metadata().iter().flatten() {
        if HEADER_KEYS.contains(&kv.key.as_str()) {
            header.insert(kv.key.clone(), kv.value.clone().unwrap_or_default());
        }
    }
    // Compressed, a few bytes can hold millions of rows: count them first.
    if metadata.num_rows > MAX_RECORD_ROWS {
        return Err(Error::invalid(
            file,
            "record",
            format!("{} rows", metadata.num_rows),
            format!("holds more than {MAX_RECORD_ROWS} rows, more than a bench record or its time series"),
        ));
    }
    let frame = reader.finish().map_err(|e| not_parquet(&e))?;
    let columns: Vec<String> = frame
        .get_column_names()
        .iter()
        .map(|c| c.to_string())
        .collect();
    let mut cells: Vec<Vec<Option<f64>>> = Vec::with_capacity(columns.len());
    for name in &columns {
        let column = frame.column(name).map_err(|e| not_parquet(&e))?;
        // Integers and f32 are numbers too; text is not.
        let refused = || {
            Error::invalid(
                file,
                format!("column {name}"),
                column.dtype().to_string(),
                "must be a column of numbers",
            )
        };
        if !column.dtype().is_primitive_numeric() {
            return Err(refused());
        }
        let as_f64 = column
            .cast(&polars::prelude::DataType::Float64)
            .map_err(|_| refused())?;
        let values = as_f64.f64().map_err(|_| refused())?;
        cells.push(values.iter().collect());
    }
    let rows: Vec<Vec<Option<f64>>> = (0..frame.height())
        .map(|r| cells.iter().map(|c| c[r]).collect())
        .collect();
    Ok(RawTable {
        header,
        columns,
        lines: (1..=rows.len()).collect(),
        rows,
    })
}
