//! The CPU twin of `shaders/evaluate.wgsl`'s `evaluate` entry point: one
//! spec at one frequency over a block of samples (`evaluate`), its
//! error (`error`: `sample_error`, scalar and in lanes), its metric
//! (`metric`: `metric_value`), the lane kernel that streams a block through
//! them (`kernel`) and a lot's per-sample variant (`lot`). Sums are formed per
//! tile in a fixed lane order, so any thread count, block size or SIMD level
//! gives the same bits.

pub(crate) mod error;
pub(crate) mod kernel;
pub(crate) mod lot;
pub(crate) mod metric;

pub use error::OutputNoise;
pub(crate) use lot::lot_bands;

use super::super::cpu::SimdLevel;
use super::super::plan::{Plan, MAX_TERMS};
use super::coefficients::{reduction_turn, SampleCoefficients};
use super::lot::FrequencyBasis;
use crate::model::gyro::Gyro;
use crate::model::metrics::Metric;
use crate::model::C64;
use crate::stats::accumulator::MetricAccumulator;
use crate::stats::histogram::BINS;
use error::Bases;
pub(crate) use kernel::ErrorSink;
use kernel::{run, stream};
use lot::lot_kernel;
use metric::{ComplexMetric, MagnitudeMetric, PhaseMetric};

/// Lanes of the inner loop; sums go to lane (index within tile) mod LANES.
pub(crate) const LANES: usize = 8;

/// Per-block inputs of the frequency passes, structure of arrays.
pub(crate) struct Block<'a> {
    pub(crate) len: usize,
    /// The index of the block's first sample (the noise's counters).
    pub(crate) start: u64,
    /// Lot plans: each sample's gyro and whether its loop is stable (else empty).
    pub(crate) gyros: &'a [crate::model::gyro::Gyro],
    pub(crate) stable: &'a [bool],
    /// coefficients[t * len + i]
    pub(crate) coefficients: &'a [f64],
    pub(crate) kappa: &'a [f64],
    pub(crate) tau: &'a [f64],
    /// cos φ̂, sin φ̂ and 2 sin²(φ̂/2) per sample (axis-corrected plans only).
    pub(crate) cos_phi: &'a [f64],
    pub(crate) sin_phi: &'a [f64],
    pub(crate) vers_phi: &'a [f64],
}

/// A block's columns, owned: the coefficients of its samples by term, and the
/// reference and turn columns where the plan reads them per sample.
pub(crate) struct Columns {
    len: usize,
    start: u64,
    coefficients: Vec<f64>,
    kappa: Vec<f64>,
    tau: Vec<f64>,
    cos_phi: Vec<f64>,
    sin_phi: Vec<f64>,
    vers_phi: Vec<f64>,
}

impl Columns {
    /// The columns of `rows`, samples `start`, `start` + 1, … of the plan.
    pub(crate) fn of(plan: &Plan, start: u64, rows: &[SampleCoefficients]) -> Columns {
        let (len, k) = (rows.len(), plan.terms.len());
        let mut coefficients = vec![0.0; k * len];
        for (i, row) in rows.iter().enumerate() {
            for t in 0..k {
                coefficients[t * len + i] = row.a[t];
            }
        }
        let (kappa, tau) = if plan.per_sample_delay {
            rows.iter().map(|r| (r.kappa, r.tau)).unzip()
        } else {
            (Vec::new(), Vec::new())
        };
        let (mut cos_phi, mut sin_phi, mut vers_phi) = (Vec::new(), Vec::new(), Vec::new());
        if plan.correction.is_some() {
            for r in rows {
                let turn = reduction_turn(r.phi_hat);
                cos_phi.push(turn.cos);
                sin_phi.push(turn.sin);
                vers_phi.push(turn.vers);
            }
        }
        Columns {
            len,
            start,
            coefficients,
            kappa,
            tau,
            cos_phi,
            sin_phi,
            vers_phi,
        }
    }

