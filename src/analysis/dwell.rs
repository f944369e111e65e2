//! The dwell plan (docs/model.md §14): the shortest dwell per frequency, and at
//! the calibration frequencies, with which the bench meets the study's specs
//! jointly with its installation factors, found by search and verified by an
//! independent run, and the test's duration.
//!
//! The family searched: with white noise alone the relative noise at f over a
//! dwell T has parts of σ_f²/T (σ_f² of one second), and a sample passes at f
//! with probability 1 − e^{−a_f T}, a_f = ε_f²/(2σ_f²) (Rayleigh; ε_f the
//! tightest relative limit a spec puts on f). Minimizing Σ T_f subject to
//! Π (1 − e^{−a_f T_f}) = p gives, by Lagrange, T_f = ln(1 + λ a_f)/a_f: the
//! one parameter λ is searched (bisection in log λ, each yield over the same
//! samples) with the installation factors drawn, the smallest that meets the
//! specs' Wilson lower bound; each T_f is then rounded up to whole periods.
//! With the axis-corrected reduction, the calibration dwell is chosen from a
//! doubling ladder, the one whose plan is the shortest test.

use crate::analysis::allocation::searches::{verification_seed, Verification};
use crate::engine::plan::{Plan, PlanNoise};
use crate::engine::Backend;
use crate::error::{Error, Result};
use crate::model::metrics::Metric;
use crate::model::noise::whole_periods;
use crate::stats::accumulator::Accumulators;
use crate::study::Study;

/// λ's bisection stops at this ratio of its bracket.
const LAMBDA_RATIO: f64 = 1.01;
/// The longest dwell a plan proposes at one frequency: beyond it the spec is
/// taken as unreachable by dwelling (the installation alone fails it).
pub const MAX_DWELL_S: f64 = 1e5;
/// Rungs of the calibration dwell's ladder (doublings from one period).
const CALIBRATION_RUNGS: usize = 16;

/// A yield and its 95 % Wilson interval: (yield, lo, hi).
type YieldInterval = (f64, f64, f64);

/// The plan and how it was found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DwellPlan {
    pub freq_hz: Vec<f64>,
    /// Whole periods at each frequency (the study's own dwell off every band).
    pub dwell_s: Vec<f64>,
    /// The study's dwell there, for comparison.
    pub study_dwell_s: Vec<f64>,
    /// σ/|W_y0| of Re and of Im of the measured Ŵ_y at the planned dwell.
    pub noise_relative: Vec<f64>,
    /// Whether some spec's band holds the frequency (else its dwell is the study's).
    pub in_band: Vec<bool>,
    /// (calibration frequency, planned dwell) of the axis-corrected reduction.
    pub calibration: Vec<(f64, f64)>,
    pub lambda: f64,
    pub duration_s: f64,
    pub study_duration_s: f64,
    /// The joint yield of the plan over the search's samples.
    #[serde(rename = "search_yield")]
    pub search_yield: YieldInterval,
    pub samples: u64,
    pub probability: f64,
    pub verification: Verification,
    /// Yield runs the search made.
    pub runs: u64,
}

/// The tightest relative limit a noisy spec sets at each frequency (None: no
/// spec with noise looks there; a drift spec measures no noise).
fn relative_limits(study: &Study, w_y0_abs: &[f64]) -> Vec<Option<f64>> {
    study
        .grid
        .iter()
        .zip(w_y0_abs)
        .map(|(&f, &w)| {
            study
                .specs
                .iter()
                .filter(|s| f >= s.band_hz.0 && f <= s.band_hz.1)
                .filter_map(|s| match s.metric {
                    Metric::Complex | Metric::Magnitude => Some(s.max_error),
                    Metric::Phase => Some(s.max_error.to_radians()),
                    Metric::Absolute => Some(s.max_error / w),
                    Metric::Drift => None,
                })
                .reduce(f64::min)
        })
        .collect()
}

/// What the search moves: per frequency its a_f (None: off every band), and
/// how a dwell becomes a plan's noise.
struct Search<'a> {
    study: &'a Study,
    backend: &'a dyn Backend,
    plan: Plan,
    a: Vec<Option<f64>>,
    runs: u64,
}

