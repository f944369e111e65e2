//! Tolerance allocation under the spec. Each random factor's distribution has a
//! scale, its tolerance T (half-width or 3σ). Every search draws the same samples
//! (common random numbers: same seed, design and N), so the headline yield is a
//! deterministic function of the tolerances, and "meets the spec" means the
//! yield's Wilson 95 % lower bound reaches the probability.
//!
//! - each alone: the largest T_i, others at their study values (bisection in log T
//!   at `allocation.samples`, then its last steps again at [`refine_samples`], so
//!   that the limit's conservatism, set by the Wilson bound's width, shrinks as
//!   the samples grow; the point-estimate limit at those samples gives the
//!   conservatism that remains, reported next to the limit);
//! - jointly: the largest common scale λ of all the tolerances;
//! - cost-weighted: the T that maximize Σ w_i log T_i subject to the spec, started
//!   from the RSS optimum T_i ∝ √w_i / a_i (a_i: RSS sensitivity per unit
//!   tolerance) and refined by steps along the spec boundary.
//!
//! Every allocated set is then checked by an independent run with a new seed.

use crate::analysis::linearized;
use crate::engine::plan::{self as plan_mod, Plan, SampledFactor};

fn plan_tolerance(r: &SampledFactor) -> f64 {
    plan_mod::tolerance(r.factor, &r.distribution)
}
use crate::engine::Backend;
use crate::error::Result;
use crate::stats::accumulator::Accumulators;
use crate::study::Study;
use std::cell::Cell;

/// The searches stop expanding at this multiple of the study tolerance.
pub const MAX_SCALE: f64 = 1000.0;
pub const MIN_SCALE: f64 = 1e-4;
/// Bisection steps of `largest_passing` at most.
const MAX_BISECTIONS: usize = 64;

/// The result of a one-dimensional search for the largest passing scale.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Search {
    /// The largest scale found to pass (0 when none does).
    pub scale: f64,
    /// false when the spec still held at the largest scale searched (MAX_SCALE,
    /// `max_relax`, or where the factor would leave its range of validity): the
    /// spec sets no limit there, and `scale` is that largest scale.
    pub bounded: bool,
    /// false when the spec failed even at MIN_SCALE.
    pub reachable: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Verification {
    #[serde(rename = "yield")]
    pub yield_: f64,
    pub yield_lo: f64,
    pub yield_hi: f64,
    pub samples: u64,
    pub seed: u64,
    pub verified: bool,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Allocation {
    pub study_tolerance: Vec<f64>,
    pub alone: Vec<Search>,
    pub joint: Search,
    pub weighted: Vec<f64>,
    pub weights: Vec<f64>,
    /// Which factors the joint and weighted searches moved.
    pub allocated: Vec<bool>,
    pub verify_alone: Vec<Option<Verification>>,
    /// Each alone: the scale at which the point estimate of the yield (not its
    /// Wilson lower bound) reaches the probability, at `refine_samples`; the
    /// exact limit lies near it, within the sampling error.
    pub alone_point: Vec<f64>,
    /// Each alone: the conservatism that remains, (point − reported) / point,
    /// the relative gap between the point-estimate limit and the reported
    /// (Wilson lower bound) one; NaN where there is no finite limit.
    pub alone_conservatism: Vec<Option<f64>>,
    /// The samples of the each-alone searches' last steps.
    pub refine_samples: u64,
    pub verify_joint: Option<Verification>,
    pub verify_weighted: Option<Verification>,
    /// The cost-weighted allocation with the dwell traded against the
    /// tolerances (`allocation.bench_time_weight`; None: not asked for).
    pub dwell_trade: Option<DwellTrade>,
    /// Monte Carlo runs the searches used.
    pub yield_evaluations: u64,
    pub search_samples: u64,
    pub search_seed: u64,
}

/// One rung of the tolerance–dwell trade: every dwell times `dwell_scale`, and
/// the cost-weighted tolerances that meet the spec with its noise.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TradeRung {
    pub dwell_scale: f64,
    /// The test's duration with these dwells, s (settling included).
    pub duration_s: f64,
    /// Tolerance scales, × the study's (0 everywhere: the spec cannot be met).
    pub scales: Vec<f64>,
    pub tolerances: Vec<f64>,
    /// Σ w_i ln T_i (−∞ where unreachable).
    pub tolerance_value: f64,
    /// Σ w_i ln T_i − w_t · duration: what the trade maximizes.
    pub objective: f64,
}

