//! The CPU twin of `shaders/coefficients.wgsl`: a sample's random factors'
//! values (`Plan::values`, WGSL `sample_slots`), its gyro in a lot
//! (`Plan::gyro_of`), its coefficients a_t with κ and τ (`Plan::coefficients_for`,
//! WGSL `coefficients_for`), φ̂ of the axis-corrected reduction (`Plan::phi_hat`,
//! WGSL `phi_hat`) and the turn it gives (`reduction_turn`).

use super::lot::folded;
use crate::engine::plan::{Correction, Plan, Term, MAX_TERMS};
use crate::model::coefficients::error_coefficients;
use crate::model::factors::{Factor, Factors};
use crate::model::gyro::Gyro;
use crate::sampling::UnitDraw;

/// One sample as the backends evaluate it: its coefficients, and in a lot
/// plan its own gyro and whether that gyro's loop is stable.
#[derive(Debug, Clone)]
pub struct Sample {
    pub coefficients: SampleCoefficients,
    /// None: the plan's nominal gyro.
    pub gyro: Option<Gyro>,
    /// An unstable sample is not a measurement: it fails every spec and is
    /// counted apart (docs/model.md §10).
    pub stable: bool,
    /// The design index whose measurement noise the sample carries (None:
    /// noiseless, as `sample_of` builds it from values alone).
    pub index: Option<u64>,
}

/// Per-sample quantities a backend needs: the coefficients, and κ, τ for the
/// per-sample delay mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleCoefficients {
    pub a: [f64; MAX_TERMS],
    pub kappa: f64,
    pub tau: f64,
    /// φ̂ of the axis-corrected reduction (0 for the direct one).
    pub phi_hat: f64,
}

/// Factor i's value from its draw, or from its correlated score: directly
/// where its inverse CDF is a function of the score (normal, lognormal), else
/// through Φ (`GaussianCopula::correlate`'s draw). The GPU takes Φ for every
/// distribution (`designs.wgsl: correlate`); the two agree within the stage's
/// f32 tolerance.
fn correlated_value(
    c: &crate::sampling::copula::GaussianCopula,
    d: &crate::sampling::distributions::Distribution,
    draw: &UnitDraw,
    score: f64,
    i: usize,
) -> f64 {
    if !c.is_correlated(i) {
        return d.quantile(draw);
    }
    d.at_normal_score(score)
        .unwrap_or_else(|| d.quantile(&crate::sampling::copula::from_normal_score(score)))
}

impl Plan {
    /// A sample's gyro from its random factors' values (lot plans).
    pub fn gyro_of(&self, values: &[f64]) -> Gyro {
        let mut g = self.gyro.clone();
        for (r, &v) in self.random.iter().zip(values) {
            if let Some(p) = r.factor.lot() {
                p.apply(&mut g, v);
            }
        }
        g
    }

    /// The model's factors from the random factors' values, for `gyro`: drift
    /// sensitivities given as Δz, q, η follow its m and H (docs/model.md §10).
    pub fn factors_of(&self, values: &[f64], gyro: &Gyro) -> Factors {
        let mut f = self.constants;
        if self.per_sample_gyro {
            for &(factor, dim, v) in &self.named {
                if dim.is_none() && matches!(factor, Factor::Dz | Factor::Q | Factor::Eta) {
                    factor.apply(&mut f, v, gyro);
                }
            }
        }
        for (r, &v) in self.random.iter().zip(values) {
            r.factor.apply(&mut f, v, gyro);
        }
        f
    }

    /// A sample from its random factors' values.
    pub fn sample_of(&self, values: &[f64]) -> Sample {
        self.sample_at(values, None)
    }

    /// As `sample_of`, with the calibration noise of sample `index` in φ̂.
    pub fn sample_at(&self, values: &[f64], index: Option<u64>) -> Sample {
        let noise = index.map_or(CalibrationNoise::None, CalibrationNoise::Drawn);
        Sample {
            index,
            ..self.sample_with(values, noise)
        }
    }

