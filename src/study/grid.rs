//! `[grid]`: start, stop, points and spacing, or an explicit list in Hz.

use super::raw::{RawGrid, Spacing};
use super::source::Source;
use crate::error::{Error, Result};
use crate::model::validity;
use crate::units::{Compact, Kind};

/// The most frequencies a grid may hold.
pub const MAX_POINTS: u64 = 1_000_000;

/// Default: 1 to 100 Hz in 1 Hz steps, the range of the seed's figures.
pub fn grid(
    raw: Option<&RawGrid>,
    source: &Source,
    warnings: &mut Vec<String>,
) -> Result<Vec<f64>> {
    let Some(raw) = raw else {
        return Ok(linear(1.0, 100.0, 100));
    };
    if let Some(hz) = &raw.hz {
        if raw.start.is_some()
            || raw.stop.is_some()
            || raw.points.is_some()
            || raw.spacing.is_some()
        {
            return Err(source.invalid(
                Some(hz.span()),
                "grid.hz",
                "(list)",
                "give a list `hz` or start/stop/points, not both",
            ));
        }
        let mut list = hz.get_ref().clone();
        if list.is_empty() {
            return Err(source.invalid(Some(hz.span()), "grid.hz", "[]", "the list is empty"));
        }
        if let Some(bad) = list.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
            return Err(source.invalid(
                Some(hz.span()),
                "grid.hz",
                bad,
                "every frequency must be above 0 Hz (W_y0 vanishes at 0 Hz)",
            ));
        }
        if let Some(bad) = list.iter().find(|f| !validity::FREQUENCY.contains(**f)) {
            return Err(source.invalid(
                Some(hz.span()),
                "grid.hz",
                bad,
                validity::FREQUENCY.refusal(),
            ));
        }
        list_in_order(&mut list)
            .map_err(|reason| source.invalid(Some(hz.span()), "grid.hz", "(list)", reason))?;
        if let Some(note) = sorted_note(hz.get_ref(), &list) {
            warnings.push(format!("{}: `grid.hz`: {note}", source.at(Some(hz.span()))));
        }
        return Ok(list);
    }
    let (Some(start_q), Some(stop_q)) = (&raw.start, &raw.stop) else {
        return Err(Error::invalid(
            source.name(),
            "grid",
            "(incomplete)",
            "needs `start` and `stop` (and `points`), or a list `hz`",
        ));
    };
    let start = source.si("grid.start", start_q, Kind::Frequency)?;
    let stop = source.si("grid.stop", stop_q, Kind::Frequency)?;
    if start <= 0.0 {
        return Err(source.invalid(
            Some(start_q.span()),
            "grid.start",
            start_q.get_ref(),
            "must be above 0 Hz (W_y0 vanishes at 0 Hz)",
        ));
    }
    source.within(
        Some(start_q.span()),
        "grid.start",
        start_q.get_ref(),
        start,
        &validity::FREQUENCY,
    )?;
    source.within(
        Some(stop_q.span()),
        "grid.stop",
        stop_q.get_ref(),
        stop,
        &validity::FREQUENCY,
    )?;
    if stop < start {
        return Err(source.invalid(
            Some(stop_q.span()),
            "grid.stop",
            stop_q.get_ref(),
            "must not be below grid.start",
        ));
    }
    let points = match &raw.points {
        Some(p) => {
            let n = p.get_ref().0;
            if n == 0 || n > MAX_POINTS {
                return Err(source.invalid(
                    Some(p.span()),
                    "grid.points",
                    n,
                    format!("must be between 1 and {MAX_POINTS}"),
                ));
            }
            if n == 1 && stop != start {
                return Err(source.invalid(
                    Some(p.span()),
                    "grid.points",
                    n,
                    "one point needs start = stop",
                ));
            }
            if n > 1 && stop == start {
                return Err(source.invalid(
                    Some(p.span()),
                    "grid.points",
                    n,
                    "start = stop gives one frequency; use points = 1 or a stop above start",
                ));
            }
            n as usize
        }
        None => {
            return Err(Error::invalid(
                source.name(),
                "grid.points",
                "(missing)",
                "start/stop need `points`",
            ))
        }
    };
    let spacing = raw.spacing.unwrap_or(Spacing::Linear);
    let list = match spacing {
        Spacing::Linear => linear(start, stop, points),
        Spacing::Log => logarithmic(start, stop, points),
    };
    distinct(&list, spacing == Spacing::Log).map_err(|reason| {
        let span = raw.points.as_ref().map(|p| p.span());
        source.invalid(span, "grid.points", points, reason)
    })?;
    Ok(list)
}

