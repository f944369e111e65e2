//! `[noise]` and the dwell keys of `[bench]`: how long the bench measures each
//! frequency and what noise its outputs carry (docs/model.md §14).

use super::raw::{RawBench, RawNoise, RawQuantity, Q};
use super::source::Source;
use crate::error::Result;
use crate::model::noise::{density_from_arw, whole_periods, OutputNoise, Quantization};
use crate::units::{self, Kind};

/// How long each frequency is measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dwell {
    /// A time, rounded up to whole periods at each frequency.
    Seconds(f64),
    /// A number of periods.
    Cycles(f64),
}

/// The measurement's noise and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Each output's noise (the same model on both); None: noiseless.
    pub noise: Option<OutputNoise>,
    /// The reference channel's white noise density, rad/s/√Hz (0: noiseless).
    pub reference_density: f64,
    /// None: no dwell given (a noiseless study needs none).
    pub dwell: Option<Dwell>,
    /// The calibration frequencies' dwell, s (None: their own `dwell`).
    pub calibration_dwell: Option<f64>,
    pub sample_rate: Option<f64>,
    /// Settling time per frequency step, s.
    pub settle: f64,
}

impl Measurement {
    /// Noiseless, no dwell: today's model.
    pub const NONE: Measurement = Measurement {
        noise: None,
        reference_density: 0.0,
        dwell: None,
        calibration_dwell: None,
        sample_rate: None,
        settle: 0.0,
    };

    pub fn is_noisy(&self) -> bool {
        self.noise.is_some_and(|n| !n.is_zero()) || self.reference_density > 0.0
    }

    /// The dwell at `freq_hz`, whole periods; 0 without a dwell.
    pub fn dwell_at(&self, freq_hz: f64) -> f64 {
        match self.dwell {
            None => 0.0,
            Some(Dwell::Seconds(t)) => whole_periods(t, freq_hz),
            Some(Dwell::Cycles(n)) => n / freq_hz,
        }
    }

    /// The measurement with every dwell, the calibration's too, times `scale`
    /// (a number of periods rounded up to a whole one).
    pub fn with_dwell_scale(&self, scale: f64) -> Measurement {
        Measurement {
            dwell: self.dwell.map(|d| match d {
                Dwell::Seconds(t) => Dwell::Seconds(t * scale),
                Dwell::Cycles(n) => Dwell::Cycles((n * scale).ceil().max(1.0)),
            }),
            calibration_dwell: self.calibration_dwell.map(|t| t * scale),
            ..self.clone()
        }
    }

    /// The dwell at a calibration frequency, whole periods.
    pub fn calibration_dwell_at(&self, freq_hz: f64) -> f64 {
        match self.calibration_dwell {
            Some(t) => whole_periods(t, freq_hz),
            None => self.dwell_at(freq_hz),
        }
    }

    /// σ of Re and of Im of one output's noise at `freq_hz` over `dwell_s`,
    /// in units of W, with the reference's share where it is noisy: Ŵ =
    /// Â/Â_ref moves by n/Ω0 − W n_ref/Ω0, whose parts add in variance (the
    /// reference's noise is independent of the output's; its share grows with
    /// |W|, at most 1).
    pub fn sigma(&self, freq_hz: f64, dwell_s: f64, amplitude: f64, w_abs: f64) -> f64 {
        if dwell_s <= 0.0 {
            return 0.0;
        }
        let output = self
            .noise
            .map_or(0.0, |n| n.amplitude_sigma(freq_hz, dwell_s, amplitude));
        let reference = self.reference_density / (amplitude * dwell_s.sqrt()) * w_abs;
        output.hypot(reference)
    }

    /// The test's duration over `grid` (and the calibration frequencies not
    /// on it): each frequency's dwell and a settling time per frequency.
    pub fn duration(&self, grid: &[f64], calibration: &[f64]) -> f64 {
        self.duration_with(grid, &|_, f| self.dwell_at(f), calibration, &|f| {
            self.calibration_dwell_at(f)
        })
    }