impl Search<'_> {
    /// The dwell at each frequency for λ: the family's, whole periods, at
    /// least one period; the study's own off every band.
    fn dwells(&self, lambda: f64) -> Vec<f64> {
        let m = &self.study.measurement;
        self.study
            .grid
            .iter()
            .zip(&self.a)
            .map(|(&f, a)| match a {
                None => m.dwell_at(f),
                Some(a) if a.is_finite() => {
                    whole_periods(((lambda * a).ln_1p() / a).clamp(1.0 / f, MAX_DWELL_S), f)
                }
                // No noise here at all: one period measures it.
                Some(_) => whole_periods(1.0 / f, f),
            })
            .collect()
    }

    fn set(&mut self, dwell: &[f64], calibration_dwell: f64) {
        let m = &self.study.measurement;
        let noise = PlanNoise::with_dwells(
            m,
            self.study.bench.amplitude,
            self.plan
                .noise
                .as_ref()
                .expect("a dwell study is noisy")
                .key,
            (&self.plan.freqs, &self.plan.w_y0),
            self.plan.correction.as_ref(),
            &|i, _| dwell[i],
            &|f| whole_periods(calibration_dwell, f),
        );
        self.plan.noise = Some(noise);
    }

    /// (yield, lo, hi) of the joint pass with the plan's noise as set.
    fn joint_yield(&mut self, samples: u64) -> Result<YieldInterval> {
        self.runs += 1;
        let mut acc = Accumulators::new(self.plan.specs.len(), self.plan.freqs.len());
        self.backend
            .evaluate(&self.plan, 0..samples, &mut acc, &|_| {})?;
        crate::analysis::monte_carlo::check(&acc, &self.plan, || self.backend.info().kind)?;
        Ok(acc.joint.yield_interval())
    }

    /// The smallest λ (bisection in log λ) whose plan meets the probability
    /// with calibration dwell `calibration`, and that plan's joint yield;
    /// None when even MAX_DWELL_S fails.
    fn smallest_lambda(
        &mut self,
        calibration: f64,
        samples: u64,
        p: f64,
    ) -> Result<Option<(f64, YieldInterval)>> {
        let yield_at = |s: &mut Self, lambda: f64| -> Result<YieldInterval> {
            let d = s.dwells(lambda);
            s.set(&d, calibration);
            s.joint_yield(samples)
        };
        let finite = || self.a.iter().flatten().filter(|a| a.is_finite());
        let a_max = finite().fold(f64::MIN_POSITIVE, |x, &y| x.max(y));
        // λ at which the longest-needed frequency reaches MAX_DWELL_S.
        let a_min = finite().fold(f64::INFINITY, |x, &y| x.min(y)).min(a_max);
        let lambda_cap = (MAX_DWELL_S * a_min).exp_m1().min(1e300) / a_min;
        let mut hi = 1.0 / a_max;
        let mut hi_yield = yield_at(self, hi)?;
        while hi_yield.1 < p {
            if hi >= lambda_cap {
                return Ok(None);
            }
            hi = (hi * 16.0).min(lambda_cap);
            hi_yield = yield_at(self, hi)?;
        }
        let mut lo = hi / 16.0;
        // Met already with shorter dwells: shrink until it fails, or until
        // every dwell is one period.
        loop {
            let y = yield_at(self, lo)?;
            if y.1 < p {
                break;
            }
            (hi, hi_yield) = (lo, y);
            lo /= 16.0;
            if lo < 1e-9 / a_max {
                return Ok(Some((hi, hi_yield)));
            }
        }
        while hi / lo > LAMBDA_RATIO {
            let mid = (hi * lo).sqrt();
            let y = yield_at(self, mid)?;
            if y.1 >= p {
                (hi, hi_yield) = (mid, y);
            } else {
                lo = mid;
            }
        }
        Ok(Some((hi, hi_yield)))
    }
}

