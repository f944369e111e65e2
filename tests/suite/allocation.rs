//! Allocation through the CLI: the files of kind = "allocate" and refused
//! settings. The searches themselves run on every backend in
//! tests/backends/allocation.rs.

use crate::common::*;

#[test]
fn allocation_study_writes_a_verified_table() {
    let dir = scratch("allocate");
    let o = gyrotol(&[
        "run",
        "studies/mg4_allocation.toml",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stdout.contains("phi [arcmin]") && o.stdout.contains("verified"),
        "{}",
        o.stdout
    );
    let t = read_parquet(&dir.join("tolerance_table.parquet"));
    let names: Vec<String> = t.get_column_names().iter().map(|s| s.to_string()).collect();
    assert_eq!(
        names,
        [
            "factor",
            "unit",
            "distribution",
            "allocated",
            "lot",
            "study_tolerance",
            "tolerance_kind",
            "s1",
            "s1_lo",
            "s1_hi",
            "st",
            "st_lo",
            "st_hi",
            "interval_outside_unit",
            "indices_of",
            "sobol_input",
            "contribution_pct",
            "worst_case_share",
            "rss_share",
            "max_tolerance_alone",
            "alone_conservatism",
            "alone_bounded",
            "tolerance_joint",
            "tolerance_weighted",
            "verified_yield",
            "verified_yield_lo",
            "verified"
        ]
    );
    assert_eq!(t.height(), 7);
    let factors = str_column(&t, "factor");
    assert_eq!(factors[0], "phi");
    // Every row is filled from computed values.
    for col in [
        "s1",
        "st",
        "contribution_pct",
        "worst_case_share",
        "rss_share",
        "tolerance_joint",
        "tolerance_weighted",
        "verified_yield",
        "verified_yield_lo",
    ] {
        let v = f64_column(&t, col);
        assert!(v.iter().all(|x| !x.is_nan()), "{col} has NaN: {v:?}");
    }
    let contribution = f64_column(&t, "contribution_pct");
    assert!((contribution.iter().sum::<f64>() - 100.0).abs() < 1e-6);
    // With the drift spec beside the complex one, the failures at the study's
    // tolerances come through the offset and the gyro's pendulosity, not φ.
    assert!(
        contribution[1] > 20.0,
        "d drives the drift: {contribution:?}"
    );
    let verified = t
        .column("verified")
        .unwrap()
        .bool()
        .unwrap()
        .iter()
        .all(|v| v == Some(true));
    assert!(verified, "every allocated set verified");
    let lo = f64_column(&t, "verified_yield_lo");
    assert!(lo.iter().all(|&x| x >= 0.9973), "{lo:?}");
    // φ's allowance: about 10 arcmin (3σ) with the rest at their study values;
    // the drift spec bounds the offset d at a few millimetres.
    let alone = f64_column(&t, "max_tolerance_alone");
    let phi_alone = alone[0].to_degrees() * 60.0;
    assert!(phi_alone > 8.0 && phi_alone < 12.0, "{phi_alone} arcmin");
    assert!(alone[1] > 4e-3 && alone[1] < 7e-3, "d alone {} m", alone[1]);
    // No spec binds the tilts (alone, no limit within the range of validity), so
    // the weighted optimum, which maximizes Σ w_i log T_i, holds them at the cap:
    // max_relax = 10 times the study's tolerance.
    let bounded: Vec<Option<bool>> = t
        .column("alone_bounded")
        .unwrap()
        .bool()
        .unwrap()
        .iter()
        .collect();
    let weighted = f64_column(&t, "tolerance_weighted");
    let study = f64_column(&t, "study_tolerance");
    for i in [2, 3] {
        assert_eq!(bounded[i], Some(false), "{} alone", factors[i]);
        let relaxed = weighted[i] / study[i];
        assert!(
            (relaxed - 10.0).abs() < 1e-9,
            "{} weighted ×{relaxed}",
            factors[i]
        );
    }
    let by_freq = read_parquet(&dir.join("sensitivity_by_frequency.parquet"));
    let names: Vec<String> = by_freq
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(
        names,
        [
            "spec",
            "freq_hz",
            "factor",
            "sobol_input",
            "s1",
            "s1_lo",
            "s1_hi",
            "st",
            "st_lo",
            "st_hi"
        ]
    );
    assert_eq!(by_freq.height(), 2 * 100 * 7);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("allocation.json")).unwrap())
            .unwrap();
    // Each spec's band-worst indices: φ is the complex spec's whole budget (the
    // seed's conclusion); the drift's is the offset and the gyro's Δz and q.
    let st = |output: usize, factor: usize| {
        summary["sensitivity"][output]["factors"][factor]["st"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(summary["sensitivity"][0]["output"], "complex");
    assert_eq!(summary["sensitivity"][1]["output"], "drift");
    assert_eq!(summary["sensitivity"][2]["output"], "joint");
    assert!(st(0, 0) > 0.95, "phi in complex: {}", st(0, 0));
    assert!(st(1, 0) < 1e-3 && st(1, 1) > 0.3 && st(1, 4) > 0.2);
    assert_eq!(summary["specs"].as_array().unwrap().len(), 2);
    // The adapter as summary.json gives it: an object, not a bare name.
    assert_eq!(summary["adapter"]["kind"], "cpu");
    assert!(summary["adapter"]["name"]
        .as_str()
        .is_some_and(|n| !n.is_empty()));
    for key in ["verify_joint", "verify_weighted"] {
        assert_eq!(summary["allocation"][key]["verified"], true, "{key}");
        assert!(summary["allocation"][key]["yield_lo"].as_f64().unwrap() >= 0.9973);
    }
    for png in ["tornado.png", "sensitivity_vs_frequency.png"] {
        let bytes = std::fs::read(dir.join(png)).unwrap();
        assert_eq!(&bytes[..4], b"\x89PNG");
    }
}

#[test]
fn bad_allocation_settings_are_refused() {
    let dir = scratch("alloc-bad");
    let path = dir.join("a.toml");
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_allocation.toml"
    ))
    .unwrap();
    for (from, to, expect) in [
        ("d = 2 }", "d = -2 }", "weights must be positive"),
        (
            "factors = [\"phi\",",
            "factors = [\"phy\",",
            "unknown factor",
        ),
        ("max_relax = 10 ", "max_relax = 0.5 ", "at least 1"),
        // dz is random but not among allocation.factors: its weight would do nothing.
        (
            "weights = { phi = 1,",
            "weights = { dz = 3, phi = 1,",
            "`dz` is not allocated",
        ),
        // With every sample passing, the Wilson bound is n/(n + 1.96²): it reaches
        // 0.9973 from n = ⌈0.9973 · 1.96² / 0.0027⌉ = 1419 on.
        (
            "samples = 20000 ",
            "samples = 1418 ",
            "from 1419 samples on",
        ),
    ] {
        assert!(base.contains(from), "{from}");
        std::fs::write(&path, base.replace(from, to)).unwrap();
        let o = gyrotol(&["check", path.to_str().unwrap()]);
        assert_eq!(o.code, 2, "{to}: {}", o.stderr);
        assert!(
            o.stderr.contains(expect) && o.stderr.contains("allocation."),
            "{to}: {}",
            o.stderr
        );
    }
}

