//! What the Monte Carlo method keeps of e at one frequency, without keeping
//! the values: sums about a pilot's mean (so that a bias large against the
//! spread loses no digits to cancellation), and fine linear histograms of the
//! magnitude and phase errors and of the Mahalanobis distance² under the
//! pilot's covariance, whose quantiles give the intervals and the region.

use super::budget::{magnitude_phase, Quantities, Response};
use crate::engine::stages::evaluate::ErrorSink;
use crate::model::C64;
use crate::stats::coverage::{LinearHistogram, Slotter};

/// What a pilot of the first samples says of one frequency: where e lies and
/// how it spreads (the histograms' ranges and the region's shape).
#[derive(Debug, Clone, PartialEq)]
pub struct Pilot {
    pub mean: C64,
    /// The covariance of (Re e, Im e): [var re, cov, var im].
    pub cov: [f64; 3],
    pub magnitude_mean: f64,
    pub phase_mean: f64,
    /// The histograms' ranges.
    pub magnitude: (f64, f64),
    pub phase: (f64, f64),
    pub distance: (f64, f64),
    /// The inverse of the region's shape matrix: [a, b, c] of a x² + 2b xy + c y².
    pub shape_inverse: [f64; 3],
}

/// The sample mean and covariance of complex values.
pub fn moments(values: &[C64]) -> (C64, [f64; 3]) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<C64>() / n;
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for v in values {
        let d = v - mean;
        xx += d.re * d.re;
        xy += d.re * d.im;
        yy += d.im * d.im;
    }
    let dof = (n - 1.0).max(1.0);
    (mean, [xx / dof, xy / dof, yy / dof])
}

/// The inverse of a 2×2 covariance, regularized where it is singular (e
/// moving along one line: the region is then a segment, its distance the
/// one along the line).
pub fn shape_inverse(cov: [f64; 3]) -> [f64; 3] {
    let trace = cov[0] + cov[2];
    if trace.is_nan() || trace <= 0.0 {
        return [0.0; 3];
    }
    let eps = 1e-12 * trace;
    let (a, b, c) = (cov[0] + eps, cov[1], cov[2] + eps);
    let det = a * c - b * b;
    [c / det, -b / det, a / det]
}

/// (z − μ)ᵀ S⁻¹ (z − μ).
pub fn distance_square(z: C64, mean: C64, inverse: &[f64; 3]) -> f64 {
    let (x, y) = (z.re - mean.re, z.im - mean.im);
    inverse[0] * x * x + 2.0 * inverse[1] * x * y + inverse[2] * y * y
}

impl Pilot {
    pub fn of(values: &[Quantities]) -> Pilot {
        let es: Vec<C64> = values.iter().map(|q| q.e).collect();
        let (mean, cov) = moments(&es);
        let inverse = shape_inverse(cov);
        let m: Vec<f64> = values.iter().map(|q| q.magnitude).collect();
        let p: Vec<f64> = values.iter().map(|q| q.phase_deg).collect();
        let d: Vec<f64> = es
            .iter()
            .map(|&e| distance_square(e, mean, &inverse))
            .collect();
        let largest = d.iter().fold(0.0f64, |a, &b| a.max(b));
        let n = values.len() as f64;
        Pilot {
            mean,
            cov,
            magnitude_mean: m.iter().sum::<f64>() / n,
            phase_mean: p.iter().sum::<f64>() / n,
            magnitude: range_around(&m),
            phase: range_around(&p),
            distance: (0.0, 2.0 * largest),
            shape_inverse: inverse,
        }
    }
}

