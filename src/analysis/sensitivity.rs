//! Sobol' indices of every random factor: for each spec's metric at each
//! frequency and its band-worst, and for the joint failure (a sample failing
//! any spec), through a backend (GPU by default where present).

use crate::engine::sensitivity::SensitivityPlan;
use crate::engine::Backend;
use crate::error::{format_hz, Error, Result};
use crate::stats::exact_sum::SumStatus;
use crate::stats::sobol_indices::{SobolEstimate, SobolSums};
use crate::study::Study;

#[derive(Debug, Clone)]
pub struct SensitivityResult {
    /// [spec][frequency][factor]
    pub by_frequency: Vec<Vec<Vec<SobolEstimate>>>,
    /// [spec][factor], for each spec's band-worst metric.
    pub band_worst: Vec<Vec<SobolEstimate>>,
    /// [factor], for the joint failure indicator.
    pub joint: Vec<SobolEstimate>,
    pub base_samples: u64,
    pub evaluations: f64,
    /// Each factor's input: factors a correlation joins share one group and
    /// one set of indices (Sobol' indices assume independent inputs).
    pub groups: Vec<usize>,
}

pub fn run(study: &Study, backend: &dyn Backend, seed: u64) -> Result<SensitivityResult> {
    let n = study.sensitivity.samples;
    let sp = SensitivityPlan::new(study, n, seed, study.sampling.design)?;
    let mut sums = sp.new_sums();
    backend.evaluate_sensitivity(&sp, 0..n, &mut sums)?;
    if let Some((output, status)) = sums.first_inexact() {
        // Per-frequency outputs first; report a frequency where there is one.
        let f = sp.plan.freqs.len();
        let specs = sp.plan.specs.len();
        let freq = if output < specs * f {
            format_hz(sp.plan.freqs[output % f])
        } else {
            "the band-worst metric".to_string()
        };
        return Err(match status {
            SumStatus::Overflow => Error::SumOverflow { freq },
            _ => Error::NonFinite {
                samples: format!("some of the {n} Sobol' base samples"),
                freq,
                elsewhere: String::new(),
                on_gpu: false,
            }
            .on_backend(&backend.info().kind),
        });
    }
    Ok(estimate(&sp, &sums, study.sensitivity.bootstrap, seed))
}

/// Point estimates and bootstrap intervals from accumulated sums.
pub fn estimate(
    sp: &SensitivityPlan,
    sums: &SobolSums,
    resamples: u64,
    seed: u64,
) -> SensitivityResult {
    let f = sp.plan.freqs.len();
    let specs = 0..sp.plan.specs.len();
    // The indices are of the inputs (groups); each factor shows its group's.
    let groups = &sp.plan.groups;
    let by_factor = |output: usize| -> Vec<SobolEstimate> {
        let of_inputs = sums.estimate(output, resamples, seed);
        groups.iter().map(|&g| of_inputs[g]).collect()
    };
    SensitivityResult {
        by_frequency: specs
            .clone()
            .map(|s| {
                (0..f)
                    .map(|k| by_factor(sp.frequency_output(s, k)))
                    .collect()
            })
            .collect(),
        band_worst: specs.map(|s| by_factor(sp.band_worst_output(s))).collect(),
        joint: by_factor(sp.joint_output()),
        base_samples: sums.counts.iter().sum(),
        evaluations: sums.counts.iter().sum::<u64>() as f64 * (sp.inputs + 2) as f64 * f as f64,
        groups: groups.clone(),
    }
}

impl SensitivityResult {
    /// The indices the tolerance table shows, factor by factor, with the spec
    /// they are of: each spec's band-worst metric, the spec where the factor's
    /// total index is largest (with one spec, that spec). The joint failure's
    /// indices are beside them in `joint`; an indicator that rarely changes
    /// makes them noisy, and undefined when no sample fails.
    pub fn headline(&self) -> Vec<(usize, SobolEstimate)> {
        let factors = self.band_worst.first().map_or(0, Vec::len);
        (0..factors)
            .map(|i| {
                (0..self.band_worst.len())
                    .map(|s| (s, defined(self.band_worst[s][i])))
                    .max_by(|a, b| a.1.st.total_cmp(&b.1.st).then(b.0.cmp(&a.0)))
                    .expect("a study has at least one spec")
            })
            .collect()
    }
}

/// An output that never varies has no variance to share: every index is 0
/// (the estimators give 0/0 there).
pub fn defined(e: SobolEstimate) -> SobolEstimate {
    let fix = |x: f64| if x.is_finite() { x } else { 0.0 };
    SobolEstimate {
        s1: fix(e.s1),
        s1_lo: fix(e.s1_lo),
        s1_hi: fix(e.s1_hi),
        st: fix(e.st),
        st_lo: fix(e.st_lo),
        st_hi: fix(e.st_hi),
    }
}
