//! Results are bit-identical for any thread count and block size, and two halves
//! merged equal the whole run.

use crate::common::*;
use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::plan::Plan;
use gyrotol::engine::{Backend, TILE};
use gyrotol::stats::accumulator::Accumulators;
use gyrotol::Study;

fn main_study() -> Study {
    Study::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    )))
    .unwrap()
}

/// N not a multiple of the lanes, the tile or the block, and a random delay to
/// cover the per-sample reference path too.
fn evaluate(study: &Study, n: u64, threads: usize, block: usize) -> Accumulators {
    let plan = Plan::new(study, n, study.sampling.seed, study.sampling.design).unwrap();
    let cpu = CpuBackend::new(Some(threads), Some(block)).unwrap();
    let mut acc = Accumulators::new(plan.freqs.len());
    cpu.evaluate(&plan, 0..n, &mut acc, &|_| {}).unwrap();
    acc
}

#[test]
fn thread_count_and_block_size_do_not_change_a_bit() {
    let study = main_study();
    let n = 5 * TILE + 77;
    let reference = evaluate(&study, n, 1, 1024);
    for (threads, block) in [(2, 1024), (7, 1024), (1, 3 * 1024), (7, 8192), (3, 2048)] {
        let acc = evaluate(&study, n, threads, block);
        assert!(acc == reference, "threads {threads}, block {block} differ");
    }
    assert_eq!(reference.samples(), n);
}

#[test]
fn two_halves_merged_equal_the_whole_run() {
    let study = main_study();
    let n = 6 * TILE + 5;
    let plan = Plan::new(&study, n, 9, study.sampling.design).unwrap();
    let cpu = CpuBackend::new(Some(2), None).unwrap();
    let mut whole = Accumulators::new(plan.freqs.len());
    cpu.evaluate(&plan, 0..n, &mut whole, &|_| {}).unwrap();
    let mut first = Accumulators::new(plan.freqs.len());
    let mut second = Accumulators::new(plan.freqs.len());
    cpu.evaluate(&plan, 0..3 * TILE, &mut first, &|_| {})
        .unwrap();
    cpu.evaluate(&plan, 3 * TILE..n, &mut second, &|_| {})
        .unwrap();
    first.merge(&second);
    assert!(first == whole);
    // A range that does not start on a tile is refused, not silently summed differently.
    let mut other = Accumulators::new(plan.freqs.len());
    assert!(cpu.evaluate(&plan, 100..200, &mut other, &|_| {}).is_err());
}

#[test]
fn the_per_sample_delay_path_is_deterministic_too() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    ))
    .unwrap();
    let text = text.replace("[defects]\n", "[defects]\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.2 ms\" }\nkappa = { tol = \"0.2 %\", dist = \"normal\" }\n");
    let study = Study::parse(&text, "delay.toml", "delay").unwrap();
    let n = 2 * TILE + 9;
    let a = evaluate(&study, n, 1, 1024);
    let b = evaluate(&study, n, 5, 2048);
    assert!(a == b);
}

#[test]
fn files_are_identical_for_one_and_seven_threads() {
    let dir = scratch("threads-files");
    let mut outputs = Vec::new();
    for threads in ["1", "7"] {
        let out = dir.join(threads);
        let o = gyrotol(&[
            "run",
            "studies/mg4_bench.toml",
            "--samples",
            "20000",
            "--threads",
            threads,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        outputs.push(out);
    }
    for file in ["frequency_stats.parquet", "samples.parquet"] {
        let a = std::fs::read(outputs[0].join(file)).unwrap();
        let b = std::fs::read(outputs[1].join(file)).unwrap();
        assert!(a == b, "{file} differs between 1 and 7 threads");
    }
    let json = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (json(&outputs[0]), json(&outputs[1]));
    assert_eq!(a["band_worst"], b["band_worst"]);
    assert_eq!(a["samples"], b["samples"]);
}
