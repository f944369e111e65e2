//! `[spec]`, sampling in `[study]`, `[outputs]`, `[allocation]`, `[sensitivity]`.

use super::defects::Defects;
use super::raw::{
    DesignName, RawAllocation, RawHeader, RawOutputs, RawQuantity, RawSamples, RawSensitivity,
    RawSpec, RawSpecs, Q,
};
use super::source::Source;
use crate::error::{Error, Result};
use crate::model::factors::Factor;
use crate::model::metrics::{Metric, DEG_PER_HOUR};
use crate::stats::sobol_indices;
use crate::units::{Compact, Kind};
use std::collections::BTreeMap;
use std::path::PathBuf;

pub use crate::limits::MAX_SPECS;

/// What the measurement must achieve: metric ≤ max_error over the band. A
/// study's specs are met jointly, at one probability.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// How outputs name it: the `name` key, else the metric's name (made unique).
    pub name: String,
    pub metric: Metric,
    /// In the metric's unit: a fraction (complex, magnitude, absolute), degrees
    /// (phase) or °/h (drift).
    pub max_error: f64,
    pub band_hz: (f64, f64),
    pub probability: f64,
}

impl Spec {
    /// The spec a study without `[spec]` gets: 5 % complex over the whole grid.
    pub fn default_for(grid: &[f64]) -> Spec {
        Spec {
            name: Metric::Complex.name().into(),
            metric: Metric::Complex,
            max_error: 0.05,
            band_hz: (grid[0], grid[grid.len() - 1]),
            probability: 0.9973,
        }
    }

    /// An absolute spec's limit as a rate at the bench amplitude (rad/s), to
    /// print beside the fraction in the units it was likely written in; None
    /// for the other metrics.
    pub fn max_rate(&self, amplitude: f64) -> Option<f64> {
        (self.metric == Metric::Absolute).then_some(self.max_error * amplitude)
    }
}

/// The study's specs: `[spec]` or each `[[spec]]`, in order (the default spec
/// when there is none). `amplitude` (rad/s) turns an absolute error given as a
/// rate into a fraction of the input.
pub fn specs(
    raw: Option<&RawSpecs>,
    grid: &[f64],
    amplitude: f64,
    source: &Source,
) -> Result<Vec<Spec>> {
    let Some(raw) = raw else {
        return Ok(vec![Spec::default_for(grid)]);
    };
    let at = |i: usize| {
        if raw.array {
            format!("spec[{i}]")
        } else {
            "spec".to_string()
        }
    };
    if raw.list.is_empty() {
        return Err(source.invalid(
            source.header("spec"),
            "spec",
            "(none)",
            "give at least one [[spec]]",
        ));
    }
    if raw.list.len() > MAX_SPECS {
        return Err(source.invalid(
            source.header("spec"),
            "spec",
            format!("{} specs", raw.list.len()),
            format!("a study holds at most {MAX_SPECS}"),
        ));
    }
    // One probability for the joint requirement: given once or more, never two values.
    // A fraction, or a percentage ("99.73 %" is the float 0.9973: units::parse).
    let given: Vec<(usize, &Q, f64)> = raw
        .list
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.probability.as_ref().map(|q| (i, q)))
        .map(|(i, q)| {
            let key = format!("{}.probability", at(i));
            Ok((i, q, source.si(&key, q, Kind::Dimensionless)?))
        })
        .collect::<Result<_>>()?;
    let Some(&(first_at, first, p)) = given.first() else {
        return Err(source.invalid(
            source.header("spec"),
            &format!("{}.probability", at(0)),
            "(missing)",
            "give the probability the spec must be met with, e.g. probability = 0.9973",
        ));
    };
    if !(p > 0.0 && p < 1.0) {
        // 1 < p < 100 is most likely a percentage written as a number.
        let reason = if p > 1.0 && p < 100.0 {
            format!(
                "a probability is a fraction between 0 and 1: write \"{} %\" for {} per cent",
                Compact(p),
                Compact(p)
            )
        } else {
            "must lie strictly between 0 and 1 (0 % and 100 %)".to_string()
        };
        return Err(source.invalid(
            Some(first.span()),
            &format!("{}.probability", at(first_at)),
            first.get_ref(),
            reason,
        ));
    }
    if let Some((i, other, _)) = given.iter().find(|(_, _, q)| *q != p) {
        return Err(source.invalid(
            Some(other.span()),
            &format!("{}.probability", at(*i)),
            other.get_ref(),
            format!(
                "the specs are met jointly, at one probability: {}.probability is {p}; \
                 give it once, or the same in every [[spec]]",
                at(first_at)
            ),
        ));
    }
    let mut out: Vec<Spec> = Vec::new();
    for (i, r) in raw.list.iter().enumerate() {
        let spec = one_spec(r, &at(i), grid, amplitude, p, source)?;
        if let Some(n) = &r.name {
            // Against the names given before it: unnamed specs are numbered
            // around the given names afterwards.
            let given = out.iter().zip(&raw.list).filter(|(_, r)| r.name.is_some());
            if given.map(|(s, _)| s).any(|s| s.name == spec.name) {
                return Err(source.invalid(
                    Some(n.span()),
                    &format!("{}.name", at(i)),
                    format!("{:?}", n.get_ref()),
                    "names another spec too; give each spec its own name",
                ));
            }
        }
        out.push(spec);
    }
    // Unnamed specs take their metric's name, numbered in order where it repeats.
    let mut taken: Vec<String> = raw
        .list
        .iter()
        .zip(&out)
        .filter(|(r, _)| r.name.is_some())
        .map(|(_, s)| s.name.clone())
        .collect();
    for (r, spec) in raw.list.iter().zip(out.iter_mut()) {
        if r.name.is_none() {
            let base = spec.name.clone();
            let mut name = base.clone();
            let mut k = 2;
            while taken.contains(&name) {
                name = format!("{base}_{k}");
                k += 1;
            }
            taken.push(name.clone());
            spec.name = name;
        }
    }
    Ok(out)
}

