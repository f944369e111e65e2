//! Measurement noise and dwell (docs/model.md §11): the spread a bench's
//! correlation leaves on each output's measured amplitude.
//!
//! The bench measures an output y at ν = 2πf by correlating it over a dwell of
//! T seconds, a whole number of periods: Â = (2/T) ∫₀ᵀ y(t) e^{−jνt} dt, and
//! Ŵ = Â/Ω0. For white rate noise of one-sided PSD G, (rad/s)²/Hz, the real
//! part (2/T) ∫ n cos νt dt has variance (4/T²)·(G/2)·(T/2) = G/T (white noise
//! of two-sided PSD G/2 has R(τ) = (G/2) δ(τ), and ∫₀ᵀ cos² = T/2 over whole
//! periods), the imaginary part the same, and ∫ cos·sin = 0 makes them
//! independent. Sampled at fs the sum (2/n) Σ y_k e^{−jνt_k} has variance
//! 2s²/n per part, so a per-sample variance s² = G·fs/2 gives the same G/T.
//!
//! The contributions to G at f add, as independent noises do: white rate noise
//! (or angle random walk), flicker rate noise (bias instability) and the
//! quantization of the output.

use std::f64::consts::{PI, SQRT_2, TAU};

/// The Allan deviation floor of flicker rate noise of two-sided PSD B²/(2πf),
/// per unit B: √(2 ln 2 / π) ≈ 0.664 (IEEE Std 952).
pub const FLICKER_FLOOR_PER_B: f64 = 0.664_282_470_267_960_1;

/// Relative slack under which a dwell counts as a whole number of periods, so
/// that 10 s at 1 Hz, or 1 s at 3 Hz, is not pushed to the next period by the
/// rounding of dwell·f.
const WHOLE_PERIOD_SLACK: f64 = 1e-9;

/// How the output is read out, each with the sample rate fs (Hz) its
/// quantization error is spread over: without one a step has no PSD.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Quantization {
    /// An analog or finely resolved output.
    #[default]
    None,
    /// A rate output with `step` rad/s per count.
    Rate { step: f64, sample_rate: f64 },
    /// An angle (pulse) output with `step` rad per pulse, the rate its derivative.
    Angle { step: f64, sample_rate: f64 },
}

impl Quantization {
    /// One-sided PSD of the rate error at f, (rad/s)²/Hz.
    ///
    /// The error of rounding to a step q is uniform on ±q/2, variance q²/12 per
    /// sample; white, spread over 0..fs/2, that is G_q = 2·(q²/12)/fs = q²/(6 fs).
    /// For an angle output that is the angle's error; the rate is its
    /// derivative, and over whole periods the correlation of a derivative is jν
    /// times that of the angle, so G_q(f) = (2πf)²·q²/(6 fs).
    ///
    /// White needs the errors independent of the signal and of each other: noise
    /// of σ ≳ q/2 per sample ahead of the rounding does it (its characteristic
    /// function at 2π/q, e^{−2π²σ²/q²}, is then < 1 %). A clean sine sampled
    /// coherently (f·n/fs a whole number of cycles well inside the dwell)
    /// repeats its samples, and so its rounding errors, every cycle of the
    /// pattern: they add coherently and the spread can be several times this
    /// one. The model does not cover that case.
    pub fn one_sided_psd(&self, freq_hz: f64) -> f64 {
        match *self {
            Quantization::None => 0.0,
            Quantization::Rate { step, sample_rate } => step * step / (6.0 * sample_rate),
            Quantization::Angle { step, sample_rate } => {
                let nu = TAU * freq_hz;
                nu * nu * step * step / (6.0 * sample_rate)
            }
        }
    }

    /// Whether it adds nothing: none, or a zero step.
    pub fn is_zero(&self) -> bool {
        match *self {
            Quantization::None => true,
            Quantization::Rate { step, .. } | Quantization::Angle { step, .. } => step == 0.0,
        }
    }
}

/// The noise on one output of the gyro, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputNoise {
    /// √G of the white rate noise, rad/s/√Hz, one-sided (see `density_from_arw`).
    pub density: f64,
    /// The Allan deviation floor σ_B, rad/s.
    pub bias_instability: f64,
    pub quantization: Quantization,
}

