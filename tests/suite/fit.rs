//! `gyrotol fit` (docs/record.md, "Fitting the unit"): the unit recovered
//! from its record within its stated uncertainty, at the stated coverage over
//! many seeds, u(φ) as the closed-form Fisher information gives it, and
//! fitted.toml a study on the fitted unit that the other commands run.

use crate::common::*;
use crate::independent_model::independent_outputs;
use gyrotol::analysis::fit::{self, parameters};
use gyrotol::model::C64;
use gyrotol::record::{BenchRecord, RecordRow};
use gyrotol::study::Study;

/// A unit of an MG-4 lot (the loop spread as studies/mg4_lot.toml spreads
/// it), installed with φ unknown to 10 arcmin, measured with the outputs'
/// noise over 10 s at each of 40 frequencies.
const LOT_UNIT: &str = "[study]\nname = \"unit\"\nkind = \"uncertainty\"\nsamples = 1000\n\
    [gyro]\npreset = \"MG-4\"\n\
    [gyro.loop]\ngain = { tol = \"10 %\", dist = \"normal\" }\nlag = { tol = \"10 %\", dist = \"normal\" }\n\
    filter = { tol = \"10 %\", dist = \"normal\" }\nfilter_damping = { tol = \"15 %\", dist = \"normal\" }\n\
    [bench]\naxis = \"vertical\"\namplitude = \"50 deg/s\"\ndwell = \"10 s\"\n\
    [grid]\nstart = \"5 Hz\"\nstop = \"100 Hz\"\npoints = 40\nspacing = \"log\"\n\
    [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
    [noise]\narw = \"0.05 deg/sqrt(h)\"\n";

fn truth_of(truth: &gyrotol::analysis::simulate::Truth, key: &str) -> f64 {
    truth
        .factors
        .iter()
        .find(|f| f.key == key)
        .unwrap_or_else(|| panic!("{key} in the truth"))
        .value
}

/// `gyrotol fit RECORD --study STUDY --out OUT`.
fn fit_cli(record: &str, study: &str, out: &str) -> Output {
    gyrotol(&["fit", record, "--study", study, "--out", out])
}

#[test]
fn simulate_then_fit_covers_the_drawn_unit_at_the_stated_rate() {
    let study = Study::parse(LOT_UNIT, "unit.toml", "unit").unwrap();
    let ps = parameters::default_parameters(&study);
    let keys: Vec<&str> = ps.iter().map(|p| p.key()).collect();
    assert_eq!(keys, ["gain", "lag", "filter", "filter_damping", "phi"]);
    let request = fit::FitRequest {
        parameters: ps.clone(),
        max_iterations: fit::DEFAULT_MAX_ITERATIONS,
    };
    const SEEDS: u64 = 200;
    let mut covered = vec![0u32; ps.len()];
    let mut worst: f64 = 0.0;
    for seed in 0..SEEDS {
        let s = gyrotol::analysis::simulate::simulate(&study, seed, false).unwrap();
        let f = fit::fit(&s.record, &study, "sim", &request)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        for (k, p) in f.parameters.iter().enumerate() {
            let z = (p.value - truth_of(&s.truth, p.parameter.key())) / p.u;
            worst = worst.max(z.abs());
            if z.abs() <= 1.959964 {
                covered[k] += 1;
            }
        }
    }
    // 1000 trials at p = 0.95: σ = 0.0069, so ±0.025 is 3.6σ (the
    // max(1, χ²/ν) scaling may raise the rate a little, never lower it).
    let total: u32 = covered.iter().sum();
    let rate = total as f64 / (SEEDS as f64 * ps.len() as f64);
    assert!(
        (0.925..=0.985).contains(&rate),
        "coverage {rate}: {covered:?}"
    );
    // Each parameter alone, 200 trials: σ = 0.015, 0.88 is 4.6σ below.
    for (k, c) in covered.iter().enumerate() {
        let r = *c as f64 / SEEDS as f64;
        assert!(r >= 0.88, "{}: coverage {r}", keys[k]);
    }
    assert!(
        worst < 5.0,
        "a truth {worst} standard uncertainties from its fit"
    );
}

