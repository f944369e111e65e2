//! The checks that weigh several settings against each other: the sampling
//! design against every count it must index, and which sections a study's kind
//! uses. A study file runs them when it is read (so `check` refuses what `run`
//! would) and `run` runs them again on its command-line overrides.

use super::defects::Defects;
use super::raw::{DesignName, RawAllocation, RawHeader, RawSensitivity, RawStudy, StudyKind};
use super::settings::{AllocationSettings, Samples, Sampling, SensitivitySettings};
use super::source::Source;
use crate::error::{Error, Result};
use crate::model::bench::CrossAxis;
use crate::sampling::{lhs, sobol};
use crate::units::Compact;

/// A setting the checks may blame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Setting {
    Samples,
    Design,
    MaxSamples,
    AllocationSamples,
    VerifySamples,
    SensitivitySamples,
}

impl Setting {
    /// Its key in a study file.
    pub fn key(self) -> &'static str {
        match self {
            Setting::Samples => "study.samples",
            Setting::Design => "study.design",
            Setting::MaxSamples => "study.max_samples",
            Setting::AllocationSamples => "allocation.samples",
            Setting::VerifySamples => "allocation.verify_samples",
            Setting::SensitivitySamples => "sensitivity.samples",
        }
    }

    /// Its value, as a study file writes it.
    pub fn value(
        self,
        s: &Sampling,
        allocation: &AllocationSettings,
        sensitivity: &SensitivitySettings,
    ) -> String {
        match self {
            Setting::Samples => match s.samples {
                Samples::Fixed(n) => n.to_string(),
                Samples::Auto { .. } => "\"auto\"".into(),
            },
            Setting::Design => format!("\"{}\"", design_name(s.design)),
            Setting::MaxSamples => s.max_samples.to_string(),
            Setting::AllocationSamples => allocation.samples.to_string(),
            Setting::VerifySamples => allocation.verify_samples.to_string(),
            Setting::SensitivitySamples => sensitivity.samples.to_string(),
        }
    }
}

pub fn design_name(d: DesignName) -> &'static str {
    match d {
        DesignName::Mc => "mc",
        DesignName::Lhs => "lhs",
        DesignName::Sobol => "sobol",
    }
}

/// Where a setting was written: `study.samples` at its line, `--samples` on the
/// command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Origin {
    pub location: String,
    pub key: String,
    pub value: String,
}

impl Origin {
    pub fn refuse(&self, reason: impl Into<String>) -> Error {
        Error::invalid(&self.location, &self.key, &self.value, reason)
    }
}

/// Names the setting at fault: `origin` answers for the settings the user gave
/// (None for defaults); a check blames the first of its settings that was given.
pub struct Blame<'a> {
    pub origin: &'a dyn Fn(Setting) -> Option<Origin>,
    /// For a check none of whose settings was given (only defaults can meet it).
    pub fallback: &'a dyn Fn(Setting) -> Origin,
}

impl Blame<'_> {
    fn pick(&self, settings: &[Setting]) -> Origin {
        settings
            .iter()
            .find_map(|&s| (self.origin)(s))
            .unwrap_or_else(|| (self.fallback)(settings[0]))
    }
}

/// The most samples a design indexes, and its name in messages.
pub fn design_limit(design: DesignName) -> Option<(u64, &'static str)> {
    match design {
        DesignName::Mc => None,
        DesignName::Lhs => Some((
            lhs::MAX_SAMPLES,
            "the Latin hypercube (lhs) indexes at most 2^31",
        )),
        DesignName::Sobol => Some((sobol::MAX_SAMPLES, "the Sobol' design indexes at most 2^32")),
    }
}

/// The sampling of a Monte Carlo or allocation study, against its design.
pub fn sampling(
    kind: StudyKind,
    s: &Sampling,
    random: usize,
    allocation: &AllocationSettings,
    sensitivity: &SensitivitySettings,
    blame: &Blame,
) -> Result<()> {
    use Setting as S;
    if !kind.is_sampled() {
        return Ok(());
    }
    if matches!(s.samples, Samples::Auto { .. }) && s.design == DesignName::Lhs {
        return Err(blame.pick(&[S::Samples, S::Design]).refuse(
            "a Latin hypercube needs its N in advance: give a number of samples, \
             or use the mc or sobol design with \"auto\"",
        ));
    }
    if let Some((limit, says)) = design_limit(s.design) {
        let over = |n: u64, settings: &[Setting]| -> Result<()> {
            if n > limit {
                Err(blame.pick(settings).refuse(format!(
                    "{n} samples: {says} = {limit} samples; the mc design has no limit"
                )))
            } else {
                Ok(())
            }
        };
        match s.samples {
            Samples::Fixed(n) => over(n, &[S::Samples, S::Design])?,
            Samples::Auto { max, .. } => over(max, &[S::MaxSamples, S::Design, S::Samples])?,
        }
        if kind == StudyKind::Allocate {
            over(allocation.samples, &[S::AllocationSamples, S::Design])?;
            over(allocation.verify_samples, &[S::VerifySamples, S::Design])?;
            over(sensitivity.samples, &[S::SensitivitySamples, S::Design])?;
        }
    }
    // The sensitivity indices draw two dimensions per factor (matrices A and B).
    let dimensions = if kind == StudyKind::Allocate {
        2 * random
    } else {
        random
    };
    if s.design == DesignName::Sobol && dimensions > sobol::DIMENSIONS {
        return Err(blame.pick(&[S::Design]).refuse(format!(
            "{dimensions} random dimensions; the Sobol' tables hold {}",
            sobol::DIMENSIONS
        )));
    }
    Ok(())
}

