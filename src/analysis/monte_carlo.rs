//! A Monte Carlo study: draw samples through a backend into accumulators, a fixed
//! number or until the headline yield is known well enough (`samples = "auto"`).

use crate::engine::plan::Plan;
use crate::engine::{Backend, BackendInfo, TILE};
use crate::error::Result;
use crate::output::progress::Progress;
use crate::stats::accumulator::Accumulators;
use crate::study::validate::{self, Blame, Origin};
use crate::study::{DesignName, Samples, Sampling, Study};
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
    pub elapsed_s: f64,
    pub backend: BackendInfo,
    /// How a `samples = "auto"` run ended; None for a fixed count.
    pub auto: Option<AutoOutcome>,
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

/// The first round of an automatic run; each round doubles the total.
const AUTO_FIRST: u64 = 64 * TILE;

pub fn run(
    study: &Study,
    backend: &dyn Backend,
    overrides: SamplingOverrides,
    quiet: bool,
) -> Result<McResult> {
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
    let planned = match samples {
        Samples::Fixed(n) => n,
        Samples::Auto { max, .. } => max,
    };
    let plan = Plan::new(study, planned, seed, design)?;
    let mut acc = Accumulators::try_new(plan.freqs.len())?;
    let progress = Progress::new(
        matches!(samples, Samples::Fixed(_)).then_some(planned),
        "monte carlo",
        quiet,
    );
    let started = Instant::now();
    let (done, auto) = match samples {
        Samples::Fixed(n) => {
            backend.evaluate(&plan, 0..n, &mut acc, &|k| progress.advance(k))?;
            (n, None)
        }
        Samples::Auto { half_width, max } => {
            let mut done = 0;
            let mut target = AUTO_FIRST.min(max);
            loop {
                backend.evaluate(&plan, done..target, &mut acc, &|k| progress.advance(k))?;
                done = target;
                let (_, lo, hi) = acc.band_worst.yield_interval();
                let achieved = 0.5 * (hi - lo);
                if achieved <= half_width || done >= max {
                    break (
                        done,
                        Some(AutoOutcome {
                            target_half_width: half_width,
                            achieved_half_width: achieved,
                            reached: achieved <= half_width,
                            samples: done,
                            max_samples: max,
                        }),
                    );
                }
                target = (2 * done).min(max);
            }
        }
    };
    progress.finish();
    Ok(McResult {
        backend: backend.info(),
        plan,
        acc,
        samples: done,
        seed,
        design,
        elapsed_s: started.elapsed().as_secs_f64().max(1e-9),
        auto,
    })
}
