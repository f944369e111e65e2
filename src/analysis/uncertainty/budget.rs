//! The GUM framework (JCGM 100 §5, JCGM 102 §6) at one frequency: the
//! sensitivity coefficients of Re e and Im e to each random factor at its
//! estimate, the combined covariance J U Jᵀ, the uncertainty budget, and the
//! second-order terms that say why the linear budget fails where it does.

use crate::engine::plan::Plan;
use crate::engine::stages::evaluate::OutputNoise;
use crate::model::C64;

/// The relative step of the central differences: h = STEP·u_i. e is smooth in
/// every factor, so the truncation error (∝ h²) and the rounding error
/// (∝ ε/h) are both far below the digits a budget states.
pub const STEP: f64 = 1e-4;

/// The quantities the GUM propagates at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantities {
    pub e: C64,
    /// The relative magnitude error (|W_y0 + e| − |W_y0|)/|W_y0|.
    pub magnitude: f64,
    /// The phase error arg(1 + e/W_y0), degrees.
    pub phase_deg: f64,
}

impl Quantities {
    /// e with its magnitude and phase errors where the true response is `w`,
    /// in the Monte Carlo kernels' arithmetic (`MagnitudeMetric`, `PhaseMetric`).
    #[inline(always)]
    pub fn of(e: C64, w: C64) -> Quantities {
        let (magnitude, phase_deg) = magnitude_phase(e.re, e.im, &Response::of(w));
        Quantities {
            e,
            magnitude,
            phase_deg,
        }
    }
}

/// The true response at one frequency as the quantities read it.
#[derive(Debug, Clone, Copy)]
pub struct Response {
    w: C64,
    w_abs: f64,
    inv_w_square: f64,
}

impl Response {
    pub fn w(&self) -> C64 {
        self.w
    }

    pub fn of(w: C64) -> Response {
        let w_square = w.norm_sqr();
        Response {
            w,
            w_abs: w_square.sqrt(),
            inv_w_square: 1.0 / w_square,
        }
    }
}

/// The relative magnitude error and the phase error (degrees) of e = (r, i):
/// one form for `Quantities::of` and the lanes, that of the Monte Carlo
/// kernels' `MagnitudeMetric` and `PhaseMetric` (whose atan2 is libm's).
#[inline(always)]
pub fn magnitude_phase(r: f64, i: f64, w: &Response) -> (f64, f64) {
    let (wr, wi, w_abs) = (w.w.re, w.w.im, w.w_abs);
    let sum = ((wr + r) * (wr + r) + (wi + i) * (wi + i)).sqrt();
    let magnitude = (2.0 * (r * wr + i * wi) + r * r + i * i) / (w_abs * (sum + w_abs));
    // z = e/W = e W̄ / |W|².
    let zr = (r * wr + i * wi) * w.inv_w_square;
    let zi = (i * wr - r * wi) * w.inv_w_square;
    let phase = crate::model::atan::atan2(zi, 1.0 + zr).to_degrees();
    (magnitude, phase)
}

/// The quantities of one combination of the random factors' values.
pub fn quantities(plan: &Plan, values: &[f64], freq_index: usize) -> Quantities {
    let sample = plan.sample_of(values);
    let fb = plan.basis_at(sample.gyro.as_ref(), freq_index);
    Quantities::of(
        plan.sample_error(&sample.coefficients, &fb, freq_index),
        fb.w_y0,
    )
}

/// Where one input of the measurement noise enters, at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
enum NoisePart {
    YRe,
    YIm,
    XRe,
    XIm,
    /// The y or the x output's real part at calibration frequency c (only
    /// the real parts enter φ̂).
    CalibrationY(usize),
    CalibrationX(usize),
}

/// One input of the measurement noise: a part of an output's noise in units
/// of W, normal about 0 with standard uncertainty σ (docs/model.md §14).
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseInput {
    pub name: String,
    pub sigma: f64,
    part: NoisePart,
}

