//! The plan of a Monte Carlo evaluation: what every backend computes.
//!
//! Per sample: unit draws → factor values → coefficients a_t (f64 on the CPU, f32
//! on the GPU). Per frequency: the basis b_t(ν), computed once here in f64. Then
//! e = Σ a_t b_t. With a constant reference delay τ the reference ratio is folded
//! into the basis (docs/model.md §7): e = r [(1+E) e₀ + E W_y0 − κ W_y0] with
//! r = 1/(1+κ) and E = e^{jντ} − 1, so the terms are r (constant term), r β_k, and r κ. A random τ makes E differ
//! per sample; then e₀ = Σ a_t b_t and the reference is applied per evaluation.
//!
//! Every spec of the study is evaluated from the same coefficients: the relative
//! metrics and `absolute` from e, `drift` from the drift terms alone (β_3..β_6,
//! `drift_basis`), which carry the reference ratio's r = 1/(1+κ) in the folded
//! form; `drift_scale` undoes it, so the drift is |e_drift|·Ω0 as in docs/model.md §6.

use crate::error::Result;
use crate::model::bench::{Axis, Bench};
use crate::model::coefficients::TERMS;
use crate::model::factors::{Factor, Factors};
use crate::model::gyro::Gyro;
use crate::model::metrics::{Metric, DEG_PER_HOUR};
use crate::model::C64;
use crate::sampling::design::Design;
use crate::sampling::distributions::Distribution;
use crate::study::reduction::Reduction;
use crate::study::{DesignName, Study};

// What a plan's samples and bases are, from the stages that compute them.
pub use super::stages::coefficients::{Sample, SampleCoefficients};
pub use super::stages::lot::{folded, folded_into, FoldedOutput, FrequencyBasis, LotLanes};

/// The most terms a plan can have: the constant term, β_1..β_8 and κ.
pub const MAX_TERMS: usize = TERMS + 2;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Term {
    /// Coefficient r (1 with a per-sample delay): cross-axis motion and E·W_y0.
    Constant,
    /// Coefficient r·β_k, k = 1..8.
    Beta(usize),
    /// Coefficient r·κ, basis −W_y0.
    Kappa,
}

impl Term {
    /// One of the drift terms β_3..β_6 (docs/model.md §6).
    pub fn is_drift(&self) -> bool {
        matches!(*self, Term::Beta(k) if crate::model::basis::is_drift_term(k))
    }
}

/// A random factor: its distribution (in the factor's own SI unit), the factor
/// that converts it to the model quantity (σ = k·Δz), and its design dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledFactor {
    pub factor: Factor,
    pub distribution: Distribution,
    pub model_scale: f64,
    pub dim: usize,
}

/// A factor's tolerance: half-width or 3σ about its nominal value, except for a
/// distance (d), whose tolerance is its largest value (a normal's mean + 3σ).
pub fn tolerance(factor: Factor, d: &Distribution) -> f64 {
    match factor {
        Factor::D => d.bounds().1,
        _ => d.tolerance(),
    }
}

/// What `tolerance` is of the distribution: "max" for a distance (its upper
/// bound), "±" for a half-width (uniform, triangular), "3σ" (normal,
/// truncated normal, lognormal); "" for a constant.
pub fn tolerance_kind(factor: Factor, d: &Distribution) -> &'static str {
    match (factor, d) {
        (_, Distribution::Constant(_)) => "",
        (Factor::D, _) => "max",
        (_, Distribution::Uniform(_) | Distribution::Triangular(_)) => "±",
        _ => "3σ",
    }
}

/// The distribution with its tolerance multiplied by λ: about the nominal value,
/// or from zero for a distance, so that d stays non-negative.
pub fn scale_tolerance(factor: Factor, d: &Distribution, lambda: f64) -> Distribution {
    match factor {
        Factor::D => d.scaled_from_zero(lambda),
        _ => d.scaled(lambda),
    }
}

/// A spec as the backends evaluate it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSpec {
    pub name: String,
    pub metric: Metric,
    pub max_error: f64,
    pub band_hz: (f64, f64),
    /// Per frequency of the plan's grid.
    pub in_band: Vec<bool>,
    /// An absolute spec's limit as a rate at the bench amplitude (rad/s).
    pub max_rate: Option<f64>,
}

