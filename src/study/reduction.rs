//! `[reduction]`: the direct estimate (the paper's, the default) or the
//! axis-corrected one with its calibration frequencies (MODEL.md §9).

use super::raw::{RawReduction, ReductionMethod};
use super::source::Source;
use crate::error::Result;
use crate::model::validity;
use crate::units::{Compact, Kind};

/// The most calibration frequencies a study may name (each is a per-sample
/// evaluation before the frequency pass).
pub const MAX_CALIBRATION: usize = 64;

#[derive(Debug, Clone, PartialEq, Default)]
pub enum Reduction {
    #[default]
    Direct,
    /// φ̂ per sample from the outputs at these frequencies (Hz), then the
    /// corrected estimate at every frequency.
    AxisCorrected { calibration_hz: Vec<f64> },
}

impl Reduction {
    pub fn name(&self) -> &'static str {
        match self {
            Reduction::Direct => "direct",
            Reduction::AxisCorrected { .. } => "axis_corrected",
        }
    }

    pub fn calibration(&self) -> &[f64] {
        match self {
            Reduction::Direct => &[],
            Reduction::AxisCorrected { calibration_hz } => calibration_hz,
        }
    }
}

pub fn reduction(raw: Option<&RawReduction>, grid: &[f64], source: &Source) -> Result<Reduction> {
    let Some(raw) = raw else {
        return Ok(Reduction::Direct);
    };
    let method = raw
        .method
        .as_ref()
        .map(|m| *m.get_ref())
        .unwrap_or_default();
    let given = [
        ("reduction.calibration", raw.calibration.as_ref()),
        ("reduction.calibration_band", raw.calibration_band.as_ref()),
    ];
    if method == ReductionMethod::Direct {
        if let Some((key, list)) = given.iter().find_map(|(k, l)| l.map(|l| (k, l))) {
            return Err(source.invalid(
                Some(list.span()),
                key,
                format!("{} values", list.get_ref().len()),
                "calibration frequencies belong to method = \"axis_corrected\"; \
                 the direct reduction has none",
            ));
        }
        return Ok(Reduction::Direct);
    }
    let calibration_hz = match (&raw.calibration, &raw.calibration_band) {
        (Some(_), Some(band)) => {
            return Err(source.invalid(
                Some(band.span()),
                "reduction.calibration_band",
                "given with reduction.calibration",
                "give the calibration frequencies or a band of grid points, not both",
            ))
        }
        (None, None) => {
            return Err(source.invalid(
                source.header("reduction"),
                "reduction.calibration",
                "(missing)",
                "the axis-corrected reduction needs calibration frequencies, \
                 e.g. calibration = [\"1 Hz\"]",
            ))
        }
        (Some(list), None) => {
            if list.get_ref().is_empty() || list.get_ref().len() > MAX_CALIBRATION {
                return Err(source.invalid(
                    Some(list.span()),
                    "reduction.calibration",
                    format!("{} values", list.get_ref().len()),
                    format!("give 1 to {MAX_CALIBRATION} frequencies"),
                ));
            }
            list.get_ref()
                .iter()
                .enumerate()
                .map(|(i, q)| {
                    source.si_within(
                        &format!("reduction.calibration[{i}]"),
                        q,
                        Kind::Frequency,
                        &validity::FREQUENCY,
                    )
                })
                .collect::<Result<Vec<f64>>>()?
        }
        (None, Some(band)) => {
            let list = band.get_ref();
            let key = "reduction.calibration_band";
            if list.len() != 2 {
                return Err(source.invalid(
                    Some(band.span()),
                    key,
                    format!("{} values", list.len()),
                    "give two frequencies: [low, high]",
                ));
            }
            let lo = source.si(&format!("{key}[0]"), &list[0], Kind::Frequency)?;
            let hi = source.si(&format!("{key}[1]"), &list[1], Kind::Frequency)?;
            let inside: Vec<f64> = grid
                .iter()
                .copied()
                .filter(|&f| f >= lo && f <= hi)
                .collect();
            if !(lo > 0.0 && hi >= lo) || inside.is_empty() || inside.len() > MAX_CALIBRATION {
                return Err(source.invalid(
                    Some(band.span()),
                    key,
                    format!("[{} Hz, {} Hz]", Compact(lo), Compact(hi)),
                    format!(
                        "needs 0 < low ≤ high and 1 to {MAX_CALIBRATION} grid points \
                         inside (it holds {})",
                        inside.len()
                    ),
                ));
            }
            inside
        }
    };
    Ok(Reduction::AxisCorrected { calibration_hz })
}
