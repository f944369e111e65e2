//! Where a value came from, for messages: `studies/x.toml:12:7` or `command line`.

use super::raw::{RawQuantity, Q};
use crate::error::Error;
use crate::model::validity::Validity;
use crate::units::{self, Kind, Quantity};
use std::ops::Range;

#[derive(Debug, Clone)]
pub struct Source {
    name: String,
    text: String,
}

impl Source {
    pub fn file(name: impl Into<String>, text: impl Into<String>) -> Self {
        Source {
            name: name.into(),
            text: text.into(),
        }
    }

    pub fn command_line() -> Self {
        Source {
            name: "command line".into(),
            text: String::new(),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// "file:line:column" for a byte span, or just the name without one.
    pub fn at(&self, span: Option<Range<usize>>) -> String {
        match span {
            Some(span) if span.start <= self.text.len() && !self.text.is_empty() => {
                let before = &self.text[..span.start];
                let line = before.matches('\n').count() + 1;
                let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("{}:{line}:{column}", self.name)
            }
            _ => self.name.clone(),
        }
    }

    /// The text of a span, for messages.
    pub fn text(&self, span: Range<usize>) -> Option<&str> {
        self.text.get(span).map(str::trim)
    }

    /// The span of the `[table]` or `[[table]]` header (or `table.` dotted
    /// header) that opens `table`, for messages about a whole section.
    pub fn header(&self, table: &str) -> Option<Range<usize>> {
        let mut offset = 0;
        for line in self.text.split_inclusive('\n') {
            let t = line.trim_start();
            let name = t.trim_start_matches('[').trim_start();
            if t.starts_with('[')
                && name.starts_with(table)
                && name[table.len()..].starts_with([']', '.', ' '])
            {
                let start = offset + (line.len() - t.len());
                return Some(start..start + t.trim_end().len());
            }
            offset += line.len();
        }
        None
    }

    pub fn invalid(
        &self,
        span: Option<Range<usize>>,
        key: &str,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Error {
        Error::invalid(self.at(span), key, value.to_string(), reason)
    }

    /// A quantity of `kind` at `key`.
    pub fn quantity(&self, key: &str, q: &Q, kind: Kind) -> Result<Quantity, Error> {
        let span = Some(q.span());
        match q.get_ref() {
            RawQuantity::Text(text) => units::parse(text, kind)
                .map_err(|e| self.invalid(span, key, q.get_ref(), e.to_string())),
            RawQuantity::Number(x) => {
                if *x == 0.0 || kind == Kind::Dimensionless {
                    Ok(Quantity {
                        si: *x,
                        number: *x,
                        unit: String::new(),
                    })
                } else {
                    Err(self.invalid(
                        span,
                        key,
                        units::Compact(*x),
                        format!(
                            "needs a unit, written as a string such as \"{} {}\" \
                             (accepted units: {})",
                            units::Compact(*x),
                            kind.accepted().split(',').next().unwrap_or(""),
                            kind.accepted()
                        ),
                    ))
                }
            }
        }
    }

    /// A fraction at `key` (dimensionless): a bare number above 1 is refused,
    /// since `max_error = 3` more likely means 3 % than 300 %.
    pub fn fraction(&self, key: &str, q: &Q) -> Result<f64, Error> {
        if let RawQuantity::Number(x) = q.get_ref() {
            if !x.is_finite() {
                return Err(self.invalid(
                    Some(q.span()),
                    key,
                    x,
                    "must be a finite fraction, such as 0.05 or \"5 %\"",
                ));
            }
            if x.abs() > 1.0 {
                return Err(self.invalid(
                    Some(q.span()),
                    key,
                    x,
                    format!(
                        "a fraction, and a bare number is taken as one ({x} = {} %): \
                         write \"{x} %\" for {x} per cent, or \"{} %\" if that is meant",
                        x * 100.0,
                        x * 100.0
                    ),
                ));
            }
        }
        self.si(key, q, Kind::Dimensionless)
    }

    pub fn si(&self, key: &str, q: &Q, kind: Kind) -> Result<f64, Error> {
        self.quantity(key, q, kind).map(|q| q.si)
    }

    /// A quantity of `kind` at `key` within the model's range of validity.
    pub fn si_within(&self, key: &str, q: &Q, kind: Kind, range: &Validity) -> Result<f64, Error> {
        let v = self.si(key, q, kind)?;
        self.within(Some(q.span()), key, q.get_ref(), v, range)
    }

    /// `v` (written as `written`) if it lies in `range`, else the refusal naming the range.
    pub fn within(
        &self,
        span: Option<Range<usize>>,
        key: &str,
        written: impl std::fmt::Display,
        v: f64,
        range: &Validity,
    ) -> Result<f64, Error> {
        range
            .check(v)
            .map_err(|reason| self.invalid(span, key, written, reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column() {
        let s = Source::file("a.toml", "x = 1\ny = 2\n");
        assert_eq!(s.at(Some(10..11)), "a.toml:2:5");
        assert_eq!(Source::command_line().at(Some(3..4)), "command line");
    }
}
