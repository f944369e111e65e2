//! `[reduction]`: the direct estimate (the paper's, the default) or the
//! axis-corrected one with its calibration frequencies (docs/model.md §9).

use super::raw::{RawReduction, ReductionMethod};
use super::source::Source;
use crate::error::Result;
use crate::model::gyro::Gyro;
use crate::model::transfer::ClosedLoop;
use crate::model::validity;
use crate::units::{Compact, Kind};

pub use crate::limits::MAX_CALIBRATION;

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

/// Why a set of calibration frequencies cannot estimate φ: the x output must be
/// in phase with the input there (Σ Re W_xx at least half of Σ |W_xx|), or
/// φ̂ = atan2(−Σ Re ŷ, Σ Re x̂) turns the wrong way (or is rounding noise,
/// where Re W_xx and Re W_y0 both vanish). None when they can.
pub fn calibration_refusal(gyro: &Gyro, calibration_hz: &[f64]) -> Option<String> {
    let (re, abs) = calibration_hz.iter().fold((0.0, 0.0), |(re, abs), &f| {
        let w = ClosedLoop::at(gyro, f).w_xx;
        (re + w.re, abs + w.norm())
    });
    (re < 0.5 * abs || re.is_nan()).then(|| {
        format!(
            "the x output is not in phase with the input there (Σ Re W_xx = {:.3} of \
             Σ |W_xx| = {:.3}; the main response lags by more than 60°), so φ̂ cannot \
             be read from it; calibrate at a low frequency, well below the loop's \
             bandwidth (the MG-4: 0.2 to 5 Hz)",
            crate::units::Rounded(re),
            crate::units::Rounded(abs)
        )
    })
}

pub fn reduction(
    raw: Option<&RawReduction>,
    grid: &[f64],
    gyro: &Gyro,
    source: &Source,
) -> Result<Reduction> {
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
    let (key, span) = match (&raw.calibration, &raw.calibration_band) {
        (Some(l), _) => ("reduction.calibration", Some(l.span())),
        (_, Some(b)) => ("reduction.calibration_band", Some(b.span())),
        _ => ("reduction.calibration", None),
    };
    let hz: Vec<String> = calibration_hz
        .iter()
        .map(|f| format!("{} Hz", Compact(*f)))
        .collect();
    let written = format!("[{}]", hz.join(", "));
    // A frequency named twice would be weighed twice in φ̂.
    if let Err(reason) = super::grid::list_in_order(&mut calibration_hz.clone()) {
        return Err(source.invalid(span, key, written, reason));
    }
    if let Some(reason) = calibration_refusal(gyro, &calibration_hz) {
        return Err(source.invalid(span, key, written, reason));
    }
    Ok(Reduction::AxisCorrected { calibration_hz })
}

/// The residual the axis-corrected reduction leaves whatever the mounting
/// (docs/model.md §9's closed form, W_y0 (cos δ − 1) − W_xx sin δ), relative to
/// |W_y0|: (its largest value over the grid, at which frequency).
pub fn closed_form_residual(gyro: &Gyro, calibration_hz: &[f64], grid: &[f64]) -> (f64, f64) {
    let (y, x) = calibration_hz.iter().fold((0.0, 0.0), |(y, x), &f| {
        let cl = ClosedLoop::at(gyro, f);
        (y + cl.w_yx.re, x + cl.w_xx.re)
    });
    let delta = y.atan2(x);
    grid.iter()
        .map(|&f| {
            let cl = ClosedLoop::at(gyro, f);
            let r = cl.w_yx * (delta.cos() - 1.0) - cl.w_xx * delta.sin();
            (r.norm() / cl.w_yx.norm(), f)
        })
        .fold(
            (0.0, grid[0]),
            |best, r| if r.0 > best.0 { r } else { best },
        )
}

/// A warning when the calibration frequencies leave a residual above 1 % of
/// W_y0 somewhere the study looks (its specs' bands, or a point's or sweep's
/// grid): the reduction still runs, but its floor may eat the spec.
pub fn residual_warning(study: &super::Study) -> Option<String> {
    let Reduction::AxisCorrected { calibration_hz } = &study.reduction else {
        return None;
    };
    // Where the study looks: its specs' bands when it has specs, else the grid.
    let sampled = study.kind.has_specs();
    let looked_at: Vec<f64> = study
        .grid
        .iter()
        .copied()
        .filter(|&f| {
            !sampled
                || study
                    .specs
                    .iter()
                    .any(|s| f >= s.band_hz.0 && f <= s.band_hz.1)
        })
        .collect();
    if looked_at.is_empty() {
        return None;
    }
    let (worst, at) = closed_form_residual(&study.gyro, calibration_hz, &looked_at);
    (worst > 0.01).then(|| {
        format!(
            "the axis-corrected reduction calibrated at {} Hz leaves a residual of {:.2} % \
             of W_y0 at {} Hz whatever the mounting (docs/model.md §9); a lower calibration \
             frequency leaves less",
            calibration_hz
                .iter()
                .map(|f| Compact(*f).to_string())
                .collect::<Vec<_>>()
                .join(", "),
            100.0 * worst,
            Compact(at)
        )
    })
}
