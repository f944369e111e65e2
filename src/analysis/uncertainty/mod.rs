//! The uncertainty of the measured dynamic error (docs/model.md §12): per
//! frequency, the bias E[e] and the covariance of (Re e, Im e) under the
//! random factors taken as states of knowledge; the magnitude and phase
//! errors' coverage intervals (JCGM 101 §7.7); the complex coverage region
//! (JCGM 102 §7.7); the GUM framework's budget beside them and its
//! validation (JCGM 101 §8); and, with `samples = "auto"`, the adaptive
//! procedure of JCGM 101 §7.9.
//!
//! The Monte Carlo pass is the CPU's, in f64: the samples' coefficients are
//! formed in parallel, then each frequency takes them in sample order, so the
//! results are the same bits on any number of threads.

pub mod accumulate;
pub mod budget;
pub mod corrected;

use crate::analysis::monte_carlo::SamplingOverrides;
use crate::engine::cpu::SimdLevel;
use crate::engine::plan::FrequencyBasis;
use crate::engine::plan::{Plan, Sample, SampleCoefficients};
use crate::engine::stages::evaluate::{stream_errors, Columns};
use crate::error::Result;
use crate::model::C64;
use crate::stats::coverage::{
    gaussian_factor, gaussian_region_factor, numerical_tolerance, sorted_symmetric, Validation,
};
use crate::study::{Samples, Study};
use accumulate::{FrequencySums, Pilot};
use budget::{Gum, Quantities};
use rayon::prelude::*;
use std::time::Instant;

/// A relative magnitude error (and its phase in radians) whose standard
/// uncertainty is below this is rounding, not an effect of the factors: f64
/// evaluates e to about 1e-16 of |W_y0|.
pub const NO_SPREAD: f64 = 1e-13;

/// Samples of the pilot that places the histograms and shapes the region.
pub const PILOT: u64 = 32_768;
/// Samples of one block of the fixed-size pass.
const BLOCK: u64 = 16_384;
/// Sample values kept for the complex-plane figures.
pub const CLOUD: usize = 2_000;

/// The samples of a block as the pass reads them: the coefficients alone
/// where every sample has the plan's gyro (a compact stream per frequency),
/// each sample's gyro with them in a lot. Each carries its index's noise.
enum Drawn {
    Nominal {
        start: u64,
        coefficients: Vec<SampleCoefficients>,
    },
    Lot(Vec<Sample>),
}

impl Drawn {
    fn of(plan: &Plan, range: std::ops::Range<u64>) -> Drawn {
        if plan.per_sample_gyro {
            Drawn::Lot(range.into_par_iter().map(|i| plan.sample(i)).collect())
        } else {
            Drawn::Nominal {
                start: range.start,
                coefficients: range
                    .into_par_iter()
                    .map(|i| plan.sample(i).coefficients)
                    .collect(),
            }
        }
    }

    fn unstable(&self) -> u64 {
        match self {
            Drawn::Nominal { .. } => 0,
            Drawn::Lot(s) => s.iter().filter(|s| !s.stable).count() as u64,
        }
    }

    /// Each (stable) sample's quantities at frequency `fi`, in sample order;
    /// `table`: the plan's bases there (no lot).
    fn each(
        &self,
        plan: &Plan,
        fi: usize,
        table: Option<&FrequencyBasis>,
        mut f: impl FnMut(Quantities),
    ) {
        match self {
            Drawn::Nominal {
                start,
                coefficients,
            } => {
                let fb = table.expect("a plan without a lot has its bases in tables");
                for (i, c) in (*start..).zip(coefficients) {
                    f(Quantities::of(
                        plan.measured_error(c, fb, fi, Some(i)),
                        fb.w_y0,
                    ));
                }
            }
            Drawn::Lot(samples) => {
                for s in samples.iter().filter(|s| s.stable) {
                    let fb = plan.basis_at(s.gyro.as_ref(), fi);
                    f(Quantities::of(
                        plan.measured_error(&s.coefficients, &fb, fi, s.index),
                        fb.w_y0,
                    ));
                }
            }
        }
    }
}

/// A coverage interval of a real quantity, both ways JCGM 101 §7.7 gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub mean: f64,
    pub u: f64,
    /// Probabilistically symmetric.
    pub symmetric: (f64, f64),
    pub shortest: (f64, f64),
}

