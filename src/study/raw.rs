//! The study file as written: serde structures that refuse unknown keys, with
//! spans kept on every quantity so that messages can point at the line.

use crate::model::metrics::Metric;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;
use std::fmt;
use toml::Spanned;

pub type Q = Spanned<RawQuantity>;

/// A quantity as written: `"5 deg"` or a bare number.
#[derive(Debug, Clone, PartialEq)]
pub enum RawQuantity {
    Text(String),
    Number(f64),
}

impl fmt::Display for RawQuantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RawQuantity::Text(s) => write!(f, "\"{s}\""),
            RawQuantity::Number(x) => write!(f, "{}", crate::units::Compact(*x)),
        }
    }
}

struct QuantityVisitor;

impl<'de> Visitor<'de> for QuantityVisitor {
    type Value = RawQuantity;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a quantity such as \"5 deg\" or a number")
    }
    fn visit_str<E: de::Error>(self, s: &str) -> Result<RawQuantity, E> {
        Ok(RawQuantity::Text(s.to_string()))
    }
    fn visit_f64<E: de::Error>(self, x: f64) -> Result<RawQuantity, E> {
        Ok(RawQuantity::Number(x))
    }
    fn visit_i64<E: de::Error>(self, x: i64) -> Result<RawQuantity, E> {
        Ok(RawQuantity::Number(x as f64))
    }
    fn visit_u64<E: de::Error>(self, x: u64) -> Result<RawQuantity, E> {
        Ok(RawQuantity::Number(x as f64))
    }
}

impl<'de> Deserialize<'de> for RawQuantity {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(QuantityVisitor)
    }
}

/// A count: an integer, or a float with an integral value such as 1e6.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawCount(pub u64);

impl<'de> Deserialize<'de> for RawCount {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawCount;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "a whole number such as 1000000 or 1e6")
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<RawCount, E> {
                u64::try_from(x)
                    .map(RawCount)
                    .map_err(|_| E::custom(format!("{x} is negative")))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<RawCount, E> {
                Ok(RawCount(x))
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<RawCount, E> {
                count_from_f64(x).map(RawCount).map_err(E::custom)
            }
        }
        d.deserialize_any(V)
    }
}

/// The largest count gyrotol reads, in messages.
pub const MAX_COUNT_TEXT: &str = "18446744073709551615 (2^64 − 1)";

/// A count written as a float (`1e6`): a whole number from 0 to 2^64 − 1, or why not.
pub fn count_from_f64(x: f64) -> Result<u64, String> {
    let shown = crate::units::Compact(x);
    if x.is_nan() || x.fract() != 0.0 {
        Err(format!("{shown} is not a whole number"))
    } else if x < 0.0 {
        Err(format!("{shown} is negative"))
    } else if x >= 18_446_744_073_709_551_616.0 {
        Err(format!(
            "{shown} is too large: the most is {MAX_COUNT_TEXT}"
        ))
    } else {
        Ok(x as u64)
    }
}

/// A seed: a whole number from 0 to 2^64 − 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawSeed(pub u64);

