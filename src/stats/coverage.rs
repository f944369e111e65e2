//! Coverage intervals and regions of a Monte Carlo output (JCGM 101 §7.7,
//! JCGM 102 §7.7), the GUM's intervals beside them, the numerical tolerance of
//! a standard uncertainty (JCGM 101 §7.9.2) and the validation of the GUM
//! framework against the Monte Carlo method (JCGM 101 §8).
//!
//! Two forms of the same intervals: from sorted values (a batch of the
//! adaptive procedure, the Supplements' examples) and from a fine linear
//! histogram (a whole run, whose values are not kept).

use crate::sampling::distributions::normal::inverse_cdf;

/// The numerical tolerance δ of a standard uncertainty `u` stated to
/// `digits` significant digits: u = c × 10^l with c of `digits` digits,
/// δ = ½ 10^l (JCGM 101 §7.9.2). u = 2.0 to two digits: δ = 0.05.
pub fn numerical_tolerance(u: f64, digits: u32) -> f64 {
    if !(u > 0.0 && u.is_finite()) {
        return 0.0;
    }
    let l = u.log10().floor() as i32 - (digits as i32 - 1);
    0.5 * 10f64.powi(l)
}

/// The coverage factor of a Gaussian output's probabilistically symmetric
/// interval: Φ⁻¹((1 + p)/2), 1.96 at p = 0.95.
pub fn gaussian_factor(p: f64) -> f64 {
    inverse_cdf(0.5 + p / 2.0)
}

/// The coverage factor of a bivariate Gaussian output's elliptical region:
/// √χ²₂(p) = √(−2 ln(1 − p)), 2.45 at p = 0.95 (JCGM 102 §6.5.2).
pub fn gaussian_region_factor(p: f64) -> f64 {
    (-2.0 * (1.0 - p).ln()).sqrt()
}

/// How many of M sorted values a coverage interval spans: q = ⌊pM + ½⌋
/// (JCGM 101 §7.7.1), at least one.
fn spanned(m: usize, p: f64) -> usize {
    ((p * m as f64 + 0.5).floor() as usize).clamp(1, m)
}

/// The probabilistically symmetric interval of sorted values
/// (JCGM 101 §7.7.2): [y_(r), y_(r+q)], r = (M − q)/2, or (M − q + 1)/2 when
/// M − q is odd (1-based).
pub fn sorted_symmetric(sorted: &[f64], p: f64) -> (f64, f64) {
    let m = sorted.len();
    assert!(m > 0, "an interval needs a value");
    let q = spanned(m, p);
    let r = ((m - q).div_ceil(2)).max(1);
    let hi = (r + q).min(m);
    (sorted[r - 1], sorted[hi - 1])
}

/// The shortest interval of sorted values (JCGM 101 §7.7.3): the
/// [y_(r), y_(r+q)] of least width.
pub fn sorted_shortest(sorted: &[f64], p: f64) -> (f64, f64) {
    let m = sorted.len();
    assert!(m > 0, "an interval needs a value");
    let q = spanned(m, p);
    if q >= m {
        return (sorted[0], sorted[m - 1]);
    }
    let best = (0..m - q)
        .min_by(|&a, &b| (sorted[a + q] - sorted[a]).total_cmp(&(sorted[b + q] - sorted[b])))
        .expect("m > q: at least one interval");
    (sorted[best], sorted[best + q])
}

/// Bins of a [`LinearHistogram`].
pub const LINEAR_BINS: usize = 2048;
const BELOW: usize = 0;
const ABOVE: usize = LINEAR_BINS + 1;

/// A histogram of fixed linear bins over a range a pilot of the values found,
/// with the values outside it counted and bounded by the least and largest
/// seen: its quantiles are interpolated linearly within a bin (beyond the
/// range, between its edge and the extreme value).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearHistogram {
    lo: f64,
    width: f64,
    /// 1/width: a multiply per value, not a divide.
    per_width: f64,
    /// The count below the range (slot BELOW), the bins' (1 ..= LINEAR_BINS)
    /// and the count above it (ABOVE): every value lands in a slot by a
    /// clamp, no branch.
    slots: Box<[u64; LINEAR_BINS + 2]>,
    least: f64,
    largest: f64,
}

