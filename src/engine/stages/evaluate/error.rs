//! e, the error of the study's estimate, for one output at one frequency
//! (`shaders/evaluate.wgsl`'s `sample_error` and `with_reference`), in one
//! arithmetic: the lanes' (`errors`, eight samples at a time), the scalar
//! tail's (`error_at`) and the plan's reference path (`Plan::sample_error`, one
//! sample in complex numbers) all sum Σ a_t b_t in term order and apply the
//! reference ratio and the axis correction through the same two functions,
//! `with_reference` and `turned`, so they give the same bits.

use super::{lanes, Block, Frequency, LANES};
use crate::engine::plan::{Correction, Plan};
use crate::engine::stages::coefficients::{reduction_turn, SampleCoefficients};
use crate::engine::stages::lot::FrequencyBasis;
use crate::model::{angular_frequency, C64};

impl Plan {
    /// An output's error Σ a_t b_t for `basis` at frequency `freq_hz`, then the
    /// reference ratio where it is per sample (`w`: that output's true response).
    pub(crate) fn output_error(
        &self,
        c: &SampleCoefficients,
        basis: &[C64],
        w: C64,
        freq_hz: f64,
    ) -> C64 {
        let e0: C64 = basis.iter().zip(&c.a).map(|(b, a)| b * *a).sum();
        if !self.per_sample_delay {
            return e0;
        }
        let nu = angular_frequency(freq_hz);
        let (re, im) = with_reference(e0.re, e0.im, c.kappa, c.tau, nu, w);
        C64::new(re, im)
    }

    /// x̂ − W_xx, the nominal gyro's x output error (axis-corrected plans only).
    pub fn x_error(&self, corr: &Correction, c: &SampleCoefficients, freq_index: usize) -> C64 {
        let f = self.freqs[freq_index];
        self.output_error(
            c,
            self.at(&corr.x_basis, freq_index),
            corr.w_xx[freq_index],
            f,
        )
    }

    pub(crate) fn at<'a>(&self, basis: &'a [C64], freq_index: usize) -> &'a [C64] {
        let k = self.terms.len();
        &basis[freq_index * k..(freq_index + 1) * k]
    }

    /// The error of the study's estimate, one sample at one frequency, straight
    /// from the plan (reference path for tests; the kernels compute the same in
    /// batches): e, or with the axis-corrected reduction
    /// e^c = e cos φ̂ − 2 sin²(φ̂/2) W_y0 + x̂ sin φ̂.
    pub fn error(&self, c: &SampleCoefficients, freq_index: usize) -> C64 {
        self.sample_error(c, &self.basis_at(None, freq_index), freq_index)
    }

    /// As `error`, with the bases of the sample's gyro (`basis_at`).
    pub fn sample_error(
        &self,
        c: &SampleCoefficients,
        fb: &FrequencyBasis,
        freq_index: usize,
    ) -> C64 {
        self.measured_error(c, fb, freq_index, None)
    }

    /// As `sample_error`, with the measurement noise of sample `index` where
    /// the plan has noise (None: the installation's error alone).
    pub fn measured_error(
        &self,
        c: &SampleCoefficients,
        fb: &FrequencyBasis,
        freq_index: usize,
        index: Option<u64>,
    ) -> C64 {
        let noise = index.and_then(|i| {
            self.frequency_noise(freq_index).map(|n| {
                let z = n.draw(i);
                OutputNoise {
                    y: C64::new(n.sigma_y * z[0], n.sigma_y * z[1]),
                    x: C64::new(n.sigma_x * z[2], n.sigma_x * z[3]),
                }
            })
        });
        self.error_with_noise(c, fb, freq_index, noise)
    }

    /// As `sample_error`, with the outputs' noise at this frequency given (the
    /// GUM's budget varies it as an input).
    pub fn error_with_noise(
        &self,
        c: &SampleCoefficients,
        fb: &FrequencyBasis,
        freq_index: usize,
        noise: Option<OutputNoise>,
    ) -> C64 {
        let f = self.freqs[freq_index];
        let k = self.terms.len();
        // e + n adds the parts as `FrequencyNoise::add_y` does (the lanes' bits).
        let mut e = self.output_error(c, &fb.y[..k], fb.w_y0, f);
        if let Some(n) = &noise {
            e = C64::new(e.re + n.y.re, e.im + n.y.im);
        }
        match &self.correction {
            None => e,
            Some(_) => {
                let mut e_x = self.output_error(c, &fb.x[..k], fb.w_xx, f);
                if let Some(n) = &noise {
                    e_x = C64::new(e_x.re + n.x.re, e_x.im + n.x.im);
                }
                let t = reduction_turn(c.phi_hat);
                let (re, im) = turn(
                    (e.re, e.im),
                    (e_x.re, e_x.im),
                    (fb.w_y0, fb.w_xx),
                    (t.cos, t.sin, t.vers),
                );
                C64::new(re, im)
            }
        }
    }
}