/// The noise inputs of the budget at frequency `freq_index`: the y output's
/// real and imaginary parts; under the axis-corrected reduction also the x
/// output's and, common to every frequency, the calibration frequencies'
/// real parts that φ̂ reads. None without noise.
pub fn noise_inputs(plan: &Plan, freq_index: usize) -> Vec<NoiseInput> {
    let Some(n) = &plan.noise else {
        return Vec::new();
    };
    let input = |name: String, sigma: f64, part| NoiseInput { name, sigma, part };
    let mut inputs = vec![
        input("noise_y_re".into(), n.y[freq_index], NoisePart::YRe),
        input("noise_y_im".into(), n.y[freq_index], NoisePart::YIm),
    ];
    if let Some(corr) = &plan.correction {
        let sigma_x = n.x[freq_index];
        inputs.push(input("noise_x_re".into(), sigma_x, NoisePart::XRe));
        inputs.push(input("noise_x_im".into(), sigma_x, NoisePart::XIm));
        for (c, (&f, &(sy, sx))) in corr.calibration_hz.iter().zip(&n.calibration).enumerate() {
            let at = crate::error::format_hz(f);
            inputs.push(input(
                format!("calibration_noise_y_re ({at})"),
                sy,
                NoisePart::CalibrationY(c),
            ));
            inputs.push(input(
                format!("calibration_noise_x_re ({at})"),
                sx,
                NoisePart::CalibrationX(c),
            ));
        }
    }
    inputs
}

/// The quantities with the random factors at `values` and the noise inputs
/// at `noise` (units of W, in the order of `inputs`).
pub fn quantities_with_noise(
    plan: &Plan,
    values: &[f64],
    inputs: &[NoiseInput],
    noise: &[f64],
    freq_index: usize,
) -> Quantities {
    let calibrations = plan
        .correction
        .as_ref()
        .map_or(0, |c| c.calibration_hz.len());
    let mut calibration = vec![(0.0, 0.0); calibrations];
    let mut at = OutputNoise {
        y: C64::new(0.0, 0.0),
        x: C64::new(0.0, 0.0),
    };
    for (input, &v) in inputs.iter().zip(noise) {
        match input.part {
            NoisePart::YRe => at.y.re = v,
            NoisePart::YIm => at.y.im = v,
            NoisePart::XRe => at.x.re = v,
            NoisePart::XIm => at.x.im = v,
            NoisePart::CalibrationY(c) => calibration[c].0 = v,
            NoisePart::CalibrationX(c) => calibration[c].1 = v,
        }
    }
    let sample = plan.sample_with_calibration_noise(values, &calibration);
    let fb = plan.basis_at(sample.gyro.as_ref(), freq_index);
    Quantities::of(
        plan.error_with_noise(&sample.coefficients, &fb, freq_index, Some(at)),
        fb.w_y0,
    )
}

/// One input's line of the budget at one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetLine {
    pub factor: String,
    pub unit: &'static str,
    pub distribution: &'static str,
    pub estimate: f64,
    pub standard_uncertainty: f64,
    /// ∂Re e/∂x_i and ∂Im e/∂x_i, per unit of the input.
    pub sensitivity: C64,
    /// |c_i| u_i: the input's contribution to e (per unit input rate).
    pub contribution: f64,
    /// Its share of the combined variance u²(Re e) + u²(Im e): u_i c_i ·
    /// Σ_j r_ij c_j u_j over the whole (the shares sum to 1; with a negative
    /// correlation one may be negative).
    pub share: f64,
    pub sensitivity_magnitude: f64,
    pub sensitivity_phase_deg: f64,
    /// ½ ∂²m/∂x_i² u_i² and the same of the phase: the second-order terms the
    /// linear budget leaves out.
    pub second_order_magnitude: f64,
    pub second_order_phase_deg: f64,
}

/// The GUM's result at one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Gum {
    /// The model at the estimates.
    pub at_estimate: Quantities,
    /// Standard uncertainties of Re e and Im e and their correlation.
    pub u_re: f64,
    pub u_im: f64,
    pub r_re_im: f64,
    pub u_magnitude: f64,
    pub u_phase_deg: f64,
    pub lines: Vec<BudgetLine>,
}

/// The correlation matrix of the plan's random factors, row-major: its
/// copula's L Lᵀ (the identity without one).
pub fn correlation_matrix(plan: &Plan) -> Vec<f64> {
    let n = plan.random.len();
    (0..n * n)
        .map(|k| {
            let (i, j) = (k / n, k % n);
            match &plan.copula {
                None => (i == j) as u8 as f64,
                Some(c) => (0..n)
                    .map(|m| c.lower()[i * n + m] * c.lower()[j * n + m])
                    .sum(),
            }
        })
        .collect()
}