impl LinearHistogram {
    /// Bins over [lo, hi]; a range of no width is widened about its value.
    pub fn new(lo: f64, hi: f64) -> Self {
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            let pad = (lo.abs() * 1e-9).max(f64::MIN_POSITIVE.sqrt());
            (lo - pad, hi + pad)
        };
        let width = (hi - lo) / LINEAR_BINS as f64;
        LinearHistogram {
            lo,
            width,
            per_width: 1.0 / width,
            slots: Box::new([0; LINEAR_BINS + 2]),
            least: f64::INFINITY,
            largest: f64::NEG_INFINITY,
        }
    }

    /// What finds a value's slot, apart from the counts (for lanes that keep
    /// it in registers).
    pub fn slotter(&self) -> Slotter {
        Slotter {
            lo: self.lo,
            per_width: self.per_width,
        }
    }

    /// Count values by their slots (`Slotter::slot`).
    #[inline(always)]
    pub fn add_slots<const N: usize>(&mut self, slots: &[usize; N]) {
        let counts = &mut *self.slots;
        for &slot in slots {
            counts[slot.min(ABOVE)] += 1;
        }
    }

    /// Take in the least and largest of values counted by `add_slots`.
    pub fn extend_extremes(&mut self, least: f64, largest: f64) {
        self.least = self.least.min(least);
        self.largest = self.largest.max(largest);
    }

    pub fn add(&mut self, x: f64) {
        let slot = self.slotter().slot(x);
        self.add_slots(&[slot]);
        self.extend_extremes(x, x);
    }

    fn bins(&self) -> &[u64] {
        &self.slots[1..=LINEAR_BINS]
    }

    fn below(&self) -> u64 {
        self.slots[BELOW]
    }

    fn above(&self) -> u64 {
        self.slots[ABOVE]
    }

    pub fn count(&self) -> u64 {
        self.slots.iter().sum::<u64>()
    }

    fn edge(&self, i: usize) -> f64 {
        self.lo + self.width * i as f64
    }

    /// The value below which a fraction `alpha` of the values lie.
    pub fn quantile(&self, alpha: f64) -> f64 {
        self.cdf().quantile(alpha)
    }

    /// The probabilistically symmetric interval: the (1 − p)/2 and (1 + p)/2 quantiles.
    pub fn symmetric(&self, p: f64) -> (f64, f64) {
        let c = self.cdf();
        (c.quantile((1.0 - p) / 2.0), c.quantile((1.0 + p) / 2.0))
    }

    /// The shortest interval of probability p: the least width over lower
    /// probabilities α in [0, 1 − p], on a grid fine against the bins, then
    /// refined about the best.
    pub fn shortest(&self, p: f64) -> (f64, f64) {
        let c = self.cdf();
        let width = |a: f64| c.quantile(a + p) - c.quantile(a);
        let free = 1.0 - p;
        let steps = LINEAR_BINS / 2;
        let mut best = (0..=steps)
            .map(|i| free * i as f64 / steps as f64)
            .min_by(|&a, &b| width(a).total_cmp(&width(b)))
            .expect("steps + 1 candidates");
        // Refine within one step either side.
        let step = free / steps as f64;
        for _ in 0..2 {
            let from = (best - step).max(0.0);
            let to = (best + step).min(free);
            best = (0..=64)
                .map(|i| from + (to - from) * i as f64 / 64.0)
                .min_by(|&a, &b| width(a).total_cmp(&width(b)))
                .expect("65 candidates");
        }
        (c.quantile(best), c.quantile(best + p))
    }

    /// The cumulative counts, for quantiles by bisection.
    fn cdf(&self) -> Cdf<'_> {
        let mut cumulative = Vec::with_capacity(LINEAR_BINS + 1);
        let mut seen = self.below();
        cumulative.push(seen);
        for &c in self.bins() {
            seen += c;
            cumulative.push(seen);
        }
        Cdf {
            h: self,
            cumulative,
            n: seen + self.above(),
        }
    }

    /// Add another histogram of the same range.
    pub fn merge(&mut self, other: &LinearHistogram) {
        assert!(
            self.lo == other.lo && self.width == other.width,
            "merged histograms share their bins"
        );
        for (a, b) in self.slots.iter_mut().zip(other.slots.iter()) {
            *a += b;
        }
        self.least = self.least.min(other.least);
        self.largest = self.largest.max(other.largest);
    }
}

