//! A record as CSV: `# key = value` header lines, the column names, then one
//! row of numbers per frequency (an empty cell: no value). Plain numbers only,
//! so each cell's error names its line and column.

use super::RawTable;
use crate::error::{Error, Result};

pub(crate) fn parse(bytes: &[u8], file: &str) -> Result<RawTable> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::invalid(
            file,
            "record",
            "(the file)",
            format!("is not UTF-8 text (at byte {})", e.valid_up_to()),
        )
    })?;
    // A byte-order mark (spreadsheets write one) is not part of the text.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut t = RawTable::default();
    let mut names: Option<Vec<String>> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let l = raw.trim();
        if l.is_empty() {
            continue;
        }
        if let Some(comment) = l.strip_prefix('#') {
            // A header line before the column names; a comment after them.
            // A header key written otherwise would be dropped unread.
            let named = |sep: char| {
                comment
                    .split_once(sep)
                    .map(|(k, _)| k.trim().to_ascii_lowercase())
                    .filter(|k| super::HEADER_KEYS.contains(&k.as_str()))
            };
            if names.is_none() && !comment.contains('=') {
                if let Some(key) = named(':') {
                    return Err(Error::invalid(
                        format!("{file}:{line}"),
                        format!("header.{key}"),
                        l,
                        format!("is not read as written: write it `# {key} = …`"),
                    ));
                }
            }
            if names.is_some() {
                if let Some(key) = named('=').or_else(|| named(':')) {
                    return Err(Error::invalid(
                        format!("{file}:{line}"),
                        format!("header.{key}"),
                        l,
                        "comes after the column names, where it is not read: move it above them",
                    ));
                }
            }
            if names.is_none() {
                if let Some((key, value)) = comment.split_once('=') {
                    let key = key.trim().to_string();
                    let value = value.trim();
                    // "quoted" or bare, as a person writes it.
                    let value = value
                        .strip_prefix('"')
                        .and_then(|v| v.strip_suffix('"'))
                        .unwrap_or(value)
                        .to_string();
                    if t.header.insert(key.clone(), value.clone()).is_some() {
                        return Err(Error::invalid(
                            format!("{file}:{line}"),
                            format!("header.{key}"),
                            value,
                            "is stated twice; state each header key once",
                        ));
                    }
                }
            }
            continue;
        }
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        match &names {
            None => {
                names = Some(
                    cells
                        .iter()
                        .map(|c| c.trim_matches('"').to_string())
                        .collect(),
                );
            }
            Some(columns) => {
                if cells.len() != columns.len() {
                    return Err(Error::invalid(
                        format!("{file}:{line}"),
                        "record",
                        l,
                        format!(
                            "has {} cells and the header {} columns",
                            cells.len(),
                            columns.len()
                        ),
                    ));
                }
                t.lines.push(line);
                let mut row = Vec::with_capacity(cells.len());
                for (cell, name) in cells.iter().zip(columns) {
                    row.push(if cell.is_empty() {
                        None
                    } else {
                        Some(cell.parse::<f64>().map_err(|_| {
                            Error::invalid(
                                format!("{file}:{line}"),
                                name,
                                *cell,
                                "must be a number (in the unit the column's name states)",
                            )
                        })?)
                    });
                }
                t.rows.push(row);
            }
        }
    }
    t.columns = names.ok_or_else(|| {
        Error::invalid(file, "record", "(empty)", "has no column names and no rows")
    })?;
    Ok(t)
}
