//! The tolerance table: per random factor, its share of the variance (Sobol'
//! indices of the band-worst metric), its shares of the linearized bounds, and
//! the tolerances the three allocations allow, with their verification.

use super::allocation::Allocation;
use super::linearized::Linearized;
use super::monte_carlo::McResult;
use super::sensitivity::SensitivityResult;
use crate::engine::plan::Plan;

#[derive(Debug, Clone, serde::Serialize)]
pub struct ToleranceRow {
    pub factor: String,
    pub unit: String,
    pub distribution: String,
    pub study_tolerance: f64,
    /// What the tolerances of the row are: "±" (half-width), "3σ" or "max".
    pub tolerance_kind: String,
    /// Some bootstrap interval of S1 or ST leaves [0, 1] (estimator noise:
    /// printed clipped).
    pub interval_outside_unit: bool,
    pub s1: f64,
    pub s1_lo: f64,
    pub s1_hi: f64,
    pub st: f64,
    pub st_lo: f64,
    pub st_hi: f64,
    /// The spec whose band-worst metric S1 and ST are of: where the factor's
    /// total index is largest.
    pub indices_of: String,
    /// The input S1 and ST are of: the factor, or its correlated group
    /// ("alpha1 + alpha2"), indexed as one (Sobol' indices assume
    /// independent inputs).
    pub sobol_input: String,
    pub contribution_pct: f64,
    /// Shares of the closed forms, which cover the relative error of the first
    /// complex spec; None without one.
    pub worst_case_share: Option<f64>,
    pub rss_share: Option<f64>,
    /// The largest tolerance alone; None when the spec fails even at 1e-4×.
    pub max_tolerance_alone: Option<f64>,
    /// false: the spec set no limit up to `max_tolerance_alone`, where the search
    /// stopped (the factor's range of validity, or 1000× its study tolerance).
    pub alone_bounded: bool,
    /// What remains conservative in `max_tolerance_alone`: the relative gap to
    /// the limit at which the yield's point estimate meets the spec (None: no limit).
    pub alone_conservatism: Option<f64>,
    /// None when the joint (weighted) search cannot meet the spec.
    pub tolerance_joint: Option<f64>,
    pub tolerance_weighted: Option<f64>,
    /// The independent check of the alone tolerance; None when there is none.
    pub verified_yield: Option<f64>,
    pub verified_yield_lo: Option<f64>,
    pub verified: bool,
    /// The joint and weighted allocations may change this tolerance (lot
    /// factors and the gyro's own are held at the study's by default).
    pub allocated: bool,
    /// A gyro parameter spread across the lot (docs/model.md §10).
    pub lot: bool,
}

/// How the linearized answers compare with the Monte Carlo one over the band.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct LinearizedComparison {
    /// Largest worst-case bound over the band, and the Monte Carlo band-worst maximum.
    pub worst_case: f64,
    pub monte_carlo_max: f64,
    /// Largest RSS level over the band, and the Monte Carlo band-worst quantile at the spec probability.
    pub rss: f64,
    pub monte_carlo_quantile: f64,
    pub worst_case_frequency_hz: f64,
    pub rss_frequency_hz: f64,
}

/// The spec the closed forms (relative |e|/|W_y0|) stand beside: the first
/// complex one. None under the axis-corrected reduction, whose error is not
/// the linear Σ β_k B_k the worst-case bound sums.
pub fn linearized_spec(plan: &Plan) -> Option<usize> {
    if plan.correction.is_some() {
        return None;
    }
    plan.specs
        .iter()
        .position(|s| s.metric == crate::model::metrics::Metric::Complex)
}

/// The frequency of the largest `v` in the band of the linearized spec (the
/// first spec's band when none is complex).
fn band_argmax(plan: &Plan, v: &[f64]) -> usize {
    let band = &plan.specs[linearized_spec(plan).unwrap_or(0)].in_band;
    (0..plan.freqs.len())
        .filter(|&k| band[k])
        .max_by(|&a, &b| v[a].total_cmp(&v[b]))
        .unwrap_or(0)
}

