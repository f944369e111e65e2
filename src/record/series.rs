//! A record's raw form: the bench's time series, `t_s, freq_hz,
//! reference_deg_s, x_deg_s, y_deg_s`, one segment of rows per frequency
//! (its dwell), reduced to a record's rows by a least-squares sine fit at the
//! segment's frequency (docs/record.md): each signal's complex amplitude A,
//! the output's over the reference's. Over whole periods the fit is the
//! bench's correlation A = (2/n) Σ s(t_k) e^{−jν(t_k − t_0)}; unlike it, the
//! fit is exact for any number of samples and ignores an offset (a bias).

use super::{RawTable, RecordRow};
use crate::error::{Error, Result};
use crate::model::C64;

/// The time column: a record with it is a time series.
pub const TIME: &str = "t_s";

/// A time series' columns, in order.
pub const SERIES: [&str; 5] = [TIME, "freq_hz", "reference_deg_s", "x_deg_s", "y_deg_s"];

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
        let line = t.lines[r];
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
        out.push(segment(&values[start..end], &t.lines[start..end], file)?);
        start = end;
    }
    Ok(out)
}

/// One frequency's samples (their file lines `lines`) as a record's row.
fn segment(samples: &[[f64; 5]], lines: &[usize], file: &str) -> Result<(usize, RecordRow)> {
    let line = lines[0];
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
    if t.len() < 4 {
        return Err(Error::invalid(
            at(),
            "freq_hz",
            crate::units::plain(f),
            format!(
                "has {} samples in a row: a frequency's segment (consecutive rows of one \
                 freq_hz) needs at least four",
                t.len()
            ),
        ));
    }
    let dt = t[1] - t[0];
    if dt <= 0.0 {
        return Err(Error::invalid(
            format!("{file}:{}", lines[1]),
            "t_s",
            crate::units::plain(t[1]),
            "must increase from sample to sample",
        ));
    }
    // Uniform sampling, to a part in 10⁶ of the first step (of the time
    // from the segment's start, so that clock times far from 0 are read too).
    if let Some(k) =
        (1..t.len()).find(|&k| ((t[k] - t[0]) - k as f64 * dt).abs() > 1e-6 * dt * k as f64)
    {
        return Err(Error::invalid(
            format!("{file}:{}", lines[k]),
            "t_s",
            crate::units::plain(t[k] - t[k - 1]),
            format!(
                "is this sample's step; the samples of a frequency must be evenly spaced, \
                 and the first step is {}",
                crate::units::plain(dt)
            ),
        ));
    }
    let fs = 1.0 / dt;
    if fs <= 2.0 * f {
        return Err(Error::invalid(
            at(),
            "t_s",
            format!("sample rate {} Hz", crate::units::plain(fs)),
            format!(
                "is not above twice the frequency, {} Hz: the fit cannot tell it from its alias",
                crate::units::plain(2.0 * f)
            ),
        ));
    }
    let span = t.len() as f64 * dt;
    if span * f < 1.0 {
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
    let nu = std::f64::consts::TAU * f;
    let column = |k: usize| -> Vec<f64> { samples.iter().map(|s| s[k]).collect() };
    let fit = SineFit::new(&t, nu);
    let reference = fit.amplitude(&column(2));
    if reference.norm() == 0.0 {
        return Err(Error::invalid(
            at(),
            "reference_deg_s",
            "0",
            "has no component at the segment's frequency",
        ));
    }
    let x = fit.amplitude(&column(3)) / reference;
    if x.norm() == 0.0 {
        return Err(Error::invalid(
            at(),
            "x_deg_s",
            "0",
            "has no component at the segment's frequency: the x output carries the input rate",
        ));
    }
    let y = fit.amplitude(&column(4)) / reference;
    if !(x.norm().is_finite() && y.norm().is_finite()) {
        return Err(Error::invalid(
            at(),
            "reference_deg_s",
            crate::units::plain(reference.norm()),
            "is too small for the outputs' amplitudes (or they are too large): their ratio overflows",
        ));
    }
    super::check_row(&at(), f, y, x, ("y_deg_s", "x_deg_s"))?;
    let mut row = RecordRow::of_ratios(f, reference.norm(), y, x);
    row.dwell_s = Some(span);
    Ok((line, row))
}

/// The least-squares fit of s ≈ a cos ντ + b sin ντ + c over one segment's
/// times (IEEE Std 1057's three-parameter fit at a known frequency): exact for
/// a sampled sinusoid with an offset whatever the samples' count, and over
/// whole periods the correlation's own answer.
struct SineFit {
    t0: f64,
    nu: f64,
    t: Vec<f64>,
    /// The normal equations' matrix, inverted once for every signal.
    inverse: nalgebra::Matrix3<f64>,
}

impl SineFit {
    fn new(t: &[f64], nu: f64) -> SineFit {
        let t0 = t[0];
        let mut m = nalgebra::Matrix3::zeros();
        for &tk in t {
            let (s, c) = (nu * (tk - t0)).sin_cos();
            let v = nalgebra::Vector3::new(c, s, 1.0);
            m += v * v.transpose();
        }
        SineFit {
            t0,
            nu,
            t: t.to_vec(),
            // Four samples or more over a period or more at fs > 2f: cos, sin
            // and 1 are independent; a matrix rounding makes singular gives
            // zero amplitudes, which the segment refuses.
            inverse: m.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros),
        }
    }

    /// The complex amplitude A of s = Re(A e^{jντ}) + c: a − j b.
    fn amplitude(&self, signal: &[f64]) -> C64 {
        let mut r = nalgebra::Vector3::zeros();
        for (&tk, &v) in self.t.iter().zip(signal) {
            let (s, c) = (self.nu * (tk - self.t0)).sin_cos();
            r += nalgebra::Vector3::new(c, s, 1.0) * v;
        }
        let p = self.inverse * r;
        C64::new(p[0], -p[1])
    }
}