/// A record of the study's gyro with φ = 1.2°, from the independent model,
/// each output with the stated σ along and across itself.
fn phi_record(study: &Study, phi: f64, sigma: f64) -> BenchRecord {
    let mut factors = study.defects.nominal(&study.gyro);
    factors.spin_axis_rotation = phi;
    let rows = study
        .grid
        .iter()
        .map(|&f| {
            let (e, _, x) = independent_outputs(&study.gyro, &study.bench, &factors, f);
            let y = gyrotol::model::transfer::ClosedLoop::at(&study.gyro, f).w_yx + e;
            let mut row = RecordRow::of_ratios(f, 50.0, y, x);
            row.u_y_amplitude_deg_s = Some(sigma * 50.0);
            row.u_y_phase_deg = Some((sigma / y.norm()).to_degrees());
            row.u_x_amplitude_deg_s = Some(sigma * 50.0);
            row.u_x_phase_deg = Some((sigma / x.norm()).to_degrees());
            row
        })
        .collect();
    let mut header = std::collections::BTreeMap::new();
    header.insert("amplitude".to_string(), "50 deg/s".to_string());
    header.insert("axis".to_string(), "vertical".to_string());
    BenchRecord { header, rows }
}

const PHI_STUDY: &str = "[study]\nname = \"phi\"\nkind = \"point\"\n[bench]\naxis = \"vertical\"\n\
    amplitude = \"50 deg/s\"\n[grid]\nhz = [3, 10, 25, 40, 60, 90]\n[defects]\nphi = \"0 deg\"\n";

#[test]
fn phi_and_its_uncertainty_are_the_closed_form_answers() {
    let study = Study::parse(PHI_STUDY, "phi.toml", "phi").unwrap();
    let (phi, sigma) = (1.2f64.to_radians(), 1e-5);
    let record = phi_record(&study, phi, sigma);
    let request = fit::FitRequest {
        parameters: parameters::parse("phi", &study).unwrap(),
        max_iterations: 100,
    };
    let f = fit::fit(&record, &study, "phi", &request).unwrap();
    assert!(
        (f.parameters[0].value - phi).abs() < 1e-12,
        "{}",
        f.parameters[0].value
    );
    // A noiseless record: χ² ≈ 0, so the covariance is (JᵀJ)⁻¹ unscaled, and
    // for one parameter with circular σ that is σ²/Σ(|∂ŷ/∂φ|² + |∂x̂/∂φ|²),
    // the derivatives here from the independent model.
    assert!(f.chi2 < 1e-12, "{}", f.chi2);
    assert_eq!(f.covariance_scale, 1.0);
    let h = 1e-6;
    let at = |p: f64, freq: f64| {
        let mut factors = study.defects.nominal(&study.gyro);
        factors.spin_axis_rotation = p;
        let (e, _, x) = independent_outputs(&study.gyro, &study.bench, &factors, freq);
        (e, x)
    };
    let information: f64 = study
        .grid
        .iter()
        .map(|&freq| {
            let ((ep, xp), (em, xm)) = (at(phi + h, freq), at(phi - h, freq));
            let dy: C64 = (ep - em) / (2.0 * h);
            let dx: C64 = (xp - xm) / (2.0 * h);
            (dy.norm_sqr() + dx.norm_sqr()) / (sigma * sigma)
        })
        .sum();
    assert_rel("u(φ)", f.parameters[0].u, 1.0 / information.sqrt(), 1e-6);
}