pub fn compare(
    plan: &Plan,
    lin: &Linearized,
    mc: &McResult,
    probability: f64,
) -> Option<LinearizedComparison> {
    let s = linearized_spec(plan)?;
    let wk = band_argmax(plan, &lin.worst_case);
    let rk = band_argmax(plan, &lin.rss);
    let band_worst = &mc.acc.specs[s].band_worst;
    Some(LinearizedComparison {
        worst_case: lin.worst_case[wk],
        monte_carlo_max: band_worst.max(),
        rss: lin.rss[rk],
        monte_carlo_quantile: band_worst.quantile(probability),
        worst_case_frequency_hz: plan.freqs[wk],
        rss_frequency_hz: plan.freqs[rk],
    })
}

pub fn rows(
    plan: &Plan,
    sens: &SensitivityResult,
    lin: &Linearized,
    alloc: &Allocation,
) -> Vec<ToleranceRow> {
    let wk = band_argmax(plan, &lin.worst_case);
    let rk = band_argmax(plan, &lin.rss);
    let headline = sens.headline();
    let linear = linearized_spec(plan).is_some();
    // A correlated group's index counts once, not once per member.
    let total_st: f64 = headline
        .iter()
        .zip(&plan.groups)
        .enumerate()
        .filter(|(i, (_, g))| plan.groups.iter().position(|h| h == *g) == Some(*i))
        .map(|(_, ((_, e), _))| e.st.max(0.0))
        .filter(|x| x.is_finite())
        .sum();
    let inputs = crate::analysis::correlation::input_names(plan);
    plan.random
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let (of, e) = headline[i];
            let t0 = alloc.study_tolerance[i];
            let a = alloc.alone[i];
            let alone = a.reachable.then_some(a.scale * t0);
            let v = alloc.verify_alone[i];
            ToleranceRow {
                factor: r.factor.key().to_string(),
                unit: r.factor.kind().si_unit().to_string(),
                distribution: r.distribution.name().to_string(),
                study_tolerance: t0,
                tolerance_kind: crate::engine::plan::tolerance_kind(r.factor, &r.distribution)
                    .to_string(),
                interval_outside_unit: [e.s1_lo, e.st_lo].iter().any(|&v| v < 0.0)
                    || [e.s1_hi, e.st_hi].iter().any(|&v| v > 1.0),
                s1: e.s1,
                s1_lo: e.s1_lo,
                s1_hi: e.s1_hi,
                st: e.st,
                st_lo: e.st_lo,
                st_hi: e.st_hi,
                contribution_pct: if total_st > 0.0 {
                    100.0 * e.st.max(0.0) / total_st
                } else {
                    0.0
                },
                indices_of: plan.specs[of].name.clone(),
                sobol_input: inputs[i].clone(),
                // The closed forms are of the nominal gyro: blind to a lot's spread.
                worst_case_share: (linear && r.factor.lot().is_none())
                    .then(|| lin.worst_case_share[wk][i]),
                rss_share: (linear && r.factor.lot().is_none()).then(|| lin.rss_share[rk][i]),
                max_tolerance_alone: alone,
                alone_bounded: a.bounded,
                alone_conservatism: alloc.alone_conservatism[i],
                tolerance_joint: match (alloc.allocated[i], alloc.joint.reachable) {
                    (false, _) => Some(t0),
                    (true, true) => Some(alloc.joint.scale * t0),
                    (true, false) => None,
                },
                tolerance_weighted: (alloc.weighted[i] > 0.0).then_some(alloc.weighted[i]),
                verified_yield: v.map(|v| v.yield_),
                verified_yield_lo: v.map(|v| v.yield_lo),
                verified: v.is_some_and(|v| v.verified),
                allocated: alloc.allocated[i],
                lot: r.factor.lot().is_some(),
            }
        })
        .collect()
}
