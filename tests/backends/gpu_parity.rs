//! GPU against CPU on the same study, seed and N (MODEL.md §6, issue 4): histogram
//! counts identical but for the samples the CPU finds within 1e-4 of a bin edge
//! (f32 m² against f64), quantiles within one bin, yield counts identical but
//! for the samples within 1e-4 of max_error², means (to max(|mean|, std/100))
//! and maxima within 1e-4. Every design and distribution, N not a multiple of
//! the workgroup, several chunks, several frequency groups, indices beyond 2^32;
//! several specs at once (complex, drift, absolute, phase), each spec's rows,
//! and the joint count: n, pass and the failing samples with their masks the
//! same but for samples within 1e-4 of a spec's threshold. Each check prints
//! its largest deviations (`--nocapture`).
//!
//! The per-stage comparisons (Philox words and unit draws, factor values to 1e-6,
//! coefficients, e) are in stages.rs.
//!
//! GPU-only: each compares a GPU run with the CPU reference on the same inputs.
//! Without an adapter they are reported as ignored, unless GYROTOL_REQUIRE_GPU=1.

use crate::common;
use crate::{backend_tests, Target};
use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::gpu::GpuBackend;
use gyrotol::engine::plan::Plan;
use gyrotol::engine::{Backend, TILE};
use gyrotol::stats::accumulator::{Accumulators, MetricAccumulator};
use gyrotol::stats::histogram::{bin_of_square, near_edge, BINS};
use gyrotol::Study;
use std::ops::Range;

backend_tests! {
    gpu_only: [
        monte_carlo_parity_for_each_design,
        parity_across_chunks_and_frequency_groups,
        parity_with_the_reference_terms_and_a_random_delay,
        parity_for_the_magnitude_and_phase_metrics_on_a_horizontal_bench,
        parity_for_a_range_beyond_two_to_the_32,
        the_main_study_gives_the_same_headline_on_both_backends,
        parity_for_several_specs_and_the_joint_count,
        parity_for_several_specs_across_chunks_and_groups,
        a_run_with_several_specs_gives_the_same_joint_yield_on_both_backends,
    ],
}

/// A study with every distribution, the delay and reference terms optional.
pub fn study(design: &str, extra: &str) -> Study {
    study_with_specs(
        design,
        extra,
        "[spec]\nmax_error = \"3 %\"\nband = [\"10 Hz\", \"80 Hz\"]\nprobability = 0.99\n",
    )
}

/// Several specs on the parity study: each metric the GPU folds into |e|² (complex,
/// absolute, drift) and the phase, each with its own band and max_error.
pub const SPECS: &str = "[[spec]]\nname = \"complex\"\nmetric = \"complex\"\nmax_error = \"3 %\"\nband = [\"10 Hz\", \"80 Hz\"]\nprobability = 0.99\n\
     [[spec]]\nname = \"drift\"\nmetric = \"drift\"\nmax_error = \"0.3 deg/h\"\n\
     [[spec]]\nname = \"absolute\"\nmetric = \"absolute\"\nmax_error = \"0.3 %\"\nband = [\"20 Hz\", \"50 Hz\"]\n\
     [[spec]]\nname = \"phase\"\nmetric = \"phase\"\nmax_error = \"1.2 deg\"\nband = [\"5 Hz\", \"30 Hz\"]\n";