/// The study's dwell plan (a `dwell` study: noisy, with specs).
pub fn plan(study: &Study, backend: &dyn Backend, say: &dyn Fn(&str)) -> Result<DwellPlan> {
    let samples = study.allocation.samples;
    let seed = study.sampling.seed;
    let p = study.probability();
    let plan = Plan::new(study, samples, seed, study.sampling.design)?;
    let w_abs: Vec<f64> = plan.w_y0.iter().map(|w| w.norm()).collect();
    let limits = relative_limits(study, &w_abs);
    let m = &study.measurement;
    let a: Vec<Option<f64>> = study
        .grid
        .iter()
        .zip(&limits)
        .zip(&w_abs)
        .map(|((&f, limit), &w)| {
            limit.map(|eps| {
                let sigma_1s = m.sigma(f, 1.0, study.bench.amplitude, w) / w;
                eps * eps / (2.0 * sigma_1s * sigma_1s)
            })
        })
        .collect();
    if a.iter().all(Option::is_none) {
        return Err(Error::Unsupported(
            "a dwell plan needs a spec whose band holds grid frequencies and that \
             measures noise (every spec here is a drift spec, or its band is empty)"
                .into(),
        ));
    }
    let calibration_hz = plan
        .correction
        .as_ref()
        .map(|c| c.calibration_hz.clone())
        .unwrap_or_default();
    let mut search = Search {
        study,
        backend,
        plan,
        a,
        runs: 0,
    };
    let duration = |d: &[f64], cal: f64| {
        m.duration_with(&study.grid, &|i, _| d[i], &calibration_hz, &|f| {
            whole_periods(cal, f)
        })
    };
    // The calibration dwell: a doubling ladder from one period of the lowest
    // calibration frequency; the direct reduction has none.
    let rungs: Vec<f64> = match calibration_hz.iter().cloned().reduce(f64::min) {
        None => vec![0.0],
        Some(lowest) => (0..CALIBRATION_RUNGS)
            .map(|k| (1u64 << k) as f64 / lowest)
            .collect(),
    };
    // (duration, λ, its yield, calibration dwell)
    let mut best: Option<(f64, f64, YieldInterval, f64)> = None;
    let mut worse = 0;
    for &cal in &rungs {
        let Some((lambda, found)) = search.smallest_lambda(cal, samples, p)? else {
            continue;
        };
        let total = duration(&search.dwells(lambda), cal);
        if !calibration_hz.is_empty() {
            say(&format!(
                "calibration dwell {} s: test {} s",
                crate::units::sig(cal, 3),
                crate::units::sig(total, 4)
            ));
        }
        if best.is_none_or(|(d, ..)| total < d) {
            best = Some((total, lambda, found, cal));
            worse = 0;
        } else {
            worse += 1;
            if worse == 2 {
                break;
            }
        }
    }
    let Some((duration_s, lambda, search_yield, cal)) = best else {
        return Err(Error::Unsupported(format!(
            "no dwell up to {MAX_DWELL_S} s per frequency meets the specs: the \
             installation's error alone fails them (run the study as a monte_carlo \
             study without [noise] to see its yield)"
        )));
    };
    let dwell_s = search.dwells(lambda);
    search.set(&dwell_s, cal);
    // An independent run: new seed, the verification's samples.
    let verify_seed = verification_seed(seed);
    let verify_samples = study.allocation.verify_samples;
    let mut fresh = Plan::new(study, verify_samples, verify_seed, study.sampling.design)?;
    let key = fresh.noise.as_ref().expect("a dwell study is noisy").key;
    let noise = search.plan.noise.clone().map(|n| PlanNoise { key, ..n });
    fresh.noise = noise;
    let mut acc = Accumulators::new(fresh.specs.len(), fresh.freqs.len());
    backend.evaluate(&fresh, 0..verify_samples, &mut acc, &|_| {})?;
    crate::analysis::monte_carlo::check(&acc, &fresh, || backend.info().kind)?;
    let (y, lo, hi) = acc.joint.yield_interval();
    let noise = search.plan.noise.as_ref().expect("set above");
    Ok(DwellPlan {
        freq_hz: study.grid.clone(),
        study_dwell_s: study.grid.iter().map(|&f| m.dwell_at(f)).collect(),
        noise_relative: noise.y.iter().zip(&w_abs).map(|(s, w)| s / w).collect(),
        in_band: search.a.iter().map(Option::is_some).collect(),
        calibration: calibration_hz
            .iter()
            .map(|&f| (f, whole_periods(cal, f)))
            .collect(),
        lambda,
        duration_s,
        study_duration_s: m.duration(&study.grid, &calibration_hz),
        search_yield,
        samples,
        probability: p,
        verification: Verification {
            yield_: y,
            yield_lo: lo,
            yield_hi: hi,
            samples: verify_samples,
            seed: verify_seed,
            verified: lo >= p,
        },
        runs: search.runs,
        dwell_s,
    })
}
