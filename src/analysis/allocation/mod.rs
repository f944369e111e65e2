//! An allocation study (`kind = "allocate"`): the Monte Carlo run at the study's
//! tolerances, the Sobol' indices, the linearized bounds and the three
//! allocation searches, gathered into the tolerance table and its summary.

use super::linearized;
use super::monte_carlo::{
    self, AutoOutcome, BandWorst, JointYield, SamplingOverrides, SpecSummary,
};
use super::sensitivity::{self, SensitivityResult};
use super::tolerance::{self, LinearizedComparison, ToleranceRow};

pub mod searches;

use crate::engine::plan::Plan;
use crate::engine::Backend;
use crate::error::Result;
use crate::study::Study;
pub use searches::*;

#[derive(Debug, Clone, serde::Serialize)]
pub struct AllocationSummary {
    pub study: String,
    pub backend: String,
    /// As in summary.json: the processor or adapter, its type, driver and why.
    pub adapter: crate::engine::BackendInfo,
    pub probability: f64,
    /// The Monte Carlo run at the study's tolerances: the first spec's
    /// band-worst, the joint yield, and each spec's own.
    pub baseline: BandWorst,
    pub baseline_joint: JointYield,
    pub specs: Vec<SpecSummary>,
    pub baseline_samples: u64,
    /// A production lot: its varying parameters and unstable samples in the
    /// baseline run (null without a lot).
    pub baseline_lot: Option<super::monte_carlo::LotSummary>,
    /// The correlations the baseline's samples carry (empty: independent).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub correlations: Vec<super::correlation::CarriedCorrelation>,
    /// With `samples = "auto"`: how the baseline run ended (see the Monte Carlo summary).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_auto: Option<AutoOutcome>,
    pub sensitivity_base_samples: u64,
    /// What the table's S1 and ST are of (each row's `indices_of` names the spec).
    pub sensitivity_of: String,
    /// Each spec's band-worst indices, then the joint failure's.
    pub sensitivity: Vec<OutputIndices>,
    /// The closed forms against the first complex spec; None without one.
    pub linearized: Option<LinearizedComparison>,
    pub allocation: searches::Allocation,
    pub table: Vec<ToleranceRow>,
    pub elapsed_s: f64,
    /// The version, command line, study file and its SHA-256, the resolved study.
    pub provenance: super::provenance::Provenance,
}

/// The Sobol' indices of one output, factor by factor.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OutputIndices {
    /// A spec's name, or "joint".
    pub output: String,
    pub factors: Vec<FactorIndices>,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct FactorIndices {
    pub factor: String,
    /// The input the indices are of: the factor, or its correlated group
    /// ("alpha1 + alpha2"), which Sobol' indices index as one.
    pub input: String,
    #[serde(flatten)]
    pub indices: crate::stats::sobol_indices::SobolEstimate,
}

fn output_indices(plan: &Plan, sens: &SensitivityResult) -> Vec<OutputIndices> {
    let inputs = super::correlation::input_names(plan);
    let of = |output: String, e: &[crate::stats::sobol_indices::SobolEstimate]| OutputIndices {
        output,
        factors: plan
            .random
            .iter()
            .zip(e)
            .zip(&inputs)
            .map(|((r, e), input)| FactorIndices {
                factor: r.factor.key().to_string(),
                input: input.clone(),
                indices: *e,
            })
            .collect(),
    };
    let mut out: Vec<OutputIndices> = plan
        .specs
        .iter()
        .zip(&sens.band_worst)
        .map(|(s, e)| of(s.name.clone(), e))
        .collect();
    out.push(of("joint".into(), &sens.joint));
    out
}

/// Everything an allocation study computes.
#[derive(Debug)]
pub struct AllocationReport {
    pub plan: Plan,
    pub sensitivity: SensitivityResult,
    pub rows: Vec<ToleranceRow>,
    pub summary: AllocationSummary,
    /// The Monte Carlo run at the study's tolerances, for its figures.
    pub baseline: monte_carlo::McResult,
}

/// Run an allocation study: the Monte Carlo run at the study's tolerances (its
/// samples reported to `progress`), the indices, the searches and the table.
/// `say` hears which stage begins.
pub fn run(
    study: &Study,
    backend: &dyn Backend,
    sampling: SamplingOverrides,
    progress: &(dyn Fn(u64) + Sync),
    say: &dyn Fn(&str),
) -> Result<AllocationReport> {
    let started = std::time::Instant::now();
    say("monte carlo at the study's tolerances…");
    let baseline = monte_carlo::run(study, backend, sampling, progress)?;
    say("sensitivity indices…");
    let sensitivity = sensitivity::run(study, backend, baseline.seed)?;
    let plan = Plan::new(study, 1, baseline.seed, baseline.design)?;
    let probability = study.probability();
    let lin = linearized::analyse(&plan, probability);
    say("allocating tolerances…");
    let allocation = searches::allocate(study, backend)?;
    let rows = tolerance::rows(&plan, &sensitivity, &lin, &allocation);
    let summary = AllocationSummary {
        study: study.name.clone(),
        backend: baseline.backend.kind.clone(),
        adapter: baseline.backend.clone(),
        probability,
        baseline: BandWorst::of(&baseline.acc.specs[0].band_worst, probability),
        baseline_joint: JointYield::of(&baseline.acc),
        specs: (0..plan.specs.len())
            .map(|s| SpecSummary::of(&baseline.plan, &baseline.acc, s, probability))
            .collect(),
        baseline_samples: baseline.samples,
        baseline_lot: super::monte_carlo::LotSummary::of(&baseline.plan, &baseline.acc),
        correlations: super::correlation::carried(study, &baseline.plan, baseline.samples),
        baseline_auto: baseline.auto,
        sensitivity_base_samples: sensitivity.base_samples,
        sensitivity_of: if plan.specs.len() == 1 {
            "the band-worst metric".into()
        } else {
            "each factor's band-worst metric in the spec where its total index is largest".into()
        },
        sensitivity: output_indices(&plan, &sensitivity),
        linearized: tolerance::compare(&plan, &lin, &baseline, probability),
        allocation,
        table: rows.clone(),
        elapsed_s: started.elapsed().as_secs_f64(),
        provenance: super::provenance::Provenance::of(study, Some(&baseline)),
    };
    Ok(AllocationReport {
        plan,
        sensitivity,
        rows,
        summary,
        baseline,
    })
}