/// The tolerance–dwell trade: the rungs searched, the best, and its check by
/// an independent run with its dwells.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DwellTrade {
    /// w_t, the cost of a second of bench time in the weights' units.
    pub weight_per_s: f64,
    /// By dwell scale, ascending.
    pub rungs: Vec<TradeRung>,
    /// The rung of the largest objective.
    pub chosen: usize,
    pub verify: Option<Verification>,
}

/// The dwell scales the trade may reach: 2^k, k from −3 to 4.
pub const TRADE_SCALES: (i32, i32) = (-3, 4);

/// The headline yield of a study as a function of the tolerance scales, under
/// common random numbers, on the band's frequencies only (the rest cannot change it).
pub struct YieldOracle<'a> {
    study: Study,
    backend: &'a dyn Backend,
    pub samples: u64,
    pub seed: u64,
    pub probability: f64,
    calls: Cell<u64>,
}

impl<'a> YieldOracle<'a> {
    pub fn new(study: &Study, backend: &'a dyn Backend, samples: u64, seed: u64) -> Self {
        // Only the frequencies some spec looks at decide a pass.
        let mut band = study.clone();
        let specs = study.specs.clone();
        band.grid
            .retain(|&f| specs.iter().any(|s| f >= s.band_hz.0 && f <= s.band_hz.1));
        YieldOracle {
            study: band,
            backend,
            samples,
            seed,
            probability: study.probability(),
            calls: Cell::new(0),
        }
    }

    /// (yield, lo, hi) of the joint pass (every spec met) at tolerance scales `scales`.
    pub fn yield_at(&self, scales: &[f64]) -> Result<(f64, f64, f64)> {
        self.calls.set(self.calls.get() + 1);
        let plan = Plan::with_scales(
            &self.study,
            self.samples,
            self.seed,
            self.study.sampling.design,
            scales,
        )?;
        // run::preflight has checked the memory of these accumulators once; the
        // searches make hundreds of them, so they do not check it again.
        let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
        self.backend
            .evaluate(&plan, 0..self.samples, &mut acc, &|_| {})?;
        // The backend's name is asked for on a refusal only: once per yield, it
        // would read /proc/cpuinfo hundreds of times in a search.
        crate::analysis::monte_carlo::check(&acc, &plan, || self.backend.info().kind)?;
        Ok(acc.joint.yield_interval())
    }

    /// The yield at `scales` as a verification: whether its lower bound meets
    /// the probability.
    pub fn verify(&self, scales: &[f64]) -> Result<Verification> {
        let (y, lo, hi) = self.yield_at(scales)?;
        Ok(Verification {
            yield_: y,
            yield_lo: lo,
            yield_hi: hi,
            samples: self.samples,
            seed: self.seed,
            verified: lo >= self.probability,
        })
    }

    pub fn passes(&self, scales: &[f64]) -> Result<bool> {
        Ok(self.yield_at(scales)?.1 >= self.probability)
    }

    pub fn calls(&self) -> u64 {
        self.calls.get()
    }
}