/// Two specs no sample fails at the study's tolerances: the joint failure has
/// no variance, so the table's indices are each factor's band-worst ones (the
/// spec named in `indices_of`), never NaN, and without a complex spec the
/// closed-form shares are null.
#[test]
fn an_allocation_without_failures_or_complex_spec_has_no_nan() {
    let dir = scratch("alloc-no-fail");
    let study = study_file(
        &dir,
        "al.toml",
        "[study]\nname = \"al\"\nkind = \"allocate\"\nsamples = 8192\nseed = 5\ndesign = \"sobol\"\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 60\n\
         [defects]\nd = { dist = \"uniform\", min = \"0 mm\", max = \"3 mm\" }\n\
         dz = { tol = \"0.37 um\", dist = \"normal\" }\nq = { tol = \"0.37 um\", dist = \"normal\" }\n\
         alpha1 = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [[spec]]\nname = \"drift-h\"\nmetric = \"drift\"\nmax_error = \"2 deg/h\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n\
         [[spec]]\nname = \"abs\"\nmetric = \"absolute\"\nmax_error = \"0.25 deg/s\"\n\
         [allocation]\nfactors = [\"d\", \"dz\"]\nsamples = 4000\nverify_samples = 20000\n\
         [sensitivity]\nsamples = 1024\nbootstrap = 50\n",
    );
    let out = dir.join("out");
    let o = gyrotol(&[
        "run",
        &study,
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(!o.stdout.contains("NaN"), "{}", o.stdout);
    let t = read_parquet(&out.join("tolerance_table.parquet"));
    for col in ["s1", "st", "contribution_pct"] {
        let v = f64_column(&t, col);
        assert!(v.iter().all(|x| x.is_finite()), "{col}: {v:?}");
    }
    assert!((f64_column(&t, "contribution_pct").iter().sum::<f64>() - 100.0).abs() < 1e-6);
    assert_eq!(str_column(&t, "indices_of")[0], "drift-h");
    for col in ["worst_case_share", "rss_share"] {
        assert_eq!(t.column(col).unwrap().null_count(), 4, "{col}");
    }
}

/// A spec met with a wide margin still shares out its variance among the
/// factors indexed on it: the table says that those shares are of what moves
/// its error, not of what threatens it (the axis-corrected study's α2).
#[test]
fn a_spec_met_with_a_wide_margin_says_what_its_shares_mean() {
    let dir = scratch("alloc-margin");
    let body = |max_error: &str| {
        format!(
            "[study]\nname = \"al\"\nkind = \"allocate\"\nsamples = 8192\nseed = 5\ndesign = \"sobol\"\n\
             [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 30\n\
             [defects]\nd = {{ dist = \"uniform\", min = \"0 mm\", max = \"3 mm\" }}\n\
             dz = {{ tol = \"0.37 um\", dist = \"normal\" }}\n\
             [spec]\nname = \"drift-h\"\nmetric = \"drift\"\nmax_error = \"{max_error}\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n\
             [allocation]\nfactors = [\"d\", \"dz\"]\nsamples = 4000\nverify_samples = 20000\n\
             [sensitivity]\nsamples = 1024\nbootstrap = 50\n"
        )
    };
    for (max_error, wide) in [("2 deg/h", false), ("20 deg/h", true)] {
        let study = study_file(&dir, "al.toml", &body(max_error));
        let out = dir.join(format!("out-{}", wide as u8));
        let o = run_on_cpu(&study, &out);
        let summary = read_json(&out.join("allocation.json"));
        // The margin from the file: the spec's limit over its quantile at 0.99.
        let q = summary["specs"][0]["band_worst"]["p_study"]
            .as_f64()
            .unwrap();
        let limit = summary["specs"][0]["max_error"].as_f64().unwrap();
        assert_eq!(limit / q >= 3.0, wide, "{max_error}: margin {}", limit / q);
        let said = o.stdout.contains("drift-h is met with a margin of");
        assert_eq!(said, wide, "{max_error}: {}", o.stdout);
        if wide {
            assert!(
                o.stdout
                    .contains("the shares of d, dz are of what moves its error"),
                "{}",
                o.stdout
            );
        }
    }
}

/// A spec whose metric never varies (a drift with no offset: φ alone moves
/// nothing of it) has no sensitivity indices: null in
/// sensitivity_by_frequency.parquet, not NaN, and the other spec's are numbers.
#[test]
fn indices_of_a_metric_that_never_varies_are_null() {
    let dir = scratch("alloc-constant-metric");
    let study = study_file(
        &dir,
        "al.toml",
        "[study]\nname = \"al\"\nkind = \"allocate\"\nsamples = 4096\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 20\n\
         [defects]\nphi = { tol = \"5 arcmin\", dist = \"normal\" }\n\
         [[spec]]\nmetric = \"complex\"\nmax_error = \"5 %\"\nprobability = 0.9973\n\
         [[spec]]\nmetric = \"drift\"\nmax_error = \"2 deg/h\"\n\
         [allocation]\nsamples = 1500\nverify_samples = 1500\n\
         [sensitivity]\nsamples = 1024\nbootstrap = 20\n",
    );
    let out = dir.join("out");
    run_on_cpu(&study, &out);
    let by_freq = read_parquet(&out.join("sensitivity_by_frequency.parquet"));
    let spec = str_column(&by_freq, "spec");
    for col in ["s1", "s1_lo", "s1_hi", "st", "st_lo", "st_hi"] {
        let values: Vec<Option<f64>> = by_freq.column(col).unwrap().f64().unwrap().iter().collect();
        for (s, v) in spec.iter().zip(&values) {
            match s.as_str() {
                "drift" => assert_eq!(*v, None, "{col}"),
                _ => assert!(v.is_some_and(f64::is_finite), "{s} {col}: {v:?}"),
            }
        }
    }
}

#[test]
fn allocated_tolerances_stay_within_the_ranges_of_validity_and_max_relax() {
    let dir = scratch("review-alloc-caps");
    let f = study_file(&dir, "a.toml", SMALL_ALLOCATE);
    let out = dir.join("out");
    let o = gyrotol(&["run", &f, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let t = read_parquet(&out.join("tolerance_table.parquet"));
    // A 10 % error budget of 100: the spec never binds, so the searches stop at
    // the ranges. φ normal with 3σ = T draws to 6.5σ ≤ 90°: T ≤ 90°·3/6.5;
    // α1 uniform ± T: T ≤ 10°.
    let phi_cap = 90f64.to_radians() * 3.0 / 6.5;
    let alpha_cap = 10f64.to_radians();
    let alone = f64_column(&t, "max_tolerance_alone");
    let bounded: Vec<bool> = t
        .column("alone_bounded")
        .unwrap()
        .bool()
        .unwrap()
        .iter()
        .map(|b| b.expect("no null"))
        .collect();
    assert_eq!(bounded, [false, false], "the spec set no limit");
    assert!((alone[0] / phi_cap - 1.0).abs() < 1e-6, "{}", alone[0]);
    assert!((alone[1] / alpha_cap - 1.0).abs() < 1e-6, "{}", alone[1]);
    // Jointly: φ reaches its range at 90·3/6.5/10 = 4.15× before max_relax = 10×.
    let joint = f64_column(&t, "tolerance_joint");
    assert!((joint[0] / phi_cap - 1.0).abs() < 1e-6, "{}", joint[0]);
    assert!(joint[1] <= 10.0 * 1f64.to_radians() + 1e-12);
    for c in [
        "tolerance_weighted",
        "verified_yield",
        "verified_yield_lo",
        "st",
        "s1",
    ] {
        assert!(f64_column(&t, c).iter().all(|v| v.is_finite()), "{c}");
    }
    // Three significant figures, as "> X": beyond the range of validity.
    assert!(o.stdout.contains("> 2490"), "{}", o.stdout);
}
