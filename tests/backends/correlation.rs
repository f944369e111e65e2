//! Correlated inputs (docs/model.md §13) on both backends: the drawn samples
//! carry the correlations asked (normal marginals: the Pearson coefficient;
//! others: their normal scores'), a factor in no pair keeps its draws bit for
//! bit, the GPU's copula (`designs.wgsl: correlate`) gives the CPU's values,
//! and the Sobol' indices of a correlated group are one input's.

use crate::{backend_tests, Target};
use gyrotol::engine::plan::Plan;
use gyrotol::engine::sensitivity::SensitivityPlan;
use gyrotol::sampling::distributions::normal::inverse_cdf;
use gyrotol::study::Study;

backend_tests! {
    plain: [
        drawn_correlations_are_the_asked_ones,
        a_factor_in_no_pair_keeps_its_draws,
    ],
    gpu_only: [gpu_copula_gives_the_cpu_values, a_lots_correlated_rotor_on_the_gpu],
    each: [a_correlated_group_is_one_sobol_input],
}

const N: u64 = 100_000;

fn study(correlation: &str) -> Study {
    let text = format!(
        "[study]\nname = \"c\"\nkind = \"monte_carlo\"\nsamples = {N}\n\
         [grid]\nhz = [10, 50]\n\
         [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
         alpha1 = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
         alpha2 = {{ tol = \"10 arcmin\", dist = \"uniform\" }}\n\
         d = {{ dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }}\n\
         dz = {{ tol = \"0.37 um\", dist = \"normal\" }}\n\
         [spec]\nmax_error = \"30 %\"\nprobability = 0.9\n{correlation}"
    );
    Study::parse(&text, "c.toml", "c").unwrap_or_else(|e| panic!("{e}"))
}

const PAIRS: &str = "[correlation]\n\"phi, alpha1\" = 0.6\n\"alpha2, d\" = -0.4\n";

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    sxy / (sxx * syy).sqrt()
}

/// The normal score Φ⁻¹(F(x)) of a uniform value on [lo, hi].
fn uniform_score(x: f64, lo: f64, hi: f64) -> f64 {
    inverse_cdf(((x - lo) / (hi - lo)).clamp(1e-12, 1.0 - 1e-12))
}

/// The factors in the order `carried` reads them.
const ORDER: [&str; 5] = ["phi", "alpha1", "alpha2", "d", "dz"];

/// Per factor of ORDER, its values over `n` samples (`values`: a sample's
/// values in the plan's order of random factors).
fn columns(p: &Plan, n: u64, values: impl Fn(u64) -> Vec<f64>) -> Vec<Vec<f64>> {
    let at: Vec<usize> = ORDER
        .iter()
        .map(|k| p.random.iter().position(|r| r.factor.key() == *k).unwrap())
        .collect();
    let mut cols: Vec<Vec<f64>> = (0..5).map(|_| Vec::with_capacity(n as usize)).collect();
    for i in 0..n {
        let v = values(i);
        for (c, &j) in cols.iter_mut().zip(&at) {
            c.push(v[j]);
        }
    }
    cols
}

/// The correlations the samples carry: (phi, alpha1) Pearson, (alpha2, d)
/// of their normal scores, (phi, dz) Pearson (not asked: 0).
fn carried(cols: &[Vec<f64>]) -> (f64, f64, f64) {
    let a = 10f64.to_radians() / 60.0;
    let s2: Vec<f64> = cols[2].iter().map(|&x| uniform_score(x, -a, a)).collect();
    let sd: Vec<f64> = cols[3]
        .iter()
        .map(|&x| uniform_score(x, 0.0, 0.005))
        .collect();
    (
        pearson(&cols[0], &cols[1]),
        pearson(&s2, &sd),
        pearson(&cols[0], &cols[4]),
    )
}

/// Three standard errors of a correlation estimate from N samples, about 0.01.
const WITHIN: f64 = 3.0 / 316.0;

fn check(what: &str, (r01, r23, r04): (f64, f64, f64)) {
    assert!((r01 - 0.6).abs() < WITHIN, "{what}: phi–alpha1 {r01}");
    assert!((r23 + 0.4).abs() < WITHIN, "{what}: alpha2–d scores {r23}");
    assert!(r04.abs() < WITHIN, "{what}: phi–dz {r04}");
}

fn drawn_correlations_are_the_asked_ones() {
    let s = study(PAIRS);
    let p = Plan::new(&s, N, 5, s.sampling.design).unwrap();
    check("cpu", carried(&columns(&p, N, |i| p.values(i))));
}

fn a_factor_in_no_pair_keeps_its_draws() {
    let (s, plain) = (study(PAIRS), study(""));
    let p = Plan::new(&s, N, 5, s.sampling.design).unwrap();
    let q = Plan::new(&plain, N, 5, plain.sampling.design).unwrap();
    let dz = p
        .random
        .iter()
        .position(|r| r.factor.key() == "dz")
        .unwrap();
    for i in 0..1000 {
        let (a, b) = (p.values(i), q.values(i));
        assert_eq!(a[dz].to_bits(), b[dz].to_bits(), "dz of sample {i}");
        // The first factor of the plan is phi, the first of its pair: its row
        // of L is (1, 0, …), so it keeps its draw too.
        assert_eq!(a[0].to_bits(), b[0].to_bits(), "phi of sample {i}");
    }
}

fn gpu_copula_gives_the_cpu_values(t: &Target) {
    let s = study(PAIRS);
    let p = Plan::new(&s, N, 5, s.sampling.design).unwrap();
    let count = 20_000u32;
    let got = t.gpu().dump_values(&p, 0, count).unwrap();
    let k = p.random.len();
    let mut worst: f64 = 0.0;
    for i in 0..count as usize {
        for (d, c) in p.values(i as u64).into_iter().enumerate() {
            let g = got[i * k + d] as f64;
            let scale = c.abs().max(p.random[d].distribution.tolerance());
            worst = worst.max((c - g).abs() / scale);
        }
    }
    // erfc in f32 (1.2e-7) through the inverse CDFs' f32 arithmetic.
    assert!(worst < 2e-5, "worst relative difference {worst:.2e}");
    let cols = columns(&p, count as u64, |i| {
        (0..k).map(|d| got[i as usize * k + d] as f64).collect()
    });
    let (r01, r23, _) = carried(&cols);
    let within = 3.0 / (count as f64).sqrt();
    assert!(
        (r01 - 0.6).abs() < within && (r23 + 0.4).abs() < within,
        "{r01} {r23}"
    );
}

fn a_correlated_group_is_one_sobol_input(t: &Target) {
    let s = study(PAIRS);
    let sp = SensitivityPlan::new(&s, 8192, 3, s.sampling.design).unwrap();
    let key = |i: usize| sp.plan.random[i].factor.key();
    let at = |k: &str| (0..5).find(|&i| key(i) == k).unwrap();
    let g = |k: &str| sp.plan.groups[at(k)];
    assert!(g("phi") == g("alpha1") && g("alpha2") == g("d"));
    assert!(g("phi") != g("d") && g("dz") != g("phi") && g("dz") != g("d"));
    assert_eq!(sp.inputs, 3);
    let mut sums = sp.new_sums();
    t.backend
        .evaluate_sensitivity(&sp, 0..8192, &mut sums)
        .unwrap();
    let r = gyrotol::analysis::sensitivity::estimate(&sp, &sums, 20, 3);
    for per_spec in &r.band_worst {
        // phi and alpha1 show one input's indices, as alpha2 and d do.
        assert_eq!(per_spec[at("phi")], per_spec[at("alpha1")]);
        assert_eq!(per_spec[at("alpha2")], per_spec[at("d")]);
        assert_ne!(per_spec[at("phi")], per_spec[at("dz")]);
    }
}

/// One rotor's H and A, correlated: the lot's draws (lot.wgsl `lot_gyro`)
/// go through the copula as the installation's do.
fn a_lots_correlated_rotor_on_the_gpu(t: &Target) {
    let text = format!(
        "[study]\nname = \"c\"\nkind = \"monte_carlo\"\nsamples = {N}\n\
         [gyro]\npreset = \"MG-4\"\nangular_momentum = {{ tol = \"2 %\", dist = \"normal\" }}\n\
         inertia = {{ tol = \"3 %\", dist = \"normal\" }}\n[grid]\nhz = [10, 50]\n\
         [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
         [spec]\nmax_error = \"30 %\"\nprobability = 0.9\n\
         [correlation]\n\"angular_momentum, inertia\" = 0.8\n"
    );
    let s = Study::parse(&text, "c.toml", "c").unwrap_or_else(|e| panic!("{e}"));
    let p = Plan::new(&s, N, 5, s.sampling.design).unwrap();
    assert!(p.per_sample_gyro);
    let count = 20_000u32;
    let got = t.gpu().dump_values(&p, 0, count).unwrap();
    let k = p.random.len();
    let at = |key: &str| p.random.iter().position(|r| r.factor.key() == key).unwrap();
    let (h, a) = (at("angular_momentum"), at("inertia"));
    let mut worst: f64 = 0.0;
    let (mut gh, mut ga) = (Vec::new(), Vec::new());
    for i in 0..count as usize {
        let cpu = p.values(i as u64);
        for (d, c) in cpu.iter().enumerate() {
            let g = got[i * k + d] as f64;
            worst = worst.max((c - g).abs() / c.abs().max(p.random[d].distribution.tolerance()));
        }
        gh.push(got[i * k + h] as f64);
        ga.push(got[i * k + a] as f64);
    }
    assert!(worst < 2e-5, "worst relative difference {worst:.2e}");
    // Normal marginals: the Pearson coefficient is the one asked.
    let r = pearson(&gh, &ga);
    assert!((r - 0.8).abs() < 3.0 / (count as f64).sqrt(), "{r}");
}