    /// `duration` with the dwells `dwell(i, grid[i])` and `calibration_dwell(f)`.
    pub fn duration_with(
        &self,
        grid: &[f64],
        dwell: &dyn Fn(usize, f64) -> f64,
        calibration: &[f64],
        calibration_dwell: &dyn Fn(f64) -> f64,
    ) -> f64 {
        let extra = calibration.iter().filter(|f| !grid.contains(f));
        let dwell: f64 = grid
            .iter()
            .enumerate()
            .map(|(i, &f)| dwell(i, f))
            .sum::<f64>()
            + extra.clone().map(|&f| calibration_dwell(f)).sum::<f64>();
        dwell + self.settle * (grid.len() + extra.count()) as f64
    }
}

/// `[noise]` and the dwell keys, checked against the grid (`grid`, ascending)
/// and the calibration frequencies.
pub fn measurement(
    noise: Option<&RawNoise>,
    bench: &RawBench,
    grid: &[f64],
    calibration: &[f64],
    source: &Source,
) -> Result<Measurement> {
    let time = |key: &str, q: &Q| -> Result<f64> {
        let t = source.si(key, q, Kind::Time)?;
        if t > 0.0 {
            Ok(t)
        } else {
            Err(source.invalid(Some(q.span()), key, q.get_ref(), "must be positive"))
        }
    };
    let lowest = grid
        .iter()
        .chain(calibration)
        .fold(f64::INFINITY, |a, &b| a.min(b));
    let highest = grid
        .iter()
        .chain(calibration)
        .fold(0.0f64, |a, &b| a.max(b));
    let dwell = match (&bench.dwell, &bench.dwell_cycles) {
        (Some(_), Some(c)) => {
            return Err(source.invalid(
                Some(c.span()),
                "bench.dwell_cycles",
                c.get_ref(),
                "give the dwell once: as a time (`dwell`) or as periods (`dwell_cycles`)",
            ))
        }
        (Some(q), None) => {
            let t = time("bench.dwell", q)?;
            // Shorter than one period at the lowest frequency: the correlation
            // has no whole period there (rounding it up would hide a typo).
            if t * lowest < 1.0 - 1e-9 {
                return Err(source.invalid(
                    Some(q.span()),
                    "bench.dwell",
                    q.get_ref(),
                    format!(
                        "is shorter than one period at {} ({} s): the correlation \
                         needs whole periods",
                        crate::error::format_hz(lowest),
                        units::sig(1.0 / lowest, 3)
                    ),
                ));
            }
            Some(Dwell::Seconds(t))
        }
        (None, Some(c)) => {
            let n = *c.get_ref();
            if !n.is_finite() || n < 1.0 || n.fract() != 0.0 || n > 1e9 {
                return Err(source.invalid(
                    Some(c.span()),
                    "bench.dwell_cycles",
                    c.get_ref(),
                    "must be a whole number of periods, at least 1",
                ));
            }
            Some(Dwell::Cycles(n))
        }
        (None, None) => None,
    };
    let calibration_dwell = match &bench.calibration_dwell {
        None => None,
        Some(q) => {
            let t = time("bench.calibration_dwell", q)?;
            if calibration.is_empty() {
                return Err(source.invalid(
                    Some(q.span()),
                    "bench.calibration_dwell",
                    q.get_ref(),
                    "belongs to the axis-corrected reduction's calibration frequencies; \
                     this study has none ([reduction] method = \"axis_corrected\")",
                ));
            }
            if let Some(&f) = calibration.iter().find(|&&f| t * f < 1.0 - 1e-9) {
                return Err(source.invalid(
                    Some(q.span()),
                    "bench.calibration_dwell",
                    q.get_ref(),
                    format!(
                        "is shorter than one period at the calibration frequency {}",
                        crate::error::format_hz(f)
                    ),
                ));
            }
            Some(t)
        }
    };
    let sample_rate = match &bench.sample_rate {
        None => None,
        Some(q) => {
            let fs = source.si("bench.sample_rate", q, Kind::Frequency)?;
            if fs <= 2.0 * highest {
                return Err(source.invalid(
                    Some(q.span()),
                    "bench.sample_rate",
                    q.get_ref(),
                    format!(
                        "must exceed twice the highest frequency measured ({}): \
                         below it the record aliases",
                        crate::error::format_hz(highest)
                    ),
                ));
            }
            Some(fs)
        }
    };
    let settle = match &bench.settle {
        None => 0.0,
        Some(q) => non_negative_value(
            source,
            q,
            "bench.settle",
            source.si("bench.settle", q, Kind::Time)?,
        )?,
    };
    let mut m = Measurement {
        dwell,
        calibration_dwell,
        sample_rate,
        settle,
        ..Measurement::NONE
    };
    let Some(raw) = noise else {
        return Ok(m);
    };
    let header = source.header("noise");
    let non_negative = |key: &str, q: &Q, kind: Kind| -> Result<f64> {
        non_negative_value(source, q, key, source.si(key, q, kind)?)
    };
    let density = match (&raw.density, &raw.arw) {
        (Some(_), Some(a)) => {
            return Err(source.invalid(
                Some(a.span()),
                "noise.arw",
                a.get_ref(),
                "give the white noise once: as a density or as an angle random walk",
            ))
        }
        (Some(q), None) => non_negative("noise.density", q, Kind::RateDensity)?,
        (None, Some(q)) => density_from_arw(non_negative("noise.arw", q, Kind::AngleRandomWalk)?),
        (None, None) => 0.0,
    };
    let bias_instability = match &raw.bias_instability {
        Some(q) => non_negative("noise.bias_instability", q, Kind::AngularRate)?,
        None => 0.0,
    };
    let quantization = match &raw.quantization {
        None => Quantization::None,
        Some(q) => {
            let key = "noise.quantization";
            let Some(fs) = sample_rate else {
                return Err(source.invalid(
                    Some(q.span()),
                    key,
                    q.get_ref(),
                    "a quantization's noise depends on the sample rate: give [bench] sample_rate",
                ));
            };
            // An angle per pulse, or a rate per count: the unit decides.
            let text = match q.get_ref() {
                RawQuantity::Text(t) => t.as_str(),
                RawQuantity::Number(_) => "",
            };
            if let Ok(v) = units::parse(text, Kind::Angle) {
                Quantization::Angle {
                    step: non_negative_value(source, q, key, v.si)?,
                    sample_rate: fs,
                }
            } else if let Ok(v) = units::parse(text, Kind::AngularRate) {
                Quantization::Rate {
                    step: non_negative_value(source, q, key, v.si)?,
                    sample_rate: fs,
                }
            } else {
                return Err(source.invalid(
                    Some(q.span()),
                    key,
                    q.get_ref(),
                    "an angle per pulse (\"1 arcsec\") or a rate per count (\"0.001 deg/s\")",
                ));
            }
        }
    };
    m.reference_density = match &raw.reference_density {
        Some(q) => non_negative("noise.reference_density", q, Kind::RateDensity)?,
        None => 0.0,
    };
    m.noise = Some(OutputNoise {
        density,
        bias_instability,
        quantization,
    });
    if m.is_noisy() && m.dwell.is_none() {
        return Err(source.invalid(
            header,
            "bench.dwell",
            "(missing)",
            "a noise averages down over the dwell: give [bench] dwell (a time) or dwell_cycles",
        ));
    }
    Ok(m)
}

