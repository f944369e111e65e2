//! GPU against CPU on the same study, seed and N (MODEL.md §6, issue 4): histogram
//! counts identical but for the samples the CPU finds within 1e-4 of a bin edge
//! (f32 m² against f64), quantiles within one bin, yields, means and maxima
//! within 1e-4. Every design and distribution, N not a multiple of the
//! workgroup, several chunks, several frequency groups, indices beyond 2^32.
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
    ],
}

/// A study with every distribution, the delay and reference terms optional.
pub fn study(design: &str, extra: &str) -> Study {
    let text = format!(
        "[study]\nname = \"parity\"\nkind = \"monte_carlo\"\ndesign = \"{design}\"\n\
         [grid]\nstart = \"2 Hz\"\nstop = \"100 Hz\"\npoints = 50\n\
         [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\nd = {{ dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }}\n\
         psi = {{ dist = \"triangular\", min = \"-30 deg\", mode = \"0 deg\", max = \"90 deg\" }}\n\
         alpha1 = {{ dist = \"truncated_normal\", mean = \"0 arcmin\", sd = \"5 arcmin\", min = \"-8 arcmin\", max = \"12 arcmin\" }}\n\
         alpha2 = {{ tol = \"10 arcmin\", dist = \"uniform\" }}\ndz = {{ tol = \"0.37 um\", dist = \"normal\" }}\n\
         q = {{ dist = \"normal\", mean = \"0.05 um\", sd = \"0.12 um\" }}\neta = {{ dist = \"lognormal\", median = \"0.1 um/N\", sigma = 0.5 }}\n{extra}\n\
         [spec]\nmax_error = \"3 %\"\nband = [\"10 Hz\", \"80 Hz\"]\nprobability = 0.99\n"
    );
    Study::parse(&text, "parity.toml", "parity").unwrap_or_else(|e| panic!("{e}"))
}

pub fn plan(study: &Study, n: u64) -> Plan {
    Plan::new(study, n, 77, study.sampling.design).unwrap()
}

fn cpu_run(plan: &Plan, range: Range<u64>) -> Accumulators {
    let mut acc = Accumulators::new(plan.freqs.len());
    CpuBackend::new(None, None)
        .unwrap()
        .evaluate(plan, range, &mut acc, &|_| {})
        .unwrap();
    acc
}

fn gpu_run(gpu: &GpuBackend, plan: &Plan, range: Range<u64>) -> Accumulators {
    let mut acc = Accumulators::new(plan.freqs.len());
    gpu.evaluate(plan, range, &mut acc, &|_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    acc
}

/// Per frequency (and, last, the band-worst), the samples whose f64 metric lies
/// within 1e-4 relative of a bin edge: they may land in a neighbour in f32.
fn near_edge_counts(plan: &Plan, range: Range<u64>) -> Vec<u64> {
    let f = plan.freqs.len();
    let mut counts = vec![0u64; f + 1];
    for i in range {
        let c = plan.coefficients(&plan.factors(i));
        let mut worst = 0.0f64;
        for (k, count) in counts.iter_mut().take(f).enumerate() {
            let v = plan.metric.value(plan.error(&c, k), plan.w_y0[k]);
            let m2 = v * v;
            if plan.in_band[k] {
                worst = worst.max(m2);
            }
            *count += near_edge(m2, 1e-4) as u64;
        }
        counts[f] += near_edge(worst, 1e-4) as u64;
    }
    counts
}

/// Report the first mismatches with index, both values, the difference and the tolerance.
fn compare(
    what: &str,
    cpu: &MetricAccumulator,
    gpu: &MetricAccumulator,
    allowed_moves: u64,
    failures: &mut Vec<String>,
) {
    assert_eq!(cpu.n, gpu.n, "{what}: sample counts");
    let moved: u64 = cpu
        .counts
        .iter()
        .zip(&gpu.counts)
        .map(|(a, b)| a.abs_diff(*b))
        .sum::<u64>()
        .div_ceil(2);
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
        if bins > 1 {
            failures.push(format!(
                "{what}: p{q} cpu {a:.6e} gpu {b:.6e}, {bins} bins apart (tolerance 1)"
            ));
        }
    }
    let (ya, yb) = (cpu.yield_interval().0, gpu.yield_interval().0);
    if (ya - yb).abs() > 1e-4 {
        failures.push(format!(
            "{what}: yield cpu {ya:.6} gpu {yb:.6}, |diff| {:.2e} > 1e-4",
            (ya - yb).abs()
        ));
    }
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(1e-30);
    if rel(cpu.mean(), gpu.mean()) > 1e-4 {
        failures.push(format!(
            "{what}: mean cpu {:.8e} gpu {:.8e}",
            cpu.mean(),
            gpu.mean()
        ));
    }
    if rel(cpu.max(), gpu.max()) > 1e-4 {
        failures.push(format!(
            "{what}: max cpu {:.8e} gpu {:.8e}",
            cpu.max(),
            gpu.max()
        ));
    }
}

fn check_parity(gpu: &GpuBackend, plan: &Plan, range: Range<u64>) {
    let cpu = cpu_run(plan, range.clone());
    let gpu_acc = gpu_run(gpu, plan, range.clone());
    let near = near_edge_counts(plan, range);
    let mut failures = Vec::new();
    for (k, (a, b)) in cpu.frequencies.iter().zip(&gpu_acc.frequencies).enumerate() {
        compare(
            &format!("{} Hz", plan.freqs[k]),
            a,
            b,
            near[k],
            &mut failures,
        );
    }
    compare(
        "band-worst",
        &cpu.band_worst,
        &gpu_acc.band_worst,
        near[plan.freqs.len()],
        &mut failures,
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
