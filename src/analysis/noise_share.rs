//! The measurement noise's share of the variance of e at each frequency
//! (docs/model.md §14): how much of the measured error's spread is the noise's
//! and how much the installation's, for the report's figure and table.
//!
//! e with its noise and e₀ without it are formed from the same samples (the
//! design's first `SAMPLES`, their installation and gyro in common), and the
//! share is the spread of what the noise adds, e − e₀, over the spread of e:
//! Σ|d − d̄|² / Σ|e − ē|² with d = e − e₀. Under the direct reduction d is the
//! noise itself, independent of the installation, so the share is the noise's
//! part of u²(Re e) + u²(Im e); under the axis-corrected one d also holds the
//! calibration's noise through φ̂ and its product with the installation's error.

use crate::engine::plan::Plan;
use crate::model::C64;
use rayon::prelude::*;

/// Samples the share is formed from: its relative standard error is about
/// √(2/n) of the smaller variance's, a percent, enough for a figure.
pub const SAMPLES: u64 = 16_384;

#[derive(Debug, Clone, PartialEq)]
pub struct NoiseShare {
    pub samples: u64,
    /// Per grid frequency: the noise's share of u²(Re e) + u²(Im e), 0 to 1.
    pub share: Vec<f64>,
}

impl NoiseShare {
    /// The share where the plan has noise (None: noiseless), from the first
    /// `SAMPLES` of its design (all of them in a smaller run).
    pub fn of(plan: &Plan, samples: u64) -> Option<NoiseShare> {
        plan.noise.as_ref()?;
        let n = samples.clamp(2, SAMPLES);
        let drawn: Vec<_> = (0..n)
            .into_par_iter()
            .map(|i| {
                let noisy = plan.sample(i);
                let quiet = plan.sample_at(&plan.values(i), None);
                (noisy, quiet)
            })
            .filter(|(s, _)| s.stable)
            .collect();
        let share = (0..plan.freqs.len())
            .into_par_iter()
            .map(|fi| {
                let table = (!plan.per_sample_gyro).then(|| plan.basis_at(None, fi));
                let (mut measured, mut added) = (Vec::new(), Vec::new());
                for (noisy, quiet) in &drawn {
                    let own;
                    let fb = match &table {
                        Some(fb) => fb,
                        None => {
                            own = plan.basis_at(noisy.gyro.as_ref(), fi);
                            &own
                        }
                    };
                    let e = plan.measured_error(&noisy.coefficients, fb, fi, noisy.index);
                    measured.push(e);
                    added.push(e - plan.measured_error(&quiet.coefficients, fb, fi, None));
                }
                let total = spread(&measured);
                if total > 0.0 {
                    (spread(&added) / total).min(1.0)
                } else {
                    0.0
                }
            })
            .collect();
        Some(NoiseShare {
            samples: drawn.len() as u64,
            share,
        })
    }
}

/// Σ|e − ē|² (the sum of both parts' squared deviations).
fn spread(values: &[C64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mean = values.iter().sum::<C64>() / values.len() as f64;
    values.iter().map(|e| (e - mean).norm_sqr()).sum()
}
