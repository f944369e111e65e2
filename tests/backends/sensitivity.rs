//! The Sobol' indices of the gyro model on every backend (the estimators on
//! functions with analytic indices, which need no backend, are in
//! tests/suite/sensitivity.rs), and the GPU's indices against the CPU's.
//!
//! Tolerances: the CPU's are the model's (phi dominates, the offset alone
//! matters least, intervals ordered); the GPU (f32 pick-and-freeze sums) is held
//! to the same, and GPU-only, each estimate within the other backend's
//! bootstrap interval.

use crate::{backend_tests, Target};
use gyrotol::engine::sensitivity::SensitivityPlan;
use gyrotol::engine::Backend;
use gyrotol::study::DesignName;
use gyrotol::Study;

backend_tests! {
    each: [gyro_indices_per_frequency_and_band_worst],
    gpu_only: [cpu_and_gpu_indices_agree_within_their_intervals],
}

fn small_study() -> Study {
    let text = "[study]\nname = \"s\"\nkind = \"allocate\"\ndesign = \"sobol\"\n[grid]\nstart = \"5 Hz\"\nstop = \"100 Hz\"\npoints = 20\n\
                [defects]\nphi = { tol = \"20 arcmin\", dist = \"uniform\" }\nd = { dist = \"uniform\", min = \"0 mm\", max = \"10 mm\" }\n\
                alpha1 = { tol = \"3 deg\", dist = \"normal\" }\nsigma_z = { tol = \"3000 deg/h/g\", dist = \"normal\" }\n\
                [spec]\nmax_error = \"10 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n[sensitivity]\nsamples = 2048\nbootstrap = 200\n";
    Study::parse(text, "s.toml", "s").unwrap_or_else(|e| panic!("{e}"))
}

fn gyro_indices_per_frequency_and_band_worst(t: &Target) {
    let s = small_study();
    let r = gyrotol::analysis::sensitivity::run(&s, t.backend, 3).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.by_frequency.len(), 20);
    assert_eq!(r.band_worst.len(), 4);
    // phi dominates (the seed's conclusion); the offset alone matters least.
    let bw = &r.band_worst;
    assert!(bw[0].st > 0.5, "{bw:?}");
    assert!(bw[1].st < bw[0].st && bw[1].st < 0.05, "{bw:?}");
    for per in &r.by_frequency {
        for e in per {
            assert!(e.s1_lo <= e.s1_hi && e.st_lo <= e.st_hi);
        }
    }
}

fn cpu_and_gpu_indices_agree_within_their_intervals(t: &Target) {
    let gpu = t.gpu();
    let cpu = gyrotol::engine::cpu::CpuBackend::new(None, None).unwrap();
    let s = small_study();
    let sp = SensitivityPlan::new(&s, 2048, 3, DesignName::Sobol).unwrap();
    let mut a = sp.new_sums();
    let mut b = sp.new_sums();
    cpu.evaluate_sensitivity(&sp, 0..2048, &mut a).unwrap();
    gpu.evaluate_sensitivity(&sp, 0..2048, &mut b)
        .unwrap_or_else(|e| panic!("{e}"));
    let ca = gyrotol::analysis::sensitivity::estimate(&sp, &a, 200, 3);
    let gb = gyrotol::analysis::sensitivity::estimate(&sp, &b, 200, 3);
    let mut bad = Vec::new();
    let outputs = ca
        .by_frequency
        .iter()
        .chain(std::iter::once(&ca.band_worst))
        .zip(
            gb.by_frequency
                .iter()
                .chain(std::iter::once(&gb.band_worst)),
        );
    for (o, (c, g)) in outputs.enumerate() {
        for (i, (c, g)) in c.iter().zip(g).enumerate() {
            let within = |x: f64, lo: f64, hi: f64| x >= lo - 1e-9 && x <= hi + 1e-9;
            if !(within(g.s1, c.s1_lo, c.s1_hi)
                && within(g.st, c.st_lo, c.st_hi)
                && within(c.st, g.st_lo, g.st_hi))
            {
                bad.push(format!("output {o} factor {i}: cpu S1 {:.5} [{:.5}, {:.5}] ST {:.5} [{:.5}, {:.5}]; gpu S1 {:.5} ST {:.5}", c.s1, c.s1_lo, c.s1_hi, c.st, c.st_lo, c.st_hi, g.s1, g.st));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} disagreements, first:\n{}",
        bad.len(),
        bad.iter().take(6).cloned().collect::<Vec<_>>().join("\n")
    );
}
