//! `[grid]`: start, stop, points and spacing, or an explicit list in Hz.

use super::raw::{RawGrid, Spacing};
use super::source::Source;
use crate::error::{Error, Result};
use crate::model::validity;
use crate::units::Kind;

/// The most frequencies a grid may hold.
pub const MAX_POINTS: u64 = 1_000_000;

/// Default: 1 to 100 Hz in 1 Hz steps, the range of the seed's figures.
pub fn grid(raw: Option<&RawGrid>, source: &Source) -> Result<Vec<f64>> {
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
        list.sort_by(f64::total_cmp);
        list.dedup();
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
    Ok(match raw.spacing.unwrap_or(Spacing::Linear) {
        Spacing::Linear => linear(start, stop, points),
        Spacing::Log => logarithmic(start, stop, points),
    })
}

pub fn linear(start: f64, stop: f64, points: usize) -> Vec<f64> {
    if points == 1 {
        return vec![start];
    }
    let step = (stop - start) / (points - 1) as f64;
    (0..points)
        .map(|i| {
            if i == points - 1 {
                stop
            } else {
                start + step * i as f64
            }
        })
        .collect()
}

pub fn logarithmic(start: f64, stop: f64, points: usize) -> Vec<f64> {
    if points == 1 {
        return vec![start];
    }
    let ratio = (stop / start).ln() / (points - 1) as f64;
    (0..points)
        .map(|i| {
            if i == points - 1 {
                stop
            } else {
                start * (ratio * i as f64).exp()
            }
        })
        .collect()
}
