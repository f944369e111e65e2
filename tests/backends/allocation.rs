//! Allocation on every backend: a closed form for φ alone, monotone yields under
//! common random numbers, verification of the allocated sets. (The files of
//! kind = "allocate" are tested through the CLI in tests/suite/allocation.rs.)
//!
//! Tolerances: the search's own (rel_tol + 2/N) on both backends; the GPU's f32
//! metric moves a sample across the threshold only within 1e-6 of it, far
//! inside that. Monotonicity and repeatability are exact on both.

use crate::common::*;
use crate::{backend_tests, Target};
use gyrotol::analysis::allocation::{self, YieldOracle};
use gyrotol::model::transfer::ClosedLoop;
use gyrotol::stats::interval::{wilson, Z95};
use gyrotol::Study;

const T0_ARCMIN: f64 = 30.0;
const MAX_ERROR: f64 = 0.05;
const P: f64 = 0.99;
const N: u64 = 4096;
const REL_TOL: f64 = 0.005;

backend_tests! {
    each: [
        each_alone_finds_the_closed_form_tolerance_for_phi,
        yield_is_monotone_in_the_common_scale,
    ],
    // 10^6 samples a search step: minutes on a software GPU, seconds on the CPU.
    cpu_only: [each_alone_converges_to_the_exact_limit_as_the_samples_grow],
}

fn phi_only() -> Study {
    let text = format!(
        "[study]\nname = \"phi alone\"\nkind = \"allocate\"\nsamples = 8192\ndesign = \"sobol\"\nseed = 11\n\
         [grid]\nstart = \"5 Hz\"\nstop = \"100 Hz\"\npoints = 20\n\
         [defects]\nphi = {{ tol = \"{T0_ARCMIN} arcmin\", dist = \"uniform\" }}\n\
         [spec]\nmax_error = {MAX_ERROR}\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = {P}\n\
         [allocation]\nsamples = {N}\nverify_samples = 100000\nrel_tol = {REL_TOL}\n[sensitivity]\nsamples = 1024\n"
    );
    Study::parse(&text, "phi_alone.toml", "phi_alone").unwrap()
}

/// The band-worst complex error of φ alone: the largest over the band of
/// |(cos φ − 1) W_y0 − sin φ W_yy| / |W_y0|, exact trigonometry.
fn band_worst(study: &Study, phi: f64) -> f64 {
    study
        .grid
        .iter()
        .filter(|&&f| f >= 10.0)
        .map(|&f| {
            let cl = ClosedLoop::at(&study.gyro, f);
            (cl.w_yx * (phi.cos() - 1.0) - cl.w_yy * phi.sin()).norm() / cl.w_yx.norm()
        })
        .fold(0.0, f64::max)
}

fn root(g: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn each_alone_finds_the_closed_form_tolerance_for_phi(t: &Target) {
    let s = phi_only();
    // The roots of the band-worst error on each side of zero (it is monotone there).
    let plus = root(|p| band_worst(&s, p) - MAX_ERROR, 0.0, 0.5);
    let minus = root(|p| band_worst(&s, -p) - MAX_ERROR, 0.0, 0.5);
    assert!((band_worst(&s, plus) - MAX_ERROR).abs() < 1e-12);
    // φ uniform on ±T passes with probability Y(T) = (min(φ+, T) + min(φ−, T)) / 2T.
    let yield_of = |t: f64| (plus.min(t) + minus.min(t)) / (2.0 * t);
    // The spec is met when the Wilson 95 % lower bound of k passes in N reaches P:
    // the smallest such k fixes the yield the searches need.
    // The each-alone search ends at its refinement's samples.
    let needed_at = |n: u64| (0..=n).find(|&k| wilson(k, n, Z95).1 >= P).unwrap() as f64 / n as f64;
    let star = |needed: f64| {
        root(
            |t| needed - yield_of(t),
            plus.min(minus),
            10.0 * plus.max(minus),
        )
    };
    let a = allocation::allocate(&s, t.backend).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.refine_samples, 100_000 / 4);
    let alone = a.alone[0].scale * a.study_tolerance[0];
    let tol = REL_TOL + 2.0 / N as f64;
    assert_rel(
        "φ each alone vs closed form",
        alone,
        star(needed_at(a.refine_samples)),
        tol,
    );
    assert_rel(
        "φ jointly (the only factor)",
        a.joint.scale * a.study_tolerance[0],
        star(needed_at(N)),
        tol,
    );
    assert!(a.alone[0].bounded && a.alone[0].reachable);
    // The verification with a new seed meets the spec.
    let v = a.verify_alone[0].unwrap();
    assert!(v.verified && v.yield_lo >= P, "{v:?}");
    assert_ne!(v.seed, s.sampling.seed);
}