    /// The block the kernels read; `gyros` and `stable`: a lot's (else empty).
    pub(crate) fn block<'a>(&'a self, gyros: &'a [Gyro], stable: &'a [bool]) -> Block<'a> {
        Block {
            len: self.len,
            start: self.start,
            gyros,
            stable,
            coefficients: &self.coefficients,
            kappa: &self.kappa,
            tau: &self.tau,
            cos_phi: &self.cos_phi,
            sin_phi: &self.sin_phi,
            vers_phi: &self.vers_phi,
        }
    }
}

/// What the kernel needs of one frequency.
#[derive(Clone, Copy)]
pub(crate) struct Frequency {
    pub(crate) w: C64,
    pub(crate) w_abs: f64,
    /// 1/|W_y0|² for the relative metrics; the spec's scale² otherwise.
    pub(crate) inv_w_square: f64,
    pub(crate) nu: f64,
    pub(crate) threshold_square: f64,
    /// W_xx: the x output's reference term (axis-corrected plans).
    pub(crate) w_x: C64,
    /// The W_y0 and W_xx of e^c = e cos φ̂ − vers φ̂ W_y0 + (W_xx + e_x) sin φ̂;
    /// zero for a drift spec, whose drift part turns without them.
    pub(crate) w_turn_y: C64,
    pub(crate) w_turn_x: C64,
    /// The outputs' noise here (None: noiseless, or a drift spec).
    pub(crate) noise: Option<FrequencyNoise>,
}

/// What the kernels need of the noise at one frequency.
#[derive(Clone, Copy)]
pub(crate) struct FrequencyNoise {
    pub(crate) key: [u32; 2],
    /// The frequency's counter word (its index) and stream.
    pub(crate) slot: u32,
    pub(crate) stream: u32,
    pub(crate) sigma_y: f64,
    pub(crate) sigma_x: f64,
}

impl FrequencyNoise {
    /// The standard normals of sample `index` here: (y re, y im, x re, x im).
    #[inline(always)]
    pub(crate) fn draw(&self, index: u64) -> [f64; 4] {
        crate::sampling::noise::standard_normals(self.key, index, self.slot, self.stream)
    }

    /// `draw` at LANES samples from `start`, bit for bit.
    #[inline(always)]
    pub(crate) fn draw_lanes(&self, start: u64) -> [[f64; LANES]; 4] {
        crate::sampling::noise::standard_normal_lanes::<LANES>(
            self.key,
            start,
            self.slot,
            self.stream,
        )
    }

    /// The y output's error with its noise.
    #[inline(always)]
    pub(crate) fn add_y(&self, (re, im): (f64, f64), z: &[f64; 4]) -> (f64, f64) {
        (re + self.sigma_y * z[0], im + self.sigma_y * z[1])
    }

    /// The x output's error with its noise.
    #[inline(always)]
    pub(crate) fn add_x(&self, (re, im): (f64, f64), z: &[f64; 4]) -> (f64, f64) {
        (re + self.sigma_x * z[2], im + self.sigma_x * z[3])
    }
}

impl Plan {
    /// The noise at grid frequency `fi` (None: noiseless).
    pub(crate) fn frequency_noise(&self, fi: usize) -> Option<FrequencyNoise> {
        let n = self.noise.as_ref()?;
        Some(FrequencyNoise {
            key: n.key,
            slot: fi as u32,
            stream: crate::sampling::philox::stream::NOISE,
            sigma_y: n.y[fi],
            sigma_x: n.x.get(fi).copied().unwrap_or(0.0),
        })
    }
}

/// What the kernel needs of frequency `fi` for spec `s`, for a gyro whose
/// responses there are `w_y0` and `w_xx` (the nominal one's or a lot sample's).
pub(crate) fn frequency(
    plan: &Plan,
    s: usize,
    fi: usize,
    w_y0: C64,
    w_xx: C64,
    inv_w_square: f64,
) -> Frequency {
    let spec = &plan.specs[s];
    let drift = spec.metric == Metric::Drift;
    let zero = C64::new(0.0, 0.0);
    let w_x = if plan.correction.is_some() {
        w_xx
    } else {
        zero
    };
    Frequency {
        w: w_y0,
        // Only the magnitude metric reads |W_y0| (a square root per evaluation in a lot).
        w_abs: if spec.metric == Metric::Magnitude {
            w_y0.norm()
        } else {
            0.0
        },
        inv_w_square,
        nu: std::f64::consts::TAU * plan.freqs[fi],
        threshold_square: spec.threshold_square(),
        w_x,
        w_turn_y: if drift { zero } else { w_y0 },
        w_turn_x: if drift { zero } else { w_x },
        // The drift is the installation's, not a measured quantity: no noise.
        noise: if drift {
            None
        } else {
            plan.frequency_noise(fi)
        },
    }
}