/// The budget at frequency `freq_index`: each random factor at its mean, with
/// its standard deviation as its standard uncertainty, then the measurement
/// noise's parts (`noise_inputs`), each at 0 with its σ.
pub fn budget(plan: &Plan, freq_index: usize) -> Gum {
    let factors = plan.random.len();
    let noise = noise_inputs(plan, freq_index);
    let mut estimates: Vec<f64> = plan.random.iter().map(|r| r.distribution.mean()).collect();
    estimates.resize(factors + noise.len(), 0.0);
    let u: Vec<f64> = plan
        .random
        .iter()
        .map(|r| r.distribution.variance().sqrt())
        .chain(noise.iter().map(|n| n.sigma))
        .collect();
    let at = |values: &[f64]| {
        if noise.is_empty() {
            quantities(plan, values, freq_index)
        } else {
            let (x, n) = values.split_at(factors);
            quantities_with_noise(plan, x, &noise, n, freq_index)
        }
    };
    let centre = at(&estimates);
    let mut lines = Vec::with_capacity(u.len());
    for (i, &ui) in u.iter().enumerate() {
        let shifted = |by: f64| {
            let mut v = estimates.clone();
            v[i] += by;
            at(&v)
        };
        let (c, c_m, c_p, q_m, q_p) = if ui > 0.0 {
            let h = STEP * ui;
            let (plus, minus) = (shifted(h), shifted(-h));
            let (wide_plus, wide_minus) = (shifted(ui), shifted(-ui));
            (
                (plus.e - minus.e) / (2.0 * h),
                (plus.magnitude - minus.magnitude) / (2.0 * h),
                (plus.phase_deg - minus.phase_deg) / (2.0 * h),
                0.5 * (wide_plus.magnitude - 2.0 * centre.magnitude + wide_minus.magnitude),
                0.5 * (wide_plus.phase_deg - 2.0 * centre.phase_deg + wide_minus.phase_deg),
            )
        } else {
            (C64::new(0.0, 0.0), 0.0, 0.0, 0.0, 0.0)
        };
        let (factor, unit, distribution) = match plan.random.get(i) {
            Some(r) => (
                r.factor.key().to_string(),
                r.factor.kind().si_unit(),
                r.distribution.name(),
            ),
            // The noise is in units of W, per unit input rate.
            None => (noise[i - factors].name.clone(), "1", "normal"),
        };
        lines.push(BudgetLine {
            factor,
            unit,
            distribution,
            estimate: estimates[i],
            standard_uncertainty: ui,
            sensitivity: c,
            contribution: c.norm() * ui,
            share: 0.0,
            sensitivity_magnitude: c_m,
            sensitivity_phase_deg: c_p,
            second_order_magnitude: q_m,
            second_order_phase_deg: q_p,
        });
    }
    // J U Jᵀ with U_ij = r_ij u_i u_j: the inputs' correlations (the normal
    // scores' coefficients, exact for normal inputs; docs/model.md §13); the
    // noise is independent of the factors and its parts of one another.
    let n = lines.len();
    let r = correlation_matrix(plan);
    let r_ij = |i: usize, j: usize| {
        if i < factors && j < factors {
            r[i * factors + j]
        } else {
            (i == j) as u8 as f64
        }
    };
    let (mut var_re, mut var_im, mut cov, mut var_m, mut var_p) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut parts = vec![0.0; n];
    for i in 0..n {
        for j in 0..n {
            let w = r_ij(i, j) * u[i] * u[j];
            if w == 0.0 {
                continue;
            }
            let (a, b) = (&lines[i], &lines[j]);
            var_re += w * a.sensitivity.re * b.sensitivity.re;
            var_im += w * a.sensitivity.im * b.sensitivity.im;
            cov += w * a.sensitivity.re * b.sensitivity.im;
            var_m += w * a.sensitivity_magnitude * b.sensitivity_magnitude;
            var_p += w * a.sensitivity_phase_deg * b.sensitivity_phase_deg;
            parts[i] +=
                w * (a.sensitivity.re * b.sensitivity.re + a.sensitivity.im * b.sensitivity.im);
        }
    }
    let total = var_re + var_im;
    for (l, part) in lines.iter_mut().zip(parts) {
        l.share = if total > 0.0 { part / total } else { 0.0 };
    }
    let (u_re, u_im) = (var_re.max(0.0).sqrt(), var_im.max(0.0).sqrt());
    let (var_m, var_p) = (var_m.max(0.0), var_p.max(0.0));
    Gum {
        at_estimate: centre,
        u_re,
        u_im,
        r_re_im: if u_re > 0.0 && u_im > 0.0 {
            (cov / (u_re * u_im)).clamp(-1.0, 1.0)
        } else {
            0.0
        },
        u_magnitude: var_m.sqrt(),
        u_phase_deg: var_p.sqrt(),
        lines,
    }
}
