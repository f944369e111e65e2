//! Results are bit-identical for any thread count and block size, and two halves
//! merged equal the whole run.
//!
//! On every backend: two halves merged equal the whole run, and the per-sample
//! delay path repeats. The CPU is bit for bit in everything, for any thread
//! count, block size or split on tile boundaries. The GPU is bit for bit for the
//! same chunking (the same run twice) and for any cut at multiples of SPAN
//! (shards, checkpoint chunks, its own chunk sizes): its reduce stage sums each
//! block of SPAN absolute samples on its own, and the host adds the blocks
//! exactly. Cut elsewhere (a tile boundary inside a block), its histogram
//! counts, yield counts, sample counts and maxima stay bit-identical, but Σm and
//! Σm² do not: that block's tiles were added in f32 in two groups, so they are
//! held to 1e-6 relative there (f32 unit roundoff 6e-8 over a reduction of at
//! most 64 tiles). The GPU has no thread count or block size; its analogue,
//! chunk and group sizes, is tested GPU-only.

use crate::{backend_tests, Target};
use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::gpu::GpuBackend;
use gyrotol::engine::plan::Plan;
use gyrotol::engine::{Backend, SPAN, TILE};
use gyrotol::stats::accumulator::Accumulators;
use gyrotol::Study;

fn main_study() -> Study {
    Study::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    )))
    .unwrap()
}

backend_tests! {
    each: [two_halves_merged_equal_the_whole_run, the_per_sample_delay_path_is_deterministic_too],
    // Thread count and block size exist on the CPU backend only.
    cpu_only: [thread_count_and_block_size_do_not_change_a_bit],
    gpu_only: [chunk_and_group_sizes_do_not_change_a_bit, cuts_at_multiples_of_the_span_change_no_bit],
}

/// N not a multiple of the lanes, the tile or the block, and a random delay to
/// cover the per-sample reference path too.
fn evaluate(study: &Study, n: u64, threads: usize, block: usize) -> Accumulators {
    let plan = Plan::new(study, n, study.sampling.seed, study.sampling.design).unwrap();
    let cpu = CpuBackend::new(Some(threads), Some(block)).unwrap();
    let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
    cpu.evaluate(&plan, 0..n, &mut acc, &|_| {}).unwrap();
    acc
}

fn thread_count_and_block_size_do_not_change_a_bit(_: &Target) {
    let study = main_study();
    let n = 5 * TILE + 77;
    let reference = evaluate(&study, n, 1, 1024);
    for (threads, block) in [(2, 1024), (7, 1024), (1, 3 * 1024), (7, 8192), (3, 2048)] {
        let acc = evaluate(&study, n, threads, block);
        assert!(acc == reference, "threads {threads}, block {block} differ");
    }
    assert_eq!(reference.samples(), n);
}

fn two_halves_merged_equal_the_whole_run(t: &Target) {
    let study = main_study();
    let n = 6 * TILE + 5;
    let plan = Plan::new(&study, n, 9, study.sampling.design).unwrap();
    let backend = t.backend;
    let mut whole = Accumulators::new(plan.specs.len(), plan.freqs.len());
    backend.evaluate(&plan, 0..n, &mut whole, &|_| {}).unwrap();
    let mut first = Accumulators::new(plan.specs.len(), plan.freqs.len());
    let mut second = Accumulators::new(plan.specs.len(), plan.freqs.len());
    backend
        .evaluate(&plan, 0..3 * TILE, &mut first, &|_| {})
        .unwrap();
    backend
        .evaluate(&plan, 3 * TILE..n, &mut second, &|_| {})
        .unwrap();
    first.merge(&second);
    assert_same_across_chunkings(t, &first, &whole, "two halves");
    // A range that does not start on a tile is refused, not silently summed
    // differently.
    let mut other = Accumulators::new(plan.specs.len(), plan.freqs.len());
    assert!(backend
        .evaluate(&plan, 100..200, &mut other, &|_| {})
        .is_err());
}

fn the_per_sample_delay_path_is_deterministic_too(t: &Target) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    ))
    .unwrap();
    let text = text.replace("[defects]\n", "[defects]\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.2 ms\" }\nkappa = { tol = \"0.2 %\", dist = \"normal\" }\n");
    let study = Study::parse(&text, "delay.toml", "delay").unwrap();
    let n = 2 * TILE + 9;
    match t.kind {
        crate::Kind::Cpu => {
            let a = evaluate(&study, n, 1, 1024);
            let b = evaluate(&study, n, 5, 2048);
            assert!(a == b);
        }
        // The same chunking, twice.
        crate::Kind::Gpu => {
            let a = evaluate_on(t.backend, &study, n);
            let b = evaluate_on(t.backend, &study, n);
            assert!(a == b);
        }
    }
}

