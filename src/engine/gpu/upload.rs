//! The plan in the shaders' f32 form (`layout`): the model, the random factors'
//! distributions, the specs, the folded basis per spec and frequency, and the
//! histogram windows.

use super::layout::{
    AnchorCode, CalibrationParams, DesignCode, DistCode, FactorParams, FrequencyParams, LotCorner,
    LotParams, MetricCode, Model, Slot, SpecParams, TermKind, COPULA_VECTORS, LOOP_POLY, LOT_NONE,
    MAX_CALIBRATION, MAX_LOT_CORNERS, MAX_RANDOM_FACTORS, MAX_SPECS, MAX_TERMS, SOBOL_WORDS,
    WINDOW,
};
use crate::engine::plan::{Plan, Term};
use crate::engine::TILE;
use crate::error::{Error, Result};
use crate::model::factors::{Factor, Factors};
use crate::model::loops::{Corner, Loop};
use crate::model::lot::{Channel, CornerPart, LotParameter};
use crate::model::metrics::Metric;
use crate::model::polynomial::Polynomial;
use crate::model::C64;
use crate::sampling::distributions::{Anchor, Distribution};
use crate::sampling::sobol;
use crate::stats::histogram::{bin_of_square, BINS, PER_OCTAVE};
use crate::study::DesignName;
use crate::units::STANDARD_GRAVITY;
use bytemuck::Zeroable;
use nalgebra::Vector3;
use rayon::prelude::*;

/// The model slot a factor sets (shaders/coefficients.wgsl `sample_slots`).
pub fn slot(factor: Factor) -> u32 {
    match factor {
        Factor::Phi => Slot::PHI,
        Factor::D => Slot::OFFSET,
        Factor::Psi => Slot::OFFSET_AZIMUTH,
        Factor::Alpha1 => Slot::ALPHA1,
        Factor::Alpha2 => Slot::ALPHA2,
        Factor::Kappa => Slot::KAPPA,
        Factor::Tau => Slot::TAU,
        Factor::Dz | Factor::SigmaZ => Slot::SIGMA_Z,
        Factor::Q | Factor::SigmaQ => Slot::SIGMA_Q,
        Factor::Eta | Factor::SigmaEta => Slot::SIGMA_ETA,
        Factor::Lot(_) => Slot::LOT,
    }
}

/// The model slots at their constant values, padded to whole vec4s.
fn slots(f: &Factors) -> [f32; 12] {
    let mut v = [0.0f64; 12];
    v[Slot::PHI as usize] = f.spin_axis_rotation;
    v[Slot::OFFSET as usize] = f.offset;
    v[Slot::OFFSET_AZIMUTH as usize] = f.offset_azimuth;
    v[Slot::ALPHA1 as usize] = f.alpha1;
    v[Slot::ALPHA2 as usize] = f.alpha2;
    v[Slot::KAPPA as usize] = f.reference_gain_error;
    v[Slot::TAU as usize] = f.reference_delay;
    v[Slot::SIGMA_Z as usize] = f.sigma_z;
    v[Slot::SIGMA_Q as usize] = f.sigma_q;
    v[Slot::SIGMA_ETA as usize] = f.sigma_eta;
    v.map(|x| x as f32)
}

fn vec4(v: Vector3<f64>) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, 0.0]
}

/// Distribution code and parameters (shaders/distributions.wgsl `quantile`).
fn distribution(d: &Distribution) -> (u32, [[f32; 4]; 2]) {
    let f = |x: f64| x as f32;
    match d {
        Distribution::Constant(c) => (
            DistCode::CONSTANT,
            [[f(c.value()), 0.0, 0.0, 0.0], [0.0; 4]],
        ),
        Distribution::Uniform(u) => {
            let anchor = match u.anchor() {
                Anchor::Center => AnchorCode::CENTER,
                Anchor::Min => AnchorCode::MIN,
                Anchor::Max => AnchorCode::MAX,
            };
            (
                DistCode::UNIFORM,
                [
                    [f(u.center()), f(u.half_width()), anchor, 0.0],
                    [f(u.min()), f(u.max()), 0.0, 0.0],
                ],
            )
        }
        Distribution::Normal(n) => (
            DistCode::NORMAL,
            [[f(n.mean()), f(n.sd()), 0.0, 0.0], [0.0; 4]],
        ),
        Distribution::TruncatedNormal(t) => {
            let (lower, upper, width) = t.tail_constants();
            (
                DistCode::TRUNCATED_NORMAL,
                [
                    [f(t.mean()), f(t.sd()), f(lower), f(upper)],
                    [f(width), f(t.min()), f(t.max()), 0.0],
                ],
            )
        }
        Distribution::Triangular(t) => (
            DistCode::TRIANGULAR,
            [[f(t.min()), f(t.mode()), f(t.max()), 0.0], [0.0; 4]],
        ),
        Distribution::LogNormal(l) => (
            DistCode::LOGNORMAL,
            [[f(l.median()), f(l.sigma()), 0.0, 0.0], [0.0; 4]],
        ),
    }
}