impl PlanSpec {
    pub fn threshold_square(&self) -> f64 {
        self.max_error * self.max_error
    }
}

#[derive(Debug, Clone)]
pub struct Plan {
    pub gyro: Gyro,
    pub bench: Bench,
    pub freqs: Vec<f64>,
    pub w_y0: Vec<C64>,
    /// 1/|W_y0|² per frequency.
    pub inv_w_y0_square: Vec<f64>,
    pub terms: Vec<Term>,
    /// b_t(ν), frequency-major: basis[f * terms.len() + t].
    pub basis: Vec<C64>,
    /// The basis with every term but the drift terms β_3..β_6 zeroed.
    pub drift_basis: Vec<C64>,
    /// |Σ_drift a_t b_t| × drift_scale = |e_drift|·Ω0 in °/h.
    pub drift_scale: f64,
    /// The reference ratio is applied per evaluation: τ is random, or κ is
    /// random and a drift spec needs the coefficients free of r = 1/(1+κ).
    pub per_sample_delay: bool,
    pub random: Vec<SampledFactor>,
    /// All factors at their constant values (random ones are overwritten per sample).
    pub constants: Factors,
    /// Every factor the study names, in order, with its constant value (for outputs).
    pub named: Vec<(Factor, Option<usize>, f64)>,
    pub design: Design,
    pub specs: Vec<PlanSpec>,
    /// The axis-corrected reduction's inputs; None for the direct estimate.
    pub correction: Option<Correction>,
    /// Each sample has its own gyro (a lot, docs/model.md §10): the bases are
    /// computed per sample and frequency instead of read from the tables.
    pub per_sample_gyro: bool,
    /// The constant reference delay folded into the bases (None: per sample).
    pub folded_delay: Option<f64>,
    /// The Gaussian copula of correlated random factors (None: independent).
    pub copula: Option<crate::sampling::copula::GaussianCopula>,
    /// Each random factor's group: those a correlation joins share one, which
    /// the Sobol' indices index as one input (independent: its own index).
    pub groups: Vec<usize>,
    /// The measurement noise per frequency (None: noiseless).
    pub noise: Option<PlanNoise>,
}

/// The outputs' noise as the kernels add it (docs/model.md §14): σ of the
/// real and of the imaginary part, in units of W, per frequency of the grid
/// and per calibration frequency, and the Philox key its draws use.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanNoise {
    pub key: [u32; 2],
    pub y: Vec<f64>,
    pub x: Vec<f64>,
    /// (σ_y, σ_x) at each calibration frequency, with its own dwell.
    pub calibration: Vec<(f64, f64)>,
}

impl PlanNoise {
    /// σ at each frequency of `grid` (with its W_y0) for the dwell `dwell(i, f)`,
    /// and at each calibration frequency for `calibration_dwell(f)` (seconds,
    /// whole periods): what a plan draws, and what a dwell plan varies.
    pub fn with_dwells(
        m: &crate::study::noise::Measurement,
        amplitude: f64,
        key: [u32; 2],
        (grid, w_y0): (&[f64], &[C64]),
        correction: Option<&Correction>,
        dwell: &dyn Fn(usize, f64) -> f64,
        calibration_dwell: &dyn Fn(f64) -> f64,
    ) -> PlanNoise {
        let sigma = |f: f64, t: f64, w: C64| m.sigma(f, t, amplitude, w.norm());
        PlanNoise {
            key,
            y: grid
                .iter()
                .zip(w_y0)
                .enumerate()
                .map(|(i, (&f, &w))| sigma(f, dwell(i, f), w))
                .collect(),
            x: correction.map_or_else(Vec::new, |c| {
                grid.iter()
                    .zip(&c.w_xx)
                    .enumerate()
                    .map(|(i, (&f, &w))| sigma(f, dwell(i, f), w))
                    .collect()
            }),
            calibration: correction.map_or_else(Vec::new, |c| {
                c.calibration_hz
                    .iter()
                    .zip(&c.calibration)
                    .map(|(&f, (y, x))| {
                        let t = calibration_dwell(f);
                        (sigma(f, t, y.w), sigma(f, t, x.w))
                    })
                    .collect()
            }),
        }
    }
}

