//! A spec's metric from e (`shaders/evaluate.wgsl`'s `metric_value`): in
//! lanes for the kernels (`MetricKind`), and per sample for the plan's
//! reference path (`Plan::spec_value*`, through `model::metrics`).

use super::{Frequency, LANES};
use crate::engine::plan::{Plan, MAX_TERMS};
use crate::engine::stages::coefficients::{Sample, SampleCoefficients};
use crate::engine::stages::lot::FrequencyBasis;
use crate::model::metrics::Metric;
use crate::model::C64;

/// How a metric value and its square follow from e, lane by lane.
pub(crate) trait MetricKind {
    fn eval(re: &[f64; LANES], im: &[f64; LANES], f: &Frequency) -> ([f64; LANES], [f64; LANES]);
}

pub(crate) struct ComplexMetric;

pub(crate) struct MagnitudeMetric;

pub(crate) struct PhaseMetric;

impl MetricKind for ComplexMetric {
    #[inline(always)]
    fn eval(re: &[f64; LANES], im: &[f64; LANES], f: &Frequency) -> ([f64; LANES], [f64; LANES]) {
        let m2: [f64; LANES] =
            std::array::from_fn(|l| (re[l] * re[l] + im[l] * im[l]) * f.inv_w_square);
        (m2.map(f64::sqrt), m2)
    }
}

impl MetricKind for MagnitudeMetric {
    #[inline(always)]
    fn eval(re: &[f64; LANES], im: &[f64; LANES], f: &Frequency) -> ([f64; LANES], [f64; LANES]) {
        let (wr, wi) = (f.w.re, f.w.im);
        let v: [f64; LANES] = std::array::from_fn(|l| {
            let (r, i) = (re[l], im[l]);
            let sum = ((wr + r) * (wr + r) + (wi + i) * (wi + i)).sqrt();
            (2.0 * (r * wr + i * wi) + r * r + i * i) / (f.w_abs * (sum + f.w_abs))
        });
        (v, v.map(|x| x * x))
    }
}

impl MetricKind for PhaseMetric {
    #[inline(always)]
    fn eval(re: &[f64; LANES], im: &[f64; LANES], f: &Frequency) -> ([f64; LANES], [f64; LANES]) {
        // z = e/W = e W̄ / |W|².
        let v: [f64; LANES] = std::array::from_fn(|l| {
            let zr = (re[l] * f.w.re + im[l] * f.w.im) * f.inv_w_square;
            let zi = (im[l] * f.w.re - re[l] * f.w.im) * f.inv_w_square;
            zi.atan2(1.0 + zr).to_degrees()
        });
        (v, v.map(|x| x * x))
    }
}

impl Plan {
    /// The basis spec `s` sums: the drift terms alone for a drift spec.
    pub fn spec_basis(&self, s: usize) -> &[C64] {
        match self.specs[s].metric {
            Metric::Drift => &self.drift_basis,
            _ => &self.basis,
        }
    }

    /// What multiplies |e|² into the metric's m² (complex, absolute, drift),
    /// for a gyro whose W_y0 at this frequency is `w_y0`.
    pub fn scale_square_for(&self, s: usize, w_y0: C64) -> f64 {
        match self.specs[s].metric {
            Metric::Absolute => 1.0,
            Metric::Drift => self.drift_scale * self.drift_scale,
            _ => 1.0 / w_y0.norm_sqr(),
        }
    }

    /// `scale_square_for` the nominal gyro, from the tables.
    pub fn scale_square(&self, s: usize, freq_index: usize) -> f64 {
        match self.specs[s].metric {
            Metric::Absolute | Metric::Drift => self.scale_square_for(s, self.w_y0[freq_index]),
            _ => self.inv_w_y0_square[freq_index],
        }
    }

    /// The value of spec `s`'s metric for one sample at one frequency (the
    /// reference path of the kernels).
    pub fn spec_value(&self, c: &SampleCoefficients, freq_index: usize, s: usize) -> f64 {
        let fb = self.basis_at(None, freq_index);
        let e = match self.specs[s].metric {
            Metric::Drift => C64::new(0.0, 0.0),
            _ => self.sample_error(c, &fb, freq_index),
        };
        self.spec_value_in(e, c, &fb, s)
    }

    /// As `spec_value`, with the sample's error `e` at that frequency already
    /// computed (`Plan::error`; a drift spec reads its own terms instead), so
    /// that several specs share one evaluation.
    pub fn spec_value_of(
        &self,
        e: C64,
        c: &SampleCoefficients,
        freq_index: usize,
        s: usize,
    ) -> f64 {
        self.spec_value_in(e, c, &self.basis_at(None, freq_index), s)
    }

    /// As `spec_value_of`, with the bases of the sample's gyro; every metric is
    /// relative to that gyro's own W_y0 (docs/model.md §10).
    pub fn spec_value_in(
        &self,
        e: C64,
        c: &SampleCoefficients,
        fb: &FrequencyBasis,
        s: usize,
    ) -> f64 {
        match self.specs[s].metric {
            Metric::Drift => {
                let sum = |basis: &[C64; MAX_TERMS]| -> C64 {
                    let b = &self.drift_only(basis)[..self.terms.len()];
                    b.iter().zip(&c.a).map(|(b, a)| b * *a).sum()
                };
                // The drift of the corrected estimate turns with the outputs.
                let e = match &self.correction {
                    None => sum(&fb.y),
                    Some(_) => {
                        let (s, co) = c.phi_hat.sin_cos();
                        sum(&fb.y) * co + sum(&fb.x) * s
                    }
                };
                e.norm() * self.drift_scale
            }
            m => m.value(e, C64::new(0.0, 0.0), fb.w_y0, 0.0),
        }
    }

    /// The metric of spec `s` for a sample: its error from its own bases.
    pub fn sample_spec_value(&self, sample: &Sample, freq_index: usize, s: usize) -> f64 {
        let fb = self.basis_at(sample.gyro.as_ref(), freq_index);
        let c = &sample.coefficients;
        let e = match self.specs[s].metric {
            Metric::Drift => C64::new(0.0, 0.0),
            _ => self.measured_error(c, &fb, freq_index, sample.index),
        };
        self.spec_value_in(e, c, &fb, s)
    }

    /// Every spec's metric for a sample at one frequency, into `out`: as
    /// `sample_spec_value`, with the sample's bases and error computed once.
    pub fn sample_spec_values(&self, sample: &Sample, freq_index: usize, out: &mut [f64]) {
        let fb = self.basis_at(sample.gyro.as_ref(), freq_index);
        let c = &sample.coefficients;
        let e = self.measured_error(c, &fb, freq_index, sample.index);
        for (s, v) in out.iter_mut().enumerate() {
            let e = match self.specs[s].metric {
                Metric::Drift => C64::new(0.0, 0.0),
                _ => e,
            };
            *v = self.spec_value_in(e, c, &fb, s);
        }
    }
}