/// A Monte Carlo or allocate study needs a random factor; a point or sweep
/// study uses nominal values, which a warning says. Returns how many are random.
pub fn random_factors(
    kind: StudyKind,
    defects: &Defects,
    noisy: bool,
    source: &Source,
    warnings: &mut Vec<String>,
) -> Result<usize> {
    let random: Vec<&str> = defects.random().iter().map(|d| d.factor.key()).collect();
    let samples = kind.is_sampled();
    // Measurement noise is random by itself.
    if samples && random.is_empty() && !noisy {
        return Err(Error::invalid(
            source.at(source.header("defects")),
            "defects",
            "(no distribution)",
            format!(
                "a study of kind {} needs at least one factor with a distribution \
                 (or a [noise])",
                kind.name()
            ),
        ));
    }
    if !samples && !random.is_empty() {
        warnings.push(format!(
            "{}: {} have distributions; a study of kind {} uses their nominal values",
            source.name(),
            random.join(", "),
            kind.name()
        ));
    }
    Ok(random.len())
}

/// What a study asks that gyrotol does differently, as it stands after any
/// command-line override (so a `--freq` or `--samples` is judged, not the file's):
/// the default spec, kept samples beyond those drawn, a cross-axis table
/// narrower than the grid, and the closed loop's resonances against the grid.
pub fn notices(study: &super::Study) -> Vec<String> {
    let mut warnings = Vec::new();
    let at = &study.source;
    if study.kind.has_specs() && !study.spec_given {
        let s = &study.specs[0];
        warnings.push(format!(
            "{at}: no [spec]; the study uses the default spec: metric = \"{}\", \
             max_error = {}, band = [{} Hz, {} Hz] (the whole grid), probability = {}",
            s.metric.name(),
            Compact(s.max_error),
            Compact(s.band_hz.0),
            Compact(s.band_hz.1),
            s.probability
        ));
    }
    if let (true, Samples::Fixed(n), Some(kept_at)) = (
        study.kind == StudyKind::MonteCarlo,
        study.sampling.samples,
        study.outputs.samples_at.as_deref(),
    ) {
        if study.outputs.samples > n {
            warnings.push(format!(
                "{kept_at}: `outputs.samples` = {} is more than the {n} samples drawn; \
                 samples.parquet keeps all {n}",
                study.outputs.samples
            ));
        }
    }
    if let CrossAxis::Table { freq_hz, .. } = &study.bench.cross_axis {
        let (lo, hi) = (freq_hz[0], freq_hz[freq_hz.len() - 1]);
        let (g0, g1) = (study.grid[0], study.grid[study.grid.len() - 1]);
        if g0 < lo || g1 > hi {
            warnings.push(format!(
                "{at}: `bench.cross_axis.table_hz` spans {} to {} Hz, the grid {} to {} Hz; \
                 outside the table the cross-axis coupling is held at its end values",
                Compact(lo),
                Compact(hi),
                Compact(g0),
                Compact(g1)
            ));
        }
    }
    super::gyro::resonance_warnings(&study.poles, &study.grid, at, &mut warnings);
    if let Some(w) = super::reduction::residual_warning(study) {
        warnings.push(format!("{at}: {w}"));
    }
    warnings
}

/// The sections of a study file that hold sampling counts, for their spans.
pub struct Written<'a> {
    pub header: &'a RawHeader,
    pub allocation: Option<&'a RawAllocation>,
    pub sensitivity: Option<&'a RawSensitivity>,
}

/// [`sampling`] on a study file, blaming the keys at their lines.
pub fn file_sampling(
    raw: &Written,
    source: &Source,
    s: &Sampling,
    random: usize,
    allocation: &AllocationSettings,
    sensitivity: &SensitivitySettings,
) -> Result<()> {
    let h = raw.header;
    let span = |setting: Setting| match setting {
        Setting::Samples => h.samples.as_ref().map(|s| s.span()),
        Setting::Design => h.design.as_ref().map(|s| s.span()),
        Setting::MaxSamples => h.max_samples.as_ref().map(|s| s.span()),
        Setting::AllocationSamples => raw
            .allocation
            .and_then(|a| a.samples.as_ref())
            .map(|s| s.span()),
        Setting::VerifySamples => raw
            .allocation
            .and_then(|a| a.verify_samples.as_ref())
            .map(|s| s.span()),
        Setting::SensitivitySamples => raw
            .sensitivity
            .and_then(|a| a.samples.as_ref())
            .map(|s| s.span()),
    };
    let origin = |setting: Setting, span: Option<std::ops::Range<usize>>| Origin {
        location: source.at(span),
        key: setting.key().into(),
        value: setting.value(s, allocation, sensitivity),
    };
    sampling(
        h.kind,
        s,
        random,
        allocation,
        sensitivity,
        &Blame {
            origin: &|setting| span(setting).map(|sp| origin(setting, Some(sp))),
            fallback: &|setting| origin(setting, None),
        },
    )
}

