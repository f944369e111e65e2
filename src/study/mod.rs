//! Study files: the TOML schema, its validation into a [`Study`] with SI units,
//! and the MG-4 preset.

pub mod bench;
pub mod correlation;
mod defects;
pub mod grid;
mod gyro;
mod locate;
mod lot;
pub mod noise;
pub mod raw;
pub mod read;
pub mod reduction;
mod resolved;
mod settings;
pub mod source;
mod sweep;
pub mod validate;

pub use defects::{refusal, Defect, Defects, Refusal};
pub use raw::{BackendName, DesignName, PlotQuantity, StudyKind};
pub use settings::{
    AllocationSettings, Outputs, Samples, Sampling, SensitivitySettings, Spec, UncertaintySettings,
    MAX_SPECS,
};
pub use source::Source;
pub use sweep::{PlotSpec, SweepCase, SweepValue, Swept};

use crate::error::{Error, Result};
use crate::model::bench::Bench;
use crate::model::gyro::Gyro;
use crate::model::stability::ClosedLoopPoles;
use std::path::Path;

/// A validated study: every quantity in SI, every cross-check done.
#[derive(Debug, Clone)]
pub struct Study {
    pub source: String,
    /// SHA-256 of the study text, lowercase hex: which file a result came from.
    pub sha256: String,
    /// The study file as read: a shard's part carries it to `merge`.
    pub text: String,
    pub name: String,
    pub description: Option<String>,
    pub kind: StudyKind,
    pub gyro: Gyro,
    pub bench: Bench,
    /// Frequencies, Hz, ascending and positive.
    pub grid: Vec<f64>,
    pub defects: Defects,
    pub sampling: Sampling,
    pub backend: BackendName,
    /// `[spec]` or each `[[spec]]`, met jointly (the default spec when none).
    pub specs: Vec<Spec>,
    /// How the bench record becomes the estimate.
    pub reduction: reduction::Reduction,
    pub sweeps: Vec<SweepCase>,
    pub plots: Vec<PlotSpec>,
    pub outputs: Outputs,
    pub allocation: AllocationSettings,
    pub sensitivity: SensitivitySettings,
    /// An uncertainty study's coverage probability and tolerance.
    pub uncertainty: UncertaintySettings,
    /// Correlated random factors (none: independent).
    pub correlations: correlation::Correlations,
    /// The outputs' noise and the dwell per frequency (`[noise]`, `[bench]`).
    pub measurement: noise::Measurement,
    /// The closed loop's poles, solved once by validation.
    pub poles: ClosedLoopPoles,
    /// Whether the file has a `[spec]` (else the default spec applies).
    pub spec_given: bool,
    /// What reading the file found worth a warning; [`Study::all_warnings`]
    /// adds what depends on the study as overridden.
    pub warnings: Vec<String>,
}

impl Study {
    /// The probability every spec is met with, jointly.
    pub fn probability(&self) -> f64 {
        self.specs[0].probability
    }

    /// Every warning: the file's own, then those that depend on the study as it
    /// stands now (after `--freq`, `--samples` and the other overrides).
    pub fn all_warnings(&self) -> Vec<String> {
        let mut all = self.warnings.clone();
        all.extend(validate::notices(self));
        all
    }

