//! Timing a backend: evaluations per second on a study's shape, the best of a
//! few repetitions after an untimed warm-up (pipelines compile, caches fill).

use super::plan::Plan;
use super::{Backend, BackendInfo, TILE};
use crate::error::Result;
use crate::sampling::design::DesignName;
use crate::stats::accumulator::Accumulators;
use crate::study::Study;
use std::time::Instant;

/// The main study, built in so that the bench runs from any directory.
pub const MAIN_STUDY: &str = include_str!("../../studies/mg4_bench.toml");

/// The shapes `gyrotol bench --shape` times, built in: (name, where the study
/// lives in the repository, its text).
pub const SHAPES: [(&str, &str, &str); 5] = [
    ("main", "studies/mg4_bench.toml", MAIN_STUDY),
    (
        "two_specs",
        "tests/bench/two_specs.toml",
        include_str!("../../tests/bench/two_specs.toml"),
    ),
    (
        "axis_corrected",
        "tests/bench/axis_corrected.toml",
        include_str!("../../tests/bench/axis_corrected.toml"),
    ),
    (
        "lot",
        "tests/bench/lot.toml",
        include_str!("../../tests/bench/lot.toml"),
    ),
    (
        "correlated",
        "tests/bench/correlated.toml",
        include_str!("../../tests/bench/correlated.toml"),
    ),
];

/// A built-in shape by name: (its file in the repository, its text).
pub fn shape(name: &str) -> Option<(&'static str, &'static str)> {
    SHAPES
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|&(_, path, text)| (path, text))
}

/// One timed repetition.
#[derive(Debug, Clone, PartialEq)]
pub struct Repetition {
    pub seconds: f64,
    pub evaluations_per_s: f64,
    /// The headline yield, so that a fast wrong answer shows.
    pub headline_yield: f64,
}

#[derive(Debug, Clone)]
pub struct TimingReport {
    pub study: String,
    pub samples: u64,
    pub frequencies: usize,
    pub random_factors: usize,
    pub terms: usize,
    pub design: DesignName,
    pub backend: BackendInfo,
    pub repetitions: Vec<Repetition>,
    /// VmHWM of this process after the runs, MB (Linux).
    pub peak_memory_mb: Option<f64>,
}

impl TimingReport {
    pub fn best(&self) -> f64 {
        self.repetitions
            .iter()
            .map(|r| r.evaluations_per_s)
            .fold(0.0, f64::max)
    }
}

/// Time `samples` samples of `study` on `backend`, `repeat` times (at least once).
pub fn time(
    study: &Study,
    backend: &dyn Backend,
    samples: u64,
    repeat: u32,
) -> Result<TimingReport> {
    let plan = Plan::new(study, samples, study.sampling.seed, study.sampling.design)?;
    let mut warm = Accumulators::try_new(plan.specs.len(), plan.freqs.len())?;
    backend.evaluate(&plan, 0..samples.min(4 * TILE), &mut warm, &|_| {})?;
    let mut repetitions = Vec::new();
    for _ in 0..repeat.max(1) {
        let mut acc = Accumulators::try_new(plan.specs.len(), plan.freqs.len())?;
        let t = Instant::now();
        backend.evaluate(&plan, 0..samples, &mut acc, &|_| {})?;
        let seconds = t.elapsed().as_secs_f64();
        repetitions.push(Repetition {
            seconds,
            evaluations_per_s: plan.evaluations(samples) / seconds,
            headline_yield: acc.joint.yield_interval().0,
        });
    }
    Ok(TimingReport {
        study: study.name.clone(),
        samples,
        frequencies: plan.freqs.len(),
        random_factors: plan.random.len(),
        terms: plan.terms.len(),
        design: study.sampling.design,
        backend: backend.info(),
        repetitions,
        peak_memory_mb: peak_memory_mb(),
    })
}

/// VmHWM of this process, MB (Linux).
pub fn peak_memory_mb() -> Option<f64> {
    crate::machine::peak_bytes().map(|b| b as f64 / (1u64 << 20) as f64)
}