/// Each term's kind, four to a vec4 (`Model::terms`).
fn term_kinds(plan: &Plan) -> [[u32; 4]; 3] {
    let mut terms = [[0u32; 4]; 3];
    for (t, term) in plan.terms.iter().enumerate() {
        terms[t / 4][t % 4] = match *term {
            Term::Constant => TermKind::CONSTANT,
            Term::Beta(k) => k as u32,
            Term::Kappa => TermKind::KAPPA,
        };
    }
    terms
}

/// The copula's L (MAX_RANDOM_FACTORS wide, row-major), in f32; zero without one.
fn copula(plan: &Plan) -> [[f32; 4]; COPULA_VECTORS] {
    let mut flat = [0f32; 4 * COPULA_VECTORS];
    if let Some(c) = &plan.copula {
        let n = c.len();
        for i in 0..n {
            for j in 0..=i {
                flat[i * MAX_RANDOM_FACTORS + j] = c.lower()[i * n + j] as f32;
            }
        }
    }
    std::array::from_fn(|v| std::array::from_fn(|k| flat[4 * v + k]))
}

/// The random factors' slots, dimensions, keys and distributions. A plan
/// without a sensitivity matrix B has no key for dimension k + dim: 0, unused.
fn factor_params(plan: &Plan) -> [FactorParams; MAX_RANDOM_FACTORS] {
    let mut factors = [FactorParams::default(); MAX_RANDOM_FACTORS];
    for (slot_params, r) in factors.iter_mut().zip(&plan.random) {
        let (dist, p) = distribution(&r.distribution);
        *slot_params = FactorParams {
            slot: slot(r.factor),
            dim: r.dim as u32,
            dist,
            dim_key: plan.design.dimension_keys[r.dim],
            dim_key_b: plan
                .design
                .dimension_keys
                .get(plan.random.len() + r.dim)
                .copied()
                .unwrap_or(0),
            p,
            model_scale: r.model_scale as f32,
            group: plan.groups[r.dim] as u32,
            correlated: plan.copula.as_ref().is_some_and(|c| c.is_correlated(r.dim)) as u32,
        };
    }
    factors
}

/// Sobol' direction numbers, 32 per dimension; zeros for other designs.
fn sobol_directions(plan: &Plan) -> [u32; SOBOL_WORDS] {
    let mut directions = [0u32; SOBOL_WORDS];
    if plan.design.kind == DesignName::Sobol {
        for (dim, v) in sobol::directions()
            .iter()
            .enumerate()
            .take(plan.design.dimension_keys.len())
        {
            directions[dim * 32..dim * 32 + 32].copy_from_slice(v);
        }
    }
    directions
}

/// The metric's code (shaders/evaluate.wgsl `metric_value`).
pub fn metric_code(m: Metric) -> u32 {
    match m {
        Metric::Complex => MetricCode::COMPLEX,
        Metric::Magnitude => MetricCode::MAGNITUDE,
        Metric::Phase => MetricCode::PHASE,
        Metric::Absolute => MetricCode::ABSOLUTE,
        Metric::Drift => MetricCode::DRIFT,
    }
}

/// First and last frequency index of spec `s`'s band (the grid is ascending);
/// with no frequency in the band, an empty range (first > last), as the CPU sees it.
pub fn band_range(plan: &Plan, s: usize) -> (u32, u32) {
    let in_band = &plan.specs[s].in_band;
    let first = in_band.iter().position(|&b| b);
    let last = in_band.iter().rposition(|&b| b);
    match (first, last) {
        (Some(first), Some(last)) => (first as u32, last as u32),
        _ => (1, 0),
    }
}

