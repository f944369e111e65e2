//! `gyrotol bench`: evaluations per second of the CPU backend on the main study.

use crate::BenchArgs;
use gyrotol::engine::gpu::device;
use gyrotol::engine::plan::Plan;
use gyrotol::engine::select;
use gyrotol::output::report;
use gyrotol::stats::accumulator::Accumulators;
use gyrotol::study::command_line::{self, RunFlags};
use gyrotol::study::Samples;
use gyrotol::{Error, Study};
use std::time::Instant;

/// The main study, built in so that the bench runs from any directory.
const MAIN_STUDY: &str = include_str!("../studies/mg4_bench.toml");

pub fn bench_command(args: BenchArgs) -> anyhow::Result<()> {
    let study = match &args.study {
        Some(p) => Study::load(p)?,
        None => Study::parse(MAIN_STUDY, "studies/mg4_bench.toml (built in)", "mg4_bench")?,
    };
    let samples = match command_line::samples(&args.samples, &study.sampling)? {
        Samples::Fixed(n) => n,
        Samples::Auto { .. } => {
            return Err(Error::invalid(
                command_line::LOCATION,
                "--samples",
                &args.samples,
                "bench times a fixed number of samples",
            )
            .into())
        }
    };
    let threads = args.threads.map(command_line::threads).transpose()?;
    // The study's checks on the timed count, blaming --samples.
    let study = RunFlags {
        samples: Some(&args.samples),
        ..RunFlags::default()
    }
    .apply(&study)?
    .study;
    let backend = select::backend(command_line::backend(&args.backend)?, threads)?;
    let plan = Plan::new(&study, samples, study.sampling.seed, study.sampling.design)?;
    let info = backend.info();
    println!(
        "bench: {} — {} samples × {} frequencies, {} random factors, {} terms, design {:?}",
        study.name,
        samples,
        plan.freqs.len(),
        plan.random.len(),
        plan.terms.len(),
        study.sampling.design
    );
    println!(
        "backend: {} ({}, {}, {})",
        info.kind, info.name, info.device_type, info.driver
    );
    // An untimed warm-up: pipelines compile, caches fill.
    let mut warm = Accumulators::new(plan.freqs.len());
    backend.evaluate(
        &plan,
        0..samples.min(4 * gyrotol::engine::TILE),
        &mut warm,
        &|_| {},
    )?;
    let mut rows = Vec::new();
    let mut best = 0.0f64;
    for rep in 0..args.repeat.max(1) {
        let mut acc = Accumulators::new(plan.freqs.len());
        let t = Instant::now();
        backend.evaluate(&plan, 0..samples, &mut acc, &|_| {})?;
        let s = t.elapsed().as_secs_f64();
        let rate = plan.evaluations(samples) / s;
        best = best.max(rate);
        rows.push(vec![
            format!("{}", rep + 1),
            format!("{s:.3}"),
            format!("{rate:.4e}"),
            format!("{:.5}", acc.band_worst.yield_interval().0),
        ]);
    }
    println!(
        "{}",
        report::table(
            &["run", "seconds", "evaluations/s", "headline yield"],
            &rows
        )
    );
    println!("best: {best:.4e} evaluations/s (one evaluation = one sample at one frequency)");
    if let Some(peak) = peak_memory_mb() {
        println!("peak memory: {peak:.1} MB");
    }
    Ok(())
}

/// VmHWM of this process, MB (Linux).
pub fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

pub fn devices_command() -> anyhow::Result<()> {
    let adapters = device::adapters();
    if adapters.is_empty() {
        println!("no GPU adapters found: the CPU backend will run every study.");
        println!("(On Debian, mesa-vulkan-drivers provides lavapipe, a software Vulkan adapter that --backend gpu can use.)");
        return Ok(());
    }
    let rows: Vec<Vec<String>> = adapters
        .iter()
        .map(|a| {
            let s = device::summarize(a);
            vec![
                s.name,
                s.device_type,
                s.backend,
                s.driver,
                format!("{:.0} MB", s.max_storage_binding_mb),
                format!("{:.0} KB", s.max_workgroup_storage_kb),
                if s.hardware {
                    "gpu, auto".into()
                } else {
                    "gpu only".into()
                },
            ]
        })
        .collect();
    println!(
        "{}",
        report::table(
            &[
                "adapter",
                "type",
                "api",
                "driver",
                "storage binding",
                "workgroup memory",
                "used by --backend"
            ],
            &rows
        )
    );
    if !adapters.iter().any(|a| device::summarize(a).hardware) {
        println!("no hardware GPU: --backend auto uses the CPU backend; --backend gpu uses the adapter above.");
    }
    Ok(())
}
