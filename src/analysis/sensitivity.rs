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
            },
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
    SensitivityResult {
        by_frequency: specs
            .clone()
            .map(|s| {
                (0..f)
                    .map(|k| sums.estimate(sp.frequency_output(s, k), resamples, seed))
                    .collect()
            })
            .collect(),
        band_worst: specs
            .map(|s| sums.estimate(sp.band_worst_output(s), resamples, seed))
            .collect(),
        joint: sums.estimate(sp.joint_output(), resamples, seed),
        base_samples: sums.counts.iter().sum(),
        evaluations: sums.counts.iter().sum::<u64>() as f64 * (sp.factors + 2) as f64 * f as f64,
    }
}

impl SensitivityResult {
    /// The indices the tolerance table shows: of the band-worst metric with one
    /// spec, of the joint failure with several.
    pub fn headline(&self) -> &[SobolEstimate] {
        if self.band_worst.len() == 1 {
            &self.band_worst[0]
        } else {
            &self.joint
        }
    }

    /// What `headline` is of, for labels.
    pub fn headline_name(&self) -> &'static str {
        if self.band_worst.len() == 1 {
            "the band-worst metric"
        } else {
            "the joint failure (any spec failed)"
        }
    }
}
