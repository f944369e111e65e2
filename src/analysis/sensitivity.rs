//! Sobol' indices of every random factor for the band-worst metric and for each
//! frequency, through a backend (GPU by default where present).

use crate::engine::sensitivity::SensitivityPlan;
use crate::engine::Backend;
use crate::error::{format_hz, Error, Result};
use crate::stats::exact_sum::SumStatus;
use crate::stats::sobol_indices::{SobolEstimate, SobolSums};
use crate::study::Study;

#[derive(Debug, Clone)]
pub struct SensitivityResult {
    /// [frequency][factor]
    pub by_frequency: Vec<Vec<SobolEstimate>>,
    /// [factor], for the band-worst metric.
    pub band_worst: Vec<SobolEstimate>,
    pub base_samples: u64,
    pub evaluations: f64,
}

pub fn run(study: &Study, backend: &dyn Backend, seed: u64) -> Result<SensitivityResult> {
    let n = study.sensitivity.samples;
    let sp = SensitivityPlan::new(study, n, seed, study.sampling.design)?;
    let mut sums = sp.new_sums();
    backend.evaluate_sensitivity(&sp, 0..n, &mut sums)?;
    if let Some((output, status)) = sums.first_inexact() {
        // The band-worst output comes last; report a frequency where there is one.
        let freq = match sp.plan.freqs.get(output) {
            Some(&hz) => format_hz(hz),
            None => "the band-worst metric".to_string(),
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
    SensitivityResult {
        by_frequency: (0..f).map(|o| sums.estimate(o, resamples, seed)).collect(),
        band_worst: sums.estimate(f, resamples, seed),
        base_samples: sums.counts.iter().sum(),
        evaluations: sums.counts.iter().sum::<u64>() as f64 * (sp.factors + 2) as f64 * f as f64,
    }
}