/// The parity study with `specs` (TOML text of [spec] or [[spec]] tables).
pub fn study_with_specs(design: &str, extra: &str, specs: &str) -> Study {
    let text = format!(
        "[study]\nname = \"parity\"\nkind = \"monte_carlo\"\ndesign = \"{design}\"\n\
         [grid]\nstart = \"2 Hz\"\nstop = \"100 Hz\"\npoints = 50\n\
         [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\nd = {{ dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }}\n\
         psi = {{ dist = \"triangular\", min = \"-30 deg\", mode = \"0 deg\", max = \"90 deg\" }}\n\
         alpha1 = {{ dist = \"truncated_normal\", mean = \"0 arcmin\", sd = \"5 arcmin\", min = \"-8 arcmin\", max = \"12 arcmin\" }}\n\
         alpha2 = {{ tol = \"10 arcmin\", dist = \"uniform\" }}\ndz = {{ tol = \"0.37 um\", dist = \"normal\" }}\n\
         q = {{ dist = \"normal\", mean = \"0.05 um\", sd = \"0.12 um\" }}\neta = {{ dist = \"lognormal\", median = \"0.1 um/N\", sigma = 0.5 }}\n{extra}\n{specs}"
    );
    Study::parse(&text, "parity.toml", "parity").unwrap_or_else(|e| panic!("{e}"))
}

pub fn plan(study: &Study, n: u64) -> Plan {
    Plan::new(study, n, 77, study.sampling.design).unwrap()
}

fn cpu_run(plan: &Plan, range: Range<u64>) -> Accumulators {
    let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
    CpuBackend::new(None, None)
        .unwrap()
        .evaluate(plan, range, &mut acc, &|_| {})
        .unwrap();
    acc
}

