//! Measurement noise (docs/model.md §14) on every backend: a noise-only yield
//! is Rayleigh's at each frequency and their product over the band; and on the
//! GPU, its noisy φ̂ and errors sample by sample against the CPU's
//! (`Plan::sample`, `Plan::measured_error`), then a noisy run's statistics.
//!
//! The GPU draws the CPU's Philox words bit for bit and forms the normals in
//! f32: −2 ln u within a few ULP (noise.wgsl), so each normal is within about
//! 1e-6 of the CPU's, relative to its magnitude plus one. The tolerance of a
//! noisy error adds that, times σ, to the stage tolerance of its terms.

use crate::gpu_parity::{check_parity_within, plan, ParityTolerance};
use crate::sensitivity::{cpu_against_gpu, report, small_study_text};
use crate::stages::{COUNT, ERROR_TOL};
use crate::{backend_tests, Target};
use gyrotol::analysis::monte_carlo::{self, SamplingOverrides};
use gyrotol::engine::sensitivity::SensitivityPlan;
use gyrotol::model::C64;
use gyrotol::study::DesignName;
use gyrotol::Study;

backend_tests! {
    each: [
        a_noise_only_yield_is_rayleigh_at_each_frequency_and_their_product_over_the_band,
        noise_takes_its_share_of_the_variance_from_the_factors_indices,
    ],
    gpu_only: [
        noisy_phi_hat_and_errors_match_the_cpu_sample_by_sample,
        noisy_statistics_match_the_cpu,
        noisy_sobol_sums_match_the_cpu,
    ],
}

const DEG: f64 = std::f64::consts::PI / 180.0;

/// σ of each part of the noise in units of W, from MODEL.md §11 directly:
/// √G / (Ω0 √T) with √G the density in rad/s/√Hz.
fn sigma(density_deg_s: f64, amplitude_deg_s: f64, dwell_s: f64) -> f64 {
    density_deg_s * DEG / (amplitude_deg_s * DEG * dwell_s.sqrt())
}

/// A binomial proportion's 5 standard errors about p, plus `slack`.
fn within_binomial(what: &str, observed: f64, p: f64, n: u64, slack: f64) {
    let se = (p * (1.0 - p) / n as f64).sqrt();
    assert!(
        (observed - p).abs() <= 5.0 * se + slack + 1e-12,
        "{what}: {observed} against {p} (5 s.e. = {})",
        5.0 * se
    );
}