/// One spec at one frequency over the block; `bases`: a lot's per-sample
/// bases at this frequency (empty: the plan's tables).
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate(
    plan: &Plan,
    s: usize,
    fi: usize,
    block: &Block,
    bases: &[FrequencyBasis],
    acc: &mut MetricAccumulator,
    band: &mut [f64],
    simd: SimdLevel,
) {
    let k = plan.terms.len();
    let spec = &plan.specs[s];
    let drift = spec.metric == Metric::Drift;
    let zero = C64::new(0.0, 0.0);
    let y = &plan.spec_basis(s)[fi * k..(fi + 1) * k];
    let (x, w_xx) = match &plan.correction {
        None => (&[][..], zero),
        Some(c) => {
            let xb = if drift { &c.x_drift_basis } else { &c.x_basis };
            (&xb[fi * k..(fi + 1) * k], c.w_xx[fi])
        }
    };
    let basis = Bases { y, x };
    let f = frequency(plan, s, fi, plan.w_y0[fi], w_xx, plan.scale_square(s, fi));
    let corrected = plan.correction.is_some();
    let band = if spec.in_band[fi] { Some(band) } else { None };
    // The drift terms are read before the reference ratio (docs/model.md §6).
    let delay = plan.per_sample_delay && spec.metric != Metric::Drift;
    let lot = plan.per_sample_gyro;
    counted(acc, |acc, counts| {
        macro_rules! dispatch_k {
            ($m:ty, $d:expr) => {
                match (corrected, lot) {
                    (false, false) => dispatch_k!($m, $d, false, run, (simd, &basis, &f, block, acc, counts, band)),
                    (true, false) => dispatch_k!($m, $d, true, run, (simd, &basis, &f, block, acc, counts, band)),
                    (false, true) => dispatch_k!($m, $d, false, lot_kernel, (plan, s, fi, block, bases, acc, counts, band)),
                    (true, true) => dispatch_k!($m, $d, true, lot_kernel, (plan, s, fi, block, bases, acc, counts, band)),
                }
            };
            ($m:ty, $d:expr, $c:expr, $run:ident, ($($arg:expr),*)) => {
                match k {
                    1 => $run::<1, $m, $d, $c>($($arg),*),
                    2 => $run::<2, $m, $d, $c>($($arg),*),
                    3 => $run::<3, $m, $d, $c>($($arg),*),
                    4 => $run::<4, $m, $d, $c>($($arg),*),
                    5 => $run::<5, $m, $d, $c>($($arg),*),
                    6 => $run::<6, $m, $d, $c>($($arg),*),
                    7 => $run::<7, $m, $d, $c>($($arg),*),
                    8 => $run::<8, $m, $d, $c>($($arg),*),
                    9 => $run::<9, $m, $d, $c>($($arg),*),
                    _ => $run::<MAX_TERMS, $m, $d, $c>($($arg),*),
                }
            };
        }
        match (spec.metric, delay) {
            // |e|² times a scale: 1/|W_y0|², 1, or the drift's (Ω0 in °/h)².
            (Metric::Complex | Metric::Absolute | Metric::Drift, false) => {
                dispatch_k!(ComplexMetric, false)
            }
            (Metric::Complex | Metric::Absolute | Metric::Drift, true) => {
                dispatch_k!(ComplexMetric, true)
            }
            (Metric::Magnitude, false) => dispatch_k!(MagnitudeMetric, false),
            (Metric::Magnitude, true) => dispatch_k!(MagnitudeMetric, true),
            (Metric::Phase, false) => dispatch_k!(PhaseMetric, false),
            (Metric::Phase, true) => dispatch_k!(PhaseMetric, true),
        }
    })
}

