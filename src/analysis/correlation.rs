//! The correlations a run's samples actually carry (docs/model.md §13): for
//! each pair the study asks for, Spearman's rank correlation of the factors'
//! values over the run's first samples, beside the coefficient asked (of the
//! normal scores; a Gaussian copula's rank correlation is (6/π) asin(ρ/2)).
//! And the groups the Sobol' indices index as one input.

use crate::engine::plan::Plan;
use crate::study::Study;

/// The samples the rank correlations are taken over, at most.
pub const SAMPLES: u64 = 20_000;

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CarriedCorrelation {
    pub pair: [String; 2],
    /// The coefficient asked: the normal scores' correlation.
    pub asked: f64,
    /// What a Gaussian copula gives as the rank correlation: (6/π) asin(ρ/2).
    pub expected_rank: f64,
    /// Spearman's rank correlation of the drawn values.
    pub rank: f64,
    pub samples: u64,
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    for (rank, &i) in order.iter().enumerate() {
        r[i] = rank as f64;
    }
    r
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx > 0.0 && syy > 0.0 {
        sxy / (sxx * syy).sqrt()
    } else {
        0.0
    }
}

/// The rank correlations of the study's pairs over the first `samples`
/// (at most SAMPLES) of `plan`; empty without a `[correlation]`.
pub fn carried(study: &Study, plan: &Plan, samples: u64) -> Vec<CarriedCorrelation> {
    if study.correlations.is_empty() {
        return Vec::new();
    }
    let n = samples.min(SAMPLES);
    let values: Vec<Vec<f64>> = (0..n).map(|i| plan.values(i)).collect();
    let column = |k: usize| -> Vec<f64> { values.iter().map(|v| v[k]).collect() };
    let at = |f| plan.random.iter().position(|r| r.factor == f);
    study
        .correlations
        .pairs
        .iter()
        .filter_map(|&(a, b, rho)| {
            let (i, j) = (at(a)?, at(b)?);
            Some(CarriedCorrelation {
                pair: [a.key().to_string(), b.key().to_string()],
                asked: rho,
                expected_rank: 6.0 / std::f64::consts::PI * (rho / 2.0).asin(),
                rank: pearson(&ranks(&column(i)), &ranks(&column(j))),
                samples: n,
            })
        })
        .collect()
}

/// Each random factor's Sobol' input as people read it: its own key, or its
/// group's keys joined by " + " where a correlation joins it to others.
pub fn input_names(plan: &Plan) -> Vec<String> {
    plan.groups
        .iter()
        .map(|&g| {
            plan.random
                .iter()
                .zip(&plan.groups)
                .filter(|(_, &h)| h == g)
                .map(|(r, _)| r.factor.key())
                .collect::<Vec<_>>()
                .join(" + ")
        })
        .collect()
}