/// A histogram's bins without its counts.
#[derive(Debug, Clone, Copy)]
pub struct Slotter {
    lo: f64,
    per_width: f64,
}

impl Slotter {
    /// The slot of x: below the range, a bin, or above it (NaN below; a run
    /// refuses non-finite values before it reads a quantile).
    #[inline(always)]
    pub fn slot(&self, x: f64) -> usize {
        let at = ((x - self.lo) * self.per_width).clamp(-1.0, LINEAR_BINS as f64);
        (at.floor() + 1.0) as usize
    }
}

/// A histogram's cumulative counts at its bin edges: cumulative[i] values lie
/// below edge i (those below the range included).
struct Cdf<'a> {
    h: &'a LinearHistogram,
    cumulative: Vec<u64>,
    n: u64,
}

impl Cdf<'_> {
    fn quantile(&self, alpha: f64) -> f64 {
        let h = self.h;
        if self.n == 0 {
            return f64::NAN;
        }
        let target = alpha.clamp(0.0, 1.0) * self.n as f64;
        // Below the range: between the least value and the range's lower edge.
        if h.below() > 0 && target <= h.below() as f64 {
            let t = target / h.below() as f64;
            return h.least + t * (h.lo - h.least);
        }
        // The least value inside: the lower edge of the first bin with one.
        if target <= 0.0 {
            let first = h.bins().iter().position(|&c| c > 0).unwrap_or(0);
            return h.edge(first);
        }
        let inside = self.cumulative[LINEAR_BINS];
        if target > inside as f64 {
            let hi = h.edge(LINEAR_BINS);
            if h.above() == 0 {
                return hi;
            }
            let t = ((target - inside as f64) / h.above() as f64).clamp(0.0, 1.0);
            return hi + t * (h.largest - hi);
        }
        // The first bin whose upper edge holds the target.
        let i = self.cumulative[1..].partition_point(|&c| (c as f64) < target);
        let before = self.cumulative[i] as f64;
        let count = h.bins()[i] as f64;
        let t = if count > 0.0 {
            (target - before) / count
        } else {
            0.0
        };
        h.edge(i) + t * h.width
    }
}

/// JCGM 101 §8: the GUM's interval y ± U against the Monte Carlo one
/// [lo, hi], to the numerical tolerance δ of the GUM's standard uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Validation {
    /// |y − U − lo|
    pub d_low: f64,
    /// |y + U − hi|
    pub d_high: f64,
    pub tolerance: f64,
}

impl Validation {
    pub fn of(gum: (f64, f64), monte_carlo: (f64, f64), tolerance: f64) -> Self {
        Validation {
            d_low: (gum.0 - monte_carlo.0).abs(),
            d_high: (gum.1 - monte_carlo.1).abs(),
            tolerance,
        }
    }

