//! One backend's accumulators held to a reference's on the same plan and
//! samples (MODEL.md §6): histogram counts equal but for the samples within
//! `near` of a bin edge, quantiles within `quantile_bins` bins, yield counts
//! equal but for the samples within `near` of the threshold, means (to
//! max(|mean|, std/100)), spreads and maxima within `near`; and the joint
//! count, the failing samples with their masks the same but for samples
//! within `near` of a spec's threshold.
//!
//! Where the values may legitimately disagree is found from the f64 model,
//! sample by sample (`Plan::sample_spec_value`), which also gives the model's
//! own accumulators: the reference the CPU backend is held to.

use crate::engine::plan::Plan;
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
use crate::stats::histogram::{bin_of_square, near_edge, BINS};
use std::collections::HashSet;
use std::ops::Range;

/// What a candidate is held to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative closeness of m² to a bin edge or a threshold under which the
    /// two may disagree; also the relative tolerance of means and maxima.
    pub near: f64,
    /// How many bins a quantile may move.
    pub quantile_bins: usize,
}

impl Tolerance {
    /// f32 against f64: the GPU's m² is within about 1e-6 of the CPU's.
    pub const GPU: Tolerance = Tolerance {
        near: 1e-4,
        quantile_bins: 1,
    };
    /// A lot's f32 transfer functions add their rounding to e's.
    pub const GPU_LOT: Tolerance = Tolerance {
        near: 1e-4,
        quantile_bins: 2,
    };
    /// f64 against f64 in another order of operations: a few ulps.
    pub const CPU: Tolerance = Tolerance {
        near: 1e-9,
        quantile_bins: 1,
    };
}

/// The largest deviations a comparison saw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Deviations {
    /// Samples that changed bins, in the row where most did, and how many
    /// lay near an edge there (allowed to move).
    pub moved: u64,
    pub moved_allowed: u64,
    /// The difference of yield counts in the row where it was largest, and
    /// how many lay near the threshold there.
    pub pass: u64,
    pub pass_allowed: u64,
    pub quantile_bins: usize,
    pub mean_rel: f64,
    pub std_rel: f64,
    pub max_rel: f64,
    /// The joint count's difference of passing samples.
    pub joint_pass: u64,
    pub joint_allowed: u64,
}

/// A comparison's deviations and what failed, each failure with both values
/// and the tolerance.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    pub deviations: Deviations,
    pub failures: Vec<String>,
}