/// The results of one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyResult {
    pub freq_hz: f64,
    pub w_y0: C64,
    pub bias: C64,
    pub u_re: f64,
    pub u_im: f64,
    pub r_re_im: f64,
    /// The relative magnitude error (1) and the phase error (degrees).
    pub magnitude: Interval,
    pub phase: Interval,
    /// The region's coverage factor: the p-quantile of the samples'
    /// Mahalanobis distances (under the pilot's shape), and the Gaussian one.
    pub region_k: f64,
    pub region_k_gaussian: f64,
    pub gum: Gum,
    /// The GUM's intervals y ± k u (k of a Gaussian output).
    pub gum_magnitude: (f64, f64),
    pub gum_phase: (f64, f64),
    pub validation_magnitude: Validation,
    pub validation_phase: Validation,
    /// Why the GUM framework does not hold here (None: it holds).
    pub why_not: Option<String>,
    /// Samples after which this frequency's results were stable (auto only).
    pub settled_after: Option<u64>,
    /// The random factors do not move e here beyond rounding (NO_SPREAD):
    /// its uncertainty is zero.
    pub no_spread: bool,
}

impl FrequencyResult {
    pub fn gum_valid(&self) -> bool {
        self.why_not.is_none()
    }
}

/// The sample cloud and both ellipses at a frequency, for the figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    pub freq_index: usize,
    pub cloud: Vec<C64>,
    /// The region's centre and shape (the pilot's) and its coverage factor.
    pub centre: C64,
    pub shape: [f64; 3],
    pub region_k: f64,
    /// The GUM's centre e(x̂), covariance J U Jᵀ, and the Gaussian factor.
    pub gum_centre: C64,
    pub gum_cov: [f64; 3],
    pub gum_k: f64,
}

/// How `samples = "auto"` ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Adaptive {
    /// Samples in a batch of JCGM 101 §7.9.4: max(⌈100/(1 − p)⌉, 10⁴).
    pub batch: u64,
    /// The frequency that settled last and the samples it took, where all did.
    pub settled_last: Option<(f64, u64)>,
    /// Frequencies not stable when `max_samples` ran out.
    pub unsettled_hz: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct UncertaintyResult {
    pub plan: Plan,
    pub samples: u64,
    pub probability: f64,
    pub digits: u32,
    pub frequencies: Vec<FrequencyResult>,
    pub planes: Vec<Plane>,
    pub adaptive: Option<Adaptive>,
    /// Samples whose loop was unstable (a lot): no measurement, left out.
    pub unstable: u64,
    /// The correlations the samples carry (empty: independent inputs).
    pub correlations: Vec<crate::analysis::correlation::CarriedCorrelation>,
    /// What to read with care (too few samples for the coverage probability).
    pub warnings: Vec<String>,
    pub elapsed_s: f64,
}

/// The batch of the adaptive procedure (JCGM 101 §7.9.4).
pub fn adaptive_batch(p: f64) -> u64 {
    ((100.0 / (1.0 - p)).ceil() as u64).max(10_000)
}

/// The quantities JCGM 101 §7.9.4 asks to be stable, per batch: bias, u and
/// the interval ends of each of (Re e | Im e | magnitude | phase).
const TRACKED: usize = 12;

/// Running sums of each tracked quantity over the batches so far.
#[derive(Debug, Clone, Default)]
struct BatchSums {
    h: u64,
    sum: [f64; TRACKED],
    square: [f64; TRACKED],
}

impl BatchSums {
    fn add(&mut self, values: [f64; TRACKED]) {
        self.h += 1;
        for (i, v) in values.iter().enumerate() {
            self.sum[i] += v;
            self.square[i] += v * v;
        }
    }

    /// The standard deviation of the batches' average, s/√h.
    fn sd_of_mean(&self, i: usize) -> f64 {
        let h = self.h as f64;
        let mean = self.sum[i] / h;
        ((self.square[i] - h * mean * mean).max(0.0) / (h * (h - 1.0))).sqrt()
    }
}

/// The tracked quantities of one batch's values.
fn batch_values(batch: &mut [Quantities], p: f64) -> [f64; TRACKED] {
    let es: Vec<C64> = batch.iter().map(|q| q.e).collect();
    let (mean, cov) = accumulate::moments(&es);
    let mut m: Vec<f64> = batch.iter().map(|q| q.magnitude).collect();
    let mut ph: Vec<f64> = batch.iter().map(|q| q.phase_deg).collect();
    let stats = |v: &mut Vec<f64>| {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        v.sort_by(f64::total_cmp);
        let (lo, hi) = sorted_symmetric(v, p);
        [mean, var.sqrt(), lo, hi]
    };
    let sm = stats(&mut m);
    let sp = stats(&mut ph);
    [
        mean.re,
        cov[0].sqrt(),
        mean.im,
        cov[2].sqrt(),
        sm[0],
        sm[1],
        sm[2],
        sm[3],
        sp[0],
        sp[1],
        sp[2],
        sp[3],
    ]
}

