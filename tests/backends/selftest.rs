//! `gyrotol selftest` (issue 15): the binary's checks on each backend, the GPU
//! against the CPU and the CPU against the f64 model, every built-in study
//! passing; and the comparison failing where a result is wrong.

use crate::common;
use crate::{backend_tests, Kind, Target};
use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::plan::Plan;
use gyrotol::engine::Backend;
use gyrotol::selftest::{cases, parity, SEED};
use gyrotol::stats::accumulator::Accumulators;

backend_tests! {
    each: [the_binary_passes_every_check],
    plain: [a_wrong_result_fails_the_comparison],
}

/// `gyrotol selftest --backend cpu|gpu`: exit 0, every study listed as ok
/// with its deviations, the count of passed checks.
fn the_binary_passes_every_check(t: &Target) {
    if t.kind == Kind::Gpu {
        let _ = t.gpu();
    }
    let backend = t.pick("cpu", "gpu");
    let o = common::gyrotol(&["selftest", "--backend", backend]);
    eprintln!("{}", o.stdout);
    assert_eq!(o.code, 0, "{}\n{}", o.stdout, o.stderr);
    let all = cases::all();
    let checks = all.len() + t.pick(1, 0);
    let names = all.iter().map(|c| c.name);
    let names: Vec<&str> = t
        .pick(Some(gyrotol::selftest::KNOWN_ANSWERS), None)
        .into_iter()
        .chain(names)
        .collect();
    for name in names {
        let line = o
            .stdout
            .lines()
            .position(|l| l.contains(name))
            .unwrap_or_else(|| panic!("no line for {name}"));
        let lines: Vec<&str> = o.stdout.lines().collect();
        assert!(lines[line].starts_with("ok"), "{}", lines[line]);
        assert!(
            lines[line + 1].contains('≤'),
            "deviations beside tolerances: {}",
            lines[line + 1]
        );
    }
    let against = t.pick("against the f64 model", "against the CPU backend");
    assert!(o.stdout.contains(against), "{}", o.stdout);
    assert!(
        o.stdout
            .contains(&format!("{checks} of {checks} checks passed")),
        "{}",
        o.stdout
    );
}

/// The comparison is not vacuous: a histogram count moved, a yield count
/// changed, another seed's run, each fails it.
fn a_wrong_result_fails_the_comparison() {
    let case = &cases::all()[0];
    let n = 4000;
    let plan = |seed| Plan::new(&case.study, n, seed, case.study.sampling.design).unwrap();
    let run = |p: &Plan| {
        let mut acc = Accumulators::new(p.specs.len(), p.freqs.len());
        CpuBackend::new(None, None)
            .unwrap()
            .evaluate(p, 0..n, &mut acc, &|_| {})
            .unwrap();
        acc
    };
    let p = plan(SEED);
    let tol = parity::Tolerance::CPU;
    let reference = parity::reference(&p, 0..n);
    let compare = |acc: &Accumulators| {
        parity::compare(
            &p,
            (&reference.model, acc),
            &reference,
            tol,
            ("model", "cpu"),
        )
    };
    let good = run(&p);
    assert!(compare(&good).passed());

    let mut moved = good.clone();
    let row = &mut moved.specs[0].frequencies[10];
    let bin = row.counts.iter().position(|&c| c > 0).unwrap();
    row.counts[bin] -= 1;
    row.counts[bin + 1] += 1;
    let out = compare(&moved);
    assert!(
        out.failures
            .iter()
            .any(|f| f.contains("moved bins away from an edge")),
        "{:?}",
        out.failures
    );

    let mut pass = good.clone();
    pass.specs[0].band_worst.pass -= 1;
    let out = compare(&pass);
    assert!(
        out.failures.iter().any(|f| f.contains("yield count")),
        "{:?}",
        out.failures
    );

    let other = run(&plan(SEED + 1));
    let out = compare(&other);
    assert!(out.failures.len() > 10, "{:?}", out.failures);
}