/// `a` and `b` as equal as the backend promises across chunkings: all bits on
/// the CPU; on the GPU all but Σm and Σm², which agree to 1e-6 relative.
fn assert_same_across_chunkings(t: &Target, a: &Accumulators, b: &Accumulators, what: &str) {
    if t.kind == crate::Kind::Cpu {
        assert!(a == b, "{what}: not bit-identical");
        return;
    }
    assert_eq!(a.joint, b.joint, "{what}: joint counts differ");
    let rows = a.specs.iter().zip(&b.specs).flat_map(|(a, b)| {
        a.frequencies
            .iter()
            .zip(&b.frequencies)
            .chain(std::iter::once((&a.band_worst, &b.band_worst)))
    });
    for (row, (x, y)) in rows.enumerate() {
        assert!(
            x.counts == y.counts && x.n == y.n && x.pass == y.pass && x.max_square == y.max_square,
            "{what}, row {row}: counts, yield or maximum differ"
        );
        let rel = |p: f64, q: f64| (p - q).abs() / p.abs().max(1e-300);
        assert!(
            rel(x.mean(), y.mean()) <= 1e-6 && rel(x.std(), y.std()) <= 1e-6,
            "{what}, row {row}: mean {:e} vs {:e}, std {:e} vs {:e} (1e-6 relative)",
            x.mean(),
            y.mean(),
            x.std(),
            y.std()
        );
    }
}

fn evaluate_on(backend: &dyn Backend, study: &Study, n: u64) -> Accumulators {
    let plan = Plan::new(study, n, study.sampling.seed, study.sampling.design).unwrap();
    let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
    backend
        .evaluate(&plan, 0..n, &mut acc, &|_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    acc
}

fn chunk_and_group_sizes_do_not_change_a_bit(t: &Target) {
    let study = main_study();
    let n = 5 * TILE + 77;
    let reference = evaluate_on(t.backend, &study, n);
    let ctx = t.gpu().context().clone();
    for (chunk, group) in [(TILE, 7), (2 * TILE, 1000), (3 * TILE, 64)] {
        let gpu = GpuBackend::new(ctx.clone())
            .with_max_chunk(chunk)
            .with_max_group(group);
        let acc = evaluate_on(&gpu, &study, n);
        assert_same_across_chunkings(
            t,
            &acc,
            &reference,
            &format!("chunk {chunk}, group {group}"),
        );
        // The same chunking twice: every bit.
        assert!(
            acc == evaluate_on(&gpu, &study, n),
            "chunk {chunk}, group {group} repeated"
        );
    }
}

/// `study`'s first `n` samples on `backend`, evaluated in ranges cut at
/// `cuts` and merged.
fn evaluate_cut(backend: &dyn Backend, study: &Study, n: u64, cuts: &[u64]) -> Accumulators {
    let plan = Plan::new(study, n, study.sampling.seed, study.sampling.design).unwrap();
    let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
    let bounds: Vec<u64> = std::iter::once(0)
        .chain(cuts.iter().copied())
        .chain([n])
        .collect();
    for r in bounds.windows(2) {
        let mut part = Accumulators::new(plan.specs.len(), plan.freqs.len());
        backend
            .evaluate(&plan, r[0]..r[1], &mut part, &|_| {})
            .unwrap_or_else(|e| panic!("{e}"));
        acc.merge(&part);
    }
    acc
}

/// What shards, checkpoint chunks and the GPU's own chunk size cut a run at:
/// multiples of SPAN. Every bit, Σm and Σm² too, as on the CPU; on the main
/// shape and on a lot (whose unstable samples are counted per block).
fn cuts_at_multiples_of_the_span_change_no_bit(t: &Target) {
    let main = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    ))
    .unwrap()
    .replace("points = 1000", "points = 40");
    let lot = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/bench/lot.toml"))
        .unwrap()
        .replace("points = 1000", "points = 40");
    let ctx = t.gpu().context().clone();
    for (name, text, n) in [
        ("main", main, 3 * SPAN + 4133),
        ("lot", lot, 2 * SPAN + 4133),
    ] {
        let study = Study::parse(&text, &format!("{name}.toml"), name).unwrap();
        let whole = evaluate_cut(t.backend, &study, n, &[]);
        assert!(whole.samples() == n, "{name}: {} samples", whole.samples());
        let cut = evaluate_cut(t.backend, &study, n, &[SPAN, 2 * SPAN]);
        assert!(
            cut == whole,
            "{name}: cut at SPAN multiples differs from one range"
        );
        // Another chunk and group size (a backend of its own compiles its
        // shaders again: once, on the main shape).
        if name == "main" {
            let (chunk, group) = (SPAN, 7);
            let gpu = GpuBackend::new(ctx.clone())
                .with_max_chunk(chunk)
                .with_max_group(group);
            let acc = evaluate_cut(&gpu, &study, n, &[]);
            assert!(
                acc == whole,
                "{name}: chunk {chunk}, group {group} differ from one range"
            );
        }
    }
}