/// One frequency's state through the pass.
struct FrequencyState {
    sums: FrequencySums,
    batches: BatchSums,
    settled_after: Option<u64>,
}

impl FrequencyState {
    /// Stable to the tolerance of each quantity's standard uncertainty (from
    /// all the samples so far): 2 s ≤ δ for every tracked quantity.
    fn stable(&self, digits: u32) -> bool {
        if self.batches.h < 2 {
            return false;
        }
        let cov = self.sums.covariance();
        let u = [
            cov[0].sqrt(),
            cov[2].sqrt(),
            self.sums.magnitude().1,
            self.sums.phase().1,
        ];
        (0..TRACKED).all(|i| {
            let group = if i < 2 {
                0
            } else if i < 4 {
                1
            } else {
                2 + (i - 4) / 4
            };
            2.0 * self.batches.sd_of_mean(i) <= numerical_tolerance(u[group], digits)
        })
    }
}

/// Evaluate an uncertainty study: the Monte Carlo pass, the GUM at every
/// frequency, their comparison. `progress` gets sample counts.
pub fn run(
    study: &Study,
    overrides: SamplingOverrides,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<UncertaintyResult> {
    let started = Instant::now();
    let settings = study.uncertainty;
    let p = settings.probability;
    let (samples, seed, design) = super::monte_carlo::sampling(study, overrides)?;
    let (planned, adaptive) = match samples {
        Samples::Fixed(n) => (n, None),
        Samples::Auto { max, .. } => (max, Some(adaptive_batch(p))),
    };
    let plan = Plan::new(study, planned, seed, design)?;
    let frequencies = plan.freqs.len();
    let table_bases: Vec<Option<FrequencyBasis>> = (0..frequencies)
        .map(|fi| (!plan.per_sample_gyro).then(|| plan.basis_at(None, fi)))
        .collect();
    // The pilot: the first samples, each frequency's values in turn.
    let pilot_samples = Drawn::of(&plan, 0..planned.min(PILOT));
    let planes_at = plane_frequencies(frequencies);
    let pilots: Vec<(Pilot, Option<Vec<C64>>)> = (0..frequencies)
        .into_par_iter()
        .map(|fi| {
            let mut values = Vec::new();
            pilot_samples.each(&plan, fi, table_bases[fi].as_ref(), |q| values.push(q));
            let cloud = planes_at
                .contains(&fi)
                .then(|| values.iter().take(CLOUD).map(|q| q.e).collect());
            (Pilot::of(&values), cloud)
        })
        .collect();
    drop(pilot_samples);
    let mut clouds = Vec::new();
    let mut states: Vec<FrequencyState> = pilots
        .into_iter()
        .enumerate()
        .map(|(fi, (pilot, cloud))| {
            if let Some(c) = cloud {
                clouds.push((fi, c));
            }
            FrequencyState {
                sums: FrequencySums::new(pilot),
                batches: BatchSums::default(),
                settled_after: None,
            }
        })
        .collect();
    let block = adaptive.unwrap_or(BLOCK);
    let simd = SimdLevel::detect();
    let mut done = 0u64;
    let mut unstable = 0u64;
    while done < planned {
        let end = (done + block).min(planned);
        let samples = Drawn::of(&plan, done..end);
        unstable += samples.unstable();
        // The plan's gyro: the block's columns once, for the lane kernel at every frequency.
        let columns = match &samples {
            Drawn::Nominal { coefficients, .. } => Some(Columns::of(&plan, done, coefficients)),
            Drawn::Lot(_) => None,
        };
        // A whole batch of the adaptive procedure (a last, shorter block is not one).
        let keep_batch = adaptive.is_some() && end - done == block;
        // One buffer of a block's values per thread, reused from frequency to frequency.
        let capacity = (end - done) as usize;
        states.par_iter_mut().enumerate().for_each_init(
            || Vec::with_capacity(capacity),
            |values: &mut Vec<Quantities>, (fi, st)| {
                values.clear();
                match &columns {
                    Some(columns) => {
                        let record = keep_batch.then_some(&mut *values);
                        let mut adder = st.sums.adder(plan.w_y0[fi], record);
                        stream_errors(&plan, fi, &columns.block(&[], &[]), simd, &mut adder);
                    }
                    None => {
                        samples.each(&plan, fi, table_bases[fi].as_ref(), |q| values.push(q));
                        st.sums.add_all(values);
                    }
                }
                if keep_batch && values.len() > 1 {
                    st.batches.add(batch_values(values, p));
                }
            },
        );
        progress(end - done);
        done = end;
        if adaptive.is_some() {
            let mut all = true;
            for st in &mut states {
                if st.stable(settings.digits) {
                    st.settled_after.get_or_insert(done);
                } else {
                    st.settled_after = None;
                    all = false;
                }
            }
            if all {
                break;
            }
        }
    }
    if done - unstable < 2 {
        let why = if unstable > 0 {
            format!(
                "{unstable} of the {done} samples have an unstable loop: fewer than two \
                 measurements to state an uncertainty from"
            )
        } else {
            "an uncertainty needs at least two samples (JCGM 101 §7.2 asks for many more \
             than 1/(1 − p))"
                .to_string()
        };
        return Err(crate::error::Error::invalid(
            study.source.as_str(),
            "samples",
            done.to_string(),
            why,
        ));
    }
    if let Some((fi, st)) = states
        .iter()
        .enumerate()
        .find(|(_, s)| s.sums.non_finite > 0)
    {
        return Err(crate::error::Error::NonFinite {
            samples: format!("{} of the {done} samples", st.sums.non_finite),
            freq: crate::error::format_hz(plan.freqs[fi]),
            elsewhere: String::new(),
            on_gpu: false,
        });
    }
    let k = gaussian_factor(p);
    let results: Vec<FrequencyResult> = states
        .par_iter()
        .enumerate()
        .map(|(fi, st)| frequency_result(&plan, fi, st, p, k, settings.digits))
        .collect();
    let planes = clouds
        .into_iter()
        .map(|(fi, cloud)| {
            let r = &results[fi];
            let g = &r.gum;
            Plane {
                freq_index: fi,
                cloud,
                centre: states[fi].sums.pilot.mean,
                shape: states[fi].sums.pilot.cov,
                region_k: r.region_k,
                gum_centre: g.at_estimate.e,
                gum_cov: [
                    g.u_re * g.u_re,
                    g.r_re_im * g.u_re * g.u_im,
                    g.u_im * g.u_im,
                ],
                gum_k: r.region_k_gaussian,
            }
        })
        .collect();
    let adaptive = adaptive.map(|batch| {
        let unsettled_hz: Vec<f64> = results
            .iter()
            .filter(|r| r.settled_after.is_none())
            .map(|r| r.freq_hz)
            .collect();
        let settled_last = if unsettled_hz.is_empty() {
            results
                .iter()
                .filter_map(|r| r.settled_after.map(|n| (r.freq_hz, n)))
                .max_by_key(|&(_, n)| n)
        } else {
            None
        };
        Adaptive {
            batch,
            settled_last,
            unsettled_hz,
        }
    });
    let mut warnings = Vec::new();
    let least = adaptive_batch(p);
    if adaptive.is_none() && done < least {
        warnings.push(format!(
            "{done} samples: JCGM 101 §7.2 asks for many more than 1/(1 − p) = {:.0} \
             samples at coverage probability {p}; the intervals' ends rest on few samples \
             (at least {least}, or samples = \"auto\")",
            1.0 / (1.0 - p)
        ));
    }
    Ok(UncertaintyResult {
        warnings,
        correlations: crate::analysis::correlation::carried(study, &plan, done),
        samples: done,
        probability: p,
        digits: settings.digits,
        frequencies: results,
        planes,
        adaptive,
        unstable,
        elapsed_s: started.elapsed().as_secs_f64(),
        plan,
    })
}

/// Up to three frequencies for the complex-plane figures: the grid's first,
/// middle and last.
pub fn plane_frequencies(frequencies: usize) -> Vec<usize> {
    let mut at = vec![0, frequencies / 2, frequencies.saturating_sub(1)];
    at.dedup();
    at
}

fn frequency_result(
    plan: &Plan,
    fi: usize,
    st: &FrequencyState,
    p: f64,
    k: f64,
    digits: u32,
) -> FrequencyResult {
    let s = &st.sums;
    let cov = s.covariance();
    let (u_re, u_im) = (cov[0].sqrt(), cov[2].sqrt());
    let interval = |(mean, u): (f64, f64), h: &crate::stats::coverage::LinearHistogram| Interval {
        mean,
        u,
        symmetric: h.symmetric(p),
        shortest: h.shortest(p),
    };
    let magnitude = interval(s.magnitude(), &s.magnitude);
    let phase = interval(s.phase(), &s.phase);
    let gum = budget::budget(plan, fi);
    let around = |y: f64, u: f64| (y - k * u, y + k * u);
    let gum_magnitude = around(gum.at_estimate.magnitude, gum.u_magnitude);
    let gum_phase = around(gum.at_estimate.phase_deg, gum.u_phase_deg);
    let validation_magnitude = Validation::of(
        gum_magnitude,
        magnitude.symmetric,
        numerical_tolerance(gum.u_magnitude, digits),
    );
    let validation_phase = Validation::of(
        gum_phase,
        phase.symmetric,
        numerical_tolerance(gum.u_phase_deg, digits),
    );
    // The random factors move e by no more than rounding here: its
    // uncertainty is zero, and neither method has an interval to compare.
    let no_spread = magnitude.u <= NO_SPREAD
        && phase.u <= NO_SPREAD.to_degrees()
        && gum.u_magnitude <= NO_SPREAD
        && gum.u_phase_deg <= NO_SPREAD.to_degrees();
    let why_not = if no_spread {
        None
    } else {
        why_not(
            &gum,
            [
                (
                    &validation_magnitude,
                    "magnitude",
                    magnitude,
                    gum.u_magnitude,
                ),
                (&validation_phase, "phase", phase, gum.u_phase_deg),
            ],
            k,
        )
    };
    FrequencyResult {
        freq_hz: plan.freqs[fi],
        w_y0: plan.w_y0[fi],
        bias: s.mean(),
        u_re,
        u_im,
        r_re_im: if u_re > 0.0 && u_im > 0.0 {
            (cov[1] / (u_re * u_im)).clamp(-1.0, 1.0)
        } else {
            0.0
        },
        magnitude,
        phase,
        region_k: s.distance.quantile(p).max(0.0).sqrt(),
        region_k_gaussian: gaussian_region_factor(p),
        gum,
        gum_magnitude,
        gum_phase,
        validation_magnitude,
        validation_phase,
        why_not,
        settled_after: st.settled_after,
        no_spread,
    }
}

/// In words, why the GUM's intervals differ from the Monte Carlo ones by more
/// than the tolerance, where they do: an input whose second-order term the
/// linear budget misses (φ about φ = 0), or an output that is not Gaussian.
fn why_not(gum: &Gum, checks: [(&Validation, &str, Interval, f64); 2], k: f64) -> Option<String> {
    let failed: Vec<String> = checks
        .iter()
        .filter(|(v, ..)| !v.holds())
        .map(|&(v, what, mc, u_gum)| {
            let second = |l: &budget::BudgetLine| {
                if what == "magnitude" {
                    l.second_order_magnitude
                } else {
                    l.second_order_phase_deg
                }
            };
            let unit = if what == "magnitude" { "" } else { "°" };
            let g = crate::units::sig;
            let largest = gum
                .lines
                .iter()
                .max_by(|a, b| second(a).abs().total_cmp(&second(b).abs()));
            let ends = format!(
                "the ends differ by {}{unit} and {}{unit}, tolerance {}{unit}",
                g(v.d_low, 2),
                g(v.d_high, 2),
                g(v.tolerance, 2)
            );
            match largest {
                Some(l) if second(l).abs() > v.tolerance => format!(
                    "{what}: it depends on {} mostly through its square about the estimate \
                     {} {}: the second-order term ½·∂²/∂x²·u² = {}{unit} against a linear \
                     standard uncertainty of {}{unit}, which the linear budget misses ({ends})",
                    l.factor,
                    g(l.estimate, 3),
                    l.unit,
                    g(second(l), 3),
                    g(u_gum, 3),
                ),
                _ => {
                    let ratio = (mc.symmetric.1 - mc.symmetric.0) / (2.0 * k * u_gum);
                    let top = gum.lines.iter().max_by(|a, b| a.share.total_cmp(&b.share));
                    let cause = match top {
                        Some(l) if l.distribution == "normal" => format!(
                            "the model is not linear over the uncertainty of {} (a normal \
                             input): its higher-order terms shape the output",
                            l.factor
                        ),
                        Some(l) => format!(
                            "the output is not Gaussian: its largest contribution, {}, is {}",
                            l.factor, l.distribution
                        ),
                        None => "the output is not Gaussian".into(),
                    };
                    format!(
                        "{what}: {cause}; the Monte Carlo interval is {:.0} % of the GUM's \
                         ±{:.2}·u ({ends})",
                        100.0 * ratio,
                        k
                    )
                }
            }
        })
        .collect();
    (!failed.is_empty()).then(|| failed.join("; "))
}