fn one_spec(
    raw: &RawSpec,
    at: &str,
    grid: &[f64],
    amplitude: f64,
    probability: f64,
    source: &Source,
) -> Result<Spec> {
    let whole = (grid[0], grid[grid.len() - 1]);
    let metric = raw.metric.unwrap_or_default();
    let key = format!("{at}.max_error");
    let max_error = match metric {
        Metric::Phase => source.si(&key, &raw.max_error, Kind::Angle)?.to_degrees(),
        Metric::Drift => {
            if let RawQuantity::Number(x) = raw.max_error.get_ref() {
                return Err(source.invalid(
                    Some(raw.max_error.span()),
                    &key,
                    Compact(*x),
                    format!(
                        "a drift needs a rate with its unit, such as \"{} deg/h\"",
                        Compact(*x)
                    ),
                ));
            }
            source.si(&key, &raw.max_error, Kind::AngularRate)? * DEG_PER_HOUR
        }
        // An absolute error is a fraction of the input rate, or a rate at the bench amplitude.
        Metric::Absolute => match raw.max_error.get_ref() {
            RawQuantity::Text(t) if crate::units::parse(t, Kind::AngularRate).is_ok() => {
                source.si(&key, &raw.max_error, Kind::AngularRate)? / amplitude
            }
            _ => source.fraction(&key, &raw.max_error).map_err(|e| match e {
                Error::Invalid {
                    location,
                    key,
                    value,
                    reason,
                } => Error::Invalid {
                    location,
                    key,
                    value,
                    reason: format!(
                        "{reason}; or a rate at the bench amplitude, such as \"0.25 deg/s\""
                    ),
                },
                other => other,
            })?,
        },
        Metric::Complex | Metric::Magnitude => source.fraction(&key, &raw.max_error)?,
    };
    if !(max_error.is_finite() && max_error > 0.0) {
        return Err(source.invalid(
            Some(raw.max_error.span()),
            &key,
            raw.max_error.get_ref(),
            "must be positive",
        ));
    }
    let name = match &raw.name {
        None => metric.name().to_string(),
        Some(n) => {
            let text = n.get_ref().as_str();
            let ok = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
            // It names columns (`band_worst_<name>`): an identifier.
            if text.is_empty() || text.len() > 64 || !text.chars().all(ok) {
                return Err(source.invalid(
                    Some(n.span()),
                    &format!("{at}.name"),
                    format!("{:?}", n.get_ref()),
                    "a spec's name is 1 to 64 letters, digits, `_` or `-` (it names columns)",
                ));
            }
            text.to_string()
        }
    };
    let band_hz = match &raw.band {
        None => whole,
        Some(band) => {
            let list = band.get_ref();
            let key = format!("{at}.band");
            if list.len() != 2 {
                return Err(source.invalid(
                    Some(band.span()),
                    &key,
                    format!("{} values", list.len()),
                    "give two frequencies: [low, high]",
                ));
            }
            let lo = source.si(&format!("{key}[0]"), &list[0], Kind::Frequency)?;
            let hi = source.si(&format!("{key}[1]"), &list[1], Kind::Frequency)?;
            if lo.is_nan() || lo <= 0.0 || hi < lo {
                return Err(source.invalid(
                    Some(band.span()),
                    &key,
                    format!("[{} Hz, {} Hz]", Compact(lo), Compact(hi)),
                    "needs 0 < low ≤ high",
                ));
            }
            // The headline covers the band; a band the grid does not cover
            // would report on less than the spec asks, so it is refused.
            let span_text = format!(
                "the grid spans {} to {} Hz",
                Compact(whole.0),
                Compact(whole.1)
            );
            if !grid.iter().any(|&f| f >= lo && f <= hi) {
                return Err(source.invalid(
                    Some(band.span()),
                    &key,
                    format!("[{} Hz, {} Hz]", Compact(lo), Compact(hi)),
                    format!("holds no grid frequency ({span_text})"),
                ));
            }
            if lo < whole.0 || hi > whole.1 {
                return Err(source.invalid(
                    Some(band.span()),
                    &key,
                    format!("[{} Hz, {} Hz]", Compact(lo), Compact(hi)),
                    format!(
                        "reaches beyond the grid ({span_text}); narrow the band \
                         or widen [grid] to cover it"
                    ),
                ));
            }
            (lo, hi)
        }
    };
    Ok(Spec {
        name,
        metric,
        max_error,
        band_hz,
        probability,
    })
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Samples {
    Fixed(u64),
    /// Draw until the headline yield's 95 % half-width ≤ `half_width`, at most `max`.
    Auto {
        half_width: f64,
        max: u64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    pub samples: Samples,
    pub seed: u64,
    pub design: DesignName,
    /// `study.half_width` and `study.max_samples` (or their defaults): what
    /// `samples = "auto"` and `--samples auto` stop at.
    pub half_width: f64,
    pub max_samples: u64,
}

pub const DEFAULT_HALF_WIDTH: f64 = 1e-3;
pub const DEFAULT_MAX_SAMPLES: u64 = 100_000_000;

pub const DEFAULT_SEED: u64 = 2022;
pub const DEFAULT_SAMPLES: u64 = 1_000_000;

pub fn sampling(raw: &RawHeader, source: &Source) -> Result<Sampling> {
    let half_width = match &raw.half_width {
        Some(h) => {
            let v = *h.get_ref();
            if !(v > 0.0 && v < 0.5) {
                return Err(source.invalid(
                    Some(h.span()),
                    "study.half_width",
                    v,
                    "must lie between 0 and 0.5",
                ));
            }
            v
        }
        None => DEFAULT_HALF_WIDTH,
    };
    let max = match &raw.max_samples {
        Some(m) => {
            if m.get_ref().0 == 0 {
                return Err(source.invalid(
                    Some(m.span()),
                    "study.max_samples",
                    0,
                    "must be at least 1",
                ));
            }
            m.get_ref().0
        }
        None => DEFAULT_MAX_SAMPLES,
    };
    let samples = match raw.samples.as_ref().map(|s| (*s.get_ref(), s.span())) {
        None => Samples::Fixed(DEFAULT_SAMPLES),
        Some((RawSamples::Count(0), span)) => {
            return Err(source.invalid(Some(span), "study.samples", 0, "must be at least 1"))
        }
        Some((RawSamples::Count(n), _)) => Samples::Fixed(n),
        Some((RawSamples::Auto, _)) => Samples::Auto { half_width, max },
    };
    Ok(Sampling {
        samples,
        seed: raw.seed.as_ref().map_or(DEFAULT_SEED, |s| s.get_ref().0),
        design: raw
            .design
            .as_ref()
            .map(|d| *d.get_ref())
            .unwrap_or_default(),
        half_width,
        max_samples: max,
    })
}

#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    pub dir: PathBuf,
    /// How many samples `samples.parquet` keeps.
    pub samples: u64,
    /// Where `outputs.samples` was written (file:line:column), if it was.
    pub samples_at: Option<String>,
}

pub fn outputs(raw: Option<&RawOutputs>, stem: &str, source: &Source) -> Result<Outputs> {
    if let Some(dir) = raw
        .and_then(|r| r.dir.as_ref())
        .filter(|d| d.trim().is_empty())
    {
        return Err(source.invalid(
            None,
            "outputs.dir",
            format!("{dir:?}"),
            format!("name a directory, such as \"results/{stem}\" (the default)"),
        ));
    }
    let dir = raw
        .and_then(|r| r.dir.clone())
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("results").join(stem));
    let samples = match raw.and_then(|r| r.samples.as_ref()) {
        Some(s) if s.get_ref().0 > 10_000_000 => {
            return Err(source.invalid(
                Some(s.span()),
                "outputs.samples",
                s.get_ref().0,
                "keep at most 10000000 samples",
            ))
        }
        Some(s) => s.get_ref().0,
        None => 10_000,
    };
    let samples_at = raw
        .and_then(|r| r.samples.as_ref())
        .map(|s| source.at(Some(s.span())));
    Ok(Outputs {
        dir,
        samples,
        samples_at,
    })
}