    /// Read and validate a study file.
    pub fn load(path: &Path) -> Result<Study> {
        let text = read::study_text(path)?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "study".into());
        Study::parse(&text, &path.display().to_string(), &stem)
    }

    /// Validate study text; `name` is used in messages, `stem` for the default output dir.
    pub fn parse(text: &str, name: &str, stem: &str) -> Result<Study> {
        let source = Source::file(name, text);
        let raw: raw::RawStudy = toml::from_str(text).map_err(|e| syntax(&source, text, &e))?;
        let mut study = Study::from_raw(raw, &source, stem)?;
        study.sha256 = sha256_hex(text.as_bytes());
        study.text = text.to_string();
        Ok(study)
    }

    /// The MG-4 on the paper's vertical bench, no defects: what `point` starts from.
    pub fn default_point() -> Study {
        let text = "[study]\nname = \"MG-4 point\"\nkind = \"point\"\n";
        match Study::parse(text, "built-in MG-4 study", "point") {
            Ok(study) => study,
            Err(e) => unreachable!("the built-in study is valid: {e}"),
        }
    }

    fn from_raw(raw: raw::RawStudy, source: &Source, stem: &str) -> Result<Study> {
        validate::sections(&raw, source)?;
        let (gyro, poles, lot) = gyro::gyro(raw.gyro.as_ref(), source)?;
        let raw_bench = raw.bench.unwrap_or_default();
        let bench = bench::bench(&raw_bench, source)?;
        let range_written = raw
            .gyro
            .as_ref()
            .and_then(|g| g.range.as_ref())
            .map(|q| q.get_ref().to_string());
        bench::amplitude_within_range(
            &bench,
            &gyro,
            raw_bench.amplitude.as_ref().map(|q| q.span()),
            range_written,
            source,
        )?;
        let mut warnings = Vec::new();
        let grid = grid::grid(raw.grid.as_ref(), source, &mut warnings)?;
        let mut defects = defects::defects(raw.defects.as_ref(), &raw_bench, source)?;
        for d in lot {
            defects.set(d.factor, d.distribution, d.written);
        }
        let specs = settings::specs(raw.spec.as_ref(), &grid, bench.amplitude, source)?;
        let reduction = reduction::reduction(raw.reduction.as_ref(), &grid, &gyro, source)?;
        let sampling = settings::sampling(&raw.study, source)?;
        let outputs = settings::outputs(raw.outputs.as_ref(), stem, source)?;
        let default_figures = raw.plot.as_ref().is_none_or(|p| p.is_empty());
        let sweeps = sweep::sweeps(
            raw.sweep.as_deref().unwrap_or(&[]),
            &gyro,
            grid.iter().fold(f64::INFINITY, |a, &b| a.min(b)),
            default_figures,
            source,
        )?;
        // A calibration sweep reduces its lines with the axis-corrected
        // reduction: it contradicts a study that asks for the direct one.
        let direct_asked = raw
            .reduction
            .as_ref()
            .and_then(|r| r.method.as_ref())
            .is_some_and(|m| *m.get_ref() == raw::ReductionMethod::Direct);
        if let (true, Some(i)) = (
            direct_asked,
            sweeps.iter().position(|c| c.factor == Swept::Calibration),
        ) {
            return Err(Error::invalid(
                source.name(),
                format!("sweep[{i}].factor"),
                "\"calibration\"",
                "a calibration sweep uses the axis-corrected reduction, but \
                 [reduction] asks for method = \"direct\"; remove one of them",
            ));
        }
        let plots = sweep::plots(
            raw.plot.as_deref().unwrap_or(&[]),
            &sweeps,
            &grid,
            source,
            &mut warnings,
        )?;
        let allocation = settings::allocation(
            raw.allocation.as_ref(),
            &defects,
            specs[0].probability,
            source,
        )?;
        let sensitivity = settings::sensitivity(raw.sensitivity.as_ref(), source)?;
        let uncertainty = settings::uncertainty(&raw.study, source)?;
        let correlations = correlation::correlations(raw.correlation.as_ref(), &defects, source)?;
        let calibration_hz = match &reduction {
            reduction::Reduction::Direct => Vec::new(),
            reduction::Reduction::AxisCorrected { calibration_hz } => calibration_hz.clone(),
        };
        let measurement = noise::measurement(
            raw.noise.as_ref(),
            &raw_bench,
            &grid,
            &calibration_hz,
            source,
        )?;
        if raw.study.kind == StudyKind::Sweep && sweeps.is_empty() {
            return Err(Error::invalid(
                source.name(),
                "sweep",
                "(none)",
                "a study of kind \"sweep\" needs at least one [[sweep]] case",
            ));
        }
        if raw.study.kind == StudyKind::Dwell && !measurement.is_noisy() {
            return Err(Error::invalid(
                source.name(),
                "noise",
                "(missing)",
                "a study of kind \"dwell\" plans the dwell against the measurement \
                 noise: give a [noise] (its density, or arw) and a [bench] dwell to start from",
            ));
        }
        if let Some(w) = raw
            .allocation
            .as_ref()
            .and_then(|a| a.bench_time_weight.as_ref())
        {
            let why = if raw.study.kind != StudyKind::Allocate {
                Some(format!(
                    "belongs to allocate studies (it trades tolerance against dwell); this \
                     study is of kind \"{}\"",
                    raw.study.kind.name()
                ))
            } else if !measurement.is_noisy() {
                Some(
                    "trades tolerance against dwell, and the study has no measurement noise \
                     for the dwell to reduce: give a [noise] and a [bench] dwell, or drop it"
                        .to_string(),
                )
            } else {
                None
            };
            if let Some(why) = why {
                return Err(source.invalid(
                    Some(w.span()),
                    "allocation.bench_time_weight",
                    w.get_ref(),
                    why,
                ));
            }
        }
        if let (false, Some(i)) = (
            measurement.is_noisy(),
            sweeps.iter().position(|c| c.factor == Swept::Dwell),
        ) {
            return Err(Error::invalid(
                source.name(),
                format!("sweep[{i}].factor"),
                "\"dwell\"",
                "a dwell sweep moves the measurement noise, and the study has none: \
                 give a [noise] (its density, or arw)",
            ));
        }
        if measurement.is_noisy() {
            // A noise whose σ overflows somewhere is no bench's (quantization =
            // "1e300 arcsec"): refused, naming the frequency.
            let overflows = grid
                .iter()
                .map(|&f| (f, measurement.dwell_at(f)))
                .chain(
                    calibration_hz
                        .iter()
                        .map(|&f| (f, measurement.calibration_dwell_at(f))),
                )
                .find(|&(f, t)| {
                    let w = crate::model::transfer::ClosedLoop::at(&gyro, f);
                    let w_abs = w.w_yx.norm().max(w.w_xx.norm());
                    !measurement.sigma(f, t, bench.amplitude, w_abs).is_finite()
                });
            if let Some((f, _)) = overflows {
                return Err(Error::invalid(
                    source.at(source.header("noise")),
                    "noise",
                    "(given)",
                    format!(
                        "is so large that its standard deviation at {} overflows: no bench's \
                         noise is this large; check the unit of each of its keys",
                        crate::error::format_hz(f)
                    ),
                ));
            }
            let at_calibration: Vec<(f64, f64)> = calibration_hz
                .iter()
                .map(|&f| (f, crate::model::transfer::ClosedLoop::at(&gyro, f).w_xx.re))
                .collect();
            warnings.extend(noise::calibration_warnings(
                &measurement,
                bench.amplitude,
                &at_calibration,
            ));
        }
        let random = validate::random_factors(
            raw.study.kind,
            &defects,
            measurement.is_noisy(),
            source,
            &mut warnings,
        )?;
        let written = validate::Written {
            header: &raw.study,
            allocation: raw.allocation.as_ref(),
            sensitivity: raw.sensitivity.as_ref(),
        };
        validate::file_sampling(
            &written,
            source,
            &sampling,
            random,
            &allocation,
            &sensitivity,
        )?;
        let study = Study {
            source: source.name().to_string(),
            sha256: String::new(),
            text: String::new(),
            name: raw.study.name,
            description: raw.study.description,
            kind: raw.study.kind,
            gyro,
            bench,
            grid,
            defects,
            sampling,
            backend: raw.study.backend.map(|b| *b.get_ref()).unwrap_or_default(),
            specs,
            reduction,
            sweeps,
            plots,
            outputs,
            allocation,
            sensitivity,
            uncertainty,
            correlations,
            measurement,
            poles,
            spec_given: raw.spec.is_some(),
            warnings,
        };
        Ok(study)
    }
}

/// A deserializer error, with the key (and value) its span falls in: the
/// deserializer reports "-1 is negative" or "duplicate key" without them.
fn syntax(source: &Source, text: &str, e: &toml::de::Error) -> Error {
    let location = source.at(e.span());
    let message = e.message().to_string();
    match e.span().and_then(|span| locate::key_at(text, span)) {
        Some(locate::Located {
            key,
            value: Some(value),
        }) => Error::invalid(location, key, value, message),
        Some(found) => Error::Syntax {
            location,
            message: format!("`{}`: {message}", found.key),
        },
        None => Error::Syntax { location, message },
    }
}

/// SHA-256 of `bytes` as lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::sha256_hex;

    #[test]
    fn sha256_of_the_fips_180_vectors() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }
}