#[test]
fn fitted_toml_is_the_fitted_unit_and_reduce_runs_on_it() {
    let dir = scratch("fit_fitted_toml");
    // A loop written by its poles, so that its corners are fitted by name.
    let study_text = LOT_UNIT.replace(
        "[gyro.loop]\ngain = { tol = \"10 %\", dist = \"normal\" }\nlag = { tol = \"10 %\", dist = \"normal\" }\n\
    filter = { tol = \"10 %\", dist = \"normal\" }\nfilter_damping = { tol = \"15 %\", dist = \"normal\" }\n",
        "[gyro.loop]\ngain = \"230 1/s\"\npoles = [\"60 Hz\", { freq = \"185 Hz\", damping = 0.5 }]\n",
    );
    let study_path = study_file(&dir, "unit.toml", &study_text);
    let record = dir.join("r.csv");
    let o = gyrotol(&[
        "simulate",
        &study_path,
        "--out",
        record.to_str().unwrap(),
        "--seed",
        "3",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let out = dir.join("fit");
    let o = fit_cli(record.to_str().unwrap(), &study_path, out.to_str().unwrap());
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("pole2_damping"), "{}", o.stdout);
    let json = read_json(&out.join("fit.json"));
    let keys = ["gain", "pole1", "pole2", "pole2_damping", "phi"];
    let names: Vec<&str> = json["correlation"]["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(names, keys);
    assert_eq!(
        json["parameters"]["pole2"]["study_key"],
        "gyro.loop.poles[1].freq"
    );
    assert_eq!(json["parameters"]["gain"]["unit"], "1/s");
    let fitted = Study::load(&out.join("fitted.toml")).unwrap();
    // Each fitted key is a normal distribution about the fit's value with its u.
    for (k, key) in keys.iter().enumerate() {
        let d = fitted
            .defects
            .random()
            .into_iter()
            .find(|d| d.factor.key() == *key)
            .unwrap_or_else(|| panic!("{key} distributed in fitted.toml"));
        let p = &json["parameters"][*key];
        assert_rel(
            key,
            d.distribution.center(),
            p["value"].as_f64().unwrap(),
            1e-15,
        );
        assert_rel(
            key,
            d.distribution.variance().sqrt(),
            p["u"].as_f64().unwrap(),
            1e-15,
        );
        // and its correlations the fit's.
        for (m, other) in keys.iter().enumerate().skip(k + 1) {
            let r = fitted
                .correlations
                .pairs
                .iter()
                .find(|(a, b, _)| a.key() == *key && b.key() == *other)
                .map_or(0.0, |p| p.2);
            let expected = json["correlation"]["matrix"][k][m].as_f64().unwrap();
            assert!(
                (r - expected).abs() < 1e-15,
                "{key}, {other}: {r} vs {expected}"
            );
        }
    }
    // The gyro's nominal loop is the fitted one.
    let pole2 = json["parameters"]["pole2"]["value"].as_f64().unwrap();
    let w = std::f64::consts::TAU * pole2;
    let denominator = fitted.gyro.loop_x.denominator.coefficients();
    assert_rel(
        "the pair's s² coefficient",
        denominator[3],
        1.0 / (w * w)
            / (std::f64::consts::TAU * json["parameters"]["pole1"]["value"].as_f64().unwrap()),
        1e-12,
    );
    let reduced = dir.join("reduced");
    let o = gyrotol(&[
        "reduce",
        record.to_str().unwrap(),
        "--study",
        out.join("fitted.toml").to_str().unwrap(),
        "--out",
        reduced.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(reduced.join("measured.parquet").exists());
}

#[test]
fn a_study_that_writes_each_channel_s_loop_fits_each_channel() {
    let text = LOT_UNIT.replace("[gyro.loop]\n", "[gyro.loop_x]\n");
    let study = Study::parse(&text, "split.toml", "split").unwrap();
    let keys: Vec<&str> = parameters::default_parameters(&study)
        .iter()
        .map(|p| p.key())
        .collect();
    assert_eq!(
        keys,
        [
            "gain_x",
            "lag_x",
            "filter_x",
            "filter_damping_x",
            "gain_y",
            "lag_y",
            "filter_y",
            "filter_damping_y",
            "phi"
        ]
    );
    let s = gyrotol::analysis::simulate::simulate(&study, 9, false).unwrap();
    let request = fit::FitRequest {
        parameters: parameters::default_parameters(&study),
        max_iterations: fit::DEFAULT_MAX_ITERATIONS,
    };
    let f = fit::fit(&s.record, &study, "split", &request).unwrap();
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
    for p in &f.parameters {
        let t = s.truth.factors.iter().find(|t| t.key == p.parameter.key());
        if let Some(t) = t {
            let z = (p.value - t.value) / p.u;
            assert!(z.abs() < 5.0, "{}: {z} u from the truth", t.key);
        }
    }
}

#[test]
fn without_a_study_the_header_s_bench_and_the_mg4_are_fitted() {
    let dir = scratch("fit_header");
    let out = dir.join("fit");
    let o = gyrotol(&[
        "fit",
        "studies/mg4_record.csv",
        "--out",
        out.to_str().unwrap(),
        "--parameters",
        "gain,lag,phi",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let json = read_json(&out.join("fit.json"));
    // The record is of the nominal MG-4: its gain within a few u of 219 1/s.
    let gain = &json["parameters"]["gain"];
    let z = (gain["value"].as_f64().unwrap() - 219.0) / gain["u"].as_f64().unwrap();
    assert!(z.abs() < 4.0, "gain {z} u from the MG-4's");
    let fitted = Study::load(&out.join("fitted.toml")).unwrap();
    assert_eq!(fitted.kind, gyrotol::study::StudyKind::Uncertainty);
}

#[test]
fn a_fit_the_record_cannot_support_is_refused_and_nothing_is_written() {
    let dir = scratch("fit_refused");
    let out = dir.join("fit");
    let run = |extra: &[&str], record: &str| {
        let mut args = vec![
            "fit",
            record,
            "--study",
            "studies/mg4_record.toml",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = gyrotol(&args);
        assert_eq!(o.code, 2, "{extra:?}: {}", o.stderr);
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
        o.stderr
    };
    let e = run(
        &["--parameters", "gain,phi,alpha1"],
        "studies/mg4_record.csv",
    );
    assert!(
        e.contains("`--parameters`") && e.contains("alpha1 is not identified"),
        "{e}"
    );
    let e = run(
        &["--parameters", "gain,angular_momentum"],
        "studies/mg4_record.csv",
    );
    assert!(e.contains("only as H/A"), "{e}");
    let e = run(&["--parameters", "pole1"], "studies/mg4_record.csv");
    assert!(e.contains("the study's loop has no pole1"), "{e}");
    let e = run(&["--max-iterations", "1"], "studies/mg4_record.csv");
    assert!(e.contains("did not converge in 1 iteration"), "{e}");
    // A record stating u on some rows only.
    let mut record = BenchRecord::read(std::path::Path::new("studies/mg4_record.csv")).unwrap();
    record.rows[4].u_y_phase_deg = None;
    let partial = dir.join("partial.csv");
    gyrotol::output::record::write(&partial, &record).unwrap();
    let e = run(&[], partial.to_str().unwrap());
    assert!(
        e.contains("`u_y_phase_deg at 1") && e.contains("give every row's or none"),
        "{e}"
    );
    // A u no bench measures to, which would overflow the weights.
    let mut tiny = BenchRecord::read(std::path::Path::new("studies/mg4_record.csv")).unwrap();
    tiny.rows[4].u_y_phase_deg = Some(1e-300);
    let path = dir.join("tiny.csv");
    gyrotol::output::record::write(&path, &tiny).unwrap();
    let e = run(&[], path.to_str().unwrap());
    assert!(
        e.contains("`u_y_phase_deg at 1") && e.contains("1e-300") && e.contains("below 1e-12"),
        "{e}"
    );
    // Fewer residuals than parameters.
    record.rows.truncate(1);
    let short = dir.join("short.csv");
    gyrotol::output::record::write(&short, &record).unwrap();
    let e = run(&[], short.to_str().unwrap());
    assert!(e.contains("fewer than the record's 4 residuals"), "{e}");
}

/// Corners written once in [gyro.loop] and a channel written apart: each
/// channel's corners are fitted and fitted.toml gives that channel its own list.
#[test]
fn a_channel_that_takes_its_corners_from_the_shared_loop_gets_its_own() {
    let dir = scratch("fit_inherited_corners");
    let text = LOT_UNIT.replace(
        "[gyro.loop]\ngain = { tol = \"10 %\", dist = \"normal\" }\nlag = { tol = \"10 %\", dist = \"normal\" }\n\
    filter = { tol = \"10 %\", dist = \"normal\" }\nfilter_damping = { tol = \"15 %\", dist = \"normal\" }\n",
        "[gyro.loop]\ngain = \"219 1/s\"\npoles = [\"56 Hz\", { freq = \"190 Hz\", damping = 0.47 }]\n\
         [gyro.loop_x]\ngain = { tol = \"10 %\", dist = \"normal\" }\n",
    );
    let study_path = study_file(&dir, "unit.toml", &text);
    let record = dir.join("r.csv");
    let o = gyrotol(&["simulate", &study_path, "--out", record.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let out = dir.join("fit");
    let o = fit_cli(record.to_str().unwrap(), &study_path, out.to_str().unwrap());
    assert_eq!(o.code, 0, "{}", o.stderr);
    let json = read_json(&out.join("fit.json"));
    let fitted = Study::load(&out.join("fitted.toml")).unwrap();
    for (key, channel) in [
        ("pole2_x", &fitted.gyro.loop_x),
        ("pole2_y", &fitted.gyro.loop_y),
    ] {
        let (_, poles) = channel.corners.as_ref().expect("a corner-form loop");
        let hz = match poles[1] {
            gyrotol::model::loops::Corner::Pair { hz, .. } => hz,
            other => panic!("{other:?}"),
        };
        assert_rel(
            key,
            hz,
            json["parameters"][key]["value"].as_f64().unwrap(),
            1e-15,
        );
    }
}