    /// Both ends within the tolerance: the GUM framework is validated.
    pub fn holds(&self) -> bool {
        self.d_low <= self.tolerance && self.d_high <= self.tolerance
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tolerance_of_a_stated_uncertainty() {
        // JCGM 101 §7.9.2's examples: u = 1.0 to two digits, δ = 0.05;
        // 2.0 → 0.05 (§9.2.2); 10.1 → 10 to two digits, δ = 0.5 (§9.2.4).
        assert!((numerical_tolerance(2.0, 2) - 0.05).abs() < 1e-15);
        assert!((numerical_tolerance(10.1, 2) - 0.5).abs() < 1e-15);
        assert!((numerical_tolerance(0.0123, 2) - 0.0005).abs() < 1e-15);
        assert!((numerical_tolerance(3.0, 1) - 0.5).abs() < 1e-15);
        assert_eq!(numerical_tolerance(0.0, 2), 0.0);
    }

    #[test]
    fn gaussian_factors() {
        assert!((gaussian_factor(0.95) - 1.959_963_984_540_054).abs() < 1e-9);
        // χ²₂(0.95) = 5.991 464 547 107 979 (closed form −2 ln 0.05).
        assert!((gaussian_region_factor(0.95) - 5.991_464_547_107_979f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn sorted_intervals_pick_the_supplements_order_statistics() {
        // M = 10, p = 0.8: q = 8, r = 1: [y_1, y_9] symmetric.
        let v: Vec<f64> = (1..=10).map(|i| (i * i) as f64).collect();
        assert_eq!(sorted_symmetric(&v, 0.8), (1.0, 81.0));
        // The shortest 8-wide window of squares starts at the first value.
        assert_eq!(sorted_shortest(&v, 0.8), (1.0, 81.0));
        let w: Vec<f64> = (1..=10).map(|i| -((11 - i) * (11 - i)) as f64).collect();
        assert_eq!(sorted_shortest(&w, 0.8), (-81.0, -1.0));
    }

    #[test]
    fn a_uniform_histogram_interpolates_its_quantiles() {
        let mut h = LinearHistogram::new(0.0, 1.0);
        let n = 1_000_000;
        for i in 0..n {
            h.add((i as f64 + 0.5) / n as f64);
        }
        for a in [0.025, 0.5, 0.975] {
            assert!((h.quantile(a) - a).abs() < 1e-6, "{a}: {}", h.quantile(a));
        }
        let (lo, hi) = h.shortest(0.95);
        assert!((hi - lo - 0.95).abs() < 1e-5, "{lo} {hi}");
    }

    #[test]
    fn values_beyond_the_range_are_bounded_by_the_extremes() {
        let mut h = LinearHistogram::new(0.0, 1.0);
        for x in [-3.0, 0.5, 0.5, 9.0] {
            h.add(x);
        }
        assert_eq!(h.quantile(0.0), -3.0);
        assert_eq!(h.quantile(1.0), 9.0);
        assert_eq!(h.count(), 4);
    }

    #[test]
    fn each_value_lands_in_its_bin_or_beyond_the_range() {
        let h = LinearHistogram::new(0.0, LINEAR_BINS as f64);
        let s = h.slotter();
        assert_eq!(s.slot(-1e300), BELOW);
        assert_eq!(s.slot(-0.5), BELOW);
        assert_eq!(s.slot(0.0), 1);
        assert_eq!(s.slot(0.999), 1);
        assert_eq!(s.slot(1.0), 2);
        assert_eq!(s.slot(LINEAR_BINS as f64 - 0.5), LINEAR_BINS);
        assert_eq!(s.slot(LINEAR_BINS as f64), ABOVE);
        assert_eq!(s.slot(f64::INFINITY), ABOVE);
        // Lanes count as one value at a time does.
        let xs = [-2.0, 0.25, 7.5, 7.5, 2047.9, 2048.0, 5e9, 3.0];
        let (mut one, mut lanes) = (h.clone(), h.clone());
        for x in xs {
            one.add(x);
        }
        lanes.add_slots(&xs.map(|x| s.slot(x)));
        lanes.extend_extremes(-2.0, 5e9);
        assert_eq!(one, lanes);
        assert_eq!(one.quantile(0.0), -2.0);
        assert_eq!(one.quantile(1.0), 5e9);
    }
}