impl<'de> Deserialize<'de> for RawSeed {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawSeed;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "a seed: a whole number from 0 to 2^64 − 1")
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<RawSeed, E> {
                u64::try_from(x).map(RawSeed).map_err(|_| {
                    E::custom(format!(
                        "{x} is negative: a seed is a whole number from 0 to 2^64 − 1"
                    ))
                })
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<RawSeed, E> {
                Ok(RawSeed(x))
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<RawSeed, E> {
                count_from_f64(x).map(RawSeed).map_err(|why| {
                    E::custom(format!(
                        "{why}: a seed is a whole number from 0 to 2^64 − 1"
                    ))
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// `samples = 1000000` or `samples = "auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RawSamples {
    Count(u64),
    Auto,
}

impl<'de> Deserialize<'de> for RawSamples {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawSamples;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "a whole number of samples or \"auto\"")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<RawSamples, E> {
                if s == "auto" {
                    Ok(RawSamples::Auto)
                } else {
                    Err(E::custom(format!(
                        "\"{s}\" is neither a number nor \"auto\""
                    )))
                }
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<RawSamples, E> {
                RawCount::deserialize(de::value::I64Deserializer::<E>::new(x))
                    .map(|c| RawSamples::Count(c.0))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<RawSamples, E> {
                Ok(RawSamples::Count(x))
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<RawSamples, E> {
                RawCount::deserialize(de::value::F64Deserializer::<E>::new(x))
                    .map(|c| RawSamples::Count(c.0))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    /// One combination of factor values (what `gyrotol point` evaluates).
    Point,
    /// The paper's method: one factor at a time over a list of values.
    Sweep,
    MonteCarlo,
    Allocate,
    /// The uncertainty of the measured dynamic error (JCGM 100/101/102).
    Uncertainty,
    /// The shortest dwell per frequency that meets the specs with the noise.
    Dwell,
}

impl StudyKind {
    pub fn name(self) -> &'static str {
        match self {
            StudyKind::Point => "point",
            StudyKind::Sweep => "sweep",
            StudyKind::MonteCarlo => "monte_carlo",
            StudyKind::Allocate => "allocate",
            StudyKind::Uncertainty => "uncertainty",
            StudyKind::Dwell => "dwell",
        }
    }

    /// A study that draws samples of its random factors.
    pub fn is_sampled(self) -> bool {
        matches!(
            self,
            StudyKind::MonteCarlo | StudyKind::Allocate | StudyKind::Uncertainty | StudyKind::Dwell
        )
    }

    /// A study judged against specs (yields).
    pub fn has_specs(self) -> bool {
        matches!(
            self,
            StudyKind::MonteCarlo | StudyKind::Allocate | StudyKind::Dwell
        )
    }
}

/// The designs are the sampling layer's; a study names one.
pub use crate::sampling::design::DesignName;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BackendName {
    #[default]
    Auto,
    Gpu,
    Cpu,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHeader {
    pub name: String,
    pub kind: StudyKind,
    pub description: Option<String>,
    pub samples: Option<Spanned<RawSamples>>,
    pub seed: Option<Spanned<RawSeed>>,
    pub design: Option<Spanned<DesignName>>,
    pub backend: Option<Spanned<BackendName>>,
    /// With `samples = "auto"`: stop when the headline yield's 95 % half-width is this small.
    pub half_width: Option<Spanned<f64>>,
    /// With `samples = "auto"`: the most samples to draw.
    pub max_samples: Option<Spanned<RawCount>>,
    /// An uncertainty study's coverage probability: 0.95 or "95 %".
    pub probability: Option<Q>,
    /// An uncertainty study's significant digits of a standard uncertainty
    /// (JCGM 101 §7.9.2): the numerical tolerance of its results.
    pub digits: Option<Spanned<i64>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum PresetName {
    #[serde(rename = "MG-4")]
    Mg4,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGyro {
    pub preset: Option<PresetName>,
    /// H, A and m: values, or distributions across a lot (docs/model.md §10).
    pub angular_momentum: Option<Spanned<RawFactor>>,
    pub inertia: Option<Spanned<RawFactor>>,
    pub rotor_mass: Option<Spanned<RawFactor>>,
    pub range: Option<Q>,
    #[serde(rename = "loop")]
    pub loop_both: Option<RawLoop>,
    pub loop_x: Option<RawLoop>,
    pub loop_y: Option<RawLoop>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoefficientOrder {
    Ascending,
    Descending,
}

/// A zero or pole: `56` or `"56 Hz"` (real), or `{ freq = "190 Hz", damping = 0.47 }`
/// (a pair; without damping, a real corner). In the table form freq and damping
/// may each be a distribution across a lot.
#[derive(Debug, Clone)]
pub enum RawCorner {
    Real(RawQuantity),
    Table {
        freq: Spanned<RawFactor>,
        damping: Option<Spanned<RawFactor>>,
    },
}

impl<'de> Deserialize<'de> for RawCorner {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawCorner;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(
                    f,
                    "a frequency such as \"56 Hz\" or {{ freq = \"190 Hz\", damping = 0.47 }}"
                )
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<RawCorner, E> {
                QuantityVisitor.visit_str(s).map(RawCorner::Real)
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<RawCorner, E> {
                Ok(RawCorner::Real(RawQuantity::Number(x)))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<RawCorner, E> {
                Ok(RawCorner::Real(RawQuantity::Number(x as f64)))
            }
            fn visit_map<M: MapAccess<'de>>(self, m: M) -> Result<RawCorner, M::Error> {
                #[derive(Deserialize)]
                #[serde(deny_unknown_fields)]
                struct Table {
                    freq: Spanned<RawFactor>,
                    damping: Option<Spanned<RawFactor>>,
                }
                let p = Table::deserialize(de::value::MapAccessDeserializer::new(m))?;
                Ok(RawCorner::Table {
                    freq: p.freq,
                    damping: p.damping,
                })
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawLoop {
    /// K, s⁻¹. It and the corners may be distributions across a lot.
    pub gain: Option<Spanned<RawFactor>>,
    /// The MG-4 form: lag corner, filter corner and damping.
    pub lag: Option<Spanned<RawFactor>>,
    pub filter: Option<Spanned<RawFactor>>,
    pub filter_damping: Option<Spanned<RawFactor>>,
    /// A rational w(s): coefficients in s, SI, in the stated order.
    pub numerator: Option<Spanned<Vec<f64>>>,
    pub denominator: Option<Spanned<Vec<f64>>>,
    pub coefficients: Option<CoefficientOrder>,
    /// Zeros and poles in Hz, unity DC gain.
    pub zeros: Option<Spanned<Vec<RawCorner>>>,
    pub poles: Option<Spanned<Vec<RawCorner>>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisName {
    Vertical,
    Horizontal,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpName {
    Spin,
    Y,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCrossAxis {
    pub magnitude: Option<Q>,
    pub phase: Option<Q>,
    pub table_hz: Option<Spanned<Vec<f64>>>,
    pub table_magnitude: Option<Vec<Q>>,
    pub table_phase: Option<Vec<Q>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawBench {
    pub axis: Option<AxisName>,
    pub up: Option<UpName>,
    pub amplitude: Option<Q>,
    pub kappa: Option<Q>,
    pub tau: Option<Q>,
    pub cross_axis: Option<RawCrossAxis>,
    pub latitude: Option<Q>,
    pub azimuth: Option<Q>,
    /// The dwell per frequency: a time, or a number of periods.
    pub dwell: Option<Q>,
    pub dwell_cycles: Option<Spanned<f64>>,
    /// The dwell at the axis-corrected reduction's calibration frequencies.
    pub calibration_dwell: Option<Q>,
    pub sample_rate: Option<Q>,
    /// The time between two frequencies' dwells (the table settling).
    pub settle: Option<Q>,
}

/// `[noise]`: the outputs' measurement noise (docs/model.md §14).
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawNoise {
    pub density: Option<Q>,
    pub arw: Option<Q>,
    pub bias_instability: Option<Q>,
    pub quantization: Option<Q>,
    pub reference_density: Option<Q>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    Linear,
    Log,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawGrid {
    pub start: Option<Q>,
    pub stop: Option<Q>,
    pub points: Option<Spanned<RawCount>>,
    pub spacing: Option<Spacing>,
    pub hz: Option<Spanned<Vec<f64>>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistName {
    Constant,
    Uniform,
    Normal,
    TruncatedNormal,
    Triangular,
    Lognormal,
}

impl DistName {
    /// The name as a study writes it: `truncated_normal`.
    pub fn key(self) -> &'static str {
        match self {
            DistName::Constant => "constant",
            DistName::Uniform => "uniform",
            DistName::Normal => "normal",
            DistName::TruncatedNormal => "truncated_normal",
            DistName::Triangular => "triangular",
            DistName::Lognormal => "lognormal",
        }
    }
}

/// A factor's distribution as written; which keys are needed depends on `dist`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawDistribution {
    pub dist: Option<DistName>,
    pub value: Option<Q>,
    pub min: Option<Q>,
    pub max: Option<Q>,
    pub mean: Option<Q>,
    pub sd: Option<Q>,
    pub mode: Option<Q>,
    pub median: Option<Q>,
    pub sigma: Option<Spanned<f64>>,
    pub tol: Option<Q>,
    pub nominal: Option<Q>,
}

/// A `[defects]` entry: a value, or a distribution table.
#[derive(Debug, Clone)]
pub enum RawFactor {
    Value(RawQuantity),
    Distribution(Box<RawDistribution>),
}

impl<'de> Deserialize<'de> for RawFactor {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawFactor;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(
                    f,
                    "a value such as \"5 deg\" or a distribution such as \
                     {{ dist = \"uniform\", min = \"-5 deg\", max = \"5 deg\" }}"
                )
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<RawFactor, E> {
                QuantityVisitor.visit_str(s).map(RawFactor::Value)
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<RawFactor, E> {
                Ok(RawFactor::Value(RawQuantity::Number(x)))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<RawFactor, E> {
                Ok(RawFactor::Value(RawQuantity::Number(x as f64)))
            }
            fn visit_map<M: MapAccess<'de>>(self, m: M) -> Result<RawFactor, M::Error> {
                RawDistribution::deserialize(de::value::MapAccessDeserializer::new(m))
                    .map(|d| RawFactor::Distribution(Box::new(d)))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpec {
    /// How outputs name this spec; the metric's name by default.
    pub name: Option<Spanned<String>>,
    pub metric: Option<Metric>,
    pub max_error: Q,
    pub band: Option<Spanned<Vec<Q>>>,
    /// A fraction, 0.9973, or a percentage, "99.73 %".
    pub probability: Option<Q>,
}

/// `[spec]` (one table) or `[[spec]]` (an array of tables).
#[derive(Debug)]
pub struct RawSpecs {
    pub list: Vec<RawSpec>,
    /// Written as `[[spec]]`: keys are named `spec[i].…` in messages.
    pub array: bool,
}

impl<'de> Deserialize<'de> for RawSpecs {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawSpecs;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "a [spec] table or [[spec]] tables")
            }
            fn visit_map<M: MapAccess<'de>>(self, m: M) -> Result<RawSpecs, M::Error> {
                RawSpec::deserialize(de::value::MapAccessDeserializer::new(m)).map(|s| RawSpecs {
                    list: vec![s],
                    array: false,
                })
            }
            fn visit_seq<S: de::SeqAccess<'de>>(self, mut seq: S) -> Result<RawSpecs, S::Error> {
                let mut list = Vec::new();
                while let Some(s) = seq.next_element::<RawSpec>()? {
                    list.push(s);
                }
                Ok(RawSpecs { list, array: true })
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSweep {
    pub name: Option<Spanned<String>>,
    pub factor: Spanned<String>,
    pub values: Spanned<Vec<Q>>,
    /// Values held for this case only, on top of `[defects]`.
    pub set: Option<BTreeMap<String, Q>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlotQuantity {
    /// |W_y0/W_xx| (the seed's Fig. 1).
    TransferRatio,
    /// |W_y0|, Re and Im (Fig. 3).
    DynamicError,
    ErrComplex,
    ErrMagnitude,
    ErrPhaseDeg,
    /// |e|, per unit input rate.
    ErrAbsolute,
    /// |e_drift|·Ω0 in °/h (Fig. 7).
    DriftDegH,
    /// σ/|W_y0|: the noise of Re and of Im of the measured Ŵ_y, relative.
    #[serde(rename = "noise")]
    NoiseRelative,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlot {
    pub file: Spanned<String>,
    pub title: Option<String>,
    pub quantity: PlotQuantity,
    pub cases: Option<Vec<Spanned<String>>>,
    /// Frequencies at which each line's value is printed on the chart.
    pub mark_hz: Option<Spanned<Vec<f64>>>,
    /// Print each line's maximum and where it occurs.
    pub mark_max: Option<bool>,
    /// Logarithmic value axis.
    pub log_y: Option<Spanned<bool>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawOutputs {
    pub dir: Option<String>,
    /// How many samples `samples.parquet` keeps.
    pub samples: Option<Spanned<RawCount>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawAllocation {
    /// Cost weights w_i of holding each factor tighter (default 1).
    pub weights: Option<BTreeMap<String, Spanned<f64>>>,
    /// Samples per yield evaluation in the searches.
    pub samples: Option<Spanned<RawCount>>,
    /// Samples of the independent verification runs.
    pub verify_samples: Option<Spanned<RawCount>>,
    /// Relative bisection tolerance on each tolerance.
    pub rel_tol: Option<Spanned<f64>>,
    /// The factors the joint and cost-weighted searches allocate (default: every random factor).
    pub factors: Option<Vec<Spanned<String>>>,
    /// How far the joint and cost-weighted searches may relax a tolerance, × its study value.
    pub max_relax: Option<Spanned<f64>>,
    /// The cost of one second of bench time, in the units of the weights: the
    /// cost-weighted search then trades tolerance against the dwell.
    pub bench_time_weight: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawSensitivity {
    /// Base samples N of the A and B matrices.
    pub samples: Option<Spanned<RawCount>>,
    /// Bootstrap resamples for the intervals.
    pub bootstrap: Option<Spanned<RawCount>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStudy {
    pub study: RawHeader,
    pub gyro: Option<RawGyro>,
    pub bench: Option<RawBench>,
    pub grid: Option<RawGrid>,
    pub defects: Option<BTreeMap<String, Spanned<RawFactor>>>,
    pub spec: Option<RawSpecs>,
    pub sweep: Option<Vec<RawSweep>>,
    pub plot: Option<Vec<RawPlot>>,
    pub outputs: Option<RawOutputs>,
    pub allocation: Option<RawAllocation>,
    pub sensitivity: Option<RawSensitivity>,
    pub reduction: Option<RawReduction>,
    /// `"alpha1, alpha2" = 0.6`: correlated random factors.
    pub correlation: Option<BTreeMap<String, Spanned<f64>>>,
    pub noise: Option<RawNoise>,
}

/// `[reduction]`: how the bench record becomes the estimate (docs/model.md §6, §9).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReduction {
    pub method: Option<Spanned<ReductionMethod>>,
    /// Calibration frequencies of the axis-corrected reduction.
    pub calibration: Option<Spanned<Vec<Q>>>,
    /// Or the grid points within a band.
    pub calibration_band: Option<Spanned<Vec<Q>>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReductionMethod {
    /// The paper's estimate Ŵ_y = ŷ.
    #[default]
    Direct,
    /// φ̂ from the calibration frequencies, then the outputs turned back by it.
    AxisCorrected,
}
