//! A Monte Carlo study: draw samples through a backend into accumulators, a fixed
//! number or until the headline yield is known well enough (`samples = "auto"`).

use super::provenance::Provenance;
use crate::engine::plan::Plan;
use crate::engine::{Backend, BackendInfo, TILE};
use crate::error::Result;
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
use crate::study::validate::{self, Blame, Origin};
use crate::study::{DesignName, Samples, Sampling, Study};
use serde::Serialize;
use std::time::Instant;

/// Overrides of the study's `[study]` sampling keys.
#[derive(Debug, Clone, Copy, Default)]
pub struct SamplingOverrides {
    pub samples: Option<Samples>,
    pub seed: Option<u64>,
    pub design: Option<DesignName>,
}

#[derive(Debug)]
pub struct McResult {
    pub plan: Plan,
    pub acc: Accumulators,
    pub samples: u64,
    pub seed: u64,
    pub design: DesignName,
    /// Seconds of evaluation, a resumed run's sessions before its checkpoint too.
    pub elapsed_s: f64,
    pub backend: BackendInfo,
    /// How a `samples = "auto"` run ended; None for a fixed count.
    pub auto: Option<AutoOutcome>,
    /// What went wrong without stopping the run (a checkpoint that could not
    /// be saved), for the console's warnings.
    pub warnings: Vec<String>,
    /// The measurement noise's share of e's variance per frequency (None:
    /// noiseless).
    pub noise_share: Option<super::noise_share::NoiseShare>,
}

/// Whether an automatic run reached its target before `max_samples`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AutoOutcome {
    /// The headline yield's 95 % half-width asked for.
    pub target_half_width: f64,
    /// The half-width the samples drawn give.
    pub achieved_half_width: f64,
    pub reached: bool,
    pub samples: u64,
    pub max_samples: u64,
}

impl McResult {
    pub fn evals_per_s(&self) -> f64 {
        self.plan.evaluations(self.samples) / self.elapsed_s
    }
}

/// How many samples a run will draw, where that is known before it starts
/// (None for `samples = "auto"`): the length of a progress bar.
pub fn planned_samples(study: &Study, overrides: SamplingOverrides) -> Option<u64> {
    match overrides.samples.unwrap_or(study.sampling.samples) {
        Samples::Fixed(n) => Some(n),
        Samples::Auto { .. } => None,
    }
}

/// The first round of an automatic run; each round doubles the total.
const AUTO_FIRST: u64 = 64 * TILE;

/// The sampling a run uses (the study's, overridden), checked as the study's own.
pub(crate) fn sampling(
    study: &Study,
    overrides: SamplingOverrides,
) -> Result<(Samples, u64, DesignName)> {
    let samples = overrides.samples.unwrap_or(study.sampling.samples);
    let seed = overrides.seed.unwrap_or(study.sampling.seed);
    let design = overrides.design.unwrap_or(study.sampling.design);
    // The study's own checks, on the overridden sampling (the command line has
    // already run them naming its flags; this covers library callers).
    let sampling = Sampling {
        samples,
        seed,
        design,
        ..study.sampling
    };
    let origin = |s: validate::Setting| Origin {
        location: study.source.clone(),
        key: s.key().into(),
        value: s.value(&sampling, &study.allocation, &study.sensitivity),
    };
    validate::sampling(
        study.kind,
        &sampling,
        study.defects.random().len(),
        &study.allocation,
        &study.sensitivity,
        &Blame {
            origin: &|s| Some(origin(s)),
            fallback: &origin,
        },
    )?;
    Ok((samples, seed, design))
}

