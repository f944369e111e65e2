//! Statistics against closed forms. With φ ~ uniform(±a) the only factor, the
//! complex error at each frequency is a known function of φ, monotone on each side
//! of zero, so its quantiles, yields and mean follow by root finding and quadrature.
//!
//! On every backend. Tolerances per backend: the CPU's are those of the sampling
//! (bin centres within 0.2 % of a quantile, a stratified yield within 2/N). The
//! GPU evaluates the metric in f32 (relative error about 1e-6), which moves a
//! sample across a histogram bin edge or the yield threshold only when it lies
//! within that of it: a quantile may land one bin (0.27 % in m) further, so
//! 0.0025 + 0.0027 = 0.0052; a yield moves by at most the parity tolerance 1e-4
//! more; means and maxima keep 1e-3 (f32 tile sums are added in f64).

use crate::common::*;
use crate::{backend_tests, Target};
use gyrotol::analysis::monte_carlo::{self, McResult, SamplingOverrides};
use gyrotol::model::transfer::ClosedLoop;
use gyrotol::study::{DesignName, Samples};
use gyrotol::Study;

const A_DEG: f64 = 2.0;
const MAX_ERROR: f64 = 0.15;
const GRID: [f64; 5] = [5.0, 10.0, 30.0, 41.0, 80.0];
const BAND: (f64, f64) = (10.0, 80.0);

fn study(design: &str, samples: u64) -> Study {
    let text = format!(
        "[study]\nname = \"phi only\"\nkind = \"monte_carlo\"\nsamples = {samples}\nseed = 5\ndesign = \"{design}\"\n\
         [grid]\nhz = {GRID:?}\n[defects]\nphi = {{ dist = \"uniform\", min = \"-{A_DEG} deg\", max = \"{A_DEG} deg\" }}\n\
         [spec]\nmax_error = {MAX_ERROR}\nband = [\"{} Hz\", \"{} Hz\"]\nprobability = 0.9\n",
        BAND.0, BAND.1
    );
    Study::parse(&text, "phi_only.toml", "phi_only").unwrap()
}

backend_tests! {
    each: [
        sobol_run_matches_the_closed_forms,
        plain_monte_carlo_is_within_its_sampling_error,
        latin_hypercube_run_matches_the_closed_forms,
        auto_sampling_stops_at_the_target_half_width,
    ],
    plain: [the_metric_is_monotone_on_each_side_of_zero],
}

/// A quantile's relative tolerance: the CPU's 0.0025 (bin centre and strata), and one more bin on the GPU.
fn quantile_tol(t: &Target) -> f64 {
    t.pick(0.0025, 0.0052)
}

/// Extra allowance on a yield's deviation: none on the CPU, the parity tolerance on the GPU.
fn yield_slack(t: &Target) -> f64 {
    t.pick(0.0, 1e-4)
}

fn run(t: &Target, design: &str, samples: u64) -> McResult {
    let s = study(design, samples);
    monte_carlo::run(&s, t.backend, SamplingOverrides::default(), &|_| {})
        .unwrap_or_else(|e| panic!("{e}"))
}

/// |e(φ)| / |W_y0| = |(cos φ − 1) W_y0 − sin φ W_yy| / |W_y0|, exact trigonometry.
fn metric(f: f64, phi: f64) -> f64 {
    let cl = ClosedLoop::at(&mg4(), f);
    ((cl.w_yx * (phi.cos() - 1.0)) - cl.w_yy * phi.sin()).norm() / cl.w_yx.norm()
}

fn band_worst(phi: f64) -> f64 {
    GRID.iter()
        .filter(|&&f| f >= BAND.0 && f <= BAND.1)
        .map(|&f| metric(f, phi))
        .fold(0.0, f64::max)
}

