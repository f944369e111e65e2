//! What the Monte Carlo method keeps of e at one frequency, without keeping
//! the values: sums about a pilot's mean (so that a bias large against the
//! spread loses no digits to cancellation), and fine linear histograms of the
//! magnitude and phase errors and of the Mahalanobis distance² under the
//! pilot's covariance, whose quantiles give the intervals and the region.

use super::budget::Quantities;
use crate::model::C64;
use crate::stats::coverage::LinearHistogram;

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