/// Shard `k` of `n` of a fixed-count run (`run --shard`): its plan (over the
/// whole run's N), its range of samples, their accumulators and how long they took.
/// The samples of the run shard `k` of `n` belongs to, or why the study
/// cannot be shard so: what `run --shard` checks before it touches a file.
pub fn shard_samples(
    study: &Study,
    overrides: SamplingOverrides,
    (k, n): (u64, u64),
    names: &crate::names::OptionNames,
) -> Result<u64> {
    let (samples, _, _) = sampling(study, overrides)?;
    let Samples::Fixed(total) = samples else {
        return Err(crate::error::Error::invalid(
            names.location,
            names.shard,
            format!("{k}/{n}"),
            format!(
                "a sharded run needs a fixed number of samples, not samples = \"auto\" \
                 (give {} N)",
                names.samples
            ),
        ));
    };
    if let Some(why) = super::shard::refusal(k, n, total) {
        return Err(crate::error::Error::invalid(
            names.location,
            names.shard,
            format!("{k}/{n}"),
            why,
        ));
    }
    Ok(total)
}

pub fn shard(
    study: &Study,
    backend: &dyn Backend,
    (overrides, names): (SamplingOverrides, &crate::names::OptionNames),
    (k, n): (u64, u64),
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Plan, std::ops::Range<u64>, Accumulators, f64)> {
    let total = shard_samples(study, overrides, (k, n), names)?;
    let (_, seed, design) = sampling(study, overrides)?;
    let plan = Plan::new(study, total, seed, design)?;
    let range = super::shard::range(k, n, total);
    let mut acc = Accumulators::try_new(plan.specs.len(), plan.freqs.len())?;
    let started = Instant::now();
    backend.evaluate(&plan, range.clone(), &mut acc, progress)?;
    Ok((plan, range, acc, started.elapsed().as_secs_f64()))
}

/// The run the merged parts of `run --shard` make: the result one run of the
/// whole range gives, timing aside.
pub fn merged(study: &Study, m: super::shard::Merged) -> Result<McResult> {
    let h = &m.first;
    let plan = Plan::new(study, h.samples, h.seed, h.design)?;
    if !m.acc.has_shape(plan.specs.len(), plan.freqs.len()) {
        return Err(crate::error::Error::invalid(
            m.first_path.display().to_string(),
            "part",
            "(accumulators)",
            "holds accumulators of another shape than its study's specs and frequencies",
        ));
    }
    check(&m.acc, &plan, || m.backend.kind.clone())?;
    Ok(McResult {
        backend: m.backend,
        noise_share: super::noise_share::NoiseShare::of(&plan, h.samples),
        plan,
        acc: m.acc,
        samples: h.samples,
        seed: h.seed,
        design: h.design,
        elapsed_s: m.elapsed_s.max(1e-9),
        auto: None,
        warnings: Vec::new(),
    })
}

