//! The Sobol' indices of the gyro model on every backend (the estimators on
//! functions with analytic indices, which need no backend, are in
//! tests/suite/sensitivity.rs), and the GPU's indices against the CPU's.
//!
//! Tolerances: the CPU's are the model's (phi dominates, the offset alone
//! matters least, intervals ordered); the GPU (f32 pick-and-freeze sums) is held
//! to the same, and GPU-only, each estimate within the other backend's
//! bootstrap interval.

use crate::{backend_tests, Target};
use gyrotol::analysis::sensitivity::SensitivityResult;
use gyrotol::engine::sensitivity::SensitivityPlan;
use gyrotol::engine::Backend;
use gyrotol::stats::sobol_indices::SobolEstimate;
use gyrotol::study::DesignName;
use gyrotol::Study;

backend_tests! {
    each: [gyro_indices_per_frequency_and_band_worst],
    gpu_only: [cpu_and_gpu_indices_agree_within_their_intervals, two_specs_and_the_joint_output_agree],
}

pub fn small_study_text() -> &'static str {
    "[study]\nname = \"s\"\nkind = \"allocate\"\ndesign = \"sobol\"\n[grid]\nstart = \"5 Hz\"\nstop = \"100 Hz\"\npoints = 20\n\
                [defects]\nphi = { tol = \"20 arcmin\", dist = \"uniform\" }\nd = { dist = \"uniform\", min = \"0 mm\", max = \"10 mm\" }\n\
                alpha1 = { tol = \"3 deg\", dist = \"normal\" }\nsigma_z = { tol = \"3000 deg/h/g\", dist = \"normal\" }\n\
                [spec]\nmax_error = \"10 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n[sensitivity]\nsamples = 2048\nbootstrap = 200\n"
}

fn small_study() -> Study {
    Study::parse(small_study_text(), "s.toml", "s").unwrap_or_else(|e| panic!("{e}"))
}

fn gyro_indices_per_frequency_and_band_worst(t: &Target) {
    let s = small_study();
    let r = gyrotol::analysis::sensitivity::run(&s, t.backend, 3).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.by_frequency.len(), 1);
    assert_eq!(r.by_frequency[0].len(), 20);
    assert_eq!(r.band_worst[0].len(), 4);
    assert_eq!(r.joint.len(), 4);
    // phi dominates (the seed's conclusion); the offset alone matters least.
    let bw = &r.band_worst[0];
    assert!(bw[0].st > 0.5, "{bw:?}");
    assert!(bw[1].st < bw[0].st && bw[1].st < 0.05, "{bw:?}");
    for per in &r.by_frequency[0] {
        for e in per {
            assert!(e.s1_lo <= e.s1_hi && e.st_lo <= e.st_hi);
        }
    }
}

/// Every output's estimates, in `SensitivityPlan::outputs` order: per spec and
/// frequency, per spec the band-worst, the joint failure.
fn outputs(r: &SensitivityResult) -> Vec<&Vec<SobolEstimate>> {
    r.by_frequency
        .iter()
        .flatten()
        .chain(&r.band_worst)
        .chain(std::iter::once(&r.joint))
        .collect()
}

/// CPU and GPU sums of the same plan, estimated; returns the disagreements
/// (each estimate within the other backend's bootstrap interval) and the largest
/// |S1| and |ST| differences outside the joint output and of the joint output.
pub fn cpu_against_gpu(
    t: &Target,
    sp: &SensitivityPlan,
    n: u64,
) -> (Vec<String>, [f64; 2], [f64; 2]) {
    cpu_against_gpu_within(t, sp, n, 1e-9)
}

