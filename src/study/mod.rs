//! Study files: the TOML schema, its validation into a [`Study`] with SI units,
//! and the MG-4 preset.

mod bench;
pub mod command_line;
mod defects;
pub mod grid;
mod gyro;
mod locate;
pub mod raw;
pub mod read;
mod settings;
pub mod source;
mod sweep;
pub mod validate;

pub use defects::{Defect, Defects};
pub use raw::{BackendName, DesignName, PlotQuantity, StudyKind};
pub use settings::{AllocationSettings, Outputs, Samples, Sampling, SensitivitySettings, Spec};
pub use source::Source;
pub use sweep::{PlotSpec, SweepCase, SweepValue};

use crate::error::{Error, Result};
use crate::model::bench::Bench;
use crate::model::gyro::Gyro;
use std::path::Path;

/// A validated study: every quantity in SI, every cross-check done.
#[derive(Debug, Clone)]
pub struct Study {
    pub source: String,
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
    pub spec: Spec,
    pub sweeps: Vec<SweepCase>,
    pub plots: Vec<PlotSpec>,
    pub outputs: Outputs,
    pub allocation: AllocationSettings,
    pub sensitivity: SensitivitySettings,
    /// What the study asks that gyrotol does differently, said on stderr.
    pub warnings: Vec<String>,
}

impl Study {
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
        Study::from_raw(raw, &source, stem)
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
        let gyro = gyro::gyro(raw.gyro.as_ref(), source)?;
        let raw_bench = raw.bench.unwrap_or_default();
        let bench = bench::bench(&raw_bench, source)?;
        let mut warnings = Vec::new();
        let grid = grid::grid(raw.grid.as_ref(), source, &mut warnings)?;
        let defects = defects::defects(raw.defects.as_ref(), &raw_bench, source)?;
        let spec = settings::spec(raw.spec.as_ref(), &grid, source, &mut warnings)?;
        let sampling = settings::sampling(&raw.study, source)?;
        let outputs = settings::outputs(raw.outputs.as_ref(), stem, source)?;
        let sweeps = sweep::sweeps(raw.sweep.as_deref().unwrap_or(&[]), source)?;
        let plots = sweep::plots(
            raw.plot.as_deref().unwrap_or(&[]),
            &sweeps,
            &grid,
            source,
            &mut warnings,
        )?;
        let allocation = settings::allocation(raw.allocation.as_ref(), &defects, source)?;
        let sensitivity = settings::sensitivity(raw.sensitivity.as_ref(), source)?;
        if raw.study.kind == StudyKind::Sweep && sweeps.is_empty() {
            return Err(Error::invalid(
                source.name(),
                "sweep",
                "(none)",
                "a study of kind \"sweep\" needs at least one [[sweep]] case",
            ));
        }
        let random = validate::random_factors(raw.study.kind, &defects, source, &mut warnings)?;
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
        let mut study = Study {
            source: source.name().to_string(),
            name: raw.study.name,
            description: raw.study.description,
            kind: raw.study.kind,
            gyro,
            bench,
            grid,
            defects,
            sampling,
            backend: raw.study.backend.map(|b| *b.get_ref()).unwrap_or_default(),
            spec,
            sweeps,
            plots,
            outputs,
            allocation,
            sensitivity,
            warnings,
        };
        let mut notes = Vec::new();
        validate::notices(
            raw.spec.is_some(),
            raw.outputs.as_ref(),
            &study,
            source,
            &mut notes,
        );
        study.warnings.extend(notes);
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