    /// As `sample_of`, with φ̂'s calibration noise given as values (the GUM's
    /// budget varies them as inputs): at calibration frequency c, the y and x
    /// outputs' real parts move by `calibration[c]`, in units of W.
    pub fn sample_with_calibration_noise(
        &self,
        values: &[f64],
        calibration: &[(f64, f64)],
    ) -> Sample {
        self.sample_with(values, CalibrationNoise::Given(calibration))
    }

    fn sample_with(&self, values: &[f64], noise: CalibrationNoise) -> Sample {
        if !self.per_sample_gyro {
            return Sample {
                coefficients: self.coefficients_with(
                    &self.factors_of(values, &self.gyro),
                    None,
                    noise,
                ),
                gyro: None,
                stable: true,
                index: None,
            };
        }
        let gyro = self.gyro_of(values);
        let factors = self.factors_of(values, &gyro);
        Sample {
            coefficients: self.coefficients_with(&factors, Some(&gyro), noise),
            stable: crate::model::stability::is_stable(&gyro),
            gyro: Some(gyro),
            index: None,
        }
    }

    /// Sample `index` of the plan's design.
    pub fn sample(&self, index: u64) -> Sample {
        if self.per_sample_gyro {
            return self.sample_at(&self.values(index), Some(index));
        }
        Sample {
            coefficients: self.coefficients_for(&self.factors(index), None, Some(index)),
            gyro: None,
            stable: true,
            index: Some(index),
        }
    }

    /// The random factors' values for a sample, each in its own SI unit.
    pub fn values(&self, index: u64) -> Vec<f64> {
        let draws: Vec<UnitDraw> = self
            .random
            .iter()
            .map(|r| self.design.draw(index, r.dim))
            .collect();
        self.values_of_draws(draws)
    }

    /// The values of one sample's unit draws (one per random factor, in
    /// order), through the copula where factors are correlated.
    pub fn values_of_draws(&self, draws: Vec<UnitDraw>) -> Vec<f64> {
        let Some(c) = &self.copula else {
            return self
                .random
                .iter()
                .zip(&draws)
                .map(|(r, u)| r.distribution.quantile(u))
                .collect();
        };
        let scores = c.correlated_scores(&draws);
        (0..self.random.len())
            .map(|i| correlated_value(c, &self.random[i].distribution, &draws[i], scores[i], i))
            .collect()
    }

    /// The model's factors for a sample (for its own gyro in a lot).
    pub fn factors(&self, index: u64) -> Factors {
        if self.per_sample_gyro {
            let v = self.values(index);
            return self.factors_of(&v, &self.gyro_of(&v));
        }
        if let Some(c) = &self.copula {
            // One sample's draws on the stack: this is the hot path of a
            // correlated study without a lot.
            let k = self.random.len();
            let mut draws = [UnitDraw::from_bits(0); crate::limits::MAX_RANDOM_FACTORS];
            for (d, r) in draws.iter_mut().zip(&self.random) {
                *d = self.design.draw(index, r.dim);
            }
            let scores = c.correlated_scores(&draws[..k]);
            let mut f = self.constants;
            for (i, r) in self.random.iter().enumerate() {
                let v = correlated_value(c, &r.distribution, &draws[i], scores[i], i);
                r.factor.apply(&mut f, v, &self.gyro);
            }
            return f;
        }
        // Without a lot, no vector of values per sample (the main shape's hot path).
        let mut f = self.constants;
        for r in &self.random {
            let v = r.distribution.quantile(&self.design.draw(index, r.dim));
            r.factor.apply(&mut f, v, &self.gyro);
        }
        f
    }

    pub fn coefficients(&self, factors: &Factors) -> SampleCoefficients {
        self.coefficients_for(factors, None, None)
    }

    /// The coefficients, with φ̂ calibrated on `gyro`'s outputs (None: the
    /// nominal gyro's) with the noise of sample `index` at the calibration
    /// frequencies (None: noiseless).
    pub fn coefficients_for(
        &self,
        factors: &Factors,
        gyro: Option<&Gyro>,
        index: Option<u64>,
    ) -> SampleCoefficients {
        let noise = index.map_or(CalibrationNoise::None, CalibrationNoise::Drawn);
        self.coefficients_with(factors, gyro, noise)
    }