/// The same, an estimate "within" an interval to `slack` (absolute, in index units).
pub fn cpu_against_gpu_within(
    t: &Target,
    sp: &SensitivityPlan,
    n: u64,
    slack: f64,
) -> (Vec<String>, [f64; 2], [f64; 2]) {
    let gpu = t.gpu();
    let cpu = gyrotol::engine::cpu::CpuBackend::new(None, None).unwrap();
    let mut a = sp.new_sums();
    let mut b = sp.new_sums();
    cpu.evaluate_sensitivity(sp, 0..n, &mut a).unwrap();
    gpu.evaluate_sensitivity(sp, 0..n, &mut b)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.counts, b.counts, "base samples per batch");
    let ca = gyrotol::analysis::sensitivity::estimate(sp, &a, 200, 3);
    let gb = gyrotol::analysis::sensitivity::estimate(sp, &b, 200, 3);
    let (oc, og) = (outputs(&ca), outputs(&gb));
    assert_eq!(oc.len(), sp.outputs());
    assert_eq!(og.len(), sp.outputs());
    let mut bad = Vec::new();
    let mut outputs_dev = [0.0f64; 2];
    let mut joint_dev = [0.0f64; 2];
    for (o, (c, g)) in oc.into_iter().zip(og).enumerate() {
        let dev = if o == sp.joint_output() {
            &mut joint_dev
        } else {
            &mut outputs_dev
        };
        for (i, (c, g)) in c.iter().zip(g).enumerate() {
            // An output that never varies (a joint failure always 0) has no
            // indices: NaN on both backends is agreement, on one a disagreement.
            if c.s1.is_nan() && g.s1.is_nan() && c.st.is_nan() && g.st.is_nan() {
                continue;
            }
            dev[0] = dev[0].max((c.s1 - g.s1).abs());
            dev[1] = dev[1].max((c.st - g.st).abs());
            if (c.s1 - g.s1).is_nan() || (c.st - g.st).is_nan() {
                dev[0] = f64::INFINITY;
            }
            let within = |x: f64, lo: f64, hi: f64| x >= lo - slack && x <= hi + slack;
            if !(within(g.s1, c.s1_lo, c.s1_hi)
                && within(g.st, c.st_lo, c.st_hi)
                && within(c.st, g.st_lo, g.st_hi))
            {
                bad.push(format!("output {o} factor {i}: cpu S1 {:.5} [{:.5}, {:.5}] ST {:.5} [{:.5}, {:.5}]; gpu S1 {:.5} ST {:.5}", c.s1, c.s1_lo, c.s1_hi, c.st, c.st_lo, c.st_hi, g.s1, g.st));
            }
        }
    }
    eprintln!(
        "sensitivity, {} specs: max |S1|, |ST| cpu − gpu {outputs_dev:?} over the metrics, {joint_dev:?} for the joint failure",
        sp.plan.specs.len()
    );
    (bad, outputs_dev, joint_dev)
}

pub fn report(bad: &[String]) {
    assert!(
        bad.is_empty(),
        "{} disagreements, first:\n{}",
        bad.len(),
        bad.iter().take(6).cloned().collect::<Vec<_>>().join("\n")
    );
}

fn cpu_and_gpu_indices_agree_within_their_intervals(t: &Target) {
    let s = small_study();
    let sp = SensitivityPlan::new(&s, 2048, 3, DesignName::Sobol).unwrap();
    let (bad, dev, _) = cpu_against_gpu(t, &sp, 2048);
    report(&bad);
    // f32 values summed per tile: the point estimates agree far inside the intervals.
    assert!(dev[0] < 1e-3 && dev[1] < 1e-3, "{dev:?}");
}

/// Two specs (complex over 10–100 Hz, drift over the grid): every output, the
/// joint failure included, in the CPU's order.
fn two_specs_and_the_joint_output_agree(t: &Target) {
    let text = small_study_text().replace(
        "[spec]\nmax_error = \"10 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n",
        "[[spec]]\nmax_error = \"10 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n\
         [[spec]]\nmetric = \"drift\"\nmax_error = \"300 deg/h\"\n",
    );
    let s = Study::parse(&text, "s2.toml", "s2").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.specs.len(), 2);
    let sp = SensitivityPlan::new(&s, 2048, 3, DesignName::Sobol).unwrap();
    assert_eq!(sp.outputs(), 2 * 20 + 2 + 1);
    let (bad, dev, joint) = cpu_against_gpu(t, &sp, 2048);
    report(&bad);
    assert!(dev[0] < 1e-3 && dev[1] < 1e-3, "{dev:?}");
    // The joint indicator flips only for a base sample within f32 of a threshold.
    assert!(joint[0] < 0.02 && joint[1] < 0.02, "{joint:?}");
    // The joint failure is neither always nor never: its indices mean something.
    let r = gyrotol::analysis::sensitivity::estimate(
        &sp,
        &{
            let mut sums = sp.new_sums();
            t.backend
                .evaluate_sensitivity(&sp, 0..2048, &mut sums)
                .unwrap();
            sums
        },
        50,
        3,
    );
    assert!(r.joint.iter().any(|e| e.st > 0.05), "{:?}", r.joint);
}