#[derive(Debug, Clone, PartialEq)]
pub struct AllocationSettings {
    /// Cost weight per factor; factors not named weigh 1.
    pub weights: BTreeMap<Factor, f64>,
    /// The factors the joint and weighted searches move; None: every random factor.
    pub factors: Option<Vec<Factor>>,
    pub max_relax: f64,
    pub samples: u64,
    pub verify_samples: u64,
    pub rel_tol: f64,
    /// The cost of a second of bench time beside the weights (None: the dwell
    /// is the study's, not traded).
    pub bench_time_weight: Option<f64>,
}

impl AllocationSettings {
    /// Whether the joint and weighted searches move `factor`: those the study
    /// names, or by default every random factor but a lot's (the engineer cannot
    /// tighten the lot: its factors are only reported unless named).
    pub fn allocates(&self, factor: Factor) -> bool {
        allocates(self.factors.as_deref(), factor)
    }
}

fn allocates(factors: Option<&[Factor]>, factor: Factor) -> bool {
    factors.map_or(factor.lot().is_none(), |list| list.contains(&factor))
}

/// The fewest samples whose yield's Wilson 95 % lower bound can reach
/// `probability` at all: with every sample passing the bound is n/(n + z²), so
/// n ≥ p z²/(1 − p) (1419 for 0.9973).
pub fn fewest_samples_to_pass(probability: f64) -> u64 {
    let z2 = crate::stats::interval::Z95 * crate::stats::interval::Z95;
    (probability * z2 / (1.0 - probability)).ceil() as u64
}