    fn coefficients_with(
        &self,
        factors: &Factors,
        gyro: Option<&Gyro>,
        noise: CalibrationNoise,
    ) -> SampleCoefficients {
        let beta = error_coefficients(&self.bench, factors);
        let kappa = factors.reference_gain_error;
        let r = if self.per_sample_delay {
            1.0
        } else {
            1.0 / (1.0 + kappa)
        };
        let mut a = [0.0; MAX_TERMS];
        for (slot, t) in a.iter_mut().zip(&self.terms) {
            *slot = match *t {
                Term::Constant => r,
                Term::Beta(k) => r * beta[k - 1],
                Term::Kappa => r * kappa,
            };
        }
        let mut c = SampleCoefficients {
            a,
            kappa,
            tau: factors.reference_delay,
            phi_hat: 0.0,
        };
        if let Some(corr) = &self.correction {
            c.phi_hat = self.phi_hat(corr, &c, gyro, noise);
        }
        c
    }

    /// φ̂ = atan2(−Σ Re ŷ, Σ Re x̂) over the calibration frequencies (docs/model.md §9).
    pub(crate) fn phi_hat(
        &self,
        corr: &Correction,
        c: &SampleCoefficients,
        gyro: Option<&Gyro>,
        noise: CalibrationNoise,
    ) -> f64 {
        let (mut y, mut x) = (0.0, 0.0);
        let k = self.terms.len();
        for (ci, (&f, (yc, xc))) in corr
            .calibration_hz
            .iter()
            .zip(&corr.calibration)
            .enumerate()
        {
            // The calibration's noise: only the real parts enter φ̂.
            match (&self.noise, noise) {
                (Some(n), CalibrationNoise::Drawn(i)) => {
                    let z = crate::sampling::noise::standard_normals(
                        n.key,
                        i,
                        ci as u32,
                        crate::sampling::philox::stream::CALIBRATION_NOISE,
                    );
                    let (sy, sx) = n.calibration[ci];
                    y += sy * z[0];
                    x += sx * z[2];
                }
                (_, CalibrationNoise::Given(values)) => {
                    let (ny, nx) = values[ci];
                    y += ny;
                    x += nx;
                }
                _ => {}
            }
            match gyro {
                None => {
                    y += (yc.w + self.output_error(c, &yc.basis, yc.w, f)).re;
                    x += (xc.w + self.output_error(c, &xc.basis, xc.w, f)).re;
                }
                Some(g) => {
                    let fb = folded(g, &self.bench, &self.terms, self.folded_delay, f, true);
                    y += (fb.w_y0 + self.output_error(c, &fb.y[..k], fb.w_y0, f)).re;
                    x += (fb.w_xx + self.output_error(c, &fb.x[..k], fb.w_xx, f)).re;
                }
            }
        }
        (-y).atan2(x)
    }
}

/// The noise of φ̂'s calibration outputs.
#[derive(Debug, Clone, Copy)]
pub(crate) enum CalibrationNoise<'a> {
    None,
    /// Sample `index`'s draws.
    Drawn(u64),
    /// Given offsets of (Re ŷ, Re x̂) per calibration frequency, units of W.
    Given(&'a [(f64, f64)]),
}

/// cos φ̂, sin φ̂ and 2 sin²(φ̂/2) (WGSL `reduction_turn`): what turns a
/// sample's outputs in e^c = e cos φ̂ − 2 sin²(φ̂/2) W_y0 + x̂ sin φ̂.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    pub cos: f64,
    pub sin: f64,
    pub vers: f64,
}

pub fn reduction_turn(phi_hat: f64) -> Turn {
    let (sin, cos) = phi_hat.sin_cos();
    let h = (0.5 * phi_hat).sin();
    Turn {
        cos,
        sin,
        vers: 2.0 * h * h,
    }
}