fn spec_params(plan: &Plan) -> [SpecParams; MAX_SPECS] {
    let mut specs = [SpecParams::zeroed(); MAX_SPECS];
    for (s, (slot, spec)) in specs.iter_mut().zip(&plan.specs).enumerate() {
        let (band_first, band_last) = band_range(plan, s);
        *slot = SpecParams {
            metric: metric_code(spec.metric),
            threshold_square: spec.threshold_square() as f32,
            band_first,
            band_last,
            max_error: spec.max_error as f32,
            ..SpecParams::zeroed()
        };
    }
    specs
}

/// A folded basis in f32, padded to MAX_TERMS.
fn basis_f32(b: &[C64]) -> [[f32; 2]; MAX_TERMS] {
    let mut out = [[0f32; 2]; MAX_TERMS];
    for (slot, b) in out.iter_mut().zip(b) {
        *slot = [b.re as f32, b.im as f32];
    }
    out
}

fn c32(w: C64) -> [f32; 2] {
    [w.re as f32, w.im as f32]
}

/// The calibration frequencies of the axis-corrected reduction (none for the
/// direct one): both outputs' folded bases, W_y0, W_xx and ν.
fn calibration(plan: &Plan) -> Result<(u32, [CalibrationParams; MAX_CALIBRATION])> {
    let mut out = [CalibrationParams::zeroed(); MAX_CALIBRATION];
    let Some(corr) = &plan.correction else {
        return Ok((0, out));
    };
    if corr.calibration.is_empty() || corr.calibration.len() > MAX_CALIBRATION {
        return Err(Error::Gpu(format!(
            "{} calibration frequencies; the shaders hold 1 to {MAX_CALIBRATION}",
            corr.calibration.len()
        )));
    }
    for (ci, (slot, (&f, (y, x)))) in out
        .iter_mut()
        .zip(corr.calibration_hz.iter().zip(&corr.calibration))
        .enumerate()
    {
        let noise = plan.noise.as_ref().map_or([0.0; 2], |n| {
            [n.calibration[ci].0 as f32, n.calibration[ci].1 as f32]
        });
        *slot = CalibrationParams {
            y_basis: basis_f32(&y.basis),
            x_basis: basis_f32(&x.basis),
            w_y: c32(y.w),
            w_x: c32(x.w),
            nu: (std::f64::consts::TAU * f) as f32,
            pad0: 0,
            eps: c32(plan.bench.cross_axis.at(f)),
            w_loop_x: c32(loop_response(&plan.gyro.loop_x, f)),
            w_loop_y: c32(loop_response(&plan.gyro.loop_y, f)),
            noise,
        };
    }
    Ok((corr.calibration.len() as u32, out))
}

pub fn model(plan: &Plan) -> Result<Model> {
    if plan.random.len() > MAX_RANDOM_FACTORS {
        return Err(Error::Gpu(format!(
            "{} random factors; the shaders hold {MAX_RANDOM_FACTORS}",
            plan.random.len()
        )));
    }
    if plan.specs.is_empty() || plan.specs.len() > MAX_SPECS {
        return Err(Error::Gpu(format!(
            "{} specs; the shaders hold 1 to {MAX_SPECS}",
            plan.specs.len()
        )));
    }
    let constants = slots(&plan.constants);
    let terms = term_kinds(plan);
    let factors = factor_params(plan);
    let directions = sobol_directions(plan);
    let (calibration_count, calibration) = calibration(plan)?;
    let e = Vector3::x();
    let up = plan.bench.up();
    Ok(Model {
        constants: [
            [constants[0], constants[1], constants[2], constants[3]],
            [constants[4], constants[5], constants[6], constants[7]],
            [constants[8], constants[9], 0.0, 0.0],
        ],
        cross_up: vec4(e.cross(&up)),
        up: vec4(up),
        cross_earth: vec4(e.cross(&plan.bench.earth_rate())),
        terms,
        key: plan.design.key,
        design: match plan.design.kind {
            DesignName::Mc => DesignCode::MC,
            DesignName::Lhs => DesignCode::LHS,
            DesignName::Sobol => DesignCode::SOBOL,
        },
        design_samples: plan.design.samples.min(u32::MAX as u64) as u32,
        factor_count: plan.random.len() as u32,
        term_count: plan.terms.len() as u32,
        spec_count: plan.specs.len() as u32,
        frequencies: plan.freqs.len() as u32,
        per_sample_delay: plan.per_sample_delay as u32,
        gravity: STANDARD_GRAVITY as f32,
        calibration_count,
        input_count: plan.groups.iter().max().map_or(0, |g| g + 1) as u32,
        factors,
        directions,
        specs: spec_params(plan),
        calibration,
        lot: lot_params(plan)?,
        copula: copula(plan),
    })
}