fn yield_is_monotone_in_the_common_scale(t: &Target) {
    let s = Study::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    )))
    .unwrap();
    let oracle = YieldOracle::new(&s, t.backend, 8192, 5);
    let n = s.defects.random().len();
    let mut last = f64::INFINITY;
    for lambda in [0.25, 0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0, 3.0] {
        let (y, lo, hi) = oracle.yield_at(&vec![lambda; n]).unwrap();
        assert!(y <= last, "yield rose from {last} to {y} at λ = {lambda}");
        assert!(lo <= y && y <= hi);
        // Deterministic: the same scales give the same yield.
        assert_eq!(oracle.yield_at(&vec![lambda; n]).unwrap().0, y);
        last = y;
    }
    assert!(last < 0.99, "large scales fail the spec: {last}");
}

/// φ alone, normal on ±T (T = 3σ), against the spec at 0.9973: the exact limit
/// is the σ at which P(−φ− ≤ φ ≤ φ+) = 0.9973.
fn phi_normal(samples: u64, verify_samples: u64) -> Study {
    let text = format!(
        "[study]\nname = \"phi normal\"\nkind = \"allocate\"\nsamples = 8192\ndesign = \"sobol\"\nseed = 3\n\
         [grid]\nstart = \"5 Hz\"\nstop = \"100 Hz\"\npoints = 20\n\
         [defects]\nphi = {{ tol = \"{T0_ARCMIN} arcmin\", dist = \"normal\" }}\n\
         [spec]\nmax_error = {MAX_ERROR}\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.9973\n\
         [allocation]\nsamples = {samples}\nverify_samples = {verify_samples}\nrel_tol = 0.002\n\
         [sensitivity]\nsamples = 1024\n"
    );
    Study::parse(&text, "phi_normal.toml", "phi_normal").unwrap()
}

fn each_alone_converges_to_the_exact_limit_as_the_samples_grow(t: &Target) {
    use gyrotol::sampling::distributions::normal::cdf;
    let s = phi_normal(20_000, 20_000);
    let plus = root(|p| band_worst(&s, p) - MAX_ERROR, 0.0, 0.5);
    let minus = root(|p| band_worst(&s, -p) - MAX_ERROR, 0.0, 0.5);
    let yield_of = |t: f64| {
        let sd = t / 3.0;
        cdf(plus / sd) - cdf(-minus / sd)
    };
    let exact = root(|t| 0.9973 - yield_of(t), 0.1 * plus.min(minus), 10.0 * plus);
    let limit = |study: &Study| {
        let a = allocation::allocate(study, t.backend).unwrap_or_else(|e| panic!("{e}"));
        let limit = a.alone[0].scale * a.study_tolerance[0];
        (limit, a)
    };
    // The old search (no refinement: 20 000 samples throughout) is a few per cent low.
    let (coarse, a) = limit(&s);
    assert_eq!(a.refine_samples, 20_000);
    let low = 1.0 - coarse / exact;
    assert!(low > 0.015, "coarse limit {coarse} vs exact {exact}: {low}");
    assert!(
        a.alone_conservatism[0].is_some_and(|c| c > 0.01),
        "{:?}",
        a.alone_conservatism
    );
    // Its last steps at 10^6 samples: within 1 % of the exact limit, and the
    // conservatism it states is about the gap that remains.
    let (fine, a) = limit(&phi_normal(20_000, 4_000_000));
    assert_eq!(a.refine_samples, 1_000_000);
    assert_rel("φ alone, refined, vs exact", fine, exact, 0.01);
    assert!(
        fine < exact * 1.002,
        "still conservative: {fine} vs {exact}"
    );
    let c = a.alone_conservatism[0].expect("a finite limit");
    assert!((0.0..0.01).contains(&c), "conservatism {c}");
    assert_rel(
        "point-estimate limit vs exact",
        a.alone_point[0] * a.study_tolerance[0],
        exact,
        0.005,
    );
    assert!(
        a.verify_alone[0].unwrap().verified,
        "{:?}",
        a.verify_alone[0]
    );
    eprintln!("exact {exact}, coarse {coarse} ({low:.4} low), refined {fine}, conservatism {c:.4}");
}