impl OutputNoise {
    /// One-sided PSD of the output's rate noise at f, (rad/s)²/Hz: the sum of
    /// the white, flicker and quantization parts.
    pub fn one_sided_psd(&self, freq_hz: f64) -> f64 {
        white_psd(self.density)
            + flicker_psd(self.bias_instability, freq_hz)
            + self.quantization.one_sided_psd(freq_hz)
    }

    /// σ of Re and of Im of the measured amplitude's noise, per unit input rate
    /// (in units of W): √(G(f)/T)/Ω0, for a dwell T (pass `whole_periods`) and
    /// the bench's rate amplitude Ω0 (rad/s).
    pub fn amplitude_sigma(&self, freq_hz: f64, dwell_s: f64, amplitude: f64) -> f64 {
        (self.one_sided_psd(freq_hz) / dwell_s).sqrt() / amplitude
    }

    /// Whether it adds nothing at any frequency.
    pub fn is_zero(&self) -> bool {
        self.density == 0.0 && self.bias_instability == 0.0 && self.quantization.is_zero()
    }
}

/// The one-sided density √G, rad/s/√Hz, of an angle random walk N, rad/√s
/// (deg/√h converts by (π/180)/60). IEEE Std 952 defines N through the
/// two-sided PSD, S = N² with Allan variance N²/τ; the one-sided PSD is twice
/// that, so √G = √2·N.
pub fn density_from_arw(arw_rad_per_sqrt_s: f64) -> f64 {
    SQRT_2 * arw_rad_per_sqrt_s
}

/// The one-sided PSD of white rate noise of density √G: G.
pub fn white_psd(density: f64) -> f64 {
    density * density
}

/// The flicker coefficient B of a bias instability given as its Allan
/// deviation floor σ_B (rad/s): σ_B = B·√(2 ln 2/π).
pub fn flicker_coefficient(bias_instability: f64) -> f64 {
    bias_instability / FLICKER_FLOOR_PER_B
}

/// The one-sided PSD at f of the flicker rate noise of a bias instability σ_B:
/// twice the two-sided B²/(2πf), G_f(f) = B²/(πf).
///
/// An approximation, valid for fT ≫ 1: the correlation over whole periods
/// passes a band ~1/T wide about f, over which 1/f barely changes, so it sees
/// the flicker as white at G_f(f). (A constant bias, the f = 0 end, is rejected
/// exactly: ∫₀ᵀ e^{−jνt} dt = 0 over whole periods.) Infinite at f = 0.
pub fn flicker_psd(bias_instability: f64, freq_hz: f64) -> f64 {
    if bias_instability == 0.0 {
        return 0.0;
    }
    let b = flicker_coefficient(bias_instability);
    b * b / (PI * freq_hz)
}