/// The range of a pilot's values with half its width on either side (the
/// values beyond it are counted apart and bounded by the extremes).
fn range_around(values: &[f64]) -> (f64, f64) {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let pad = 0.5 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Sums and histograms of one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencySums {
    pub pilot: Pilot,
    pub n: u64,
    /// Values whose e, magnitude or phase is not finite (a model's failure:
    /// the run refuses to state an uncertainty from them).
    pub non_finite: u64,
    /// Σ of (Re, Im) about the pilot's mean, their squares and product.
    s: [f64; 2],
    s2: [f64; 3],
    /// Σ of the magnitude and phase errors about the pilot's means, and squares.
    sm: [f64; 2],
    sp: [f64; 2],
    pub magnitude: LinearHistogram,
    pub phase: LinearHistogram,
    pub distance: LinearHistogram,
}

impl FrequencySums {
    pub fn new(pilot: Pilot) -> Self {
        FrequencySums {
            magnitude: LinearHistogram::new(pilot.magnitude.0, pilot.magnitude.1),
            phase: LinearHistogram::new(pilot.phase.0, pilot.phase.1),
            distance: LinearHistogram::new(pilot.distance.0, pilot.distance.1),
            pilot,
            n: 0,
            non_finite: 0,
            s: [0.0; 2],
            s2: [0.0; 3],
            sm: [0.0; 2],
            sp: [0.0; 2],
        }
    }

    /// Add a run of values, in order: the sums in local accumulators (a
    /// value's sums never wait on the previous value's stores), then each
    /// histogram.
    pub fn add_all(&mut self, values: &[Quantities]) {
        let p = &self.pilot;
        let (mut x1, mut y1, mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut m1, mut mm, mut p1, mut pp) = (0.0, 0.0, 0.0, 0.0);
        self.non_finite += values
            .iter()
            .filter(|q| {
                !(q.e.re.is_finite()
                    && q.e.im.is_finite()
                    && q.phase_deg.is_finite()
                    && q.magnitude.is_finite())
            })
            .count() as u64;
        for q in values {
            let (x, y) = (q.e.re - p.mean.re, q.e.im - p.mean.im);
            x1 += x;
            y1 += y;
            xx += x * x;
            xy += x * y;
            yy += y * y;
            let dm = q.magnitude - p.magnitude_mean;
            m1 += dm;
            mm += dm * dm;
            let dp = q.phase_deg - p.phase_mean;
            p1 += dp;
            pp += dp * dp;
        }
        self.n += values.len() as u64;
        self.s[0] += x1;
        self.s[1] += y1;
        self.s2[0] += xx;
        self.s2[1] += xy;
        self.s2[2] += yy;
        self.sm[0] += m1;
        self.sm[1] += mm;
        self.sp[0] += p1;
        self.sp[1] += pp;
        for q in values {
            self.magnitude.add(q.magnitude);
        }
        for q in values {
            self.phase.add(q.phase_deg);
        }
        let (mean, inverse) = (p.mean, p.shape_inverse);
        for q in values {
            self.distance.add(distance_square(q.e, mean, &inverse));
        }
    }

    /// A sink for a block's errors at this frequency (`stream_errors`), where
    /// the true response is `w`; `record` keeps each value as well.
    pub fn adder<'a>(&'a mut self, w: C64, record: Option<&'a mut Vec<Quantities>>) -> Adder<'a> {
        Adder {
            w: Response::of(w),
            record,
            sums: self,
        }
    }

    fn dof(&self) -> f64 {
        (self.n as f64 - 1.0).max(1.0)
    }

    /// E[e], the bias of the measured value.
    pub fn mean(&self) -> C64 {
        let n = self.n as f64;
        self.pilot.mean + C64::new(self.s[0] / n, self.s[1] / n)
    }

    /// The covariance of (Re e, Im e): [var re, cov, var im].
    pub fn covariance(&self) -> [f64; 3] {
        let n = self.n as f64;
        let (mx, my) = (self.s[0] / n, self.s[1] / n);
        let k = n / self.dof();
        [
            ((self.s2[0] / n - mx * mx) * k).max(0.0),
            (self.s2[1] / n - mx * my) * k,
            ((self.s2[2] / n - my * my) * k).max(0.0),
        ]
    }

    fn mean_sd(&self, sums: [f64; 2], centre: f64) -> (f64, f64) {
        let n = self.n as f64;
        let m = sums[0] / n;
        let var = ((sums[1] / n - m * m) * n / self.dof()).max(0.0);
        (centre + m, var.sqrt())
    }

    /// Mean and standard deviation of the relative magnitude error.
    pub fn magnitude(&self) -> (f64, f64) {
        self.mean_sd(self.sm, self.pilot.magnitude_mean)
    }

    /// Mean and standard deviation of the phase error, degrees.
    pub fn phase(&self) -> (f64, f64) {
        self.mean_sd(self.sp, self.pilot.phase_mean)
    }
}

/// What the lanes read of one frequency (the pilot's centres and shape, the
/// histograms' bins) and eight of each of its sums, one per lane.
pub struct LaneSums {
    w: Response,
    mean: C64,
    magnitude_mean: f64,
    phase_mean: f64,
    inverse: [f64; 3],
    bins: [Slotter; 3],
    n: u64,
    non_finite: [u64; LANES],
    x: [f64; LANES],
    y: [f64; LANES],
    xx: [f64; LANES],
    xy: [f64; LANES],
    yy: [f64; LANES],
    m: [f64; LANES],
    mm: [f64; LANES],
    p: [f64; LANES],
    pp: [f64; LANES],
    /// The least and largest magnitude, phase and distance² per lane.
    least: [[f64; LANES]; 3],
    largest: [[f64; LANES]; 3],
}

const LANES: usize = crate::engine::stages::evaluate::LANES;

impl LaneSums {
    /// One value into lane `l`: its sums and extremes; returns its slots in
    /// the magnitude, phase and distance histograms.
    #[inline(always)]
    fn add(&mut self, l: usize, (re, im): (f64, f64)) -> [usize; 3] {
        let (m, p) = magnitude_phase(re, im, &self.w);
        let finite = re.is_finite() && im.is_finite() && m.is_finite() && p.is_finite();
        self.non_finite[l] += !finite as u64;
        let (x, y) = (re - self.mean.re, im - self.mean.im);
        self.x[l] += x;
        self.y[l] += y;
        self.xx[l] += x * x;
        self.xy[l] += x * y;
        self.yy[l] += y * y;
        let dm = m - self.magnitude_mean;
        self.m[l] += dm;
        self.mm[l] += dm * dm;
        let dp = p - self.phase_mean;
        self.p[l] += dp;
        self.pp[l] += dp * dp;
        let i = &self.inverse;
        let d = i[0] * x * x + 2.0 * i[1] * x * y + i[2] * y * y;
        let values = [m, p, d];
        for (h, &v) in values.iter().enumerate() {
            let (least, largest) = (&mut self.least[h][l], &mut self.largest[h][l]);
            *least = if v < *least { v } else { *least };
            *largest = if v > *largest { v } else { *largest };
        }
        std::array::from_fn(|h| self.bins[h].slot(values[h]))
    }
}

/// A block's errors into one frequency's sums: the quantities, sums and
/// histogram slots in lanes.
pub struct Adder<'a> {
    sums: &'a mut FrequencySums,
    w: Response,
    record: Option<&'a mut Vec<Quantities>>,
}