/// The nominal gyro's w(jν) of a loop at `f` Hz.
fn loop_response(l: &Loop, f: f64) -> C64 {
    l.shaping(C64::new(0.0, std::f64::consts::TAU * f))
}

/// The lot's gyro in the shaders' form (`LotParams`): which random factor sets
/// each of H, A, m and the gains (the last one named, as `Plan::gyro_of`
/// applies them in order), the varied corners, and each loop's fixed part.
pub fn lot_params(plan: &Plan) -> Result<LotParams> {
    let g = &plan.gyro;
    let mut lp = LotParams::zeroed();
    lp.h_factor = LOT_NONE;
    lp.a_factor = LOT_NONE;
    lp.m_factor = LOT_NONE;
    lp.gain_x_factor = LOT_NONE;
    lp.gain_y_factor = LOT_NONE;
    lp.h0 = g.angular_momentum as f32;
    lp.a0 = g.inertia as f32;
    lp.m0 = g.rotor_mass as f32;
    lp.k0_x = g.loop_x.gain as f32;
    lp.k0_y = g.loop_y.gain as f32;
    // (loop, zero, index) of each varied corner, with its entry.
    let mut corners: Vec<((usize, bool, usize), LotCorner)> = Vec::new();
    let loop_of = |c: Channel| -> (usize, &Loop) {
        match c {
            Channel::Y => (1, &g.loop_y),
            _ => (0, &g.loop_x),
        }
    };
    for (i, r) in plan.random.iter().enumerate() {
        let Some(p) = r.factor.lot() else { continue };
        let i = i as u32;
        match p {
            LotParameter::AngularMomentum => lp.h_factor = i,
            LotParameter::Inertia => lp.a_factor = i,
            LotParameter::RotorMass => lp.m_factor = i,
            LotParameter::Gain(c) => {
                for &ch in LotParameter::channels(c) {
                    match loop_of(ch).0 {
                        0 => lp.gain_x_factor = i,
                        _ => lp.gain_y_factor = i,
                    }
                }
            }
            _ => {
                let (zero, index, part) = p.corner().expect("a loop corner parameter");
                let channel = p.channel().expect("a loop parameter has a channel");
                for &ch in LotParameter::channels(channel) {
                    let (li, l) = loop_of(ch);
                    let key = (li, zero, index);
                    let at = match corners.iter().position(|(k, _)| *k == key) {
                        Some(at) => at,
                        None => {
                            let (zeros, poles) = l.corners.as_ref().ok_or_else(|| {
                                Error::Gpu(format!("{}: the loop has no corners", p.study_key()))
                            })?;
                            let list = if zero { zeros } else { poles };
                            let (hz, damping, pair) = match list.get(index) {
                                Some(Corner::Real { hz }) => (*hz, 0.0, 0),
                                Some(Corner::Pair { hz, damping }) => (*hz, *damping, 1),
                                None => {
                                    return Err(Error::Gpu(format!(
                                        "{}: the loop has no such corner",
                                        p.study_key()
                                    )))
                                }
                            };
                            corners.push((
                                key,
                                LotCorner {
                                    loop_index: li as u32,
                                    zero: zero as u32,
                                    pair,
                                    freq_factor: LOT_NONE,
                                    damping_factor: LOT_NONE,
                                    omega: crate::model::angular_frequency(hz) as f32,
                                    damping: damping as f32,
                                    pad0: 0,
                                },
                            ));
                            corners.len() - 1
                        }
                    };
                    match part {
                        CornerPart::Frequency => corners[at].1.freq_factor = i,
                        CornerPart::Damping => corners[at].1.damping_factor = i,
                    }
                }
            }
        }
    }
    if corners.len() > MAX_LOT_CORNERS {
        return Err(Error::Gpu(format!(
            "{} varied loop corners; the shaders hold {MAX_LOT_CORNERS}",
            corners.len()
        )));
    }
    lp.corner_count = corners.len() as u32;
    for (slot, (_, c)) in lp.corners.iter_mut().zip(&corners) {
        *slot = *c;
    }
    // σ_z, σ_q, σ_η follow the sample's m and H when their last source (the
    // last random factor that sets them, else a constant) is Δz, q or η.
    let physical = |physical: Factor, sigma: Factor| -> u32 {
        let is = |f: Factor| f == physical || f == sigma;
        let source = plan
            .random
            .iter()
            .rev()
            .map(|r| r.factor)
            .find(|&f| is(f))
            .or_else(|| plan.named.iter().rev().map(|n| n.0).find(|&f| is(f)));
        (plan.per_sample_gyro && source == Some(physical)) as u32
    };
    lp.physical_z = physical(Factor::Dz, Factor::SigmaZ);
    lp.physical_q = physical(Factor::Q, Factor::SigmaQ);
    lp.physical_eta = physical(Factor::Eta, Factor::SigmaEta);
    let wn = g.nutation_rate();
    for (li, l) in [&g.loop_x, &g.loop_y].into_iter().enumerate() {
        let (num, den) = fixed_parts(l, li, &corners, wn);
        for (k, p) in [num, den].iter().enumerate() {
            let c = p.coefficients();
            if c.len() > LOOP_POLY {
                return Err(Error::Gpu(format!(
                    "a loop of degree {}; the shaders hold {}",
                    c.len() - 1,
                    LOOP_POLY - 1
                )));
            }
            lp.degrees[2 * li + k] = p.degree() as u32;
            for (slot, &x) in lp.fixed[2 * li + k].iter_mut().zip(c) {
                *slot = x as f32;
            }
        }
    }
    Ok(lp)
}

