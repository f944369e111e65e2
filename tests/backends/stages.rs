//! Stage-level parity (issue 9, item 4; vello's habit): each WGSL stage, dumped
//! by its own entry point of shaders/dump.wgsl, against the CPU function of the
//! same name on the same inputs, so that a wrong coefficient shows up as a wrong
//! coefficient and not as a drifted histogram. GPU-only.
//!
//! | stage (GpuBackend::)  | CPU function                        | tolerance (f32)                                  |
//! |-----------------------|-------------------------------------|--------------------------------------------------|
//! | dump_draws: bits      | Design::bits                        | identical (integer arithmetic)                   |
//! | dump_draws: u, 1−u, 2u−1 | Design::draw (UnitDraw)          | 4e-7 relative: an integer rounded to f32 (2^-24) and one or two roundings more |
//! | dump_values           | Plan::values (inverse CDFs)         | 1e-6 of max(|value|, the factor's tolerance): no f32 formula keeps relative precision near zero |
//! | dump_coefficients     | Plan::coefficients(&Plan::factors)  | COEFFICIENT_TOL of the term's largest |a_t| over the samples: the f32 rotation and drift products, cancellation-free |
//! | dump_error            | Plan::error, Plan::spec_value       | ERROR_TOL of Σ|a_t b_t| (+|W_y0|) for e, METRIC_TOL of max(m, 1e-3) for m: a sum of f32 products of f32 basis values |
//!
//! Every design and distribution (the parity study of gpu_parity.rs), the folded
//! reference terms, a horizontal bench (β_5..β_8, cross-axis) and the per-sample delay, start indices 0, 1234 and past 2^32;
//! dump_error also for every spec of a four-spec study (complex, drift: e_drift
//! before the reference ratio, absolute, phase).

use crate::gpu_parity::{plan, study, study_with_specs, SPECS};
use crate::{backend_tests, Target};
use gyrotol::engine::plan::{Plan, Term};
use gyrotol::model::metrics::Metric;
use gyrotol::model::C64;

backend_tests! {
    gpu_only: [
        draws_match_design_draw,
        draws_beyond_two_to_the_32,
        values_match_plan_values,
        coefficients_match_plan_coefficients,
        error_matches_plan_error,
    ],
}

/// Of each term's largest |a_t|; seen on lavapipe: at most 3.5e-7.
const COEFFICIENT_TOL: f64 = 2e-6;
/// Of Σ_t |a_t b_t| (+ |W_y0| with a per-sample delay), the terms e sums.
pub const ERROR_TOL: f64 = 5e-7;
/// Of max(m, 1e-3) for the metric's value; seen: at most 1e-6 (sqrt and the
/// division by |W| in f32 on top of e's rounding).
pub const METRIC_TOL: f64 = 5e-6;
/// A drift spec's e sums β_3..β_6 alone, whose f32 coefficients carry a rounding
/// relative to the term's largest |a_t| over the samples (see COEFFICIENT_TOL),
/// not to the sample's own, and nothing larger hides it: of Σ_t max|a_t| |b_t|.
/// Seen on lavapipe: 3.5e-7 (coefficients), so 1e-6.
pub const DRIFT_COEFFICIENT_TOL: f64 = 1e-6;
pub const COUNT: u32 = 1500;

/// The studies every stage is checked on: each design, then the reference terms
/// folded into the basis (random κ, constant τ), then a per-sample delay.
fn plans() -> Vec<(String, Plan)> {
    let mut v: Vec<(String, Plan)> = ["mc", "lhs", "sobol"]
        .iter()
        .map(|d| (d.to_string(), plan(&study(d, ""), 5000)))
        .collect();
    v.push((
        "folded reference".into(),
        plan(
            &study(
                "mc",
                "kappa = { tol = \"0.2 %\", dist = \"uniform\" }\ntau = \"0.05 ms\"",
            ),
            5000,
        ),
    ));
    v.push(("horizontal bench".into(), horizontal()));
    v.push((
        "four specs, per-sample reference".into(),
        plan(
            &study_with_specs(
                "mc",
                "kappa = { tol = \"0.2 %\", dist = \"normal\" }\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.2 ms\" }",
                SPECS,
            ),
            5000,
        ),
    ));
    v.push((
        "four specs, folded reference".into(),
        plan(
            &study_with_specs("sobol", "kappa = \"0.1 %\"\ntau = \"0.05 ms\"", SPECS),
            5000,
        ),
    ));
    v.push((
        "per-sample delay".into(),
        plan(
            &study(
                "sobol",
                "kappa = { tol = \"0.2 %\", dist = \"normal\" }\ntau = { dist = \"uniform\", min = \"0 ms\", max = \"0.2 ms\" }",
            ),
            5000,
        ),
    ));
    v
}