fn non_negative_value(source: &Source, q: &Q, key: &str, v: f64) -> Result<f64> {
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(source.invalid(Some(q.span()), key, q.get_ref(), "must not be negative"))
    }
}

/// A warning per calibration frequency whose signal, |Re W_xx| (what φ̂
/// divides by), is not well above its noise: φ̂ is then mostly noise.
pub fn calibration_warnings(
    m: &Measurement,
    amplitude: f64,
    calibration: &[(f64, f64)],
) -> Vec<String> {
    calibration
        .iter()
        .filter_map(|&(f, re_w_xx)| {
            let sigma = m.sigma(f, m.calibration_dwell_at(f), amplitude, 0.0);
            let ratio = re_w_xx.abs() / sigma;
            (sigma > 0.0 && ratio < CALIBRATION_SIGNAL_TO_NOISE).then(|| {
                format!(
                    "the calibration at {} has a signal only {} times its noise \
                     (|Re W_xx| = {}, σ = {}): φ̂ is mostly noise; dwell longer there \
                     (bench.calibration_dwell) or calibrate at another frequency",
                    crate::error::format_hz(f),
                    units::sig(ratio, 2),
                    units::sig(re_w_xx.abs(), 3),
                    units::sig(sigma, 3)
                )
            })
        })
        .collect()
}

/// Below this |Re W_xx|/σ a calibration's φ̂ has a spread above 1/10 rad.
const CALIBRATION_SIGNAL_TO_NOISE: f64 = 10.0;