/// A dwell rounded up to a whole number of periods of f, at least one: the
/// correlation rejects a constant and separates Re from Im only over whole
/// periods. A dwell within 1e-9 (relative) of a whole number stays there, so
/// the float rounding of dwell·f does not add a period. NaN for a frequency
/// that is not positive and finite, or a NaN dwell.
pub fn whole_periods(dwell_s: f64, freq_hz: f64) -> f64 {
    if !(freq_hz > 0.0 && freq_hz.is_finite()) || dwell_s.is_nan() {
        return f64::NAN;
    }
    let periods = dwell_s * freq_hz;
    let nearest = periods.round();
    let whole = if (periods - nearest).abs() <= WHOLE_PERIOD_SLACK * nearest {
        nearest
    } else {
        periods.ceil()
    };
    whole.max(1.0) / freq_hz
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::LN_2;

    const DEG: f64 = PI / 180.0;

    /// xorshift64*, and normals by Box–Muller: deterministic, no dependency.
    struct Rng {
        state: u64,
        spare: Option<f64>,
    }

    impl Rng {
        fn new(seed: u64) -> Self {
            Rng {
                state: seed | 1,
                spare: None,
            }
        }

        fn next_u64(&mut self) -> u64 {
            self.state ^= self.state >> 12;
            self.state ^= self.state << 25;
            self.state ^= self.state >> 27;
            self.state.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }

        /// Uniform on (0, 1), never 0 (for the logarithm).
        fn uniform(&mut self) -> f64 {
            ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }

        fn normal(&mut self) -> f64 {
            if let Some(z) = self.spare.take() {
                return z;
            }
            let r = (-2.0 * self.uniform().ln()).sqrt();
            let theta = TAU * self.uniform();
            self.spare = Some(r * theta.sin());
            r * theta.cos()
        }
    }

    /// Sample standard deviation.
    fn std_dev(x: &[f64]) -> f64 {
        let m = x.len() as f64;
        let mean = x.iter().sum::<f64>() / m;
        (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt()
    }

    /// Sample correlation coefficient.
    fn correlation(x: &[f64], y: &[f64]) -> f64 {
        let m = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / m, y.iter().sum::<f64>() / m);
        let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
        sxy / (sxx * syy).sqrt()
    }

    /// The bench's discrete correlation (2/n) Σ y_k e^{−jνt_k}, t_k = k/fs, of
    /// `trials` records of n = fs·T samples each drawn by `record(trial, t_k)`;
    /// returns (Re Â, Im Â) per trial, less `exact(trial)`, the noiseless amplitude.
    fn correlate(
        fs: f64,
        freq: f64,
        dwell: f64,
        trials: usize,
        mut record: impl FnMut(usize, &[f64], &mut Vec<f64>),
        exact: impl Fn(usize) -> (f64, f64),
    ) -> (Vec<f64>, Vec<f64>) {
        let n = (fs * dwell).round() as usize;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / fs).collect();
        let nu = TAU * freq;
        let (sin, cos): (Vec<f64>, Vec<f64>) = t.iter().map(|&t| (nu * t).sin_cos()).unzip();
        let mut y = Vec::with_capacity(n);
        let (mut re, mut im) = (Vec::new(), Vec::new());
        for trial in 0..trials {
            y.clear();
            record(trial, &t, &mut y);
            let scale = 2.0 / n as f64;
            let r: f64 = y.iter().zip(&cos).map(|(y, c)| y * c).sum::<f64>() * scale;
            let i: f64 = -y.iter().zip(&sin).map(|(y, s)| y * s).sum::<f64>() * scale;
            let (er, ei) = exact(trial);
            re.push(r - er);
            im.push(i - ei);
        }
        (re, im)
    }

    /// White noise of one-sided PSD G sampled at fs: per-sample σ √(G·fs/2).
    fn white_records(
        g: f64,
        fs: f64,
        freq: f64,
        dwell: f64,
        trials: usize,
        seed: u64,
    ) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Rng::new(seed);
        let s = (g * fs / 2.0).sqrt();
        correlate(
            fs,
            freq,
            dwell,
            trials,
            |_, t, y| y.extend(t.iter().map(|_| s * rng.normal())),
            |_| (0.0, 0.0),
        )
    }

    #[test]
    fn arw_of_a_tenth_degree_per_root_hour() {
        // 0.1 deg/√h = 0.1/60 deg/√s; one-sided density √2 times that, in deg/s/√Hz.
        let got = density_from_arw(0.1 * DEG / 60.0);
        let want = 2f64.sqrt() * 0.1 / 60.0 * (PI / 180.0);
        assert!((got - want).abs() <= 1e-15 * want, "{got} vs {want}");
    }

    #[test]
    fn white_noise_spreads_each_part_by_root_g_over_t() {
        let (fs, freq, m) = (1000.0, 7.0, 2000);
        let g = 4e-6; // (rad/s)²/Hz: a density of 2e-3 rad/s/√Hz
        let se = 5.0 / (2.0 * m as f64).sqrt(); // 5 s.e. of a σ estimate, relative
        let mut sigmas = Vec::new();
        for (dwell, seed) in [(2.0, 0x9e37_79b9_7f4a_7c15), (4.0, 0x1234_5678_9abc_def1)] {
            let (re, im) = white_records(g, fs, freq, dwell, m, seed);
            let want = (g / dwell).sqrt();
            let (sr, si) = (std_dev(&re), std_dev(&im));
            assert!((sr / want - 1.0).abs() < se, "Re: {sr} vs {want}");
            assert!((si / want - 1.0).abs() < se, "Im: {si} vs {want}");
            let rho = correlation(&re, &im);
            assert!(rho.abs() < 5.0 / (m as f64).sqrt(), "correlation {rho}");
            // The module's σ, at Ω0 = 1, is the same closed form.
            let noise = OutputNoise {
                density: g.sqrt(),
                ..OutputNoise::default()
            };
            let closed = noise.amplitude_sigma(freq, dwell, 1.0);
            assert!((closed / want - 1.0).abs() < 1e-12);
            sigmas.push((sr, si));
        }
        // Doubling T shrinks σ by √2; a ratio of two independent σ estimates
        // has relative s.e. √(1/(2M) + 1/(2M)) = 1/√M.
        let tol = 5.0 / (m as f64).sqrt();
        for ratio in [sigmas[0].0 / sigmas[1].0, sigmas[0].1 / sigmas[1].1] {
            assert!((ratio / SQRT_2 - 1.0).abs() < tol, "ratio {ratio}");
        }
    }

    /// Trials for the quantization simulations: the quantization is a quarter
    /// of the dithered variance, so it takes ~4× the trials of the white test to
    /// tell the sum from the dither alone by several standard errors.
    const QUANTIZED_TRIALS: usize = 8000;

    #[test]
    fn rate_quantization_adds_q_squared_over_six_fs() {
        let (fs, freq, dwell, m) = (1000.0_f64, 7.0_f64, 2.0_f64, QUANTIZED_TRIALS);
        // A step q, and white noise of per-sample σ = q/2 before the rounding: the
        // dither under which the rounding error is uniform and white (f·1 s is a
        // whole number, so undithered the samples of a pure sine repeat every
        // second and so do their errors).
        let (a, q) = (50.0 * DEG, 0.01_f64);
        let s = q / 2.0;
        let white_g = 2.0 * s * s / fs; // σ² = G fs/2
        let nu = TAU * freq;
        let mut rng = Rng::new(0xdead_beef_cafe_f00d);
        let phases: Vec<f64> = (0..m).map(|_| TAU * rng.uniform()).collect();
        let (re, im) = correlate(
            fs,
            freq,
            dwell,
            m,
            |trial, t, y| {
                let phi = phases[trial];
                y.extend(t.iter().map(|&t| {
                    let v = a * (nu * t + phi).sin() + s * rng.normal();
                    (v / q).round() * q
                }))
            },
            // A sin(νt + φ) correlates over whole periods to −jA e^{jφ}.
            |trial| (a * phases[trial].sin(), -a * phases[trial].cos()),
        );
        let want = ((white_g + q * q / (6.0 * fs)) / dwell).sqrt();
        let se = 5.0 / (2.0 * m as f64).sqrt();
        let (sr, si) = (std_dev(&re), std_dev(&im));
        assert!((sr / want - 1.0).abs() < se, "Re: {sr} vs {want}");
        assert!((si / want - 1.0).abs() < se, "Im: {si} vs {want}");
        // And the quantization is seen: the dither alone is √(3/4) of it.
        let dither_only = (white_g / dwell).sqrt();
        assert!(sr / dither_only - 1.0 > 2.0 * se && si / dither_only - 1.0 > 2.0 * se);
        let noise = OutputNoise {
            density: white_g.sqrt(),
            bias_instability: 0.0,
            quantization: Quantization::Rate {
                step: q,
                sample_rate: fs,
            },
        };
        let closed = noise.amplitude_sigma(freq, dwell, 1.0);
        assert!((closed / want - 1.0).abs() < 1e-12);
    }

    #[test]
    fn angle_quantization_is_differentiated() {
        // A pulse output: the angle θ = ∫ A sin(νt + φ) dt = −(A/ν) cos(νt + φ),
        // dithered by σ = q/2 (as above), is quantized to q rad and correlated,
        // and the rate amplitude is jν Â_θ.
        let (fs, freq, dwell, m) = (1000.0_f64, 7.0_f64, 2.0_f64, QUANTIZED_TRIALS);
        let (a, q) = (50.0 * DEG, 1e-4_f64);
        let s = q / 2.0;
        let white_angle_g = 2.0 * s * s / fs;
        let nu = TAU * freq;
        let mut rng = Rng::new(0x0bad_c0de_1234_5678);
        let phases: Vec<f64> = (0..m).map(|_| TAU * rng.uniform()).collect();
        let (re_t, im_t) = correlate(
            fs,
            freq,
            dwell,
            m,
            |trial, t, y| {
                let phi = phases[trial];
                y.extend(t.iter().map(|&t| {
                    let theta = -(a / nu) * (nu * t + phi).cos() + s * rng.normal();
                    (theta / q).round() * q
                }))
            },
            // −(A/ν) cos(νt + φ) correlates to −(A/ν) e^{jφ}.
            |trial| {
                let phi = phases[trial];
                (-(a / nu) * phi.cos(), -(a / nu) * phi.sin())
            },
        );
        // jν(x + jy) = −νy + jνx: the rate's parts are ν times the angle's.
        let re: Vec<f64> = im_t.iter().map(|y| -nu * y).collect();
        let im: Vec<f64> = re_t.iter().map(|x| nu * x).collect();
        let want = (nu * nu * (white_angle_g + q * q / (6.0 * fs)) / dwell).sqrt();
        let se = 5.0 / (2.0 * m as f64).sqrt();
        let (sr, si) = (std_dev(&re), std_dev(&im));
        assert!((sr / want - 1.0).abs() < se, "Re: {sr} vs {want}");
        assert!((si / want - 1.0).abs() < se, "Im: {si} vs {want}");
        let dither_only = (nu * nu * white_angle_g / dwell).sqrt();
        assert!(sr / dither_only - 1.0 > 2.0 * se && si / dither_only - 1.0 > 2.0 * se);
        let g = Quantization::Angle {
            step: q,
            sample_rate: fs,
        }
        .one_sided_psd(freq);
        let closed = nu * nu * q * q / (6.0 * fs);
        assert!((g / closed - 1.0).abs() < 1e-12);
    }

    #[test]
    fn flicker_closed_form_and_the_parts_add() {
        assert!((FLICKER_FLOOR_PER_B - (2.0 * LN_2 / PI).sqrt()).abs() < 1e-16);
        // σ_B = 0.01 deg/h at 5 Hz: B = σ_B/0.6643, G = B²/(5π).
        let sigma_b = 0.01 * DEG / 3600.0;
        let b = sigma_b / (2.0 * LN_2 / PI).sqrt();
        let want = b * b / (PI * 5.0);
        let got = flicker_psd(sigma_b, 5.0);
        assert!((got / want - 1.0).abs() < 1e-14, "{got} vs {want}");
        // Each part alone, then all three: the sum.
        let (density, q, fs) = (1e-5, 1e-4, 2000.0);
        let white = density * density;
        let quant = (TAU * 5.0).powi(2) * q * q / (6.0 * fs);
        let all = OutputNoise {
            density,
            bias_instability: sigma_b,
            quantization: Quantization::Angle {
                step: q,
                sample_rate: fs,
            },
        };
        let total = all.one_sided_psd(5.0);
        assert!((total / (white + want + quant) - 1.0).abs() < 1e-14);
        let only = |n: OutputNoise| n.one_sided_psd(5.0);
        let zero = OutputNoise::default();
        assert!(zero.is_zero() && only(zero) == 0.0);
        assert!(!all.is_zero());
        assert!((only(OutputNoise { density, ..zero }) / white - 1.0).abs() < 1e-15);
        let flicker_only = OutputNoise {
            bias_instability: sigma_b,
            ..zero
        };
        assert!((only(flicker_only) / want - 1.0).abs() < 1e-14);
        // A zero step adds nothing and counts as no quantization.
        let zero_step = OutputNoise {
            quantization: Quantization::Rate {
                step: 0.0,
                sample_rate: fs,
            },
            ..zero
        };
        assert!(zero_step.is_zero() && only(zero_step) == 0.0);
    }

    #[test]
    fn dwells_round_up_to_whole_periods() {
        assert_eq!(whole_periods(10.0, 1.0), 10.0);
        assert_eq!(whole_periods(10.2, 1.0), 11.0);
        assert_eq!(whole_periods(0.3, 1.0), 1.0);
        assert_eq!(whole_periods(1.0, 3.0), 1.0);
        assert_eq!(whole_periods(0.5, 3.0), 2.0 / 3.0);
        // dwell·f off a whole number by float rounding only: 0.1·30 = 3.0000000000000004.
        assert_eq!(whole_periods(0.1, 30.0), 0.1);
        assert_eq!(whole_periods(0.0, 2.0), 0.5);
        assert!(whole_periods(1.0, 0.0).is_nan());
        assert!(whole_periods(1.0, f64::NAN).is_nan());
        assert!(whole_periods(f64::NAN, 1.0).is_nan());
    }
}