pub fn allocation(
    raw: Option<&RawAllocation>,
    defects: &Defects,
    probability: f64,
    source: &Source,
) -> Result<AllocationSettings> {
    let raw_default = RawAllocation::default();
    let raw = raw.unwrap_or(&raw_default);
    let mut weights = BTreeMap::new();
    let mut weighed = Vec::new();
    for (key, w) in raw.weights.iter().flatten() {
        let k = format!("allocation.weights.{key}");
        let Some(factor) = Factor::from_any_key(key) else {
            return Err(source.invalid(
                Some(w.span()),
                &k,
                w.get_ref(),
                format!("unknown factor `{key}`"),
            ));
        };
        if !defects
            .get(factor)
            .is_some_and(|d| d.distribution.is_random())
        {
            return Err(source.invalid(
                Some(w.span()),
                &k,
                w.get_ref(),
                format!("`{key}` is not a random factor of this study"),
            ));
        }
        let v = *w.get_ref();
        if !(v.is_finite() && v > 0.0) {
            return Err(source.invalid(Some(w.span()), &k, v, "weights must be positive"));
        }
        weights.insert(factor, v);
        weighed.push((factor, key.clone(), w.span(), v));
    }
    let count =
        |key: &str, v: &Option<toml::Spanned<super::raw::RawCount>>, default: u64| -> Result<u64> {
            let fewest = fewest_samples_to_pass(probability).max(100);
            match v {
                Some(c) if c.get_ref().0 < fewest => Err(source.invalid(
                    Some(c.span()),
                    key,
                    c.get_ref().0,
                    format!(
                        "with probability {probability} a yield's 95 % lower bound reaches it \
                         only from {fewest} samples on (even when every sample passes): \
                         use at least that many, better ten times more"
                    ),
                )),
                Some(c) => Ok(c.get_ref().0),
                None => Ok(default),
            }
        };
    let rel_tol = match &raw.rel_tol {
        Some(t) if !(*t.get_ref() > 0.0 && *t.get_ref() < 0.5) => {
            return Err(source.invalid(
                Some(t.span()),
                "allocation.rel_tol",
                t.get_ref(),
                "must lie between 0 and 0.5",
            ))
        }
        Some(t) => *t.get_ref(),
        None => 0.01,
    };
    let factors = match &raw.factors {
        None => None,
        Some(list) => {
            let mut out = Vec::new();
            for f in list {
                let Some(factor) = Factor::from_any_key(f.get_ref()) else {
                    return Err(source.invalid(
                        Some(f.span()),
                        "allocation.factors",
                        format!("\"{}\"", f.get_ref()),
                        "unknown factor",
                    ));
                };
                if !defects
                    .get(factor)
                    .is_some_and(|d| d.distribution.is_random())
                {
                    return Err(source.invalid(
                        Some(f.span()),
                        "allocation.factors",
                        format!("\"{}\"", f.get_ref()),
                        "is not a random factor of this study",
                    ));
                }
                if out.contains(&factor) {
                    return Err(source.invalid(
                        Some(f.span()),
                        "allocation.factors",
                        format!("\"{}\"", f.get_ref()),
                        "is named more than once; name each factor once",
                    ));
                }
                out.push(factor);
            }
            if out.is_empty() {
                return Err(Error::invalid(
                    source.name(),
                    "allocation.factors",
                    "[]",
                    "name at least one factor",
                ));
            }
            Some(out)
        }
    };
    for (factor, key, span, v) in weighed {
        if !allocates(factors.as_deref(), factor) {
            return Err(source.invalid(
                Some(span),
                &format!("allocation.weights.{key}"),
                v,
                format!(
                    "`{key}` is not allocated (allocation.factors), so its weight has no \
                     effect: add it to allocation.factors or drop the weight"
                ),
            ));
        }
    }
    let max_relax = match &raw.max_relax {
        Some(m) if !(*m.get_ref() >= 1.0 && m.get_ref().is_finite()) => {
            return Err(source.invalid(
                Some(m.span()),
                "allocation.max_relax",
                m.get_ref(),
                "must be at least 1",
            ))
        }
        Some(m) => *m.get_ref(),
        None => 10.0,
    };
    let bench_time_weight = match &raw.bench_time_weight {
        Some(w) if !(*w.get_ref() > 0.0 && w.get_ref().is_finite()) => {
            return Err(source.invalid(
                Some(w.span()),
                "allocation.bench_time_weight",
                w.get_ref(),
                "must be a positive number (the cost of one second of bench time, in the \
                 units of the weights)",
            ))
        }
        Some(w) => Some(*w.get_ref()),
        None => None,
    };
    Ok(AllocationSettings {
        weights,
        factors,
        max_relax,
        bench_time_weight,
        samples: count("allocation.samples", &raw.samples, 20_000)?,
        verify_samples: count("allocation.verify_samples", &raw.verify_samples, 200_000)?,
        rel_tol,
    })
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensitivitySettings {
    /// Base samples N: the study evaluates N (k + 2) combinations.
    pub samples: u64,
    pub bootstrap: u64,
}

/// The fewest batches a sensitivity bootstrap resamples.
const MIN_BATCHES: u64 = 4;

pub fn sensitivity(raw: Option<&RawSensitivity>, source: &Source) -> Result<SensitivitySettings> {
    let mut s = SensitivitySettings {
        samples: 8192,
        bootstrap: 200,
    };
    if let Some(raw) = raw {
        if let Some(n) = &raw.samples {
            let least = MIN_BATCHES * sobol_indices::TILE;
            if n.get_ref().0 < least {
                return Err(source.invalid(
                    Some(n.span()),
                    "sensitivity.samples",
                    n.get_ref().0,
                    format!(
                        "use at least {least} base samples: the 95 % intervals are a bootstrap \
                         over batches of {} samples, and fewer than {MIN_BATCHES} batches give \
                         intervals of no width",
                        sobol_indices::TILE
                    ),
                ));
            }
            s.samples = n.get_ref().0;
        }
        if let Some(b) = &raw.bootstrap {
            if !(10..=10_000).contains(&b.get_ref().0) {
                return Err(source.invalid(
                    Some(b.span()),
                    "sensitivity.bootstrap",
                    b.get_ref().0,
                    "must be between 10 and 10000",
                ));
            }
            s.bootstrap = b.get_ref().0;
        }
    }
    Ok(s)
}

/// An uncertainty study's coverage probability and numerical tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UncertaintySettings {
    /// The coverage probability of its intervals and regions.
    pub probability: f64,
    /// Significant digits of a standard uncertainty (JCGM 101 §7.9.2): the
    /// numerical tolerance of the validation and of `samples = "auto"`.
    pub digits: u32,
}