/// The largest λ ≤ `max_scale` with `passes(λ)`, for `passes` true for small λ
/// and false for large; the doubling search also stops at the first power of
/// two at or past MAX_SCALE (`max_scale` infinite: that alone bounds it).
pub fn largest_passing(
    passes: &dyn Fn(f64) -> Result<bool>,
    rel_tol: f64,
    max_scale: f64,
) -> Result<Search> {
    let (mut lo, mut hi);
    let unbounded = |scale| Search {
        scale,
        bounded: false,
        reachable: true,
    };
    if max_scale < 1.0 {
        // The study's own tolerance already reaches the limit: search below it.
        if passes(max_scale)? {
            return Ok(unbounded(max_scale));
        }
        hi = max_scale;
        lo = max_scale / 2.0;
        while !passes(lo)? {
            hi = lo;
            lo /= 2.0;
            if lo < MIN_SCALE {
                return Ok(Search {
                    scale: 0.0,
                    bounded: true,
                    reachable: false,
                });
            }
        }
    } else if passes(1.0)? {
        lo = 1.0;
        hi = 2.0f64.min(max_scale);
        loop {
            if !passes(hi)? {
                break;
            }
            if hi >= max_scale || hi >= MAX_SCALE {
                return Ok(unbounded(hi));
            }
            lo = hi;
            hi = (2.0 * hi).min(max_scale);
        }
    } else {
        hi = 1.0;
        lo = 0.5;
        while !passes(lo)? {
            hi = lo;
            lo /= 2.0;
            if lo < MIN_SCALE {
                return Ok(Search {
                    scale: 0.0,
                    bounded: true,
                    reachable: false,
                });
            }
        }
    }
    // Bounded: from a factor-2 bracket, 64 halvings of log λ reach adjacent
    // floats, after which the midpoint can no longer move (a rel_tol below the
    // f64 spacing would otherwise loop forever, each step a Monte Carlo run).
    for _ in 0..MAX_BISECTIONS {
        if hi / lo - 1.0 <= rel_tol {
            break;
        }
        let mid = (lo * hi).sqrt();
        if mid <= lo || mid >= hi {
            break;
        }
        if passes(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Search {
        scale: lo,
        bounded: true,
        reachable: true,
    })
}

/// The largest scale of each random factor's tolerance that keeps every value it
/// can draw within the factor's range of validity: beyond it the model says
/// nothing, so no search goes there. Infinite where the doubling search, which
/// stops at the first power of two at or past MAX_SCALE, stays in range anyway.
pub fn validity_caps(plan: &Plan) -> Vec<f64> {
    plan.random
        .iter()
        .map(|r| {
            let keeps = |lambda: f64| {
                let scaled = plan_mod::scale_tolerance(r.factor, &r.distribution, lambda);
                crate::study::refusal(r.factor, &scaled).is_none()
            };
            let reach = MAX_SCALE.log2().ceil().exp2();
            if keeps(reach) {
                return f64::INFINITY;
            }
            // Widths grow with λ: bisect in log λ between a kept and a refused scale.
            let (mut lo, mut hi) = (0.0f64, reach);
            for _ in 0..MAX_BISECTIONS {
                let mid = if lo == 0.0 {
                    hi / 1024.0
                } else {
                    (lo * hi).sqrt()
                };
                if keeps(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
                if lo > 0.0 && hi / lo - 1.0 < 1e-9 {
                    break;
                }
            }
            lo
        })
        .collect()
}

/// The samples of the each-alone searches' last steps: a quarter of the
/// verification's (at least the search's own), so that a limit found at them,
/// whose yield's lower bound is the probability, still has its yield about
/// 2σ of the verification's above the probability and passes it.
pub fn refine_samples(search: u64, verify: u64) -> u64 {
    search.max(verify / 4)
}

/// `s` refined by `passes` at more samples: the largest passing scale near
/// `s.scale` (a factor-2 bracket about it, then bisection to `rel_tol`).
fn refine(
    s: Search,
    passes: &dyn Fn(f64) -> Result<bool>,
    rel_tol: f64,
    max_scale: f64,
) -> Result<Search> {
    if !(s.reachable && s.bounded) || s.scale <= 0.0 {
        return Ok(s);
    }
    let r = largest_passing(&|x: f64| passes(s.scale * x), rel_tol, max_scale / s.scale)?;
    Ok(Search {
        scale: if r.reachable { r.scale * s.scale } else { 0.0 },
        bounded: r.bounded,
        reachable: r.reachable,
    })
}

/// A seed for the verification runs, distinct from the search's.
pub fn verification_seed(seed: u64) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15
}

pub fn allocate(study: &Study, backend: &dyn Backend) -> Result<Allocation> {
    let settings = &study.allocation;
    let seed = study.sampling.seed;
    let oracle = YieldOracle::new(study, backend, settings.samples, seed);
    let plan = Plan::new(&oracle.study, 1, seed, study.sampling.design)?;
    let n = plan.random.len();
    let study_tolerance: Vec<f64> = plan.random.iter().map(plan_tolerance).collect();
    let weights: Vec<f64> = plan
        .random
        .iter()
        .map(|r| settings.weights.get(&r.factor).copied().unwrap_or(1.0))
        .collect();
    let allocated: Vec<bool> = plan
        .random
        .iter()
        .map(|r| settings.allocates(r.factor))
        .collect();
    let rel = settings.rel_tol;
    let caps = validity_caps(&plan);

    let refine_n = refine_samples(settings.samples, settings.verify_samples);
    let fine = YieldOracle::new(study, backend, refine_n, seed);
    let mut alone = Vec::with_capacity(n);
    let mut alone_point = Vec::with_capacity(n);
    let mut alone_conservatism = Vec::with_capacity(n);
    for i in 0..n {
        let at = |lambda: f64| {
            let mut s = vec![1.0; n];
            s[i] = lambda;
            s
        };
        let coarse = largest_passing(&|l: f64| oracle.passes(&at(l)), rel, caps[i])?;
        let (limit, point) = if refine_n > settings.samples {
            let limit = refine(coarse, &|l: f64| fine.passes(&at(l)), rel, caps[i])?;
            let point = refine(
                limit,
                &|l: f64| Ok(fine.yield_at(&at(l))?.0 >= fine.probability),
                rel,
                caps[i],
            )?;
            (limit, point)
        } else {
            let point = refine(
                coarse,
                &|l: f64| Ok(oracle.yield_at(&at(l))?.0 >= oracle.probability),
                rel,
                caps[i],
            )?;
            (coarse, point)
        };
        let conservatism = (limit.reachable && limit.bounded && point.scale > 0.0)
            .then(|| ((point.scale - limit.scale) / point.scale).max(0.0));
        alone.push(limit);
        alone_point.push(point.scale);
        alone_conservatism.push(conservatism);
    }
    let common = |lambda: f64| -> Vec<f64> {
        allocated
            .iter()
            .map(|&a| if a { lambda } else { 1.0 })
            .collect()
    };
    // The joint scale is held to max_relax and to every allocated factor's range.
    let joint_cap = (0..n)
        .filter(|&i| allocated[i])
        .map(|i| caps[i])
        .fold(settings.max_relax, f64::min);
    let joint = largest_passing(
        &|lambda: f64| oracle.passes(&common(lambda)),
        rel,
        joint_cap,
    )?;
    let weighted_scales = weighted(
        &oracle,
        &plan,
        &alone,
        &weights,
        &allocated,
        settings.max_relax,
        rel,
    )?;
    let weighted: Vec<f64> = weighted_scales
        .iter()
        .zip(&study_tolerance)
        .map(|(s, t)| s * t)
        .collect();

    let verifier = YieldOracle::new(
        study,
        backend,
        settings.verify_samples,
        verification_seed(seed),
    );
    let verify = |scales: &[f64]| verifier.verify(scales);
    let mut verify_alone = Vec::with_capacity(n);
    for (i, a) in alone.iter().enumerate() {
        verify_alone.push(if a.reachable {
            let mut s = vec![1.0; n];
            s[i] = a.scale;
            Some(verify(&s)?)
        } else {
            None
        });
    }
    let verify_joint = if joint.reachable {
        Some(verify(&common(joint.scale))?)
    } else {
        None
    };
    let verify_weighted = if weighted_scales.iter().all(|&s| s > 0.0) {
        Some(verify(&weighted_scales)?)
    } else {
        None
    };
    let trade_caps: Vec<Search> = caps
        .iter()
        .map(|&c| Search {
            scale: c.min(settings.max_relax),
            bounded: false,
            reachable: true,
        })
        .collect();
    let mut trade_calls = 0;
    let dwell_trade = match settings.bench_time_weight {
        None => None,
        Some(w_t) => {
            let t = trade(
                study,
                backend,
                &plan,
                &trade_caps,
                &weights,
                &allocated,
                w_t,
            )?;
            trade_calls = t.1;
            Some(t.0)
        }
    };
    Ok(Allocation {
        dwell_trade,
        study_tolerance,
        alone,
        joint,
        weighted,
        weights,
        allocated,
        verify_alone,
        verify_joint,
        verify_weighted,
        alone_point,
        alone_conservatism,
        refine_samples: refine_n,
        yield_evaluations: oracle.calls() + fine.calls() + trade_calls,
        search_samples: settings.samples,
        search_seed: seed,
    })
}

/// The study with every dwell times `scale`.
fn with_dwell_scale(study: &Study, scale: f64) -> Study {
    let mut s = study.clone();
    s.measurement = study.measurement.with_dwell_scale(scale);
    s
}

/// The tolerance–dwell trade (docs/allocation.md): at each dwell scale 2^k the
/// cost-weighted tolerances under that dwell's noise, and the objective
/// Σ w_i ln T_i − w_t·D; from 1, doubling (or else halving) while the objective
/// grows, within TRADE_SCALES. Longer dwells buy tolerance with diminishing
/// returns (σ ∝ 1/√T) at a linear cost, so the objective rises, then falls.
/// With its yield calls.
fn trade(
    study: &Study,
    backend: &dyn Backend,
    plan: &Plan,
    caps: &[Search],
    weights: &[f64],
    allocated: &[bool],
    w_t: f64,
) -> Result<(DwellTrade, u64)> {
    let settings = &study.allocation;
    let seed = study.sampling.seed;
    let calibration: Vec<f64> = match &study.reduction {
        crate::study::reduction::Reduction::Direct => Vec::new(),
        crate::study::reduction::Reduction::AxisCorrected { calibration_hz } => {
            calibration_hz.clone()
        }
    };
    let tol: Vec<f64> = plan.random.iter().map(plan_tolerance).collect();
    let mut calls = 0;
    let mut rung = |k: i32| -> Result<TradeRung> {
        let scale = 2f64.powi(k);
        let at = with_dwell_scale(study, scale);
        let oracle = YieldOracle::new(&at, backend, settings.samples, seed);
        let scales = weighted(
            &oracle,
            plan,
            caps,
            weights,
            allocated,
            settings.max_relax,
            settings.rel_tol,
        )?;
        calls += oracle.calls();
        let duration_s = at.measurement.duration(&study.grid, &calibration);
        let reachable = scales.iter().all(|&s| s > 0.0);
        let tolerance_value = if reachable {
            (0..scales.len())
                .map(|i| weights[i] * (scales[i] * tol[i]).ln())
                .sum()
        } else {
            f64::NEG_INFINITY
        };
        Ok(TradeRung {
            dwell_scale: scale,
            duration_s,
            tolerances: scales.iter().zip(&tol).map(|(s, t)| s * t).collect(),
            scales,
            tolerance_value,
            objective: tolerance_value - w_t * duration_s,
        })
    };
    let mut rungs = vec![rung(0)?];
    let mut best = 0;
    // Up while it pays (or while no dwell meets the spec yet: a longer one
    // only helps); else down while it pays.
    for k in 1..=TRADE_SCALES.1 {
        let next = rung(k)?;
        let unmet =
            next.objective == f64::NEG_INFINITY && rungs[best].objective == f64::NEG_INFINITY;
        let up = next.objective > rungs[best].objective || unmet;
        rungs.push(next);
        if !up {
            break;
        }
        best = rungs.len() - 1;
    }
    if best == 0 {
        for k in (TRADE_SCALES.0..0).rev() {
            let next = rung(k)?;
            let down = next.objective > rungs[best].objective;
            rungs.push(next);
            if !down {
                break;
            }
            best = rungs.len() - 1;
        }
    }
    rungs.sort_by(|a, b| a.dwell_scale.total_cmp(&b.dwell_scale));
    let chosen = (0..rungs.len())
        .max_by(|&a, &b| rungs[a].objective.total_cmp(&rungs[b].objective))
        .expect("the study's own rung");
    let best = &rungs[chosen];
    let verify = if best.tolerance_value.is_finite() {
        let verifier = YieldOracle::new(
            &with_dwell_scale(study, best.dwell_scale),
            backend,
            settings.verify_samples,
            verification_seed(seed),
        );
        Some(verifier.verify(&best.scales)?)
    } else {
        None
    };
    Ok((
        DwellTrade {
            weight_per_s: w_t,
            rungs,
            chosen,
            verify,
        },
        calls,
    ))
}

/// Scales of the cost-weighted allocation (0 everywhere when the spec cannot be met).
///
/// For an RSS constraint Σ (a_i T_i)² ≤ C with caps, maximizing Σ w_i log T_i gives
/// T_i = min(cap_i, t √w_i / a_i) for one t (KKT with bounds); t is found by
/// bisection against the Monte Carlo yield. Exchange steps then move tolerance
/// between factors while the objective improves: relax one factor by 10 %, tighten
/// the others by the common factor that keeps the spec.
fn weighted(
    oracle: &YieldOracle,
    plan: &Plan,
    alone: &[Search],
    weights: &[f64],
    allocated: &[bool],
    max_relax: f64,
    rel: f64,
) -> Result<Vec<f64>> {
    let n = weights.len();
    if alone.iter().any(|a| !a.reachable) {
        return Ok(vec![0.0; n]);
    }
    // Scales: each capped by what the factor could take alone and by max_relax.
    let cap: Vec<f64> = (0..n)
        .map(|i| {
            if allocated[i] {
                alone[i].scale.min(max_relax)
            } else {
                1.0
            }
        })
        .collect();
    let lin = linearized::analyse(plan, oracle.probability);
    let worst = (0..plan.freqs.len())
        .max_by(|&a, &b| lin.rss[a].total_cmp(&lin.rss[b]))
        .unwrap_or(0);
    let tol: Vec<f64> = plan.random.iter().map(plan_tolerance).collect();
    // t √w_i / a_i in units of the study tolerance; a_i = 0 means "at the cap".
    let unit: Vec<f64> = (0..n)
        .map(|i| {
            let a = lin.per_tolerance[worst][i] * tol[i];
            if a > 0.0 {
                weights[i].sqrt() / a
            } else {
                f64::INFINITY
            }
        })
        .collect();
    // t = 1 puts the most sensitive allocated factor at its study tolerance.
    let reference = (0..n)
        .filter(|&i| allocated[i])
        .map(|i| unit[i])
        .fold(f64::INFINITY, f64::min);
    // A factor the closed form sees no sensitivity to starts at its cap; where
    // that fails (a spec the closed form does not cover, such as drift, binds
    // it), it scales with t like the rest.
    let shape = |t: f64, free_at_cap: bool| -> Vec<f64> {
        (0..n)
            .map(|i| {
                if !allocated[i] {
                    1.0
                } else if unit[i].is_finite() && reference.is_finite() {
                    (t * unit[i] / reference).min(cap[i])
                } else if free_at_cap {
                    cap[i]
                } else {
                    t.min(cap[i])
                }
            })
            .collect()
    };
    let mut free_at_cap = true;
    let mut s = largest_passing(&|t: f64| oracle.passes(&shape(t, true)), rel, f64::INFINITY)?;
    if !s.reachable {
        free_at_cap = false;
        s = largest_passing(
            &|t: f64| oracle.passes(&shape(t, false)),
            rel,
            f64::INFINITY,
        )?;
    }
    if !s.reachable {
        return Ok(vec![0.0; n]);
    }
    let mut best = shape(s.scale, free_at_cap);
    relax_each(oracle, &mut best, &cap, allocated, rel)?;
    let objective = |s: &[f64]| -> f64 { (0..n).map(|i| weights[i] * (s[i] * tol[i]).ln()).sum() };
    let mut best_value = objective(&best);
    for _ in 0..3 {
        let mut improved = false;
        for i in 0..n {
            if !allocated[i] || best[i] >= cap[i] {
                continue;
            }
            let mut trial = best.clone();
            trial[i] = (trial[i] * 1.1).min(cap[i]);
            let others = |f: f64| -> Vec<f64> {
                (0..n)
                    .map(|j| {
                        if j != i && allocated[j] {
                            trial[j] * f
                        } else {
                            trial[j]
                        }
                    })
                    .collect()
            };
            let fit = largest_passing(
                &|f: f64| Ok(f <= 1.0 && oracle.passes(&others(f))?),
                rel,
                f64::INFINITY,
            )?;
            if !fit.reachable {
                continue;
            }
            let candidate = others(fit.scale);
            let value = objective(&candidate);
            if value > best_value + 1e-9 {
                best = candidate;
                best_value = value;
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    // The exchanges tighten every other factor, the unbound ones too.
    relax_each(oracle, &mut best, &cap, allocated, rel)?;
    Ok(best)
}

/// Each allocated factor raised alone, the others held, as far as the spec
/// allows up to its cap. Raising a factor raises Σ w_i log T_i, so one that the
/// spec does not bind at `scales` belongs at its cap: the tilts, when the drift
/// spec that stops the common scale t binds only d (`weighted`'s shape moves
/// them with t). One Monte Carlo run settles a factor that binds.
fn relax_each(
    oracle: &YieldOracle,
    scales: &mut [f64],
    cap: &[f64],
    allocated: &[bool],
    rel: f64,
) -> Result<()> {
    for i in 0..scales.len() {
        if !allocated[i] || scales[i] >= cap[i] {
            continue;
        }
        let from = scales.to_vec();
        let at = |lambda: f64| -> Vec<f64> {
            let mut s = from.clone();
            s[i] = (from[i] * lambda).min(cap[i]);
            s
        };
        if !oracle.passes(&at(1.0 + 2.0 * rel))? {
            continue;
        }
        let found = largest_passing(&|l: f64| oracle.passes(&at(l)), rel, cap[i] / from[i])?;
        if found.reachable {
            scales[i] = at(found.scale)[i];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tolerance_below_the_f64_spacing_still_ends_the_search() {
        // The spec holds up to λ = 3.7; the search must bracket it and stop.
        let calls = std::cell::Cell::new(0);
        let passes = |x: f64| {
            calls.set(calls.get() + 1);
            Ok(x <= 3.7)
        };
        let s = largest_passing(&passes, 1e-300, f64::INFINITY).unwrap();
        assert!(s.bounded && s.reachable);
        assert!(s.scale <= 3.7 && 3.7 - s.scale < 1e-14, "{}", s.scale);
        assert!(calls.get() < 100, "{} calls", calls.get());
        let s = largest_passing(&passes, 0.01, f64::INFINITY).unwrap();
        assert!(s.scale <= 3.7 && s.scale > 3.7 / 1.01, "{}", s.scale);
    }
}