/// A loop's numerator and denominator without the corners the lot varies, in
/// s̄ = s/ω_n of the nominal gyro (a rational loop: the whole w).
fn fixed_parts(
    l: &Loop,
    li: usize,
    varied: &[((usize, bool, usize), LotCorner)],
    wn: f64,
) -> (Polynomial, Polynomial) {
    let Some((zeros, poles)) = &l.corners else {
        return (
            l.numerator.in_scaled_variable(wn),
            l.denominator.in_scaled_variable(wn),
        );
    };
    let product = |list: &[Corner], zero: bool| {
        list.iter()
            .enumerate()
            .filter(|(i, _)| !varied.iter().any(|(k, _)| *k == (li, zero, *i)))
            .fold(Polynomial::constant(1.0), |p, (_, c)| p.mul(&c.factor()))
            .in_scaled_variable(wn)
    };
    (product(zeros, true), product(poles, false))
}

impl Default for FactorParams {
    fn default() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}

/// What a CPU pilot of the first samples tells the GPU run: each (spec,
/// frequency)'s window of privatized bins, placed to end two octaves of m²
/// above the pilot's largest value and span 16 octaves below (any window gives
/// the same counts; a good one keeps global atomics rare), and the shifts the
/// f32 tile sums are taken about: each row's pilot mean, as f32.
pub struct Pilot {
    /// S × F, spec-major.
    pub windows: Vec<u32>,
    pub shifts: Vec<f32>,
    /// Per spec, for its band-worst row.
    pub band_shifts: Vec<f32>,
}

pub fn pilot(plan: &Plan) -> Pilot {
    let n = (2 * TILE).min(plan.design.samples.max(1));
    let (specs, freqs) = (plan.specs.len(), plan.freqs.len());
    // The model's values, sample by sample: only each row's largest square and
    // mean are needed, so no histograms (a full set is 82 KB per frequency).
    // Runs of samples in parallel, combined in order: the same sums every time.
    let samples: Vec<_> = (0..n)
        .map(|i| plan.sample(i))
        .filter(|s| s.stable)
        .collect();
    let parts: Vec<(Vec<PilotRow>, Vec<PilotRow>)> = samples
        .par_chunks(PILOT_RUN)
        .map(|run| {
            let mut rows = vec![PilotRow::default(); specs * freqs];
            let mut band = vec![PilotRow::default(); specs];
            let mut values = vec![0.0; specs];
            let mut worst = vec![0.0f64; specs];
            for sample in run {
                worst.fill(0.0);
                for fi in 0..freqs {
                    plan.sample_spec_values(sample, fi, &mut values);
                    for (s, &v) in values.iter().enumerate() {
                        rows[s * freqs + fi].add(v);
                        if plan.specs[s].in_band[fi] {
                            worst[s] = worst[s].max(v * v);
                        }
                    }
                }
                for (b, w) in band.iter_mut().zip(&worst) {
                    b.add(w.sqrt());
                }
            }
            (rows, band)
        })
        .collect();
    let mut rows = vec![PilotRow::default(); specs * freqs];
    let mut band = vec![PilotRow::default(); specs];
    for (r, b) in &parts {
        rows.iter_mut().zip(r).for_each(|(x, y)| x.merge(y));
        band.iter_mut().zip(b).for_each(|(x, y)| x.merge(y));
    }
    Pilot {
        windows: rows
            .iter()
            .map(|r| {
                let top = bin_of_square(r.max_square) + 2 * PER_OCTAVE;
                (top + 1)
                    .saturating_sub(WINDOW as usize)
                    .min(BINS - WINDOW as usize) as u32
            })
            .collect(),
        shifts: rows.iter().map(PilotRow::shift).collect(),
        band_shifts: band.iter().map(PilotRow::shift).collect(),
    }
}