/// A computed grid's frequencies must be distinct as 64-bit floats: points
/// closer than the floats' resolution would repeat rows under one frequency.
pub fn distinct(list: &[f64], log: bool) -> std::result::Result<(), String> {
    let Some(i) = list.windows(2).position(|w| w[1] <= w[0]) else {
        return Ok(());
    };
    let n = list.len();
    let distinct = 1 + list.windows(2).filter(|w| w[1] > w[0]).count();
    let (a, b) = (list[0], list[n - 1]);
    let spacing = if log {
        format!(
            "a ratio of {} between neighbours",
            Compact((b / a).powf(1.0 / (n - 1) as f64))
        )
    } else {
        format!("{} Hz apart", Compact((b - a) / (n - 1) as f64))
    };
    Err(format!(
        "{n} points from {} to {} Hz are {spacing}, finer than a 64-bit float \
         resolves near {} Hz: only {distinct} of them are distinct; use fewer points \
         or a wider range",
        Compact(a),
        Compact(b),
        Compact(list[i])
    ))
}

/// A list of frequencies sorted; a frequency given twice is refused.
pub fn list_in_order(list: &mut [f64]) -> std::result::Result<(), String> {
    list.sort_by(f64::total_cmp);
    match list.windows(2).find(|w| w[0] == w[1]) {
        Some(w) => Err(format!(
            "{} Hz is given more than once; give each frequency once",
            Compact(w[0])
        )),
        None => Ok(()),
    }
}

/// What sorting did to a list, if anything, for a warning.
pub fn sorted_note(written: &[f64], sorted: &[f64]) -> Option<String> {
    (written != sorted).then(|| {
        "the frequencies are not in increasing order; gyrotol sorts them (the results \
         list them from the lowest)"
            .to_string()
    })
}

pub fn linear(start: f64, stop: f64, points: usize) -> Vec<f64> {
    let step = (stop - start) / (points.max(2) - 1) as f64;
    computed(start, stop, points, |i| start + step * i as f64)
}

pub fn logarithmic(start: f64, stop: f64, points: usize) -> Vec<f64> {
    let ratio = (stop / start).ln() / (points.max(2) - 1) as f64;
    computed(start, stop, points, |i| start * (ratio * i as f64).exp())
}

/// `points` frequencies from `start` to `stop`, point i from `at(i)` between them.
fn computed(start: f64, stop: f64, points: usize, at: impl Fn(usize) -> f64) -> Vec<f64> {
    if points == 1 {
        return vec![start];
    }
    let grid = (0..points)
        .map(|i| if i == points - 1 { stop } else { at(i) })
        .collect();
    decimal_grid(grid)
}

/// A computed grid with each point between its ends at its nearest decimal
/// of 15 significant digits (`decimal`), so that decimal steps give
/// decimal frequencies: 40, not the 40.00000000000001 of 0.1 + 399 × 0.1,
/// which a band ending at 40 Hz (or a reader's `freq_hz == 40`) would miss.
/// The step's rounding is a few units in the 16th digit; no point moves by
/// more than 5e-15 of itself. The ends stay the start and stop as written
/// (parsed exactly, as band edges are); a grid too fine for 15 digits is
/// kept as computed.
fn decimal_grid(grid: Vec<f64>) -> Vec<f64> {
    let n = grid.len();
    let rounded: Vec<f64> = (0..n)
        .map(|i| {
            if i == 0 || i == n - 1 {
                grid[i]
            } else {
                decimal(grid[i])
            }
        })
        .collect();
    if rounded.windows(2).all(|w| w[1] > w[0]) {
        rounded
    } else {
        grid
    }
}