fn gpu_run(gpu: &GpuBackend, plan: &Plan, range: Range<u64>) -> Accumulators {
    let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
    gpu.evaluate(plan, range, &mut acc, &|_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    acc
}

/// Relative closeness to a bin edge or to the threshold under which f32 and f64
/// may disagree: the f32 metric's m² is within about 1e-6 of the f64 one.
const NEAR: f64 = 1e-4;

/// What `check_parity_within` holds a GPU run to: `near`, the relative closeness
/// of m² to a bin edge or threshold under which f32 may disagree with f64 (also
/// the mean's and maximum's relative tolerance); `quantile_bins`, how many bins
/// a quantile may move.
#[derive(Debug, Clone, Copy)]
pub struct ParityTolerance {
    pub near: f64,
    pub quantile_bins: usize,
}

impl Default for ParityTolerance {
    fn default() -> Self {
        ParityTolerance {
            near: NEAR,
            quantile_bins: 1,
        }
    }
}

/// Where f32 may legitimately disagree with f64, from the f64 reference.
struct Near {
    /// [spec][frequency; the band-worst last]: samples within NEAR of a bin edge.
    edges: Vec<Vec<u64>>,
    /// [spec][frequency; the band-worst last]: samples within NEAR of max_error².
    threshold: Vec<Vec<u64>>,
    /// Samples whose band-worst m² of some spec lies within NEAR of its threshold.
    joint: std::collections::HashSet<u64>,
}

fn near_counts(plan: &Plan, range: Range<u64>, near_rel: f64) -> Near {
    let f = plan.freqs.len();
    let specs = plan.specs.len();
    let mut near = Near {
        edges: vec![vec![0; f + 1]; specs],
        threshold: vec![vec![0; f + 1]; specs],
        joint: Default::default(),
    };
    for i in range {
        // A lot sample with its own gyro; an unstable one is in no row.
        let sample = plan.sample(i);
        if !sample.stable {
            continue;
        }
        for (s, spec) in plan.specs.iter().enumerate() {
            let t2 = spec.threshold_square();
            let close = |m2: f64| (m2 - t2).abs() <= near_rel * t2;
            let mut worst = 0.0f64;
            for k in 0..f {
                let v = plan.sample_spec_value(&sample, k, s);
                let m2 = v * v;
                if spec.in_band[k] {
                    worst = worst.max(m2);
                }
                near.edges[s][k] += near_edge(m2, near_rel) as u64;
                near.threshold[s][k] += close(m2) as u64;
            }
            near.edges[s][f] += near_edge(worst, near_rel) as u64;
            near.threshold[s][f] += close(worst) as u64;
            if close(worst) {
                near.joint.insert(i);
            }
        }
    }
    near
}

/// The largest deviations seen by `compare`, for the report.
#[derive(Debug, Default)]
struct Deviations {
    moved: u64,
    pass: u64,
    quantile_bins: usize,
    quantile_rel: f64,
    mean_rel: f64,
    mean_row: String,
    max_rel: f64,
}

/// Report the first mismatches with index, both values, the difference and the tolerance.
fn compare(
    what: &str,
    cpu: &MetricAccumulator,
    gpu: &MetricAccumulator,
    (allowed_moves, allowed_pass): (u64, u64),
    tol: ParityTolerance,
    dev: &mut Deviations,
    failures: &mut Vec<String>,
) {
    assert_eq!(cpu.n, gpu.n, "{what}: sample counts");
    assert_eq!(cpu.unstable, gpu.unstable, "{what}: unstable samples");
    let moved: u64 = cpu
        .counts
        .iter()
        .zip(&gpu.counts)
        .map(|(a, b)| a.abs_diff(*b))
        .sum::<u64>()
        .div_ceil(2);
    dev.moved = dev.moved.max(moved);
    if moved > allowed_moves {
        let first: Vec<String> = (0..BINS)
            .filter(|&b| cpu.counts[b] != gpu.counts[b])
            .take(4)
            .map(|b| format!("bin {b}: cpu {} gpu {}", cpu.counts[b], gpu.counts[b]))
            .collect();
        failures.push(format!(
            "{what}: {moved} samples changed bins, {allowed_moves} near edges allowed ({})",
            first.join("; ")
        ));
    }
    for q in [0.5, 0.9, 0.99, 0.9973] {
        let (a, b) = (cpu.quantile(q), gpu.quantile(q));
        let bins = bin_of_square(a * a).abs_diff(bin_of_square(b * b));
        dev.quantile_bins = dev.quantile_bins.max(bins);
        if a != 0.0 {
            dev.quantile_rel = dev.quantile_rel.max((a - b).abs() / a.abs());
        }
        if bins > tol.quantile_bins {
            failures.push(format!(
                "{what}: p{q} cpu {a:.6e} gpu {b:.6e}, {bins} bins apart (tolerance {})",
                tol.quantile_bins
            ));
        }
    }
    // The yield count: equal but for the samples within NEAR of the threshold.
    let pass = cpu.pass.abs_diff(gpu.pass);
    dev.pass = dev.pass.max(pass);
    if pass > allowed_pass {
        failures.push(format!(
            "{what}: yield count cpu {} gpu {}, {allowed_pass} near the threshold allowed",
            cpu.pass, gpu.pass
        ));
    }
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(1e-30);
    // A signed metric (phase, magnitude) may have a mean near zero with a wide
    // spread; each value's f32 error is relative to |m|, so the mean's is to
    // its scale: max(|mean|, std/100).
    let mean_rel =
        (cpu.mean() - gpu.mean()).abs() / cpu.mean().abs().max(1e-2 * cpu.std()).max(1e-30);
    if mean_rel > dev.mean_rel {
        dev.mean_rel = mean_rel;
        dev.mean_row = format!("{what}: mean {:.3e} std {:.3e}", cpu.mean(), cpu.std());
    }
    dev.max_rel = dev.max_rel.max(rel(cpu.max(), gpu.max()));
    if mean_rel > tol.near {
        failures.push(format!(
            "{what}: mean cpu {:.8e} gpu {:.8e}",
            cpu.mean(),
            gpu.mean()
        ));
    }
    // The GPU's f32 sums are about each row's pilot mean, so the spread keeps
    // its digits even when it is far below the mean (the corrected reduction's
    // floor): the std agrees to the values' own f32 error.
    let std_scale = cpu.mean().abs().max(cpu.std());
    if (cpu.std() - gpu.std()).abs() > 4.0 * tol.near * std_scale {
        failures.push(format!(
            "{what}: std cpu {:.8e} gpu {:.8e} (mean {:.3e})",
            cpu.std(),
            gpu.std(),
            cpu.mean()
        ));
    }
    if rel(cpu.max(), gpu.max()) > tol.near {
        failures.push(format!(
            "{what}: max cpu {:.8e} gpu {:.8e}",
            cpu.max(),
            gpu.max()
        ));
    }
}

fn check_parity(gpu: &GpuBackend, plan: &Plan, range: Range<u64>) {
    check_parity_within(gpu, plan, range, ParityTolerance::default());
}

/// GPU against CPU on `plan` over `range`, held to `tol`.
pub fn check_parity_within(gpu: &GpuBackend, plan: &Plan, range: Range<u64>, tol: ParityTolerance) {
    let cpu = cpu_run(plan, range.clone());
    let gpu_acc = gpu_run(gpu, plan, range.clone());
    let near = near_counts(plan, range.clone(), tol.near);
    let mut failures = Vec::new();
    let mut dev = Deviations::default();
    let f = plan.freqs.len();
    for (s, spec) in plan.specs.iter().enumerate() {
        let (a, b) = (&cpu.specs[s], &gpu_acc.specs[s]);
        for (k, (a, b)) in a.frequencies.iter().zip(&b.frequencies).enumerate() {
            compare(
                &format!("spec {} at {} Hz", spec.name, plan.freqs[k]),
                a,
                b,
                (near.edges[s][k], near.threshold[s][k]),
                tol,
                &mut dev,
                &mut failures,
            );
        }
        compare(
            &format!("spec {} band-worst", spec.name),
            &a.band_worst,
            &b.band_worst,
            (near.edges[s][f], near.threshold[s][f]),
            tol,
            &mut dev,
            &mut failures,
        );
    }
    // The joint count: every sample, and the failing samples with their masks,
    // the same but for those within NEAR of a spec's threshold.
    let (jc, jg) = (&cpu.joint, &gpu_acc.joint);
    assert_eq!(jc.n, range.end - range.start, "joint n on the CPU");
    assert_eq!(jc.n, jg.n, "joint n");
    assert_eq!(jc.unstable, jg.unstable, "joint unstable");
    let allowed = near.joint.len() as u64;
    let joint_pass = jc.pass.abs_diff(jg.pass);
    if joint_pass > allowed {
        failures.push(format!(
            "joint pass cpu {} gpu {}, {allowed} near a threshold allowed",
            jc.pass, jg.pass
        ));
    }
    let set =
        |j: &gyrotol::stats::accumulator::JointCount| -> std::collections::HashSet<(u64, u32)> {
            j.failing.iter().copied().collect()
        };
    let (fc, fg) = (set(jc), set(jg));
    let differ: Vec<(u64, u32)> = fc.symmetric_difference(&fg).copied().collect();
    let unexplained: Vec<_> = differ
        .iter()
        .filter(|(i, _)| !near.joint.contains(i))
        .take(5)
        .collect();
    if !unexplained.is_empty() {
        failures.push(format!(
            "failing samples differ away from any threshold: {unexplained:?} (cpu {} failing, gpu {})",
            jc.failing.len(),
            jg.failing.len()
        ));
    }
    let per_spec: Vec<String> = plan
        .specs
        .iter()
        .zip(&cpu.specs)
        .map(|(spec, a)| {
            format!(
                "{}: band-worst yield {:.4} p50 {:.3e}",
                spec.name,
                a.band_worst.yield_interval().0,
                a.band_worst.quantile(0.5)
            )
        })
        .collect();
    eprintln!("parity per spec (cpu): {}", per_spec.join("; "));
    eprintln!(
        "parity {} specs, {} samples: {dev:?}; joint pass cpu {} gpu {} (|diff| {joint_pass}), failing listed cpu {} gpu {}, {} (index, mask) pairs differ, {} samples near a threshold",
        plan.specs.len(),
        jc.n,
        jc.pass,
        jg.pass,
        jc.failing.len(),
        jg.failing.len(),
        differ.len(),
        near.joint.len()
    );
    assert!(
        failures.is_empty(),
        "{} mismatches, first:\n{}",
        failures.len(),
        failures
            .iter()
            .take(10)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}

fn monte_carlo_parity_for_each_design(t: &Target) {
    let gpu = t.gpu();
    for design in ["mc", "lhs", "sobol"] {
        let s = study(design, "");
        let n = 20_007; // not a multiple of the workgroup or the tile
        check_parity(gpu, &plan(&s, n), 0..n);
    }
}

fn parity_across_chunks_and_frequency_groups(t: &Target) {
    let gpu = t.gpu();
    let gpu = &GpuBackend::new(gpu.context().clone())
        .with_max_chunk(4096)
        .with_max_group(7);
    let s = study("sobol", "");
    let n = 3 * 4096 + 555;
    check_parity(gpu, &plan(&s, n), 0..n);
}

fn parity_with_the_reference_terms_and_a_random_delay(t: &Target) {
    let gpu = t.gpu();
    let folded = study(
        "mc",
        "kappa = { tol = \"0.2 %\", dist = \"uniform\" }\ntau = \"0.05 ms\"",
    );
    check_parity(gpu, &plan(&folded, 8000), 0..8000);
    let per_sample = study(
        "mc",
        "kappa = \"0.1 %\"\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.2 ms\" }",
    );
    check_parity(gpu, &plan(&per_sample, 8000), 0..8000);
}

fn parity_for_the_magnitude_and_phase_metrics_on_a_horizontal_bench(t: &Target) {
    let gpu = t.gpu();
    for metric in ["magnitude", "phase"] {
        let mut text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/studies/mg4_bench.toml"
        ))
        .unwrap();
        text = text.replace("axis = \"vertical\"", "axis = \"horizontal\"\nup = \"y\"\nlatitude = \"55.75 deg\"\ncross_axis = { magnitude = 1e-3, phase = \"20 deg\" }");
        text = text.replace("points = 1000             # 0.1 Hz steps", "points = 40");
        text = text.replace(
            "metric = \"complex\"\nmax_error = \"5 %\"",
            &format!(
                "metric = \"{metric}\"\nmax_error = \"{}\"",
                if metric == "phase" { "0.5 deg" } else { "2 %" }
            ),
        );
        let s = Study::parse(&text, "h.toml", "h").unwrap_or_else(|e| panic!("{e}"));
        check_parity(gpu, &plan(&s, 6000), 0..6000);
    }
}