/// The noise of both outputs' complex amplitudes at one frequency, in units
/// of W (the x output's is read by the axis-corrected reduction only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputNoise {
    pub y: C64,
    pub x: C64,
}

/// The bases of one frequency: the y output's, and the x output's for an
/// axis-corrected plan (else empty).
pub(crate) struct Bases<'a> {
    pub(crate) y: &'a [C64],
    pub(crate) x: &'a [C64],
}

/// The bases as arrays of real and imaginary parts, for the lanes.
pub(crate) struct Parts<const K: usize> {
    pub(crate) yr: [f64; K],
    pub(crate) yi: [f64; K],
    pub(crate) xr: [f64; K],
    pub(crate) xi: [f64; K],
}

impl<const K: usize> Parts<K> {
    pub(crate) fn of(b: &Bases, corrected: bool) -> Self {
        let x = |t: usize| {
            if corrected {
                b.x[t]
            } else {
                C64::new(0.0, 0.0)
            }
        };
        Parts {
            yr: std::array::from_fn(|t| b.y[t].re),
            yi: std::array::from_fn(|t| b.y[t].im),
            xr: std::array::from_fn(|t| x(t).re),
            xi: std::array::from_fn(|t| x(t).im),
        }
    }
}

/// Σ_t a_t b_t in term order at LANES samples from `i`.
#[inline(always)]
pub(crate) fn basis_sum<const K: usize>(
    cols: &[&[f64]; K],
    br: &[f64; K],
    bi: &[f64; K],
    i: usize,
) -> ([f64; LANES], [f64; LANES]) {
    let mut re = [0.0; LANES];
    let mut im = [0.0; LANES];
    for t in 0..K {
        let a = lanes(cols[t], i);
        for l in 0..LANES {
            re[l] += a[l] * br[t];
            im[l] += a[l] * bi[t];
        }
    }
    (re, im)
}

/// The error of the study's estimate at LANES samples from `i`: e = Σ a_t b_t,
/// the per-sample reference ratio if τ varies, and with the axis-corrected
/// reduction e^c = e cos φ̂ − vers φ̂ W_y0 + (W_xx + e_x) sin φ̂ (Plan::error).
#[inline(always)]
pub(crate) fn errors<const K: usize, const DELAY: bool, const CORR: bool>(
    cols: &[&[f64]; K],
    b: &Parts<K>,
    i: usize,
    f: &Frequency,
    block: &Block,
) -> ([f64; LANES], [f64; LANES]) {
    // The reference ratio at each lane, with the output's own true response w.
    let reference = |re: &mut [f64; LANES], im: &mut [f64; LANES], w: C64| {
        for l in 0..LANES {
            let (k, t) = (block.kappa[i + l], block.tau[i + l]);
            (re[l], im[l]) = with_reference(re[l], im[l], k, t, f.nu, w);
        }
    };
    let (mut re, mut im) = basis_sum(cols, &b.yr, &b.yi, i);
    if DELAY {
        reference(&mut re, &mut im, f.w);
    }
    // FrequencyNoise::add_y and add_x lane by lane: the scalar paths' bits.
    let noise = f.noise.map(|n| (n, n.draw_lanes(block.start + i as u64)));
    if let Some((n, z)) = &noise {
        for l in 0..LANES {
            (re[l], im[l]) = n.add_y((re[l], im[l]), &lane(z, l));
        }
    }
    if CORR {
        let (mut xr, mut xi) = basis_sum(cols, &b.xr, &b.xi, i);
        if DELAY {
            reference(&mut xr, &mut xi, f.w_x);
        }
        if let Some((n, z)) = &noise {
            for l in 0..LANES {
                (xr[l], xi[l]) = n.add_x((xr[l], xi[l]), &lane(z, l));
            }
        }
        for l in 0..LANES {
            (re[l], im[l]) = turned(re[l], im[l], xr[l], xi[l], i + l, f, block);
        }
    }
    (re, im)
}