/// The nearest decimal of 15 significant digits to `x`, as the nearest f64:
/// removes the last-digit noise of a decimal computed in binary (a grid's
/// step), moving `x` by at most 5e-15 of itself.
fn decimal(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let exponent = 14 - x.abs().log10().floor() as i32;
    // Powers of ten to 10^22 are exact in f64, so the quotient is correctly rounded.
    match exponent {
        0..=22 => {
            let scale = 10f64.powi(exponent);
            (x * scale).round() / scale
        }
        -22..=-1 => {
            let scale = 10f64.powi(-exponent);
            (x / scale).round() * scale
        }
        _ => x,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The main study's grid is the decimals 0.1, 0.2, …, 100 exactly (each
    /// the f64 nearest k/10, which the division k / 10 gives).
    #[test]
    fn a_decimal_step_gives_decimal_frequencies() {
        let grid = linear(0.1, 100.0, 1000);
        for (k, &f) in (1..=1000).zip(&grid) {
            assert_eq!(f, k as f64 / 10.0, "point {k}");
        }
        assert_eq!(linear(10.0, 40.0, 301)[300], 40.0);
        assert_eq!(linear(0.0, 1.0, 11)[3], 0.3);
    }

    /// A log grid moves by at most 5e-15 of itself, a grid finer than 15
    /// digits is kept as computed, and big and small magnitudes round too.
    #[test]
    fn rounding_is_within_fifteen_digits_and_keeps_points_distinct() {
        let grid = logarithmic(0.1, 100.0, 31);
        for (i, &f) in grid.iter().enumerate() {
            let exact = 0.1 * 1000f64.powf(i as f64 / 30.0);
            assert!(
                ((f - exact) / exact).abs() <= 6e-15,
                "point {i}: {f} vs {exact}"
            );
        }
        assert_eq!(grid[10], 1.0);
        let fine = linear(1.0, 1.0 + 1e-12, 1001);
        assert!(fine.windows(2).all(|w| w[1] > w[0]));
        assert!(fine[1] - 1.0 < 1e-14);
        assert_eq!(grid[20], 10.0);
        assert_eq!(decimal(40.00000000000001), 40.0);
        assert_eq!(decimal(-2009.9999999999998), -2010.0);
        assert_eq!(decimal(1.0e17 + 16.0), 1.0e17);
        assert_eq!(decimal(1e-30 * (1.0 + 4e-16)), 1e-30 * (1.0 + 4e-16));
        // Ends of 17 digits stay as written.
        let grid = linear(1.0, 2.0100000000000002, 3);
        assert_eq!(
            (grid[0], grid[1], grid[2]),
            (1.0, 1.505, 2.0100000000000002)
        );
    }

    /// A grid's ends are the frequencies its start and stop parse to, so a
    /// band written as they are holds them (kHz and mHz parse to decimals too).
    #[test]
    fn the_ends_are_the_parsed_start_and_stop() {
        let hz = |t: &str| crate::units::parse(t, Kind::Frequency).unwrap().si;
        let grid = linear(hz("1 kHz"), hz("2.01 kHz"), 11);
        assert_eq!((grid[0], grid[10]), (1000.0, hz("2.01 kHz")));
        let grid = linear(hz("1.3 mHz"), hz("11.3 mHz"), 11);
        assert_eq!((grid[0], grid[10]), (hz("1.3 mHz"), hz("11.3 mHz")));
        assert_eq!(grid[5], hz("6.3 mHz"));
    }
}