pub fn run(
    study: &Study,
    backend: &dyn Backend,
    overrides: SamplingOverrides,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<McResult> {
    run_saving(study, backend, overrides, progress, None)
}

/// Where and how often a long run saves its accumulators (`run --checkpoint`),
/// and the state it resumes from (`run --resume`).
pub struct Checkpoint {
    pub path: std::path::PathBuf,
    pub interval: std::time::Duration,
    /// Samples per evaluation call between saves: fixed per backend (not
    /// timed), so that a run's chunks, and so its bits, are the same every
    /// time and a resumed run starts on one of them.
    pub chunk: u64,
    /// What every save says of the run (study, seed, design, N, backend).
    pub header: super::shard::PartHeader,
    /// What `--resume` found; None for a fresh run.
    pub resume: Option<Resumed>,
}

/// A checkpoint's state: the accumulators saved, the samples they hold, the
/// round of a `samples = "auto"` run they were in, and the seconds of
/// evaluation they took (a resumed run's time and rate count them too).
#[derive(Clone)]
pub struct Resumed {
    pub acc: Accumulators,
    pub done: u64,
    pub round: Option<u64>,
    pub elapsed_s: f64,
}

/// Saves that failed during a run: the run goes on (its results do not
/// depend on them), and says so once at the end.
#[derive(Default)]
struct FailedSaves {
    count: u64,
    first: Option<String>,
}

impl FailedSaves {
    fn warning(&self) -> Option<String> {
        let first = self.first.as_ref()?;
        Some(format!(
            "{} checkpoint save(s) failed ({first}); the run went on and its results are \
             complete, but a run killed meanwhile could not have resumed from them",
            self.count
        ))
    }
}

/// Evaluate `range` into `acc`; with a checkpoint, in its fixed chunks (whole
/// granules), saving after a chunk whenever the interval has passed.
fn evaluate(
    backend: &dyn Backend,
    plan: &Plan,
    range: std::ops::Range<u64>,
    acc: &mut Accumulators,
    progress: &(dyn Fn(u64) + Sync),
    saving: Option<(
        &Checkpoint,
        &mut Instant,
        Option<u64>,
        f64,
        &mut FailedSaves,
    )>,
) -> Result<()> {
    let Some((cp, last, round, elapsed_before, failed)) = saving else {
        return backend.evaluate(plan, range, acc, progress);
    };
    let mut at = range.start;
    let started = Instant::now();
    while at < range.end {
        // Up to the next multiple of the chunk: the boundaries do not depend on
        // where a resumed run started.
        let next = ((at / cp.chunk) + 1) * cp.chunk;
        let len = next.min(range.end) - at;
        backend.evaluate(plan, at..at + len, acc, progress)?;
        at += len;
        if last.elapsed() >= cp.interval && at < range.end {
            let mut h = cp.header.clone();
            h.range = [0, at];
            h.round_target = round;
            h.elapsed_s = elapsed_before + started.elapsed().as_secs_f64();
            // A full disk is no reason to lose the run: the next save tries again.
            if let Err(e) = super::shard::write_to(&cp.path, &h, acc) {
                failed.count += 1;
                failed.first.get_or_insert_with(|| e.to_string());
            }
            *last = Instant::now();
        }
    }
    Ok(())
}

/// `run` that saves checkpoints and resumes from one.
pub fn run_saving(
    study: &Study,
    backend: &dyn Backend,
    overrides: SamplingOverrides,
    progress: &(dyn Fn(u64) + Sync),
    checkpoint: Option<&Checkpoint>,
) -> Result<McResult> {
    let (samples, seed, design) = sampling(study, overrides)?;
    let planned = match samples {
        Samples::Fixed(n) => n,
        Samples::Auto { max, .. } => max,
    };
    let plan = Plan::new(study, planned, seed, design)?;
    let (mut acc, mut done, resumed_round, elapsed_before) =
        match checkpoint.and_then(|c| c.resume.clone()) {
            Some(r) => (r.acc, r.done, r.round, r.elapsed_s),
            None => (
                Accumulators::try_new(plan.specs.len(), plan.freqs.len())?,
                0,
                None,
                0.0,
            ),
        };
    progress(done);
    let mut last = Instant::now();
    let started = Instant::now();
    let mut failed = FailedSaves::default();
    let auto = match samples {
        Samples::Fixed(n) => {
            let before = elapsed_before + started.elapsed().as_secs_f64();
            let saving = checkpoint.map(|c| (c, &mut last, None, before, &mut failed));
            evaluate(backend, &plan, done..n, &mut acc, progress, saving)?;
            done = n;
            None
        }
        Samples::Auto { half_width, max } => {
            let mut target = resumed_round.unwrap_or(AUTO_FIRST.min(max)).max(done);
            loop {
                let before = elapsed_before + started.elapsed().as_secs_f64();
                let saving = checkpoint.map(|c| (c, &mut last, Some(target), before, &mut failed));
                evaluate(backend, &plan, done..target, &mut acc, progress, saving)?;
                done = target;
                let (_, lo, hi) = acc.joint.yield_interval();
                let achieved = 0.5 * (hi - lo);
                if achieved <= half_width || done >= max {
                    break Some(AutoOutcome {
                        target_half_width: half_width,
                        achieved_half_width: achieved,
                        reached: achieved <= half_width,
                        samples: done,
                        max_samples: max,
                    });
                }
                target = (2 * done).min(max);
            }
        }
    };
    check(&acc, &plan, || backend.info().kind)?;
    Ok(McResult {
        backend: backend.info(),
        noise_share: super::noise_share::NoiseShare::of(&plan, done),
        plan,
        acc,
        samples: done,
        seed,
        design,
        elapsed_s: (elapsed_before + started.elapsed().as_secs_f64()).max(1e-9),
        auto,
        warnings: failed.warning().into_iter().collect(),
    })
}

/// Spec `si`'s in-band frequencies, worst first: the lowest yield, then the
/// highest quantile at the study's probability `p`.
pub fn worst_frequencies(r: &McResult, si: usize, p: f64) -> Vec<usize> {
    let spec = &r.plan.specs[si];
    let freqs = &r.acc.specs[si].frequencies;
    // Each key computed once per frequency, not once per comparison (a
    // quantile walks the histogram).
    let mut keyed: Vec<(f64, f64, usize)> = (0..r.plan.freqs.len())
        .filter(|&i| spec.in_band[i])
        .map(|i| {
            let a = &freqs[i];
            (a.yield_interval().0, a.quantile(p), i)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
    keyed.into_iter().map(|(_, _, i)| i).collect()
}

/// The headline: the band-worst metric's quantiles, maximum and yield. A
/// quantile above the histogram's ceiling (|m| > 1024) is None (null in JSON).
#[derive(Debug, Clone, Serialize)]
pub struct BandWorst {
    pub p50: Option<f64>,
    pub p95: Option<f64>,
    pub p99: Option<f64>,
    pub p99_73: Option<f64>,
    /// The quantile at the study's probability (the one its spec is met with).
    pub p_study: Option<f64>,
    /// None when no sample was measured (every sample of a lot unstable).
    pub max: Option<f64>,
    #[serde(rename = "yield")]
    pub yield_: f64,
    pub yield_lo: f64,
    pub yield_hi: f64,
}

impl BandWorst {
    pub fn of(a: &MetricAccumulator, probability: f64) -> Self {
        let (y, lo, hi) = a.yield_interval();
        BandWorst {
            p50: a.quantile_known(0.5),
            p95: a.quantile_known(0.95),
            p99: a.quantile_known(0.99),
            p99_73: a.quantile_known(0.9973),
            p_study: a.quantile_known(probability),
            max: (a.n > 0).then(|| a.max()),
            yield_: y,
            yield_lo: lo,
            yield_hi: hi,
        }
    }
}

/// One spec's part of a run: its own band-worst statistics and yield.
#[derive(Debug, Clone, Serialize)]
pub struct SpecSummary {
    pub name: String,
    pub metric: String,
    pub metric_unit: String,
    pub band_hz: [f64; 2],
    pub max_error: f64,
    /// An absolute spec's limit as a rate at the bench amplitude, in deg/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_error_deg_s: Option<f64>,
    pub band_worst: BandWorst,
    /// This spec alone is met: its yield's 95 % lower bound reaches the probability.
    pub pass: bool,
}

impl SpecSummary {
    pub fn of(plan: &Plan, acc: &Accumulators, s: usize, probability: f64) -> Self {
        let spec = &plan.specs[s];
        let band_worst = BandWorst::of(&acc.specs[s].band_worst, probability);
        SpecSummary {
            name: spec.name.clone(),
            metric: spec.metric.name().into(),
            metric_unit: spec.metric.unit().into(),
            band_hz: [spec.band_hz.0, spec.band_hz.1],
            max_error: spec.max_error,
            max_error_deg_s: spec
                .max_rate
                .map(|r| crate::units::without_noise(r.to_degrees())),
            pass: band_worst.yield_lo >= probability,
            band_worst,
        }
    }
}

/// The joint yield: P(every spec met), with its Wilson 95 % interval.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct JointYield {
    #[serde(rename = "yield")]
    pub yield_: f64,
    pub yield_lo: f64,
    pub yield_hi: f64,
    pub failing: u64,
}

impl JointYield {
    pub fn of(acc: &Accumulators) -> Self {
        let (y, lo, hi) = acc.joint.yield_interval();
        JointYield {
            yield_: y,
            yield_lo: lo,
            yield_hi: hi,
            failing: acc.joint.n - acc.joint.pass,
        }
    }
}

/// The lot's part of a run (docs/model.md §10).
#[derive(Debug, Clone, Serialize)]
pub struct LotSummary {
    /// The gyro parameters that vary, by key.
    pub parameters: Vec<String>,
    /// Samples whose closed loop is unstable: they fail every spec and are left
    /// out of the quantiles, means and maxima.
    pub unstable: u64,
    pub unstable_fraction: f64,
}

impl LotSummary {
    pub fn of(plan: &Plan, acc: &Accumulators) -> Option<Self> {
        if !plan.per_sample_gyro {
            return None;
        }
        let n = acc.joint.n.max(1);
        Some(LotSummary {
            parameters: plan
                .random
                .iter()
                .filter_map(|r| r.factor.lot().map(|p| p.key().to_string()))
                .collect(),
            unstable: acc.joint.unstable,
            unstable_fraction: acc.joint.unstable as f64 / n as f64,
        })
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub study: String,
    pub samples: u64,
    pub frequencies: usize,
    pub backend: String,
    pub adapter: BackendInfo,
    pub seed: u64,
    pub design: DesignName,
    pub elapsed_s: f64,
    pub evals_per_s: f64,
    pub metric: String,
    pub metric_unit: String,
    pub band_hz: [f64; 2],
    pub max_error: f64,
    pub probability: f64,
    /// The first spec's band-worst statistics (`specs` holds every spec's).
    pub band_worst: BandWorst,
    /// The headline: every spec met at once.
    pub joint: JointYield,
    /// Every spec is met jointly: the joint yield's 95 % lower bound reaches
    /// the probability.
    pub pass: bool,
    pub specs: Vec<SpecSummary>,
    /// Which factor the failing samples fail through, per spec.
    pub failures: super::attribution::Failures,
    /// With `samples = "auto"`: the target half-width, the one achieved, whether
    /// it was reached, and the samples drawn against `max_samples`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auto: Option<AutoOutcome>,
    /// A production lot: which gyro parameters vary, and how many samples had
    /// an unstable loop (null without a lot).
    pub lot: Option<LotSummary>,
    /// The correlations the samples carry, pair by pair (empty: independent).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub correlations: Vec<super::correlation::CarriedCorrelation>,
    pub gyrotol_version: String,
    /// The version, command line, study file and its SHA-256, the resolved study.
    pub provenance: Provenance,
}

impl Summary {
    pub fn of(study: &Study, r: &McResult, failures: super::attribution::Failures) -> Self {
        let probability = study.probability();
        let specs: Vec<SpecSummary> = (0..r.plan.specs.len())
            .map(|s| SpecSummary::of(&r.plan, &r.acc, s, probability))
            .collect();
        let first = &specs[0];
        let joint = JointYield::of(&r.acc);
        Summary {
            study: study.name.clone(),
            samples: r.samples,
            frequencies: r.plan.freqs.len(),
            backend: r.backend.kind.clone(),
            adapter: r.backend.clone(),
            seed: r.seed,
            design: r.design,
            elapsed_s: r.elapsed_s,
            evals_per_s: r.evals_per_s(),
            metric: first.metric.clone(),
            metric_unit: first.metric_unit.clone(),
            band_hz: first.band_hz,
            max_error: first.max_error,
            probability,
            band_worst: first.band_worst.clone(),
            pass: joint.yield_lo >= probability,
            joint,
            specs,
            failures,
            auto: r.auto,
            lot: LotSummary::of(&r.plan, &r.acc),
            correlations: super::correlation::carried(study, &r.plan, r.samples),
            gyrotol_version: env!("CARGO_PKG_VERSION").into(),
            provenance: Provenance::of(study, Some(r)),
        }
    }
}

/// `Accumulators::check` with the plan's spec names, for a run on the backend
/// of kind `backend` (`Error::on_backend`).
pub fn check(acc: &Accumulators, plan: &Plan, backend: impl FnOnce() -> String) -> Result<()> {
    let names: Vec<&str> = plan.specs.iter().map(|s| s.name.as_str()).collect();
    acc.check(&plan.freqs, &names)
        .map_err(|e| e.on_backend(&backend()))
}