/// e of the study's estimate (the y output under the reduction) at frequency
/// `fi` for every sample of a block of the plan's gyro, through `sink`: the
/// lane kernel's arithmetic (`errors`), the bits of `Plan::sample_error`.
pub(crate) fn stream_errors<S: ErrorSink>(
    plan: &Plan,
    fi: usize,
    block: &Block,
    simd: SimdLevel,
    sink: &mut S,
) {
    assert!(
        !plan.per_sample_gyro,
        "a lot's samples have their own bases (Plan::basis_at)"
    );
    let k = plan.terms.len();
    let zero = C64::new(0.0, 0.0);
    let (x, w_x) = match &plan.correction {
        None => (&[][..], zero),
        Some(c) => (plan.at(&c.x_basis, fi), c.w_xx[fi]),
    };
    let basis = Bases {
        y: plan.at(&plan.basis, fi),
        x,
    };
    let w = plan.w_y0[fi];
    let f = Frequency {
        w,
        w_abs: 0.0,
        inv_w_square: 0.0,
        nu: std::f64::consts::TAU * plan.freqs[fi],
        threshold_square: 0.0,
        w_x,
        w_turn_y: w,
        w_turn_x: w_x,
        noise: plan.frequency_noise(fi),
    };
    macro_rules! dispatch_k {
        ($d:expr, $c:expr) => {
            match k {
                1 => stream::<1, $d, $c, S>(simd, &basis, &f, block, sink),
                2 => stream::<2, $d, $c, S>(simd, &basis, &f, block, sink),
                3 => stream::<3, $d, $c, S>(simd, &basis, &f, block, sink),
                4 => stream::<4, $d, $c, S>(simd, &basis, &f, block, sink),
                5 => stream::<5, $d, $c, S>(simd, &basis, &f, block, sink),
                6 => stream::<6, $d, $c, S>(simd, &basis, &f, block, sink),
                7 => stream::<7, $d, $c, S>(simd, &basis, &f, block, sink),
                8 => stream::<8, $d, $c, S>(simd, &basis, &f, block, sink),
                9 => stream::<9, $d, $c, S>(simd, &basis, &f, block, sink),
                _ => stream::<MAX_TERMS, $d, $c, S>(simd, &basis, &f, block, sink),
            }
        };
    }
    match (plan.per_sample_delay, plan.correction.is_some()) {
        (false, false) => dispatch_k!(false, false),
        (true, false) => dispatch_k!(true, false),
        (false, true) => dispatch_k!(false, true),
        (true, true) => dispatch_k!(true, true),
    }
}

thread_local! {
    /// Where an uncounted accumulator's increments go (nobody reads them).
    static UNREAD_COUNTS: std::cell::RefCell<Box<[u64; BINS]>> = std::cell::RefCell::new(
        vec![0; BINS].into_boxed_slice().try_into().expect("a slice of BINS counts"),
    );
}

/// Run `pass` with `acc` and the counts it adds to: the accumulator's own, or
/// for an uncounted one (`Accumulators::uncounted`) this thread's unread set.
pub(crate) fn counted<R>(
    acc: &mut MetricAccumulator,
    pass: impl FnOnce(&mut MetricAccumulator, &mut [u64; BINS]) -> R,
) -> R {
    let mut own = std::mem::take(&mut acc.counts);
    let r = if own.is_empty() {
        UNREAD_COUNTS.with_borrow_mut(|counts| pass(acc, counts))
    } else {
        let counts = <&mut [u64; BINS]>::try_from(own.as_mut_slice())
            .expect("an accumulator holds BINS counts or none");
        pass(acc, counts)
    };
    acc.counts = own;
    r
}

/// LANES consecutive values of a column from `i` (the caller keeps i + LANES ≤ len).
#[inline(always)]
pub(crate) fn lanes(column: &[f64], i: usize) -> [f64; LANES] {
    <[f64; LANES]>::try_from(&column[i..i + LANES]).expect("a slice of LANES values")
}