/// Samples per parallel run of the pilot.
const PILOT_RUN: usize = 256;

/// A pilot row: the largest m² and the sum of the values, over `n` samples.
#[derive(Clone, Copy, Default)]
struct PilotRow {
    max_square: f64,
    sum: f64,
    n: u64,
}

impl PilotRow {
    fn add(&mut self, v: f64) {
        // As the kernels keep it: a NaN leaves the maximum as it is.
        if v * v > self.max_square {
            self.max_square = v * v;
        }
        self.sum += v;
        self.n += 1;
    }

    fn merge(&mut self, other: &PilotRow) {
        if other.max_square > self.max_square {
            self.max_square = other.max_square;
        }
        self.sum += other.sum;
        self.n += other.n;
    }

    /// The row's mean as f32; a mean that is not finite (a pilot of unfinished
    /// values) shifts by nothing.
    fn shift(&self) -> f32 {
        let m = (self.sum / self.n as f64) as f32;
        if m.is_finite() {
            m
        } else {
            0.0
        }
    }
}

/// The S × F (spec, frequency) parameters, spec-major: each spec's basis (a
/// drift spec's holds only the drift terms) and its scale of |e|² into m²; for
/// the axis-corrected reduction the x basis (a drift spec's x_drift_basis) and W_xx.
/// `pilot`: the windows and shifts of an evaluation run (None: all zero).
pub fn frequencies(plan: &Plan, pilot: Option<&Pilot>) -> Vec<FrequencyParams> {
    let k = plan.terms.len();
    let f = plan.freqs.len();
    (0..plan.specs.len())
        .flat_map(|s| (0..f).map(move |i| (s, i)))
        .map(|(s, i)| {
            let w = plan.w_y0[i];
            let (x_basis, w_x) = match &plan.correction {
                None => ([[0f32; 2]; MAX_TERMS], [0f32; 2]),
                Some(c) => {
                    let xb = match plan.specs[s].metric {
                        Metric::Drift => &c.x_drift_basis,
                        _ => &c.x_basis,
                    };
                    (basis_f32(&xb[i * k..(i + 1) * k]), c32(c.w_xx[i]))
                }
            };
            FrequencyParams {
                basis: basis_f32(&plan.spec_basis(s)[i * k..(i + 1) * k]),
                w: c32(w),
                inv_w_square: plan.scale_square(s, i) as f32,
                w_abs: w.norm() as f32,
                nu: (std::f64::consts::TAU * plan.freqs[i]) as f32,
                window_lo: pilot.map_or(0, |p| p.windows[s * f + i]),
                x_basis,
                w_x,
                shift: pilot.map_or(0.0, |p| p.shifts[s * f + i]),
                pad0: 0.0,
                eps: c32(plan.bench.cross_axis.at(plan.freqs[i])),
                w_loop_x: c32(loop_response(&plan.gyro.loop_x, plan.freqs[i])),
                w_loop_y: c32(loop_response(&plan.gyro.loop_y, plan.freqs[i])),
                // A drift spec's drift is the installation's, not measured: no noise.
                noise: match plan.frequency_noise(i) {
                    Some(n) if plan.specs[s].metric != Metric::Drift => {
                        [n.sigma_y as f32, n.sigma_x as f32]
                    }
                    _ => [0.0; 2],
                },
            }
        })
        .collect()
}
