//! A record's raw form: the bench's time series, `t_s, freq_hz,
//! reference_deg_s, x_deg_s, y_deg_s`, one segment of rows per frequency
//! (its dwell), reduced to a record's rows by the sine correlation over the
//! segment's whole periods (docs/record.md, docs/model.md §14):
//! A = (2/n) Σ s(t_k) e^{−jν(t_k − t_0)}, the output's over the reference's.
//!
//! Exact for a sinusoid sampled uniformly over whole periods (n samples of
//! m periods with n > 2m: the e^{−2jνt} terms sum to zero); a segment whose
//! samples do not span whole periods is cut to the most whole periods it
//! holds, within one sample.

use super::{RawTable, RecordRow};
use crate::error::{Error, Result};
use crate::model::C64;

/// The time column: a record with it is a time series.
pub const TIME: &str = "t_s";

/// A time series' columns, in order.
pub const SERIES: [&str; 5] = [TIME, "freq_hz", "reference_deg_s", "x_deg_s", "y_deg_s"];

/// The complex amplitude of `signal` at `nu` (rad/s) over the samples `t`.
pub fn correlate(t: &[f64], signal: &[f64], nu: f64) -> C64 {
    let t0 = t[0];
    let sum: C64 = t
        .iter()
        .zip(signal)
        .map(|(&tk, &s)| C64::from_polar(s, -nu * (tk - t0)))
        .sum();
    sum * (2.0 / t.len() as f64)
}

/// The rows of a time series, one per segment, each with the line of its first sample.
pub(crate) fn rows(t: &RawTable, file: &str) -> Result<Vec<(usize, RecordRow)>> {
    let mut index = [0usize; 5];
    for (k, name) in SERIES.iter().enumerate() {
        index[k] = t.columns.iter().position(|c| c == name).ok_or_else(|| {
            Error::invalid(
                file,
                format!("column {name}"),
                "(missing)",
                format!("a time-series record has the columns {}", SERIES.join(", ")),
            )
        })?;
    }
    if let Some(extra) = t.columns.iter().find(|c| !SERIES.contains(&c.as_str())) {
        return Err(Error::invalid(
            file,
            format!("column {extra}"),
            extra,
            format!(
                "is not a column of a time-series record ({}); rates are in deg/s",
                SERIES.join(", ")
            ),
        ));
    }
    // Every cell a finite number, row by row.
    let mut values: Vec<[f64; 5]> = Vec::with_capacity(t.rows.len());
    for (r, cells) in t.rows.iter().enumerate() {
        let line = t.first_line + r;
        let mut v = [0.0; 5];
        for k in 0..5 {
            let name = SERIES[k];
            v[k] = match cells[index[k]] {
                Some(x) if x.is_finite() => x,
                Some(x) => {
                    return Err(Error::invalid(
                        format!("{file}:{line}"),
                        name,
                        x.to_string(),
                        "must be a finite number",
                    ))
                }
                None => {
                    return Err(Error::invalid(
                        format!("{file}:{line}"),
                        name,
                        "(empty)",
                        "must have a value in every row",
                    ))
                }
            };
        }
        values.push(v);
    }
    if values.is_empty() {
        return Err(Error::invalid(
            file,
            "record",
            "(no rows)",
            "has no samples",
        ));
    }
    let mut out = Vec::new();
    let mut start = 0;
    while start < values.len() {
        let f = values[start][1];
        let mut end = start;
        while end < values.len() && values[end][1] == f {
            end += 1;
        }
        out.push(segment(&values[start..end], t.first_line + start, file)?);
        start = end;
    }
    Ok(out)
}

/// One frequency's samples, from line `line`, as a record's row.
fn segment(samples: &[[f64; 5]], line: usize, file: &str) -> Result<(usize, RecordRow)> {
    let at = || format!("{file}:{line}");
    let f = samples[0][1];
    if f <= 0.0 {
        return Err(Error::invalid(
            at(),
            "freq_hz",
            f.to_string(),
            "must be positive",
        ));
    }
    let t: Vec<f64> = samples.iter().map(|s| s[0]).collect();
    if t.len() < 3 {
        return Err(Error::invalid(
            at(),
            "t_s",
            format!("{} samples", t.len()),
            "a frequency's segment needs at least three samples",
        ));
    }
    let dt = t[1] - t[0];
    // Uniform sampling, to a part in 10⁶ of the first step.
    if let Some(k) = (1..t.len()).find(|&k| ((t[k] - t[k - 1]) - dt).abs() > 1e-6 * dt.abs()) {
        return Err(Error::invalid(
            format!("{file}:{}", line + k),
            "t_s",
            crate::units::plain(t[k]),
            "the samples of a frequency must be evenly spaced and increasing",
        ));
    }
    if dt <= 0.0 {
        return Err(Error::invalid(
            at(),
            "t_s",
            crate::units::plain(t[1]),
            "must increase",
        ));
    }
    let fs = 1.0 / dt;
    if fs <= 2.0 * f {
        return Err(Error::invalid(
            at(),
            "t_s",
            format!("sample rate {} Hz", crate::units::plain(fs)),
            format!(
                "is not above twice the frequency, {} Hz: the correlation cannot tell it from its alias",
                crate::units::plain(2.0 * f)
            ),
        ));
    }
    // The most whole periods the segment spans, and the samples over them.
    let span = t.len() as f64 * dt;
    let periods = (span * f + 1e-9).floor();
    if periods < 1.0 {
        return Err(Error::invalid(
            at(),
            "t_s",
            format!("{} s", crate::units::plain(span)),
            format!(
                "spans less than one period of {} Hz",
                crate::units::plain(f)
            ),
        ));
    }
    let n = ((periods / f) * fs).round().min(t.len() as f64) as usize;
    let nu = std::f64::consts::TAU * f;
    let column = |k: usize| -> Vec<f64> { samples[..n].iter().map(|s| s[k]).collect() };
    let t = &t[..n];
    let reference = correlate(t, &column(2), nu);
    if reference.norm() == 0.0 {
        return Err(Error::invalid(
            at(),
            "reference_deg_s",
            "0",
            "has no component at the segment's frequency",
        ));
    }
    let x = correlate(t, &column(3), nu) / reference;
    if x.norm() == 0.0 {
        return Err(Error::invalid(
            at(),
            "x_deg_s",
            "0",
            "has no component at the segment's frequency: the x output carries the input rate",
        ));
    }
    let y = correlate(t, &column(4), nu) / reference;
    if !(x.norm().is_finite() && y.norm().is_finite()) {
        return Err(Error::invalid(
            at(),
            "reference_deg_s",
            crate::units::plain(reference.norm()),
            "is too small for the outputs' amplitudes: their ratio to it overflows",
        ));
    }
    let mut row = RecordRow::of_ratios(f, reference.norm(), y, x);
    row.dwell_s = Some(n as f64 * dt);
    Ok((line, row))
}