/// The main study on a horizontal bench with the Earth's rate and cross-axis
/// motion: the terms β_5..β_8 and the constant term.
fn horizontal() -> Plan {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    ))
    .unwrap()
    .replace("axis = \"vertical\"", "axis = \"horizontal\"\nup = \"y\"\nlatitude = \"55.75 deg\"\ncross_axis = { magnitude = 1e-3, phase = \"20 deg\" }")
    .replace("points = 1000             # 0.1 Hz steps", "points = 40");
    let s = gyrotol::Study::parse(&text, "h.toml", "h").unwrap_or_else(|e| panic!("{e}"));
    let p = plan(&s, 5000);
    for k in 5..=8 {
        assert!(p.terms.contains(&Term::Beta(k)), "β_{k} in {:?}", p.terms);
    }
    assert!(p.terms.contains(&Term::Constant));
    p
}

fn report(what: &str, bad: &[String]) {
    assert!(
        bad.is_empty(),
        "{what}: {} mismatches, first:\n{}",
        bad.len(),
        bad.iter().take(8).cloned().collect::<Vec<_>>().join("\n")
    );
}

fn check_draws(t: &Target, name: &str, p: &Plan, start: u64, count: u32) -> Vec<String> {
    let got = t.gpu().dump_draws(p, start, count).unwrap();
    let k = p.random.len();
    let mut bad = Vec::new();
    for i in 0..count as usize {
        let index = start + i as u64;
        for d in 0..k {
            let g = got[i * k + d];
            let want = p.design.bits(index, d);
            if g.bits != want {
                bad.push(format!(
                    "{name} sample {index} dim {d}: bits cpu {want:08x} gpu {:08x}",
                    g.bits
                ));
            }
            let u = p.design.draw(index, d);
            for (form, c, gv) in [
                ("u", u.lower, g.lower),
                ("1-u", u.upper, g.upper),
                ("2u-1", u.centered, g.centered),
            ] {
                if (c - gv as f64).abs() > 4e-7 * c.abs() {
                    bad.push(format!(
                        "{name} sample {index} dim {d} {form}: cpu {c:.9e} gpu {gv:.9e}"
                    ));
                }
            }
        }
    }
    bad
}

fn draws_match_design_draw(t: &Target) {
    for (name, p) in plans() {
        for start in [0u64, 1234] {
            report("dump_draws", &check_draws(t, &name, &p, start, COUNT));
        }
    }
}

fn draws_beyond_two_to_the_32(t: &Target) {
    let p = plan(&study("mc", ""), 1 << 40);
    report(
        "dump_draws",
        &check_draws(t, "mc", &p, (1u64 << 32) - 5, 10),
    );
}

fn values_match_plan_values(t: &Target) {
    for (name, p) in plans() {
        for start in [0u64, 1234] {
            let got = t.gpu().dump_values(&p, start, COUNT).unwrap();
            let k = p.random.len();
            let mut bad = Vec::new();
            for i in 0..COUNT as usize {
                let index = start + i as u64;
                for (d, c) in p.values(index).into_iter().enumerate() {
                    let g = got[i * k + d] as f64;
                    // Relative to the value, or to the factor's tolerance near zero.
                    let tol = 1e-6 * c.abs().max(p.random[d].distribution.tolerance());
                    if (c - g).abs() > tol {
                        bad.push(format!(
                            "{name} sample {index} {}: cpu {c:.9e} gpu {g:.9e} |diff| {:.2e} tol {tol:.2e}",
                            p.random[d].factor.key(),
                            (c - g).abs()
                        ));
                    }
                }
            }
            report("dump_values", &bad);
        }
    }
}

fn term_name(t: Term) -> String {
    match t {
        Term::Constant => "constant r".into(),
        Term::Beta(k) => format!("r*beta_{k}"),
        Term::Kappa => "r*kappa".into(),
    }
}