pub const DEFAULT_COVERAGE: f64 = 0.95;
pub const DEFAULT_DIGITS: u32 = 2;
/// The widest coverage probability: the histograms' ranges come from a pilot
/// of the first samples, and beyond 0.999 too few of them reach the tails.
pub const MAX_COVERAGE: f64 = 0.999;

pub fn uncertainty(raw: &RawHeader, source: &Source) -> Result<UncertaintySettings> {
    let mut s = UncertaintySettings {
        probability: DEFAULT_COVERAGE,
        digits: DEFAULT_DIGITS,
    };
    if let Some(p) = &raw.probability {
        let v = source.si("study.probability", p, Kind::Dimensionless)?;
        if !(0.5..=MAX_COVERAGE).contains(&v) {
            return Err(source.invalid(
                Some(p.span()),
                "study.probability",
                p.get_ref(),
                format!(
                    "a coverage probability lies between 0.5 and {MAX_COVERAGE} \
                     (0.95 or \"95 %\" is usual, 0.99 for a wider interval)"
                ),
            ));
        }
        s.probability = v;
    }
    if let Some(d) = &raw.digits {
        let v = *d.get_ref();
        if !(1..=4).contains(&v) {
            return Err(source.invalid(
                Some(d.span()),
                "study.digits",
                v,
                "significant digits of a standard uncertainty: 1 to 4 (JCGM 101 uses 1 or 2)",
            ));
        }
        s.digits = v as u32;
    }
    Ok(s)
}