fn a_noise_only_yield_is_rayleigh_at_each_frequency_and_their_product_over_the_band(t: &Target) {
    let n = 100_000;
    let text = format!(
        "[study]\nname = \"noise\"\nkind = \"monte_carlo\"\nsamples = {n}\nseed = 5\n\
         [grid]\nhz = [2, 10, 40]\n[bench]\namplitude = \"50 deg/s\"\ndwell = \"4 s\"\n\
         [noise]\ndensity = \"0.05 deg/s/sqrt(Hz)\"\n\
         [spec]\nmax_error = \"0.8 %\"\nband = [\"10 Hz\", \"40 Hz\"]\nprobability = 0.5\n"
    );
    let study = Study::parse(&text, "noise.toml", "noise").expect("a valid study");
    let r = monte_carlo::run(&study, t.backend, SamplingOverrides::default(), &|_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    // f32 moves a sample across the threshold only within 1e-6 of it.
    let slack = t.pick(0.0, 1e-4);
    let s = sigma(0.05, 50.0, 4.0);
    let eps = 0.008;
    let mut band = 1.0;
    for (fi, &f) in [2.0, 10.0, 40.0].iter().enumerate() {
        // P(|n| ≤ ε|W_y0|) for n with independent N(0, σ²) parts.
        let w = r.plan.w_y0[fi].norm();
        let p = 1.0 - (-(eps * w).powi(2) / (2.0 * s * s)).exp();
        let (y, _, _) = r.acc.specs[0].frequencies[fi].yield_interval();
        within_binomial(&format!("yield at {f} Hz"), y, p, n, slack);
        if f >= 10.0 {
            band *= p;
        }
    }
    // Independent draws per frequency: the band-worst yield is the product.
    let (y, _, _) = r.acc.specs[0].band_worst.yield_interval();
    within_binomial("band-worst yield", y, band, n, slack);
    assert!(
        band > 0.2 && band < 0.9,
        "a yield that tests something: {band}"
    );
}

/// φ over ±3° with a random reference gain and delay (the per-sample reference
/// ratio), the axis-corrected reduction at 1 Hz, and noise whose σ at each
/// frequency is near the installation's error: every branch noise enters.
fn noisy_study(samples: u64) -> Study {
    let text = format!(
        "[study]\nname = \"noisy\"\nkind = \"monte_carlo\"\nsamples = {samples}\nseed = 3\n\
         [grid]\nhz = [2, 10, 25, 40, 80]\n\
         [bench]\namplitude = \"50 deg/s\"\ndwell = \"4 s\"\ncalibration_dwell = \"20 s\"\n\
         [defects]\nphi = {{ tol = \"3 deg\", dist = \"uniform\" }}\n\
         kappa = {{ tol = \"0.2 %\", dist = \"normal\" }}\n\
         tau = {{ dist = \"uniform\", min = \"0 ms\", max = \"0.01 ms\" }}\n\
         [noise]\ndensity = \"0.05 deg/s/sqrt(Hz)\"\n\
         [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n\
         [spec]\nmax_error = \"1.5 %\"\nband = [\"10 Hz\", \"80 Hz\"]\nprobability = 0.5\n"
    );
    Study::parse(&text, "noisy.toml", "noisy").unwrap_or_else(|e| panic!("{e}"))
}

fn noisy_phi_hat_and_errors_match_the_cpu_sample_by_sample(t: &Target) {
    let p = plan(&noisy_study(5000), 5000);
    let noise = p.noise.as_ref().expect("a noisy plan");
    let start = 1234u64;
    let samples: Vec<_> = (0..COUNT as u64).map(|i| p.sample(start + i)).collect();
    let mut bad = Vec::new();
    // φ̂: the f32 sums of the calibration outputs, their noise and atan2.
    let got = t.gpu().dump_coefficients(&p, start, COUNT).unwrap();
    let (sy, sx) = noise.calibration[0];
    let w_xx = p.correction.as_ref().unwrap().calibration[0].1.w.re.abs();
    for (i, (s, g)) in samples.iter().zip(&got).enumerate() {
        let c = s.coefficients.phi_hat;
        // 2e-6 of φ̂ (reduction.rs PHI_TOL) and 1e-5 of the noise's share, 7σ/|Re W_xx|.
        let tol = 2e-6 * c.abs().max(1e-3) + 1e-5 * 7.0 * (sy + sx) / w_xx;
        if (c - g.phi_hat as f64).abs() > tol {
            bad.push(format!(
                "sample {}: phi_hat cpu {c:.9e} gpu {:.9e} tol {tol:.2e}",
                start + i as u64,
                g.phi_hat
            ));
        }
    }
    // e^c at every frequency: the terms' rounding, the noise's (1e-5 of 7σ of
    // each output) and Δφ̂ times |x̂|.
    for fi in 0..p.freqs.len() {
        let got = t.gpu().dump_error(&p, fi, start, COUNT).unwrap();
        let fb = p.basis_at(None, fi);
        let k = p.terms.len();
        let corr = p.correction.as_ref().unwrap();
        for (i, (s, g)) in samples.iter().zip(&got).enumerate() {
            let c = &s.coefficients;
            let e = p.measured_error(c, &fb, fi, s.index);
            let terms: f64 = (0..k)
                .map(|t| (fb.y[t] * c.a[t]).norm() + (fb.x[t] * c.a[t]).norm())
                .sum::<f64>()
                + p.w_y0[fi].norm();
            let x_hat = corr.w_xx[fi].norm() + 7.0 * noise.x[fi];
            let tol = ERROR_TOL * terms
                + 1e-5 * 7.0 * (noise.y[fi] + noise.x[fi])
                + (2e-6 * c.phi_hat.abs().max(1e-3) + 1e-5 * 7.0 * (sy + sx) / w_xx) * x_hat;
            let d = (e - C64::new(g.re as f64, g.im as f64)).norm();
            if d > tol {
                bad.push(format!(
                    "{} Hz sample {}: e cpu {e:.9e} gpu ({:.9e}, {:.9e}) |diff| {d:.2e} tol {tol:.2e}",
                    p.freqs[fi],
                    start + i as u64,
                    g.re,
                    g.im
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} of the noisy stage values differ:\n{}",
        bad.len(),
        bad[..bad.len().min(20)].join("\n")
    );
}

fn noisy_statistics_match_the_cpu(t: &Target) {
    let p = plan(&noisy_study(12_007), 12_007);
    check_parity_within(t.gpu(), &p, 0..12_007, ParityTolerance::GPU);
}

/// The sensitivity tests' small allocation study with noise of `density`
/// (deg/s/√Hz) over a 2 s dwell, under the axis-corrected reduction (noise in
/// φ̂ and at every frequency).
fn noisy_allocation(density: f64) -> Study {
    let text = small_study_text().replace(
        "[spec]",
        &format!(
            "[bench]\ndwell = \"2 s\"\n[noise]\ndensity = \"{density} deg/s/sqrt(Hz)\"\n\
             [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"5 Hz\"]\n[spec]"
        ),
    );
    Study::parse(&text, "noisy_s.toml", "noisy_s").unwrap_or_else(|e| panic!("{e}"))
}

/// Noise is held common to the pick-and-freeze matrices (drawn at the base
/// sample's index), so it is no factor's: the factors' total indices of the
/// band-worst error sum to about 1 without noise and fall as noise takes the
/// variance (by Var(Y) = Var(E[Y|X]) + E[Var(Y|X)], the factors' share is at
/// most the first term).
fn noise_takes_its_share_of_the_variance_from_the_factors_indices(t: &Target) {
    let total = |density: f64| -> f64 {
        let s = noisy_allocation(density);
        let r =
            gyrotol::analysis::sensitivity::run(&s, t.backend, 3).unwrap_or_else(|e| panic!("{e}"));
        r.band_worst[0].iter().map(|e| e.st).sum()
    };
    let (quiet, loud) = (total(1e-6), total(0.5));
    assert!(quiet > 0.9, "Σ ST without noise to speak of: {quiet}");
    assert!(loud < 0.5, "Σ ST when noise dominates: {loud}");
}

fn noisy_sobol_sums_match_the_cpu(t: &Target) {
    let s = noisy_allocation(0.05);
    let sp = SensitivityPlan::new(&s, 2048, 3, DesignName::Sobol).unwrap();
    let (bad, dev, _) = cpu_against_gpu(t, &sp, 2048);
    report(&bad);
    assert!(dev[0] < 1e-3 && dev[1] < 1e-3, "{dev:?}");
}