/// Four specs (complex, drift, absolute, phase; each its own band and max_error)
/// on random φ, d, α1, α2, σ_z (dz), κ, then with a random τ too; and a drift
/// spec on its own with random κ (the per-sample reference for the others, none
/// for the drift).
fn parity_for_several_specs_and_the_joint_count(t: &Target) {
    let gpu = t.gpu();
    for (design, extra) in [
        ("mc", "kappa = { tol = \"0.2 %\", dist = \"uniform\" }"),
        (
            "sobol",
            "kappa = { tol = \"0.2 %\", dist = \"normal\" }\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.2 ms\" }",
        ),
        ("lhs", "kappa = \"0.1 %\"\ntau = \"0.05 ms\""),
    ] {
        let s = study_with_specs(design, extra, SPECS);
        let p = plan(&s, 12_007);
        assert_eq!(p.specs.len(), 4);
        if design != "lhs" {
            assert!(p.per_sample_delay, "{design}: random kappa and a drift spec");
        }
        check_parity(gpu, &p, 0..12_007);
    }
}

fn parity_for_several_specs_across_chunks_and_groups(t: &Target) {
    let gpu = t.gpu();
    let gpu = &GpuBackend::new(gpu.context().clone())
        .with_max_chunk(4096)
        .with_max_group(7);
    let s = study_with_specs(
        "sobol",
        "kappa = { tol = \"0.2 %\", dist = \"uniform\" }",
        SPECS,
    );
    let n = 2 * 4096 + 555;
    check_parity(gpu, &plan(&s, n), 0..n);
}