fn coefficients_match_plan_coefficients(t: &Target) {
    for (name, p) in plans() {
        for start in [0u64, 1234] {
            let got = t.gpu().dump_coefficients(&p, start, COUNT).unwrap();
            let cpu: Vec<_> = (0..COUNT as u64)
                .map(|i| p.coefficients(&p.factors(start + i)))
                .collect();
            let mut bad = Vec::new();
            for (ti, &term) in p.terms.iter().enumerate() {
                let scale = cpu.iter().map(|c| c.a[ti].abs()).fold(0.0, f64::max);
                let mut worst = 0.0f64;
                for (i, (c, g)) in cpu.iter().zip(&got).enumerate() {
                    let diff = (c.a[ti] - g.a[ti] as f64).abs();
                    worst = worst.max(diff / scale.max(1e-300));
                    if diff > COEFFICIENT_TOL * scale {
                        bad.push(format!(
                            "{name} sample {} {}: cpu {:.9e} gpu {:.9e} |diff| {diff:.2e} tol {:.2e}",
                            start + i as u64,
                            term_name(term),
                            c.a[ti],
                            g.a[ti],
                            COEFFICIENT_TOL * scale
                        ));
                    }
                }
                assert!(worst.is_finite(), "{name} {}", term_name(term));
            }
            for (i, (c, g)) in cpu.iter().zip(&got).enumerate() {
                for (what, cv, gv, tol) in [
                    ("kappa", c.kappa, g.kappa, 1e-6 * c.kappa.abs().max(1e-3)),
                    ("tau", c.tau, g.tau, 1e-6 * c.tau.abs().max(1e-4)),
                ] {
                    if (cv - gv as f64).abs() > tol {
                        bad.push(format!(
                            "{name} sample {} {what}: cpu {cv:.9e} gpu {gv:.9e}",
                            start + i as u64
                        ));
                    }
                }
                // Past the plan's terms the GPU writes zeros.
                assert!(g.a[p.terms.len()..].iter().all(|&x| x == 0.0));
            }
            report("dump_coefficients", &bad);
        }
    }
}

/// e of spec `s` as the kernels sum it: a drift spec's drift terms alone, before
/// the reference ratio; any other spec's Plan::error.
fn spec_error(p: &Plan, c: &gyrotol::engine::plan::SampleCoefficients, fi: usize, s: usize) -> C64 {
    if p.specs[s].metric == Metric::Drift {
        let k = p.terms.len();
        let b = &p.drift_basis[fi * k..(fi + 1) * k];
        (0..k).map(|t| b[t] * c.a[t]).sum()
    } else {
        p.error(c, fi)
    }
}

fn error_matches_plan_error(t: &Target) {
    for (name, p) in plans() {
        let freqs = [0, p.freqs.len() / 3, p.freqs.len() - 1];
        for (s, fi) in (0..p.specs.len()).flat_map(|s| freqs.map(|fi| (s, fi))) {
            let start = 1234u64;
            let got = t.gpu().dump_spec_error(&p, s, fi, start, COUNT).unwrap();
            let w = p.w_y0[fi].norm();
            let drift = p.specs[s].metric == Metric::Drift;
            let k = p.terms.len();
            let basis = p.spec_basis(s);
            let coefficients: Vec<_> = (0..COUNT as u64)
                .map(|i| p.coefficients(&p.factors(start + i)))
                .collect();
            let coefficient_scale: f64 = if drift {
                (0..k)
                    .map(|t| {
                        let largest = coefficients
                            .iter()
                            .map(|c| c.a[t].abs())
                            .fold(0.0, f64::max);
                        largest * basis[fi * k + t].norm()
                    })
                    .sum()
            } else {
                0.0
            };
            let mut bad = Vec::new();
            for (i, g) in got.iter().enumerate() {
                let index = start + i as u64;
                let c = coefficients[i];
                let e = spec_error(&p, &c, fi, s);
                let m = p.spec_value(&c, fi, s);
                let de = (e - C64::new(g.re as f64, g.im as f64)).norm();
                // f32 rounding is relative to the terms summed, not to their sum.
                let mut scale: f64 = (0..k).map(|t| (basis[fi * k + t] * c.a[t]).norm()).sum();
                if p.per_sample_delay && !drift {
                    scale += w;
                }
                let e_tol = ERROR_TOL * scale + DRIFT_COEFFICIENT_TOL * coefficient_scale;
                // The metric: its own rounding, relative (to 1e-3 at least), plus
                // e's rounding carried through (|Δe|/|W_y0|, in degrees for the
                // phase: it shows with a per-sample delay, whose reference ratio
                // cancels terms of |W_y0|'s size); for a drift and an absolute
                // error, relative plus e's tolerance once scaled.
                let m_tol = if p.specs[s].metric.is_relative() {
                    let unit = if p.specs[s].metric == Metric::Phase {
                        180.0 / std::f64::consts::PI
                    } else {
                        1.0
                    };
                    METRIC_TOL * m.abs().max(1e-3) + de / w * unit
                } else {
                    METRIC_TOL * m.abs() + e_tol * p.scale_square(s, fi).sqrt()
                };
                let dm = (m - g.metric as f64).abs();
                if de > e_tol || dm > m_tol {
                    bad.push(format!(
                        "{name} spec {} {} Hz sample {index}: e cpu {e:.9e} gpu ({:.9e}, {:.9e}) |diff| {de:.2e} (tol {e_tol:.2e}); m cpu {m:.9e} gpu {:.9e} |diff| {dm:.2e} (tol {m_tol:.2e})",
                        p.specs[s].name, p.freqs[fi], g.re, g.im, g.metric
                    ));
                }
            }
            report("dump_error", &bad);
        }
    }
}