impl Adder<'_> {
    fn record(&mut self, re: f64, im: f64) {
        if let Some(r) = self.record.as_deref_mut() {
            r.push(Quantities::of(C64::new(re, im), self.w.w()));
        }
    }

    fn histograms(&mut self) -> [&mut LinearHistogram; 3] {
        let s = &mut *self.sums;
        [&mut s.magnitude, &mut s.phase, &mut s.distance]
    }
}

impl ErrorSink for Adder<'_> {
    type Lanes = LaneSums;

    fn begin(&mut self) -> LaneSums {
        let p = &self.sums.pilot;
        let h = &self.sums;
        LaneSums {
            w: self.w,
            mean: p.mean,
            magnitude_mean: p.magnitude_mean,
            phase_mean: p.phase_mean,
            inverse: p.shape_inverse,
            bins: [
                h.magnitude.slotter(),
                h.phase.slotter(),
                h.distance.slotter(),
            ],
            n: 0,
            non_finite: [0; LANES],
            x: [0.0; LANES],
            y: [0.0; LANES],
            xx: [0.0; LANES],
            xy: [0.0; LANES],
            yy: [0.0; LANES],
            m: [0.0; LANES],
            mm: [0.0; LANES],
            p: [0.0; LANES],
            pp: [0.0; LANES],
            least: [[f64::INFINITY; LANES]; 3],
            largest: [[f64::NEG_INFINITY; LANES]; 3],
        }
    }

    #[inline(always)]
    fn lanes(&mut self, sums: &mut LaneSums, re: &[f64; LANES], im: &[f64; LANES]) {
        let mut slots = [[0usize; LANES]; 3];
        for l in 0..LANES {
            let s = sums.add(l, (re[l], im[l]));
            for h in 0..3 {
                slots[h][l] = s[h];
            }
        }
        sums.n += LANES as u64;
        for (h, slots) in self.histograms().into_iter().zip(&slots) {
            h.add_slots(slots);
        }
        if self.record.is_some() {
            for l in 0..LANES {
                self.record(re[l], im[l]);
            }
        }
    }

    fn one(&mut self, sums: &mut LaneSums, re: f64, im: f64) {
        let slots = sums.add(0, (re, im));
        sums.n += 1;
        for (h, &slot) in self.histograms().into_iter().zip(&slots) {
            h.add_slots(&[slot]);
        }
        self.record(re, im);
    }

    /// The lane sums and extremes into the frequency's.
    fn end(&mut self, l: LaneSums) {
        let total = |v: &[f64; LANES]| v.iter().sum::<f64>();
        for (h, (least, largest)) in self
            .histograms()
            .into_iter()
            .zip(l.least.iter().zip(&l.largest))
        {
            h.extend_extremes(
                least.iter().fold(f64::INFINITY, |a, &b| a.min(b)),
                largest.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)),
            );
        }
        let s = &mut *self.sums;
        s.n += l.n;
        s.non_finite += l.non_finite.iter().sum::<u64>();
        s.s[0] += total(&l.x);
        s.s[1] += total(&l.y);
        s.s2[0] += total(&l.xx);
        s.s2[1] += total(&l.xy);
        s.s2[2] += total(&l.yy);
        s.sm[0] += total(&l.m);
        s.sm[1] += total(&l.mm);
        s.sp[0] += total(&l.p);
        s.sp[1] += total(&l.pp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::cpu::SimdLevel;
    use crate::engine::plan::Plan;
    use crate::engine::stages::evaluate::{stream_errors, Columns};
    use crate::study::{DesignName, Study};

    /// The axis-corrected reduction with a random reference gain and delay:
    /// every branch of the lanes' e.
    const STUDY: &str = "[study]\nname = \"u\"\nkind = \"uncertainty\"\n\
        [grid]\nhz = [0.7, 12, 41.15, 95]\n\
        [defects]\nphi = { tol = \"3 deg\", dist = \"normal\" }\nalpha1 = { tol = \"20 arcmin\", dist = \"uniform\" }\n\
        kappa = { tol = \"0.5 %\", dist = \"normal\" }\ntau = { tol = \"50 us\", dist = \"uniform\" }\n\
        [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n";

    #[test]
    fn the_lanes_count_what_the_plans_values_give() {
        let study = Study::parse(STUDY, "test", "u").expect("the test study is valid");
        let n = 203; // lanes and a tail
        let plan = Plan::new(&study, n, 5, DesignName::Mc).expect("a plan");
        assert!(plan.per_sample_delay && plan.correction.is_some());
        let rows: Vec<_> = (0..n).map(|i| plan.sample(i).coefficients).collect();
        let columns = Columns::of(&plan, 0, &rows);
        for fi in 0..plan.freqs.len() {
            let fb = plan.basis_at(None, fi);
            let values: Vec<Quantities> = rows
                .iter()
                .map(|c| Quantities::of(plan.sample_error(c, &fb, fi), fb.w_y0))
                .collect();
            let pilot = Pilot::of(&values);
            let mut one = FrequencySums::new(pilot.clone());
            one.add_all(&values);
            for simd in SimdLevel::ALL.into_iter().filter(|s| s.supported()) {
                let mut lanes = FrequencySums::new(pilot.clone());
                let mut recorded = Vec::new();
                let mut adder = lanes.adder(fb.w_y0, Some(&mut recorded));
                stream_errors(&plan, fi, &columns.block(&[], &[]), simd, &mut adder);
                assert_eq!(
                    recorded, values,
                    "{simd:?} at {fi}: the same values, bit for bit"
                );
                assert_eq!((lanes.n, lanes.non_finite), (one.n, one.non_finite));
                assert_eq!(lanes.magnitude, one.magnitude);
                assert_eq!(lanes.phase, one.phase);
                assert_eq!(lanes.distance, one.distance);
                // The sums in another order: equal to their rounding.
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (a.abs() + b.abs()) + 1e-300;
                let (a, b) = (lanes.covariance(), one.covariance());
                assert!((0..3).all(|i| close(a[i], b[i])), "{a:?} {b:?}");
                let (a, b) = (lanes.mean(), one.mean());
                assert!(close(a.re, b.re) && close(a.im, b.im), "{a} {b}");
                let (a, b) = (lanes.phase(), one.phase());
                assert!(close(a.0, b.0) && close(a.1, b.1), "{a:?} {b:?}");
                let (a, b) = (lanes.magnitude(), one.magnitude());
                assert!(close(a.0, b.0) && close(a.1, b.1), "{a:?} {b:?}");
            }
        }
    }
}