/// Refuse the sections and `[study]` keys a study of its kind would ignore.
pub fn sections(raw: &RawStudy, source: &Source) -> Result<()> {
    let kind = raw.study.kind;
    let h = &raw.study;
    let keys: [(&str, bool, Option<std::ops::Range<usize>>); 15] = [
        (
            "correlation",
            raw.correlation.is_some(),
            source.header("correlation"),
        ),
        ("spec", raw.spec.is_some(), source.header("spec")),
        (
            "allocation",
            raw.allocation.is_some(),
            source.header("allocation"),
        ),
        (
            "sensitivity",
            raw.sensitivity.is_some(),
            source.header("sensitivity"),
        ),
        ("sweep", raw.sweep.is_some(), source.header("sweep")),
        ("plot", raw.plot.is_some(), source.header("plot")),
        (
            "outputs.samples",
            raw.outputs.as_ref().is_some_and(|o| o.samples.is_some()),
            raw.outputs
                .as_ref()
                .and_then(|o| o.samples.as_ref())
                .map(|s| s.span()),
        ),
        (
            "study.samples",
            h.samples.is_some(),
            h.samples.as_ref().map(|s| s.span()),
        ),
        (
            "study.seed",
            h.seed.is_some(),
            h.seed.as_ref().map(|s| s.span()),
        ),
        (
            "study.design",
            h.design.is_some(),
            h.design.as_ref().map(|s| s.span()),
        ),
        (
            "study.backend",
            h.backend.is_some(),
            h.backend.as_ref().map(|s| s.span()),
        ),
        (
            "study.half_width",
            h.half_width.is_some(),
            h.half_width.as_ref().map(|s| s.span()),
        ),
        (
            "study.max_samples",
            h.max_samples.is_some(),
            h.max_samples.as_ref().map(|s| s.span()),
        ),
        (
            "study.probability",
            h.probability.is_some(),
            h.probability.as_ref().map(|s| s.span()),
        ),
        (
            "study.digits",
            h.digits.is_some(),
            h.digits.as_ref().map(|s| s.span()),
        ),
    ];
    for (key, present, span) in keys {
        if !present {
            continue;
        }
        if let Err(reason) = section_applies(key, kind) {
            let value = span
                .clone()
                .and_then(|s| source.text(s))
                .unwrap_or("(given)")
                .to_string();
            return Err(source.invalid(span, key, value, reason));
        }
    }
    Ok(())
}

/// Why a section does not apply to a study of `kind`, if it does not.
pub fn section_applies(section: &str, kind: StudyKind) -> Result<(), String> {
    let (applies, to) = match section {
        "spec" => (
            kind.has_specs(),
            "monte_carlo and allocate studies (an uncertainty study states the \
             uncertainty of the measured value, with no spec to meet)",
        ),
        "study.samples" | "study.half_width" | "study.max_samples" if kind == StudyKind::Dwell => (
            false,
            "monte_carlo, allocate and uncertainty studies (a dwell study's yields \
             take [allocation] samples, and its verification verify_samples)",
        ),
        "study.half_width" => (
            kind.has_specs(),
            "monte_carlo and allocate studies (an uncertainty study with samples = \
             \"auto\" stops at its numerical tolerance, study.digits)",
        ),
        "study.probability" | "study.digits" => (
            kind == StudyKind::Uncertainty,
            "uncertainty studies (a spec's probability is [spec] probability)",
        ),
        "allocation" => (
            matches!(kind, StudyKind::Allocate | StudyKind::Dwell),
            "allocate and dwell studies",
        ),
        "sensitivity" => (kind == StudyKind::Allocate, "allocate studies"),
        "sweep" | "plot" => (kind == StudyKind::Sweep, "sweep studies"),
        "outputs.samples" => (
            kind == StudyKind::MonteCarlo,
            "monte_carlo studies (their samples.parquet)",
        ),
        _ => (
            kind.is_sampled(),
            "monte_carlo, allocate and uncertainty studies",
        ),
    };
    // Sections as their headers are written, keys as they are.
    let name = match section {
        "sweep" | "plot" => format!("[[{section}]]"),
        s if !s.contains('.') => format!("[{s}]"),
        s => s.to_string(),
    };
    if applies {
        Ok(())
    } else {
        Err(format!(
            "the study is of kind {}; {name} applies to {to}",
            kind.name()
        ))
    }
}
