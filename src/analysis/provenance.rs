//! Where a result came from: the gyrotol version, the study file (path and
//! SHA-256), the resolved study in SI and how the sampling ended, and (for the
//! JSON summaries only) the command line, so that a result can be traced and rerun.
//!
//! The parquet tables carry [`Provenance::for_tables`]: only what is the same for
//! the same results (no command line, time, thread count or output directory),
//! so that two runs that compute the same tables write the same bytes.

use super::monte_carlo::McResult;
use crate::study::validate::design_name;
use crate::study::Study;
use serde::Serialize;
use serde_json::{json, Value};

/// The key of the provenance in a parquet file's key-value metadata.
pub const PARQUET_KEY: &str = "gyrotol.provenance";

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Provenance {
    pub gyrotol_version: String,
    /// `std::env::args`, as the program was started; None in the parquet metadata.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_line: Option<Vec<String>>,
    pub study_path: String,
    pub study_sha256: String,
    /// Every input in SI ([`Study::resolved`]).
    pub study: Value,
    /// The sampling a Monte Carlo run used, after the command line's overrides:
    /// samples drawn, seed, design, and where `samples = "auto"` stopped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampling_run: Option<Value>,
}

impl Provenance {
    /// The provenance of a run of `study`; `run` is its Monte Carlo run, if any.
    pub fn of(study: &Study, run: Option<&McResult>) -> Self {
        Provenance {
            gyrotol_version: env!("CARGO_PKG_VERSION").into(),
            command_line: Some(std::env::args().collect()),
            study_path: study.source.clone(),
            study_sha256: study.sha256.clone(),
            study: study.resolved(),
            sampling_run: run.map(|r| {
                json!({
                    "samples": r.samples,
                    "seed": r.seed,
                    "design": design_name(r.design),
                    "auto": r.auto,
                })
            }),
        }
    }

    /// The same without the command line: what the parquet metadata holds.
    pub fn for_tables(&self) -> String {
        let p = Provenance {
            command_line: None,
            ..self.clone()
        };
        serde_json::to_string(&p).unwrap_or_default()
    }
}