fn parity_for_a_range_beyond_two_to_the_32(t: &Target) {
    let gpu = t.gpu();
    let s = study("mc", "");
    let start = (1u64 << 32) - 2 * TILE;
    check_parity(gpu, &plan(&s, 1 << 40), start..start + 4 * TILE + 17);
}

fn the_main_study_gives_the_same_headline_on_both_backends(t: &Target) {
    let _gpu = t.gpu();
    let dir = common::scratch("backends");
    let mut summaries = Vec::new();
    for backend in ["cpu", "gpu"] {
        let out = dir.join(backend);
        let o = common::gyrotol(&[
            "run",
            "studies/mg4_bench.toml",
            "--backend",
            backend,
            "--samples",
            "65536",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
        summaries.push(serde_json::from_str::<serde_json::Value>(&text).unwrap());
    }
    let (cpu, gpu) = (&summaries[0], &summaries[1]);
    assert_eq!(gpu["backend"], "gpu");
    assert!(gpu["adapter"]["name"]
        .as_str()
        .is_some_and(|n| !n.is_empty()));
    assert!(gpu["adapter"]["device_type"].as_str().is_some());
    for key in ["yield", "yield_lo", "yield_hi"] {
        let (a, b) = (
            cpu["band_worst"][key].as_f64().unwrap(),
            gpu["band_worst"][key].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-4, "{key}: cpu {a} gpu {b}");
    }
    for key in ["p50", "p95", "p99_73"] {
        let (a, b) = (
            cpu["band_worst"][key].as_f64().unwrap(),
            gpu["band_worst"][key].as_f64().unwrap(),
        );
        assert!(
            (a / b - 1.0).abs() < 0.008,
            "{key}: cpu {a} gpu {b} (one bin is 0.39 %)"
        );
    }
}

/// Through `monte_carlo::run`, as `gyrotol run` drives a backend: the joint yield
/// and each spec's headline yield agree to the parity tolerance.
fn a_run_with_several_specs_gives_the_same_joint_yield_on_both_backends(t: &Target) {
    use gyrotol::analysis::monte_carlo::{self, SamplingOverrides};
    use gyrotol::study::Samples;
    let gpu = t.gpu();
    let cpu = CpuBackend::new(None, None).unwrap();
    let s = study_with_specs(
        "sobol",
        "kappa = { tol = \"0.2 %\", dist = \"uniform\" }",
        SPECS,
    );
    let overrides = SamplingOverrides {
        samples: Some(Samples::Fixed(1 << 15)),
        seed: Some(11),
        design: None,
    };
    let run = |b: &dyn Backend| {
        monte_carlo::run(&s, b, overrides, &|_| {}).unwrap_or_else(|e| panic!("{e}"))
    };
    let (a, b) = (run(&cpu), run(gpu));
    assert_eq!(a.acc.joint.n, 1 << 15);
    assert_eq!(a.acc.joint.n, b.acc.joint.n);
    let (ya, yb) = (
        a.acc.joint.yield_interval().0,
        b.acc.joint.yield_interval().0,
    );
    assert!((ya - yb).abs() <= 1e-4, "joint yield cpu {ya} gpu {yb}");
    assert!(
        ya > 0.05 && ya < 0.95,
        "a joint yield that tells specs apart: {ya}"
    );
    for (sa, sb) in a.acc.specs.iter().zip(&b.acc.specs) {
        let (ya, yb) = (
            sa.band_worst.yield_interval().0,
            sb.band_worst.yield_interval().0,
        );
        assert!((ya - yb).abs() <= 1e-4, "spec yield cpu {ya} gpu {yb}");
    }
}