impl Outcome {
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

/// Where values may legitimately disagree, from the f64 model, with the model's
/// own accumulators.
pub struct Reference {
    /// The model evaluated sample by sample, aggregated as the kernels do.
    pub model: Accumulators,
    /// [spec][frequency; the band-worst last]: samples within `near` of a bin edge.
    edges: Vec<Vec<u64>>,
    /// [spec][frequency; the band-worst last]: samples within `near` of max_error².
    threshold: Vec<Vec<u64>>,
    /// Samples whose band-worst m² of some spec lies within `near` of its threshold.
    joint: HashSet<u64>,
}

/// The model at every sample of `range`, and where a backend may differ from it.
pub fn reference(plan: &Plan, range: Range<u64>, near_rel: f64) -> Reference {
    let f = plan.freqs.len();
    let specs = plan.specs.len();
    let mut r = Reference {
        model: Accumulators::new(specs, f),
        edges: vec![vec![0; f + 1]; specs],
        threshold: vec![vec![0; f + 1]; specs],
        joint: HashSet::new(),
    };
    let mut masks = Vec::with_capacity((range.end - range.start) as usize);
    for i in range.clone() {
        let sample = plan.sample(i);
        if !sample.stable {
            // A lot sample whose loop is unstable: in no row, failing every spec.
            for sa in r.model.specs.iter_mut() {
                sa.frequencies.iter_mut().for_each(|a| a.unstable += 1);
                sa.band_worst.unstable += 1;
            }
            r.model.joint.unstable += 1;
            masks.push((1u32 << specs) - 1);
            continue;
        }
        let mut mask = 0u32;
        for (s, spec) in plan.specs.iter().enumerate() {
            let t2 = spec.threshold_square();
            let close = |m2: f64| (m2 - t2).abs() <= near_rel * t2;
            let sa = &mut r.model.specs[s];
            let mut worst = 0.0f64;
            for k in 0..f {
                let v = plan.sample_spec_value(&sample, k, s);
                let m2 = v * v;
                if spec.in_band[k] {
                    worst = worst.max(m2);
                }
                add(&mut sa.frequencies[k], v, m2, t2);
                r.edges[s][k] += near_edge(m2, near_rel) as u64;
                r.threshold[s][k] += close(m2) as u64;
            }
            add(&mut sa.band_worst, worst.sqrt(), worst, t2);
            r.edges[s][f] += near_edge(worst, near_rel) as u64;
            r.threshold[s][f] += close(worst) as u64;
            if close(worst) {
                r.joint.insert(i);
            }
            mask |= ((worst > t2 || worst.is_nan()) as u32) << s;
        }
        masks.push(mask);
    }
    r.model.joint.add(range.start, &masks);
    r
}

/// One value into an accumulator, as the kernels add it.
fn add(acc: &mut MetricAccumulator, value: f64, m2: f64, threshold_square: f64) {
    acc.counts[bin_of_square(m2)] += 1;
    acc.n += 1;
    acc.pass += (m2 <= threshold_square) as u64;
    acc.sum.add(value);
    acc.sum_sq.add(m2);
    acc.max_square = acc.max_square.max(m2);
    acc.non_finite += (!m2.is_finite()) as u64;
}

/// `candidate` against `reference` on `plan`, held to `tol`; `near` from
/// `reference()` with the same tolerance.
pub fn compare(
    plan: &Plan,
    reference: &Accumulators,
    candidate: &Accumulators,
    near: &Reference,
    tol: Tolerance,
) -> Outcome {
    let mut out = Outcome::default();
    if !reference.same_shape(candidate) {
        out.failures
            .push("the accumulators differ in specs or frequencies".into());
        return out;
    }
    let f = plan.freqs.len();
    for (s, spec) in plan.specs.iter().enumerate() {
        let (a, b) = (&reference.specs[s], &candidate.specs[s]);
        for (k, (a, b)) in a.frequencies.iter().zip(&b.frequencies).enumerate() {
            let what = format!(
                "spec {} at {} Hz",
                spec.name,
                crate::units::sig(plan.freqs[k], 6)
            );
            row(
                &what,
                a,
                b,
                (near.edges[s][k], near.threshold[s][k]),
                tol,
                &mut out,
            );
        }
        row(
            &format!("spec {} band-worst", spec.name),
            &a.band_worst,
            &b.band_worst,
            (near.edges[s][f], near.threshold[s][f]),
            tol,
            &mut out,
        );
    }
    joint(reference, candidate, near, &mut out);
    out
}

/// One row (a frequency or the band-worst) of one spec.
fn row(
    what: &str,
    a: &MetricAccumulator,
    b: &MetricAccumulator,
    (allowed_moves, allowed_pass): (u64, u64),
    tol: Tolerance,
    out: &mut Outcome,
) {
    let (dev, failures) = (&mut out.deviations, &mut out.failures);
    if (a.n, a.unstable) != (b.n, b.unstable) {
        failures.push(format!(
            "{what}: {} samples ({} unstable) against {} ({} unstable)",
            a.n, a.unstable, b.n, b.unstable
        ));
        return;
    }
    let moved = a
        .counts
        .iter()
        .zip(&b.counts)
        .map(|(x, y)| x.abs_diff(*y))
        .sum::<u64>()
        .div_ceil(2);
    if (moved, allowed_moves) > (dev.moved, dev.moved_allowed) {
        (dev.moved, dev.moved_allowed) = (moved, allowed_moves);
    }
    if moved > allowed_moves {
        let first: Vec<String> = (0..BINS)
            .filter(|&i| a.counts[i] != b.counts[i])
            .take(4)
            .map(|i| format!("bin {i}: {} against {}", a.counts[i], b.counts[i]))
            .collect();
        failures.push(format!(
            "{what}: {moved} samples changed bins, {allowed_moves} near an edge allowed ({})",
            first.join("; ")
        ));
    }
    for q in [0.5, 0.9, 0.99, 0.9973] {
        let (x, y) = (a.quantile(q), b.quantile(q));
        let bins = bin_of_square(x * x).abs_diff(bin_of_square(y * y));
        dev.quantile_bins = dev.quantile_bins.max(bins);
        if bins > tol.quantile_bins {
            failures.push(format!(
                "{what}: p{} {x:.6e} against {y:.6e}, {bins} bins apart (tolerance {})",
                q * 100.0,
                tol.quantile_bins
            ));
        }
    }
    let pass = a.pass.abs_diff(b.pass);
    if (pass, allowed_pass) > (dev.pass, dev.pass_allowed) {
        (dev.pass, dev.pass_allowed) = (pass, allowed_pass);
    }
    if pass > allowed_pass {
        failures.push(format!(
            "{what}: yield count {} against {}, {allowed_pass} near the threshold allowed",
            a.pass, b.pass
        ));
    }
    if a.n == 0 {
        return;
    }
    // A signed metric (phase, magnitude) may have a mean near zero with a wide
    // spread; each value's error is relative to |m|, so the mean's is to its
    // scale: max(|mean|, std/100).
    let mean_rel = (a.mean() - b.mean()).abs() / a.mean().abs().max(1e-2 * a.std()).max(1e-300);
    dev.mean_rel = dev.mean_rel.max(mean_rel);
    if mean_rel > tol.near {
        failures.push(format!(
            "{what}: mean {:.8e} against {:.8e} (relative {mean_rel:.1e}, tolerance {:.0e})",
            a.mean(),
            b.mean(),
            tol.near
        ));
    }
    // The spread agrees to the values' own error, relative to their scale.
    let scale = a.mean().abs().max(a.std()).max(1e-300);
    let std_rel = (a.std() - b.std()).abs() / scale;
    dev.std_rel = dev.std_rel.max(std_rel);
    if std_rel > 4.0 * tol.near {
        failures.push(format!(
            "{what}: std {:.8e} against {:.8e} (mean {:.3e}, tolerance {:.0e})",
            a.std(),
            b.std(),
            a.mean(),
            4.0 * tol.near
        ));
    }
    let max_rel = (a.max() - b.max()).abs() / a.max().abs().max(1e-300);
    dev.max_rel = dev.max_rel.max(max_rel);
    if max_rel > tol.near {
        failures.push(format!(
            "{what}: max {:.8e} against {:.8e} (tolerance {:.0e})",
            a.max(),
            b.max(),
            tol.near
        ));
    }
}

/// The joint count: every sample, and the failing samples with their masks,
/// the same but for those within `near` of a spec's threshold.
fn joint(reference: &Accumulators, candidate: &Accumulators, near: &Reference, out: &mut Outcome) {
    let (a, b) = (&reference.joint, &candidate.joint);
    if (a.n, a.unstable) != (b.n, b.unstable) {
        out.failures.push(format!(
            "joint count: {} samples ({} unstable) against {} ({} unstable)",
            a.n, a.unstable, b.n, b.unstable
        ));
        return;
    }
    let allowed = near.joint.len() as u64;
    let pass = a.pass.abs_diff(b.pass);
    (out.deviations.joint_pass, out.deviations.joint_allowed) = (pass, allowed);
    if pass > allowed {
        out.failures.push(format!(
            "joint yield count {} against {}, {allowed} near a threshold allowed",
            a.pass, b.pass
        ));
    }
    let set = |j: &crate::stats::accumulator::JointCount| -> HashSet<(u64, u32)> {
        j.failing.iter().copied().collect()
    };
    let (fa, fb) = (set(a), set(b));
    let unexplained: Vec<_> = fa
        .symmetric_difference(&fb)
        .filter(|(i, _)| !near.joint.contains(i))
        .take(5)
        .collect();
    if !unexplained.is_empty() {
        out.failures.push(format!(
            "failing samples differ away from any threshold: {unexplained:?} ({} failing against {})",
            a.failing.len(),
            b.failing.len()
        ));
    }
}