fn bisect(mut lo: f64, mut hi: f64, g: impl Fn(f64) -> f64) -> f64 {
    // g(lo) ≤ 0 ≤ g(hi)
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// P(m(φ) ≤ x) for φ uniform on [−a, a], m monotone on each side of zero.
fn cdf(m: &dyn Fn(f64) -> f64, x: f64) -> f64 {
    let a = deg(A_DEG);
    let plus = if m(a) <= x {
        a
    } else {
        bisect(0.0, a, |p| m(p) - x)
    };
    let minus = if m(-a) <= x {
        -a
    } else {
        -bisect(0.0, a, |p| m(-p) - x)
    };
    (plus - minus) / (2.0 * a)
}

fn quantile(m: &dyn Fn(f64) -> f64, q: f64) -> f64 {
    let a = deg(A_DEG);
    let top = m(a).max(m(-a));
    bisect(0.0, top, |x| cdf(m, x) - q)
}

fn mean(m: &dyn Fn(f64) -> f64) -> f64 {
    // Simpson on [−a, a].
    let a = deg(A_DEG);
    let n = 4000;
    let h = 2.0 * a / n as f64;
    let s: f64 = (0..=n)
        .map(|i| {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * m(-a + i as f64 * h)
        })
        .sum();
    s * h / 3.0 / (2.0 * a)
}

fn the_metric_is_monotone_on_each_side_of_zero() {
    let a = deg(A_DEG);
    for &f in &GRID {
        let side = |sign: f64| {
            (1..=200)
                .map(|i| metric(f, sign * a * i as f64 / 200.0))
                .collect::<Vec<_>>()
        };
        for s in [side(1.0), side(-1.0)] {
            assert!(s.windows(2).all(|w| w[1] > w[0]), "{f} Hz");
        }
    }
}

fn sobol_run_matches_the_closed_forms(t: &Target) {
    let n = 1u64 << 16;
    let r = run(t, "sobol", n);
    // Quantiles: the histogram reports bin centres (≤ 0.2 %), and the stratified
    // draws put each rank within one of N strata.
    for (i, &f) in GRID.iter().enumerate() {
        let acc = &r.acc.specs[0].frequencies[i];
        let m = |p: f64| metric(f, p);
        for q in [0.5, 0.9, 0.99, 0.9973] {
            let exact = quantile(&m, q);
            assert_rel(
                &format!("p{q} at {f} Hz"),
                acc.quantile(q),
                exact,
                quantile_tol(t),
            );
        }
        let (y, lo, hi) = acc.yield_interval();
        let exact = cdf(&m, MAX_ERROR);
        assert!(
            (y - exact).abs() <= 2.0 / n as f64 + yield_slack(t),
            "yield at {f} Hz: {y} vs {exact}"
        );
        assert!(
            lo - yield_slack(t) <= exact && exact <= hi + yield_slack(t),
            "{f} Hz: {exact} not in [{lo}, {hi}] (estimate {y})"
        );
        assert_rel(&format!("mean at {f} Hz"), acc.mean(), mean(&m), 1e-3);
        assert_rel(
            &format!("max at {f} Hz"),
            acc.max(),
            metric(f, deg(A_DEG)).max(metric(f, -deg(A_DEG))),
            1e-3,
        );
    }
    let bw = &r.acc.specs[0].band_worst;
    for q in [0.5, 0.95, 0.9973] {
        assert_rel(
            &format!("band-worst p{q}"),
            bw.quantile(q),
            quantile(&band_worst, q),
            quantile_tol(t),
        );
    }
    let exact = cdf(&band_worst, MAX_ERROR);
    assert!(
        (bw.yield_interval().0 - exact).abs() <= 2.0 / n as f64 + yield_slack(t),
        "headline yield {} vs {exact}",
        bw.yield_interval().0
    );
}

fn plain_monte_carlo_is_within_its_sampling_error(t: &Target) {
    let n = 100_000u64;
    let r = run(t, "mc", n);
    for (i, &f) in GRID.iter().enumerate() {
        let acc = &r.acc.specs[0].frequencies[i];
        let m = |p: f64| metric(f, p);
        let exact = cdf(&m, MAX_ERROR);
        let (y, _, _) = acc.yield_interval();
        let sigma = (exact * (1.0 - exact) / n as f64)
            .sqrt()
            .max(1.0 / n as f64);
        assert!(
            (y - exact).abs() <= 4.5 * sigma + yield_slack(t),
            "yield at {f} Hz: {y} vs {exact} (σ {sigma:e})"
        );
        // DKW: the empirical CDF is within ε of F with probability 1 − 2e^{−2nε²}.
        let eps = (f64::ln(2.0 / 1e-6) / (2.0 * n as f64)).sqrt();
        for q in [0.5, 0.9] {
            let (lo, hi) = (quantile(&m, q - eps), quantile(&m, q + eps));
            let got = acc.quantile(q);
            assert!(
                got >= lo * (1.0 - t.pick(0.003, 0.0057))
                    && got <= hi * (1.0 + t.pick(0.003, 0.0057)),
                "p{q} at {f} Hz: {got} not in [{lo}, {hi}]"
            );
        }
    }
}

fn latin_hypercube_run_matches_the_closed_forms(t: &Target) {
    let n = 50_000u64;
    let r = run(t, "lhs", n);
    for (i, &f) in GRID.iter().enumerate() {
        let m = |p: f64| metric(f, p);
        let (y, _, _) = r.acc.specs[0].frequencies[i].yield_interval();
        assert!(
            (y - cdf(&m, MAX_ERROR)).abs() <= 2.0 / n as f64 + yield_slack(t),
            "{f} Hz"
        );
        assert_rel(
            &format!("p90 at {f} Hz"),
            r.acc.specs[0].frequencies[i].quantile(0.9),
            quantile(&m, 0.9),
            quantile_tol(t),
        );
    }
}

fn auto_sampling_stops_at_the_target_half_width(t: &Target) {
    let s = study("mc", 1);
    let overrides = SamplingOverrides {
        samples: Some(Samples::Auto {
            half_width: 2e-3,
            max: 1 << 22,
        }),
        seed: None,
        design: Some(DesignName::Mc),
    };
    let r = monte_carlo::run(&s, t.backend, overrides, &|_| {}).unwrap_or_else(|e| panic!("{e}"));
    let (_, lo, hi) = r.acc.specs[0].band_worst.yield_interval();
    assert!(0.5 * (hi - lo) <= 2e-3, "half-width {}", 0.5 * (hi - lo));
    assert!(r.samples < 1 << 22, "stopped early: {}", r.samples);
    // The round before was not yet precise enough: n/2 samples give a wider interval.
    let y = r.acc.specs[0].band_worst.yield_interval().0;
    let half_before = 1.96 * (y * (1.0 - y) / (r.samples / 2) as f64).sqrt();
    assert!(half_before > 2e-3 * 0.95, "{half_before}");
}
