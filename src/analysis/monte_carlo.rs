//! A Monte Carlo study: draw samples through a backend into accumulators, a fixed
//! number or until the headline yield is known well enough (`samples = "auto"`).

use crate::engine::plan::Plan;
use crate::engine::{Backend, BackendInfo, TILE};
use crate::error::{Error, Result};
use crate::output::progress::Progress;
use crate::stats::accumulator::Accumulators;
use crate::study::{DesignName, Samples, Study};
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
    if study.defects.random().is_empty() {
        return Err(Error::invalid(
            study.source.as_str(),
            "defects",
            "(no distribution)",
            "a Monte Carlo study needs at least one factor with a distribution",
        ));
    }
    let planned = match samples {
        Samples::Fixed(n) => n,
        Samples::Auto { max, .. } => {
            if design == DesignName::Lhs {
                return Err(Error::invalid(
                    study.source.as_str(),
                    "study.samples",
                    "\"auto\"",
                    "a Latin hypercube needs its N in advance; give a number, or use design = \"mc\" or \"sobol\"",
                ));
            }
            max
        }
    };
    let plan = Plan::new(study, planned, seed, design)?;
    let mut acc = Accumulators::new(plan.freqs.len());
    let progress = Progress::new(
        matches!(samples, Samples::Fixed(_)).then_some(planned),
        "monte carlo",
        quiet,
    );
    let started = Instant::now();
    let done = match samples {
        Samples::Fixed(n) => {
            backend.evaluate(&plan, 0..n, &mut acc, &|k| progress.advance(k))?;
            n
        }
        Samples::Auto { half_width, max } => {
            let mut done = 0;
            let mut target = AUTO_FIRST.min(max);
            loop {
                backend.evaluate(&plan, done..target, &mut acc, &|k| progress.advance(k))?;
                done = target;
                let (_, lo, hi) = acc.band_worst.yield_interval();
                if 0.5 * (hi - lo) <= half_width || done >= max {
                    break;
                }
                target = (2 * done).min(max);
            }
            done
        }
    };
    progress.finish();
    acc.check(&plan.freqs)?;
    Ok(McResult {
        backend: backend.info(),
        plan,
        acc,
        samples: done,
        seed,
        design,
        elapsed_s: started.elapsed().as_secs_f64().max(1e-9),
    })
}