/// Lane `l`'s four normals of `draw_lanes`, as `draw` gives one sample's.
#[inline(always)]
fn lane(z: &[[f64; LANES]; 4], l: usize) -> [f64; 4] {
    [z[0][l], z[1][l], z[2][l], z[3][l]]
}

/// e^c from e and e_x at sample `i` of the block.
#[inline(always)]
pub(crate) fn turned(
    re: f64,
    im: f64,
    xr: f64,
    xi: f64,
    i: usize,
    f: &Frequency,
    block: &Block,
) -> (f64, f64) {
    let t = (block.cos_phi[i], block.sin_phi[i], block.vers_phi[i]);
    turn((re, im), (xr, xi), (f.w_turn_y, f.w_turn_x), t)
}

/// e^c = e cos φ̂ − vers φ̂ W_y0 + (W_xx + e_x) sin φ̂ (docs/model.md §9), from
/// e, e_x, the (W_y0, W_xx) it turns (zero for a drift spec, whose drift part
/// turns alone) and (cos φ̂, sin φ̂, vers φ̂ = 2 sin²(φ̂/2)): the one form of
/// it, in model::reduction::corrected_error's order.
#[inline(always)]
pub(crate) fn turn(
    (re, im): (f64, f64),
    (xr, xi): (f64, f64),
    (w_y, w_x): (C64, C64),
    (c, s, v): (f64, f64, f64),
) -> (f64, f64) {
    (
        re * c - w_y.re * v + (w_x.re + xr) * s,
        im * c - w_y.im * v + (w_x.im + xi) * s,
    )
}

/// ((1 + E) e₀ + (E − κ) W) / (1 + κ) with E = e^{jντ} − 1 (docs/model.md §7).
#[inline(always)]
pub(crate) fn with_reference(
    re: f64,
    im: f64,
    kappa: f64,
    tau: f64,
    nu: f64,
    w: C64,
) -> (f64, f64) {
    let x = nu * tau;
    let h = (0.5 * x).sin();
    let (er, ei) = (-2.0 * h * h, x.sin());
    let nr = (1.0 + er) * re - ei * im + (er - kappa) * w.re - ei * w.im;
    let ni = (1.0 + er) * im + ei * re + (er - kappa) * w.im + ei * w.re;
    (nr / (1.0 + kappa), ni / (1.0 + kappa))
}

/// The same at one sample (the tail of a tile), in the same order.
#[inline(always)]
pub(crate) fn error_at<const K: usize, const DELAY: bool, const CORR: bool>(
    cols: &[&[f64]; K],
    b: &Parts<K>,
    i: usize,
    f: &Frequency,
    block: &Block,
) -> (f64, f64) {
    let sum = |br: &[f64; K], bi: &[f64; K]| {
        let (mut re, mut im) = (0.0, 0.0);
        for t in 0..K {
            let a = cols[t][i];
            re += a * br[t];
            im += a * bi[t];
        }
        (re, im)
    };
    let (mut re, mut im) = sum(&b.yr, &b.yi);
    if DELAY {
        (re, im) = with_reference(re, im, block.kappa[i], block.tau[i], f.nu, f.w);
    }
    let noise = f.noise.map(|n| (n, n.draw(block.start + i as u64)));
    if let Some((n, z)) = &noise {
        (re, im) = n.add_y((re, im), z);
    }
    if CORR {
        let (mut xr, mut xi) = sum(&b.xr, &b.xi);
        if DELAY {
            (xr, xi) = with_reference(xr, xi, block.kappa[i], block.tau[i], f.nu, f.w_x);
        }
        if let Some((n, z)) = &noise {
            (xr, xi) = n.add_x((xr, xi), z);
        }
        (re, im) = turned(re, im, xr, xi, i, f, block);
    }
    (re, im)
}