/// What the axis-corrected reduction (docs/model.md §9) needs beyond the direct one.
/// The x output is x̂ = W_xx + e_x with e_x = Σ a_t b^x_t, folded with the
/// reference as e is (W_xx in place of W_y0).
#[derive(Debug, Clone, PartialEq)]
pub struct Correction {
    /// b^x_t(ν), frequency-major like `Plan::basis`.
    pub x_basis: Vec<C64>,
    /// The x basis with all but the drift terms zeroed.
    pub x_drift_basis: Vec<C64>,
    pub w_xx: Vec<C64>,
    pub calibration_hz: Vec<f64>,
    /// (y, x) at each calibration frequency.
    pub calibration: Vec<(FoldedOutput, FoldedOutput)>,
}

impl Plan {
    pub fn new(study: &Study, samples: u64, seed: u64, design: DesignName) -> Result<Plan> {
        Plan::with_scales(study, samples, seed, design, &[])
    }

    /// A plan whose random factors' tolerances are multiplied by `scales` (one per
    /// random factor, in order; empty: unscaled), for the allocation searches.
    pub fn with_scales(
        study: &Study,
        samples: u64,
        seed: u64,
        design: DesignName,
        scales: &[f64],
    ) -> Result<Plan> {
        let gyro = study.gyro.clone();
        let mut constants = Factors::default();
        let mut random = Vec::new();
        let mut named = Vec::new();
        for d in &study.defects.list {
            if d.distribution.is_random() {
                let scale = scales.get(random.len()).copied().unwrap_or(1.0);
                let dim = random.len();
                named.push((d.factor, Some(dim), d.distribution.center()));
                random.push(SampledFactor {
                    factor: d.factor,
                    distribution: scale_tolerance(d.factor, &d.distribution, scale),
                    model_scale: d.factor.model_scale(&gyro),
                    dim,
                });
            } else {
                let v = d.distribution.center();
                named.push((d.factor, None, v));
                d.factor.apply(&mut constants, v, &gyro);
            }
        }
        let is_random = |f: Factor| {
            random
                .iter()
                .any(|r| r.factor == f || Some(r.factor) == f.alternative())
        };
        let nonzero = |f: Factor| {
            is_random(f)
                || study.defects.list.iter().any(|d| {
                    (d.factor == f || Some(d.factor) == f.alternative())
                        && d.distribution.center() != 0.0
                })
        };
        let drift_spec = study.specs.iter().any(|s| s.metric == Metric::Drift);
        let per_sample_delay = is_random(Factor::Tau) || (drift_spec && is_random(Factor::Kappa));
        let drift = nonzero(Factor::SigmaZ) || nonzero(Factor::SigmaQ) || nonzero(Factor::SigmaEta);
        let mut terms = Vec::new();
        let has_cross = !study.bench.cross_axis.is_none();
        if has_cross || (!per_sample_delay && constants.reference_delay != 0.0) {
            terms.push(Term::Constant);
        }
        if nonzero(Factor::Phi) || nonzero(Factor::Alpha1) || nonzero(Factor::Alpha2) {
            terms.extend([Term::Beta(1), Term::Beta(2)]);
        }
        if nonzero(Factor::D) && drift {
            terms.extend([Term::Beta(3), Term::Beta(4)]);
        }
        if matches!(study.bench.axis, Axis::Horizontal { .. }) && drift {
            terms.extend([Term::Beta(5), Term::Beta(6)]);
        }
        if study.bench.earth.is_some() {
            terms.extend([Term::Beta(7), Term::Beta(8)]);
        }
        if !per_sample_delay && nonzero(Factor::Kappa) {
            terms.push(Term::Kappa);
        }
        if terms.is_empty() {
            // A perfect installation: one term that is always zero keeps kernels uniform.
            terms.push(Term::Beta(1));
        }
        let freqs = study.grid.clone();
        let delay = (!per_sample_delay).then_some(constants.reference_delay);
        let k = terms.len();
        let corrected = study.reduction != Reduction::Direct;
        let fold = |f: f64| folded(&gyro, &study.bench, &terms, delay, f, corrected).outputs(k);
        let mut basis = Vec::with_capacity(freqs.len() * terms.len());
        let mut w_y0 = Vec::with_capacity(freqs.len());
        for &f in &freqs {
            let y = fold(f).0;
            basis.extend(y.basis);
            w_y0.push(y.w);
        }
        let is_drift = |t: &Term| t.is_drift();
        let drift_only = |b: &[C64]| -> Vec<C64> {
            b.chunks(terms.len())
                .flat_map(|b| {
                    b.iter()
                        .zip(&terms)
                        .map(|(&b, t)| if is_drift(t) { b } else { C64::new(0.0, 0.0) })
                })
                .collect()
        };
        let correction = match &study.reduction {
            Reduction::Direct => None,
            Reduction::AxisCorrected { calibration_hz } => {
                let x: Vec<FoldedOutput> = freqs.iter().map(|&f| fold(f).1).collect();
                let x_basis: Vec<C64> = x.iter().flat_map(|o| o.basis.clone()).collect();
                let cal: Vec<(FoldedOutput, FoldedOutput)> =
                    calibration_hz.iter().map(|&f| fold(f)).collect();
                Some(Correction {
                    x_drift_basis: drift_only(&x_basis),
                    x_basis,
                    w_xx: x.iter().map(|o| o.w).collect(),
                    calibration_hz: calibration_hz.clone(),
                    calibration: cal,
                })
            }
        };
        let specs = study
            .specs
            .iter()
            .map(|s| PlanSpec {
                name: s.name.clone(),
                metric: s.metric,
                max_error: s.max_error,
                band_hz: s.band_hz,
                max_rate: s.max_rate(study.bench.amplitude),
                in_band: freqs
                    .iter()
                    .map(|&f| f >= s.band_hz.0 && f <= s.band_hz.1)
                    .collect(),
            })
            .collect();
        let drift_basis = drift_only(&basis);
        let r_inverse = if per_sample_delay {
            1.0
        } else {
            1.0 + constants.reference_gain_error
        };
        let per_sample_gyro = random.iter().any(|r| r.factor.lot().is_some());
        let random_factors: Vec<Factor> = random.iter().map(|r| r.factor).collect();
        let copula = (!study.correlations.is_empty()).then(|| {
            crate::sampling::copula::GaussianCopula::new(
                random.len(),
                &study.correlations.matrix(&random_factors),
            )
            .expect("the study's validation found the correlation matrix positive definite")
        });
        let groups = study.correlations.groups(&random_factors);
        let m = &study.measurement;
        let noise = m.is_noisy().then(|| {
            PlanNoise::with_dwells(
                m,
                study.bench.amplitude,
                crate::sampling::philox::key(seed),
                (&freqs, &w_y0),
                correction.as_ref(),
                &|_, f| m.dwell_at(f),
                &|f| m.calibration_dwell_at(f),
            )
        });
        Ok(Plan {
            inv_w_y0_square: w_y0.iter().map(|w| 1.0 / w.norm_sqr()).collect(),
            drift_basis,
            drift_scale: study.bench.amplitude * DEG_PER_HOUR * r_inverse,
            design: Design::new(design, seed, samples, random.len())?,
            gyro,
            bench: study.bench.clone(),
            freqs,
            w_y0,
            terms,
            basis,
            per_sample_delay,
            random,
            constants,
            named,
            specs,
            correction,
            per_sample_gyro,
            folded_delay: delay,
            copula,
            groups,
            noise,
        })
    }

    /// The same plan with every sample's bases computed from its own gyro, as
    /// if a gyro parameter varied (tests: with none varying, the same bits).
    pub fn with_per_sample_gyro(mut self) -> Plan {
        self.per_sample_gyro = true;
        self
    }

    /// Evaluations (sample × frequency) for `samples` samples.
    pub fn evaluations(&self, samples: u64) -> f64 {
        samples as f64 * self.freqs.len() as f64
    }
}
