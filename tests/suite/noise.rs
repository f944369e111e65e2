//! Measurement noise and dwell (docs/model.md §14), held to closed forms (the
//! noise-only Rayleigh yields, on every backend, are in tests/backends/noise.rs):
//! φ̂'s spread is the calibration's noise over |Re W_xx|; the study's
//! keys refuse what a bench cannot do.

use crate::common::*;
use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::plan::Plan;
use gyrotol::model::C64;
use gyrotol::study::{DesignName, Study};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// `gyrotol check` exits 2 on the study at `path`, its message naming each of `needles`.
fn check_refuses(path: &std::path::Path, needles: &[&str]) {
    let o = gyrotol(&["check", path.to_str().unwrap()]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    for n in needles {
        assert!(o.stderr.contains(n), "{n:?} in {}", o.stderr);
    }
}

/// σ of each part of the noise in units of W, from MODEL.md §11 directly:
/// √G / (Ω0 √T) with √G the density in rad/s/√Hz.
fn sigma(density_deg_s: f64, amplitude_deg_s: f64, dwell_s: f64) -> f64 {
    density_deg_s * DEG / (amplitude_deg_s * DEG * dwell_s.sqrt())
}

#[test]
fn a_doubled_dwell_shrinks_the_noise_by_root_two() {
    let point = |dwell: &str| {
        let text = format!(
            "[study]\nname = \"p\"\nkind = \"point\"\n[grid]\nhz = [3, 30]\n\
             [bench]\ndwell = \"{dwell}\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n"
        );
        let study = Study::parse(&text, "p.toml", "p").expect("a valid study");
        gyrotol::analysis::point::of_study(&study)
    };
    let (one, two) = (point("5 s"), point("10 s"));
    for (a, b) in one.iter().zip(&two) {
        assert_rel(
            "σ(5 s)/σ(10 s)",
            a.noise_sigma / b.noise_sigma,
            2f64.sqrt(),
            1e-12,
        );
        // The paper's bench amplitude, 50 °/s, the default.
        assert_rel("σ(5 s)", a.noise_sigma, sigma(0.01, 50.0, 5.0), 1e-12);
    }
}

#[test]
fn an_angle_random_walk_is_root_two_times_its_density() {
    // IEEE Std 952: N through the two-sided PSD, √G = √2 N.
    let text = |noise: &str| {
        format!(
            "[study]\nname = \"p\"\nkind = \"point\"\n[grid]\nhz = [5]\n\
             [bench]\ndwell = \"2 s\"\n[noise]\n{noise}\n"
        )
    };
    let of = |noise: &str| {
        let study = Study::parse(&text(noise), "p.toml", "p").expect("a valid study");
        gyrotol::analysis::point::of_study(&study)[0].noise_sigma
    };
    let arw = of("arw = \"0.6 deg/sqrt(h)\"");
    let density = of(&format!(
        "density = \"{} deg/s/sqrt(Hz)\"",
        2f64.sqrt() * 0.6 / 60.0
    ));
    assert_rel("σ of the ARW against its density", arw, density, 1e-12);
}

#[test]
fn phi_hat_spreads_by_the_calibrations_noise_over_re_w_xx() {
    // No installation factor: φ̂ = atan2(−Re ŷ, Re x̂) moves by the noise alone,
    // to first order −n_y,re / Re W_xx (MODEL.md §11).
    let n = 40_000u64;
    let text = "[study]\nname = \"cal\"\nkind = \"monte_carlo\"\nsamples = 40000\n\
         [grid]\nhz = [20]\n[bench]\ndwell = \"2 s\"\ncalibration_dwell = \"50 s\"\n\
         [noise]\ndensity = \"0.02 deg/s/sqrt(Hz)\"\n\
         [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n";
    let study = Study::parse(text, "cal.toml", "cal").expect("a valid study");
    let plan = Plan::new(&study, n, 9, DesignName::Mc).expect("a plan");
    let phi: Vec<f64> = (0..n)
        .map(|i| plan.sample(i).coefficients.phi_hat)
        .collect();
    let mean = phi.iter().sum::<f64>() / n as f64;
    let sd = (phi.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let re_w_xx = gyrotol::model::transfer::ClosedLoop::at(&study.gyro, 1.0)
        .w_xx
        .re;
    let expected = sigma(0.02, 50.0, 50.0) / re_w_xx.abs();
    // 5 standard errors of a standard deviation, and the linearization's own
    // error (second order in σ/|Re W_xx|, here below 1e-3 of it).
    let se = expected / (2.0 * n as f64).sqrt();
    assert!(
        (sd - expected).abs() < 5.0 * se + 2e-3 * expected,
        "σ(φ̂) = {sd}, closed form {expected}"
    );
}

#[test]
fn noise_keys_refuse_what_a_bench_cannot_do() {
    let dir = scratch("noise-refusals");
    let base = "[study]\nname = \"n\"\nkind = \"monte_carlo\"\nsamples = 4096\n\
                [grid]\nhz = [1, 10, 100]\n";
    let cases: [(&str, &[&str]); 9] = [
        (
            "[bench]\ndwell = \"0.5 s\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n",
            &["bench.dwell", "\"0.5 s\"", "shorter than one period at 1 Hz"],
        ),
        (
            "[bench]\ndwell = \"5 s\"\n[noise]\ndensity = \"0.01 deg/s\"\n",
            &["noise.density", "wrong dimension"],
        ),
        (
            "[bench]\ndwell = \"5 s\"\n[noise]\ndensity = \"0.1 deg/sqrt(h)\"\n",
            &["noise.density", "wrong dimension", "deg/s/sqrt(Hz)"],
        ),
        (
            "[bench]\ndwell = \"5 s\"\nsample_rate = \"150 Hz\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n",
            &["bench.sample_rate", "\"150 Hz\"", "twice the highest frequency", "100 Hz"],
        ),
        (
            "[bench]\ndwell = \"5 s\"\ndwell_cycles = 10\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n",
            &["bench.dwell_cycles", "give the dwell once"],
        ),
        (
            "[bench]\ndwell_cycles = 2.5\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n",
            &["bench.dwell_cycles", "2.5", "whole number"],
        ),
        (
            "[bench]\ndwell = \"5 s\"\n[noise]\nquantization = \"1 arcsec\"\n",
            &["noise.quantization", "sample_rate"],
        ),
        (
            "[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n",
            &["bench.dwell", "(missing)", "dwell_cycles"],
        ),
        (
            "[bench]\ndwell = \"5 s\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\narw = \"0.1 deg/sqrt(h)\"\n",
            &["noise.arw", "once"],
        ),
    ];
    for (i, (tail, needles)) in cases.iter().enumerate() {
        let path = dir.join(format!("case{i}.toml"));
        std::fs::write(&path, format!("{base}{tail}")).unwrap();
        let out = dir.join(format!("out{i}"));
        let o = gyrotol(&[
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 2, "case {i}: {}", o.stderr);
        for needle in *needles {
            assert!(
                o.stderr.contains(needle),
                "case {i}: `{needle}` in {}",
                o.stderr
            );
        }
        assert!(!out.exists(), "case {i}: nothing written");
    }
}

#[test]
fn a_calibration_buried_in_noise_is_a_warning_naming_its_frequency() {
    let dir = scratch("noise-calibration-warning");
    let path = dir.join("s.toml");
    std::fs::write(
        &path,
        "[study]\nname = \"n\"\nkind = \"point\"\n[grid]\nhz = [0.2, 10]\n\
         [bench]\ndwell = \"10 s\"\n[noise]\ndensity = \"30 deg/s/sqrt(Hz)\"\n\
         [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"0.2 Hz\"]\n",
    )
    .unwrap();
    let o = gyrotol(&["check", path.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let all = format!("{}{}", o.stdout, o.stderr);
    assert!(
        all.contains("calibration at 0.2 Hz") && all.contains("times its noise"),
        "{all}"
    );
}

#[test]
fn check_states_the_tests_duration() {
    let dir = scratch("noise-duration");
    let path = dir.join("s.toml");
    // 1 Hz: 10 s; 3 Hz: 10 s (30 periods); 0.16 Hz: 10 s rounds up to 12.5 s
    // (two periods); three settlings of 2 s: 38.5 s.
    std::fs::write(
        &path,
        "[study]\nname = \"n\"\nkind = \"point\"\n[grid]\nhz = [0.16, 1, 3]\n\
         [bench]\ndwell = \"10 s\"\nsettle = \"2 s\"\n",
    )
    .unwrap();
    let o = gyrotol(&["check", path.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("the test takes 38.5 s"), "{}", o.stdout);
}

#[test]
fn a_dwell_sweep_gives_the_noise_of_each_dwell() {
    let text = "[study]\nname = \"dwell sweep\"\nkind = \"sweep\"\n\
         [grid]\nhz = [2, 10, 40]\n[bench]\ndwell = \"4 s\"\n\
         [noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n\
         [[sweep]]\nname = \"dwell\"\nfactor = \"dwell\"\nvalues = [\"2 s\", \"8 s\"]\n\
         [[sweep]]\nname = \"phi\"\nfactor = \"phi\"\nvalues = [\"10 arcmin\"]\n";
    let study = Study::parse(text, "ds.toml", "ds").expect("a valid study");
    let lines = gyrotol::analysis::sweep::run(&study);
    assert_eq!(lines.len(), 3);
    // Whole periods at every grid frequency: σ = density/(Ω0 √T) exactly.
    for (line, dwell) in [(&lines[0], 2.0), (&lines[1], 8.0), (&lines[2], 4.0)] {
        for r in &line.rows {
            assert_rel(
                &format!("{} at {} Hz", line.value_label(), r.freq_hz),
                r.noise_sigma,
                sigma(0.01, 50.0, dwell),
                1e-12,
            );
        }
    }
    // And the CLI draws the dwell case's noise.
    let dir = scratch("dwell-sweep");
    let path = dir.join("ds.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let o = gyrotol(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(out.join("dwell.png").is_file() && out.join("phi.png").is_file());
    // A dwell sweep without noise, and a dwell shorter than a period, are refused.
    let quiet = text.replace("[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n", "");
    std::fs::write(&path, &quiet).unwrap();
    check_refuses(&path, &["sweep[0].factor", "[noise]"]);
    std::fs::write(&path, text.replace("[\"2 s\", \"8 s\"]", "[\"0.1 s\"]")).unwrap();
    check_refuses(&path, &["sweep[0].values[0]", "one period"]);
}

/// Noise alone, direct reduction: a sample passes at f with probability
/// 1 − exp(−a_f T), a_f = ε²|W_y0|²Ω0²/(2G) (Rayleigh), independently per
/// frequency, so the least total dwell for a joint yield q is the Lagrange
/// optimum T_f = ln(1 + λa_f)/a_f with Π (1 − 1/(1 + λa_f)) = q, solved here
/// by bisection in λ, apart from the tool's search.
#[test]
fn a_dwell_plan_for_noise_alone_is_the_lagrange_optimum_and_verifies() {
    let grid = [2.0, 5.0, 10.0, 20.0, 40.0];
    let (density, amplitude, eps, p): (f64, f64, f64, f64) = (0.05, 50.0, 0.01, 0.95);
    let text = format!(
        "[study]\nname = \"dwell\"\nkind = \"dwell\"\nseed = 5\n[grid]\nhz = {grid:?}\n\
         [bench]\namplitude = \"{amplitude} deg/s\"\ndwell = \"4 s\"\nsettle = \"2 s\"\n\
         [noise]\ndensity = \"{density} deg/s/sqrt(Hz)\"\n\
         [spec]\nmax_error = \"1 %\"\nband = [\"2 Hz\", \"40 Hz\"]\nprobability = {p}\n\
         [allocation]\nsamples = 20000\nverify_samples = 100000\n"
    );
    let dir = scratch("dwell-plan");
    let path = dir.join("d.toml");
    std::fs::write(&path, &text).unwrap();
    let out = dir.join("out");
    let o = gyrotol(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("dwell_plan.json")).unwrap())
            .unwrap();
    let dwell: Vec<f64> = json["dwell_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let study = Study::parse(&text, "d.toml", "d").unwrap();
    let a: Vec<f64> = grid
        .iter()
        .map(|&f| {
            let w = gyrotol::model::transfer::ClosedLoop::at(&study.gyro, f)
                .w_yx
                .norm();
            let s1 = sigma(density, amplitude, 1.0) / w;
            eps * eps / (2.0 * s1 * s1)
        })
        .collect();
    // Whole periods, at least one.
    for (&f, &t) in grid.iter().zip(&dwell) {
        assert!(
            (f * t - (f * t).round()).abs() < 1e-6 && f * t >= 1.0,
            "{t} s at {f} Hz"
        );
    }
    // The plan's own yield, in closed form, and the independent run's.
    let yield_of = |d: &[f64]| {
        d.iter()
            .zip(&a)
            .map(|(t, a)| 1.0 - (-a * t).exp())
            .product::<f64>()
    };
    let planned = yield_of(&dwell);
    let verify = json["verification"]["yield"].as_f64().unwrap();
    let se = (planned * (1.0 - planned) / 100_000.0).sqrt();
    assert!(
        (verify - planned).abs() < 5.0 * se,
        "verified {verify}, closed form {planned}"
    );
    assert_eq!(json["verification"]["verified"], true);
    // The total against the optimum: at least T*(p) less the search's
    // sampling error (the searched yield's lower bound met p over 20000
    // samples), at most T* at p plus 4 s.e. plus a period per frequency.
    let optimum = |q: f64| -> f64 {
        let yield_at = |l: f64| a.iter().map(|a| 1.0 - 1.0 / (1.0 + l * a)).product::<f64>();
        let (mut lo, mut hi) = (1e-6f64, 1e12f64);
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if yield_at(mid) < q {
                lo = mid
            } else {
                hi = mid
            }
        }
        a.iter().map(|a| (1.0 + hi * a).ln() / a).sum()
    };
    let search_se = (p * (1.0 - p) / 20_000.0).sqrt();
    let total: f64 = dwell.iter().sum();
    let lowest = optimum(p - 4.0 * search_se);
    let highest = optimum(p + 4.0 * search_se) + grid.iter().map(|f| 1.0 / f).sum::<f64>();
    assert!(
        total >= lowest && total <= highest,
        "Σ dwell {total} s, optimum between {lowest} and {highest} s"
    );
    // The duration adds the settling per frequency.
    assert_rel(
        "duration",
        json["duration_s"].as_f64().unwrap(),
        total + 2.0 * grid.len() as f64,
        1e-12,
    );
    assert!(out.join("dwell.png").is_file() && out.join("dwell_plan.parquet").is_file());
    // A dwell study without noise, or with the Monte Carlo's sample keys, is refused by name.
    let quiet = text.replace(
        &format!("[noise]\ndensity = \"{density} deg/s/sqrt(Hz)\"\n"),
        "",
    );
    std::fs::write(&path, quiet).unwrap();
    check_refuses(&path, &["`noise`", "dwell"]);
    std::fs::write(
        &path,
        text.replace("seed = 5\n", "seed = 5\nsamples = 1000\n"),
    )
    .unwrap();
    check_refuses(&path, &["study.samples", "[allocation]"]);
}

#[test]
fn an_axis_corrected_dwell_plan_chooses_and_verifies_its_calibration_dwell() {
    let text = "[study]\nname = \"dwell\"\nkind = \"dwell\"\nseed = 3\n[grid]\nhz = [5, 20, 40]\n\
         [bench]\namplitude = \"50 deg/s\"\ndwell = \"4 s\"\nsettle = \"2 s\"\n\
         [defects]\nphi = { tol = \"2 deg\", dist = \"uniform\" }\n\
         [noise]\ndensity = \"0.05 deg/s/sqrt(Hz)\"\n\
         [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n\
         [spec]\nmax_error = \"2 %\"\nband = [\"5 Hz\", \"40 Hz\"]\nprobability = 0.95\n\
         [allocation]\nsamples = 10000\nverify_samples = 50000\n";
    let study = Study::parse(text, "c.toml", "c").unwrap();
    let cpu = CpuBackend::new(Some(2), None).unwrap();
    let plan = gyrotol::analysis::dwell::plan(&study, &cpu, &|_| {}).unwrap();
    assert_eq!(plan.calibration.len(), 1);
    let (f, t) = plan.calibration[0];
    assert_eq!(f, 1.0);
    // One of the ladder's whole numbers of periods, and verified apart.
    assert!(
        t >= 1.0 && (t.log2() - t.log2().round()).abs() < 1e-9,
        "{t} s"
    );
    assert!(plan.verification.verified, "{:?}", plan.verification);
    // The calibration is not on the grid: its dwell and settling are in the test.
    let total: f64 = plan.dwell_s.iter().sum::<f64>() + t + 2.0 * 4.0;
    assert_rel("duration", plan.duration_s, total, 1e-12);
}

/// An uncertainty study of the MG-4 at `hz` with `defects`, the noise of a
/// 0.01 °/s/√Hz density over `dwell`, and `extra` keys.
fn uncertainty(hz: &str, defects: &str, noise: bool, extra: &str) -> Study {
    let noise = if noise {
        "[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n"
    } else {
        ""
    };
    let bench = if extra.contains("axis_corrected") {
        "calibration_dwell = \"20 s\"\n"
    } else {
        ""
    };
    let text = format!(
        "[study]\nname = \"u\"\nkind = \"uncertainty\"\nsamples = 20000\n\
         [grid]\nhz = [{hz}]\n[bench]\ndwell = \"5 s\"\n{bench}\
         {noise}[defects]\n{defects}{extra}"
    );
    Study::parse(&text, "u.toml", "u").expect("a valid study")
}

fn run_uncertainty(study: &Study) -> gyrotol::analysis::uncertainty::UncertaintyResult {
    gyrotol::analysis::uncertainty::run(study, Default::default(), &|_| {}).expect("a run")
}

#[test]
fn an_uncertainty_budget_takes_the_noise_as_inputs() {
    // Direct reduction: e = e_installation + n, n's parts independent normals
    // of σ = √G/(Ω0√T) (MODEL.md §11), so the budget gains two lines of
    // sensitivity 1 and u(e)² grows by 2σ² exactly (e is linear in n).
    let defects = "alpha1 = { tol = \"20 arcmin\", dist = \"normal\" }\n";
    let quiet = run_uncertainty(&uncertainty("2, 40", defects, false, ""));
    let noisy = run_uncertainty(&uncertainty("2, 40", defects, true, ""));
    let s = sigma(0.01, 50.0, 5.0);
    for (q, n) in quiet.frequencies.iter().zip(&noisy.frequencies) {
        let lines: Vec<_> = n
            .gum
            .lines
            .iter()
            .filter(|l| l.factor.starts_with("noise_y"))
            .collect();
        assert_eq!(lines.len(), 2, "{:?}", n.gum.lines);
        for (l, c) in lines.iter().zip([C64::new(1.0, 0.0), C64::new(0.0, 1.0)]) {
            assert_rel("u of the noise", l.standard_uncertainty, s, 1e-12);
            assert!(
                (l.sensitivity - c).norm() < 1e-9,
                "{}: {}",
                l.factor,
                l.sensitivity
            );
        }
        let var = |g: &gyrotol::analysis::uncertainty::budget::Gum| g.u_re.powi(2) + g.u_im.powi(2);
        assert_rel(
            "u²(e) with noise",
            var(&n.gum),
            var(&q.gum) + 2.0 * s * s,
            1e-9,
        );
        let shares: f64 = n.gum.lines.iter().map(|l| l.share).sum();
        assert!((shares - 1.0).abs() < 1e-12, "shares sum to {shares}");
        // The Monte Carlo pass draws the same noise: its variance within five
        // standard errors of the GUM's (normal inputs, e linear in both).
        let mc = n.u_re.powi(2) + n.u_im.powi(2);
        let se = var(&n.gum) * (2.0 / noisy.samples as f64).sqrt();
        assert!(
            (mc - var(&n.gum)).abs() < 5.0 * se,
            "{mc} against {}",
            var(&n.gum)
        );
    }
}

#[test]
fn noise_alone_is_a_normal_uncertainty_about_no_bias() {
    // No installation factor: every sample's e is the noise, so the Monte Carlo
    // pass's bias is 0 and u(Re e) = u(Im e) = σ within their standard errors.
    let r = run_uncertainty(&uncertainty("3, 30", "", true, ""));
    let s = sigma(0.01, 50.0, 5.0);
    let n = r.samples as f64;
    for f in &r.frequencies {
        assert!(f.bias.norm() < 5.0 * s / n.sqrt(), "bias {}", f.bias);
        for u in [f.u_re, f.u_im] {
            assert!((u - s).abs() < 5.0 * s / (2.0 * n).sqrt(), "u {u}, σ {s}");
        }
        assert_rel("GUM u(Re e)", f.gum.u_re, s, 1e-9);
        assert_rel("GUM u(Im e)", f.gum.u_im, s, 1e-9);
    }
}

#[test]
fn the_calibrations_noise_enters_every_frequencys_budget_through_phi_hat() {
    // Axis-corrected, noise alone: φ̂ = atan2(−Y, X) with Y = Re ŷ, X = Re x̂
    // at 1 Hz, and e^c = e cos φ̂ − 2 sin²(φ̂/2) W_y0 + x̂ sin φ̂ (MODEL.md §9),
    // so ∂e^c/∂n_cal,y = (W_xx cos φ̂ − W_y0 sin φ̂)·(−X/(X² + Y²)) at every
    // frequency, from the closed-loop responses alone.
    let study = uncertainty(
        "5, 40",
        "",
        true,
        "[reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n",
    );
    let r = run_uncertainty(&study);
    let at = |f: f64| gyrotol::model::transfer::ClosedLoop::at(&study.gyro, f);
    let cal = at(1.0);
    let (x, y) = (cal.w_xx.re, cal.w_yx.re);
    let phi = (-y).atan2(x);
    let d_phi = -x / (x * x + y * y);
    for f in &r.frequencies {
        let w = at(f.freq_hz);
        let expected = (w.w_xx * phi.cos() - w.w_yx * phi.sin()) * d_phi;
        let line = f
            .gum
            .lines
            .iter()
            .find(|l| l.factor == "calibration_noise_y_re (1 Hz)")
            .expect("the calibration's line");
        assert_rel(
            "σ of the calibration",
            line.standard_uncertainty,
            sigma(0.01, 50.0, 20.0),
            1e-12,
        );
        assert!(
            (line.sensitivity - expected).norm() < 1e-6 * expected.norm(),
            "{} Hz: {} against {expected}",
            f.freq_hz,
            line.sensitivity
        );
        // The Monte Carlo pass draws the calibration's noise into φ̂ as well.
        let (gum, mc) = (
            f.gum.u_re.powi(2) + f.gum.u_im.powi(2),
            f.u_re.powi(2) + f.u_im.powi(2),
        );
        let se = gum * (2.0 / r.samples as f64).sqrt();
        assert!(
            (mc - gum).abs() < 5.0 * se + 1e-3 * gum,
            "{mc} against {gum}"
        );
    }
}

#[test]
fn a_noisy_run_states_the_noises_share_of_the_error() {
    // Direct reduction: e = e_inst + n with n independent of the installation,
    // so the noise's share of u²(e) is 2σ²/(2σ² + V_inst), V_inst the
    // installation's variance of e from the first-principles model.
    let dir = scratch("noise_share");
    let study = study_file(
        &dir,
        "s.toml",
        "[study]\nname = \"share\"\nkind = \"monte_carlo\"\nsamples = 20000\nseed = 4\n\
         [grid]\nhz = [3, 20, 90]\n[bench]\ndwell = \"4 s\"\n\
         [noise]\ndensity = \"0.07 deg/s/sqrt(Hz)\"\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [spec]\nmax_error = \"50 %\"\nprobability = 0.9\n",
    );
    let out = dir.join("out");
    let o = run_on_cpu(&study, &out);
    assert!(
        o.stdout.contains("measurement noise: its share"),
        "{}",
        o.stdout
    );
    for file in ["noise_share.png", "frequency_stats.parquet", "report.html"] {
        assert!(out.join(file).exists(), "{file}");
    }
    assert!(std::fs::read_to_string(out.join("report.html"))
        .unwrap()
        .contains("noise_share.png"));
    let shares = f64_column(
        &read_parquet(&out.join("frequency_stats.parquet")),
        "noise_share",
    );
    let parsed = Study::parse(&std::fs::read_to_string(&study).unwrap(), "s.toml", "s").unwrap();
    let n = gyrotol::analysis::noise_share::SAMPLES;
    let plan = Plan::new(&parsed, 20_000, 4, DesignName::Mc).expect("a plan");
    let s = sigma(0.07, 50.0, 4.0);
    for (k, &f) in [3.0, 20.0, 90.0].iter().enumerate() {
        let es: Vec<C64> = (0..n)
            .map(|i| {
                crate::independent_model::independent_error(
                    &parsed.gyro,
                    &parsed.bench,
                    &plan.factors(i),
                    f,
                )
            })
            .collect();
        let mean = es.iter().sum::<C64>() / n as f64;
        let v_inst = es.iter().map(|e| (e - mean).norm_sqr()).sum::<f64>() / (n - 1) as f64;
        let expected = 2.0 * s * s / (2.0 * s * s + v_inst);
        // The sampled variances' errors, √(2/n) each, a few percent in all.
        assert!(
            (shares[k] - expected).abs() < 0.05 * expected.min(1.0 - expected) + 0.01,
            "{f} Hz: share {} against {expected}",
            shares[k]
        );
    }
    // A case where neither dominates, so the check has teeth both ways.
    assert!(shares.iter().all(|&v| v > 0.3 && v < 0.95), "{shares:?}");
}

/// An allocation of α1 (which e at 20 Hz does not see) under noise whose
/// Rayleigh yield at 20 Hz over a dwell of μ s is 1 − exp(−1.5 μ): 0.78 at
/// μ = 1, 0.95 at 2, 0.9975 at 4 (MODEL.md §11).
fn trade_study(extra: &str) -> (Study, f64) {
    let w = gyrotol::model::transfer::ClosedLoop::at(&gyrotol::model::gyro::Gyro::mg4(), 20.0)
        .w_yx
        .norm();
    let epsilon = 0.05;
    // (ε|W|)²/(2σ²) = 1.5 at 1 s: σ = ε|W|/√3, density = σ Ω0 √T.
    let sigma_1 = epsilon * w / 3f64.sqrt();
    let density = sigma_1 * 50.0;
    let text = format!(
        "[study]\nname = \"trade\"\nkind = \"allocate\"\nsamples = 4096\nseed = 8\n\
         [grid]\nhz = [20]\n[bench]\ndwell = \"1 s\"\nsettle = \"2 s\"\n\
         [noise]\ndensity = \"{density:.15e} deg/s/sqrt(Hz)\"\n\
         [defects]\nalpha1 = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
         [spec]\nmetric = \"complex\"\nmax_error = {epsilon}\nprobability = 0.99\n\
         [allocation]\nsamples = 6000\nverify_samples = 40000\n{extra}\n"
    );
    (
        Study::parse(&text, "t.toml", "t").expect("a valid study"),
        1.5,
    )
}

#[test]
fn the_tolerance_dwell_trade_picks_the_shortest_dwell_the_noise_allows() {
    // α1 is free at every dwell (the tolerance term is the same wherever the
    // spec can be met), so the trade's best is the shortest dwell whose
    // Rayleigh yield clears 0.99: 2^2 s on the ladder; the rungs' durations
    // are μ·1 s + 2 s of settling.
    let (study, a) = trade_study("bench_time_weight = 0.01");
    let cpu = CpuBackend::new(Some(2), None).unwrap();
    let alloc = gyrotol::analysis::allocation::allocate(&study, &cpu).expect("an allocation");
    let t = alloc.dwell_trade.expect("a trade");
    let chosen = &t.rungs[t.chosen];
    assert_eq!(chosen.dwell_scale, 4.0, "{:#?}", t.rungs);
    for r in &t.rungs {
        assert_rel("duration", r.duration_s, r.dwell_scale + 2.0, 1e-12);
        let closed = 1.0 - (-a * r.dwell_scale).exp();
        assert_eq!(
            r.tolerance_value.is_finite(),
            closed > 0.99,
            "{} s: {closed}",
            r.dwell_scale
        );
    }
    let v = t.verify.expect("verified");
    let expected = 1.0 - (-4.0 * a).exp();
    let se = (expected * (1.0 - expected) / v.samples as f64).sqrt();
    assert!(
        (v.yield_ - expected).abs() < 5.0 * se,
        "{} against {expected}",
        v.yield_
    );
    assert!(v.verified);
}

#[test]
fn a_bench_time_weight_needs_noise_and_an_allocation() {
    let dir = scratch("trade_refusals");
    let cases = [
        ("bench_time_weight = -1", "must be a positive number"),
        ("bench_time_weight = 0", "must be a positive number"),
    ];
    for (i, (key, why)) in cases.iter().enumerate() {
        let text = format!(
            "[study]\nname = \"t\"\nkind = \"allocate\"\n[grid]\nhz = [20]\n\
             [bench]\ndwell = \"1 s\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n\
             [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
             [spec]\nmax_error = 0.05\nprobability = 0.9\n[allocation]\n{key}\n"
        );
        let path = dir.join(format!("w{i}.toml"));
        std::fs::write(&path, text).unwrap();
        check_refuses(&path, &["allocation.bench_time_weight", why]);
    }
    let quiet = dir.join("quiet.toml");
    std::fs::write(
        &quiet,
        "[study]\nname = \"t\"\nkind = \"allocate\"\n[grid]\nhz = [20]\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [spec]\nmax_error = 0.05\nprobability = 0.9\n[allocation]\nbench_time_weight = 0.01\n",
    )
    .unwrap();
    check_refuses(
        &quiet,
        &["allocation.bench_time_weight", "no measurement noise"],
    );
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        "[study]\nname = \"t\"\nkind = \"dwell\"\n[grid]\nhz = [20]\n\
         [bench]\ndwell = \"1 s\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [spec]\nmax_error = 0.05\nprobability = 0.9\n[allocation]\nbench_time_weight = 0.01\n",
    )
    .unwrap();
    check_refuses(&other, &["allocation.bench_time_weight", "\"dwell\""]);
}