#[cfg(test)]
mod tests {
    use super::super::frequency;
    use super::*;
    use crate::study::{DesignName, Study};

    /// A random reference gain and delay (the per-sample reference ratio) with
    /// the axis-corrected reduction: every branch of e's arithmetic.
    const STUDY: &str = "[study]\nname = \"e\"\nkind = \"monte_carlo\"\n\
        [grid]\nhz = [0.7, 12, 41.15, 95]\n\
        [defects]\nphi = { tol = \"3 deg\", dist = \"normal\" }\nalpha1 = { tol = \"20 arcmin\", dist = \"uniform\" }\n\
        kappa = { tol = \"0.5 %\", dist = \"normal\" }\ntau = { tol = \"50 us\", dist = \"uniform\" }\n\
        [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n\
        [spec]\nmax_error = \"5 %\"\nband = [\"10 Hz\", \"95 Hz\"]\nprobability = 0.99\n";

    #[test]
    fn the_plans_error_is_the_lanes_error_bit_for_bit() {
        the_same_bits(STUDY);
    }

    #[test]
    fn with_noise_the_plans_error_is_the_lanes_error_bit_for_bit() {
        let noisy = format!(
            "{STUDY}[bench]\ndwell = \"3 s\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n"
        );
        the_same_bits(&noisy);
    }

    fn the_same_bits(text: &str) {
        let study = Study::parse(text, "test", "e").expect("the test study is valid");
        let plan = Plan::new(&study, 64, 11, DesignName::Mc).expect("a plan");
        assert!(plan.per_sample_delay && plan.correction.is_some());
        assert_eq!(plan.noise.is_some(), text.contains("[noise]"));
        const K: usize = 2;
        assert_eq!(plan.terms.len(), K, "{:?}", plan.terms);
        let len = 2 * LANES;
        let samples: Vec<_> = (0..len as u64)
            .map(|i| plan.sample(i).coefficients)
            .collect();
        // The columns as the CPU backend lays them out.
        let columns = super::super::Columns::of(&plan, 0, &samples);
        let block = columns.block(&[], &[]);
        let coefficients = block.coefficients;
        let cols: [&[f64]; K] = std::array::from_fn(|t| &coefficients[t * len..(t + 1) * len]);
        for fi in 0..plan.freqs.len() {
            let fb = plan.basis_at(None, fi);
            let parts = Parts::<K>::of(&Bases { y: &fb.y, x: &fb.x }, true);
            let f = frequency(&plan, 0, fi, fb.w_y0, fb.w_xx, plan.scale_square(0, fi));
            let (re, im) = errors::<K, true, true>(&cols, &parts, 0, &f, &block);
            for (i, c) in samples.iter().enumerate() {
                let e = plan.measured_error(c, &fb, fi, Some(i as u64));
                let (r1, i1) = error_at::<K, true, true>(&cols, &parts, i, &f, &block);
                assert_eq!(
                    (e.re.to_bits(), e.im.to_bits()),
                    (r1.to_bits(), i1.to_bits()),
                    "{i} at {fi}"
                );
                if i < LANES {
                    assert_eq!(
                        (re[i].to_bits(), im[i].to_bits()),
                        (r1.to_bits(), i1.to_bits())
                    );
                }
            }
        }
    }
}
