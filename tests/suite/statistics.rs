//! Statistics against closed forms. With φ ~ uniform(±a) the only factor, the
//! complex error at each frequency is a known function of φ, monotone on each side
//! of zero, so its quantiles, yields and mean follow by root finding and quadrature.

use crate::common::*;
use gyrotol::analysis::monte_carlo::{self, McResult, SamplingOverrides};
use gyrotol::engine::cpu::CpuBackend;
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

fn run(design: &str, samples: u64) -> McResult {
    let s = study(design, samples);
    let cpu = CpuBackend::new(None, None).unwrap();
    monte_carlo::run(&s, &cpu, SamplingOverrides::default(), &|_| {}).unwrap()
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

#[test]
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

#[test]
fn sobol_run_matches_the_closed_forms() {
    let n = 1u64 << 16;
    let r = run("sobol", n);
    // Quantiles: the histogram reports bin centres (≤ 0.2 %), and the stratified
    // draws put each rank within one of N strata.
    for (i, &f) in GRID.iter().enumerate() {
        let acc = &r.acc.frequencies[i];
        let m = |p: f64| metric(f, p);
        for q in [0.5, 0.9, 0.99, 0.9973] {
            let exact = quantile(&m, q);
            assert_rel(&format!("p{q} at {f} Hz"), acc.quantile(q), exact, 0.0025);
        }
        let (y, lo, hi) = acc.yield_interval();
        let exact = cdf(&m, MAX_ERROR);
        assert!(
            (y - exact).abs() <= 2.0 / n as f64,
            "yield at {f} Hz: {y} vs {exact}"
        );
        assert!(
            lo <= exact && exact <= hi,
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
    let bw = &r.acc.band_worst;
    for q in [0.5, 0.95, 0.9973] {
        assert_rel(
            &format!("band-worst p{q}"),
            bw.quantile(q),
            quantile(&band_worst, q),
            0.0025,
        );
    }
    let exact = cdf(&band_worst, MAX_ERROR);
    assert!(
        (bw.yield_interval().0 - exact).abs() <= 2.0 / n as f64,
        "headline yield {} vs {exact}",
        bw.yield_interval().0
    );
}

#[test]
fn plain_monte_carlo_is_within_its_sampling_error() {
    let n = 100_000u64;
    let r = run("mc", n);
    for (i, &f) in GRID.iter().enumerate() {
        let acc = &r.acc.frequencies[i];
        let m = |p: f64| metric(f, p);
        let exact = cdf(&m, MAX_ERROR);
        let (y, _, _) = acc.yield_interval();
        let sigma = (exact * (1.0 - exact) / n as f64)
            .sqrt()
            .max(1.0 / n as f64);
        assert!(
            (y - exact).abs() <= 4.5 * sigma,
            "yield at {f} Hz: {y} vs {exact} (σ {sigma:e})"
        );
        // DKW: the empirical CDF is within ε of F with probability 1 − 2e^{−2nε²}.
        let eps = (f64::ln(2.0 / 1e-6) / (2.0 * n as f64)).sqrt();
        for q in [0.5, 0.9] {
            let (lo, hi) = (quantile(&m, q - eps), quantile(&m, q + eps));
            let got = acc.quantile(q);
            assert!(
                got >= lo * 0.997 && got <= hi * 1.003,
                "p{q} at {f} Hz: {got} not in [{lo}, {hi}]"
            );
        }
    }
}

#[test]
fn latin_hypercube_run_matches_the_closed_forms() {
    let n = 50_000u64;
    let r = run("lhs", n);
    for (i, &f) in GRID.iter().enumerate() {
        let m = |p: f64| metric(f, p);
        let (y, _, _) = r.acc.frequencies[i].yield_interval();
        assert!((y - cdf(&m, MAX_ERROR)).abs() <= 2.0 / n as f64, "{f} Hz");
        assert_rel(
            &format!("p90 at {f} Hz"),
            r.acc.frequencies[i].quantile(0.9),
            quantile(&m, 0.9),
            0.0025,
        );
    }
}

#[test]
fn auto_sampling_stops_at_the_target_half_width() {
    let s = study("mc", 1);
    let cpu = CpuBackend::new(None, None).unwrap();
    let overrides = SamplingOverrides {
        samples: Some(Samples::Auto {
            half_width: 2e-3,
            max: 1 << 22,
        }),
        seed: None,
        design: Some(DesignName::Mc),
    };
    let r = monte_carlo::run(&s, &cpu, overrides, &|_| {}).unwrap();
    let (_, lo, hi) = r.acc.band_worst.yield_interval();
    assert!(0.5 * (hi - lo) <= 2e-3, "half-width {}", 0.5 * (hi - lo));
    assert!(r.samples < 1 << 22, "stopped early: {}", r.samples);
    // The round before was not yet precise enough: n/2 samples give a wider interval.
    let y = r.acc.band_worst.yield_interval().0;
    let half_before = 1.96 * (y * (1.0 - y) / (r.samples / 2) as f64).sqrt();
    assert!(half_before > 2e-3 * 0.95, "{half_before}");
}
