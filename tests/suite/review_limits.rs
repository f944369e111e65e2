//! What a careless study still found after the first round of issue 8: the
//! allocation searching beyond the model's range of validity or past max_relax,
//! NaN from factors with no spread, quantiles above the histogram, and memory
//! limits other than the machine's (ulimit -v).

use crate::common::*;

const ALLOCATE: &str = "[study]\nname = \"t\"\nkind = \"allocate\"\nsamples = 2048\nbackend = \"cpu\"\n\
    [grid]\nstart = \"10 Hz\"\nstop = \"100 Hz\"\npoints = 5\n\
    [spec]\nmetric = \"complex\"\nmax_error = \"10000 %\"\nprobability = 0.9\n\
    [defects]\nphi = { tol = \"10 deg\", dist = \"normal\" }\nalpha1 = { tol = \"1 deg\", dist = \"uniform\" }\n\
    [allocation]\nsamples = 1000\nverify_samples = 2000\nmax_relax = 10\n\
    [sensitivity]\nsamples = 1024\nbootstrap = 10\n";

#[test]
fn allocated_tolerances_stay_within_the_ranges_of_validity_and_max_relax() {
    let dir = scratch("review-alloc-caps");
    let f = study_file(&dir, "a.toml", ALLOCATE);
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

#[test]
fn a_distribution_with_no_spread_is_refused() {
    let dir = scratch("review-no-spread");
    for (written, key) in [
        (
            "phi = { tol = \"0 arcmin\", dist = \"normal\" }",
            "defects.phi",
        ),
        (
            "alpha1 = { dist = \"uniform\", min = \"1 arcmin\", max = \"1 arcmin\" }",
            "defects.alpha1",
        ),
        (
            "d = { dist = \"uniform\", min = \"0 mm\", max = \"0 mm\" }",
            "defects.d",
        ),
        (
            "eta = { dist = \"lognormal\", median = \"0.1 um/N\", sigma = 0 }",
            "defects.eta",
        ),
    ] {
        let body = match key {
            "defects.phi" => {
                ALLOCATE.replace("phi = { tol = \"10 deg\", dist = \"normal\" }", written)
            }
            "defects.alpha1" => {
                ALLOCATE.replace("alpha1 = { tol = \"1 deg\", dist = \"uniform\" }", written)
            }
            _ => ALLOCATE.replace("[allocation]", &format!("{written}\n[allocation]")),
        };
        let f = study_file(&dir, "z.toml", &body);
        let o = gyrotol(&["check", &f]);
        assert_eq!(o.code, 2, "{written}: {}", o.stderr);
        assert!(
            o.stderr.contains(key) && o.stderr.contains("has no spread"),
            "{written}: {}",
            o.stderr
        );
    }
}

#[test]
fn too_few_search_samples_for_the_probability_are_refused() {
    let dir = scratch("review-few-samples");
    // n/(n + 1.96²) ≥ 0.9973 needs n ≥ 1419 (every sample passing).
    let body = ALLOCATE.replace("probability = 0.9\n", "probability = 0.9973\n");
    let f = study_file(&dir, "s.toml", &body);
    let o = gyrotol(&["check", &f]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("allocation.samples") && o.stderr.contains("1419"),
        "{}",
        o.stderr
    );
}

#[test]
fn quantiles_above_the_histogram_are_null_not_its_ceiling() {
    let dir = scratch("review-ceiling");
    // Every factor across its whole range at 1 mHz: |e|/|W_y0| far above 1024.
    let f = study_file(
        &dir,
        "x.toml",
        "[study]\nname = \"t\"\nkind = \"monte_carlo\"\nsamples = 4096\nbackend = \"cpu\"\n\
         [grid]\nhz = [0.001, 1]\n\
         [defects]\nphi = { dist = \"uniform\", min = \"-90 deg\", max = \"90 deg\" }\n",
    );
    let out = dir.join("out");
    let o = gyrotol(&["run", &f, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let stats = read_parquet(&out.join("frequency_stats.parquet"));
    let p50 = stats.column("p50").unwrap().f64().unwrap();
    // At 1 mHz |W_y0| ~ 1e-6 of the main response: the metric is ~1e5.
    assert!(p50.get(0).is_none(), "p50 at 1 mHz: {:?}", p50.get(0));
    assert!(p50.get(1).is_some_and(|v| v.is_finite()));
    let max = f64_column(&stats, "max");
    assert!(max[0] > 1024.0, "{}", max[0]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["band_worst"]["p50"].is_null(), "{summary}");
    assert!(o.stdout.contains("> 1024"), "{}", o.stdout);
}

#[test]
fn the_address_space_limit_counts_as_memory() {
    let dir = scratch("review-ulimit");
    let f = study_file(
        &dir,
        "g.toml",
        "[study]\nname = \"t\"\nkind = \"monte_carlo\"\nsamples = 4096\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 20000\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n",
    );
    // 20 000 frequencies × 2 copies × 82 KB ≈ 3.3 GB, under a 3 GB address space.
    for command in ["check", "run"] {
        let out = std::process::Command::new("sh")
            .arg("-c")
            .arg("ulimit -v 3000000; exec \"$0\" \"$1\" \"$2\" --out \"$3\"")
            .arg(env!("CARGO_BIN_EXE_gyrotol"))
            .arg(command)
            .arg(&f)
            .arg(dir.join("out"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        // check takes no --out: clap refuses it with 2 too, so drop it there.
        if command == "check" {
            let again = std::process::Command::new("sh")
                .arg("-c")
                .arg("ulimit -v 3000000; exec \"$0\" check \"$1\"")
                .arg(env!("CARGO_BIN_EXE_gyrotol"))
                .arg(&f)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&again.stderr);
            assert_eq!(again.status.code(), Some(2), "{stderr}");
            assert!(stderr.contains("ulimit -v"), "{stderr}");
            continue;
        }
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains("ulimit -v") && stderr.contains("20000 frequencies"),
            "{stderr}"
        );
        assert!(!dir.join("out").exists());
    }
}

#[test]
fn a_sweep_too_large_for_memory_is_refused() {
    let dir = scratch("review-sweep-memory");
    let values = vec!["\"1 arcmin\""; 3000].join(", ");
    let f = study_file(
        &dir,
        "s.toml",
        &format!(
            "[study]\nname = \"t\"\nkind = \"sweep\"\n[grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\n\
             points = 1000000\n[[sweep]]\nfactor = \"phi\"\nvalues = [{values}]\n"
        ),
    );
    // 3000 lines × 10⁶ frequencies × 512 B ≈ 1.5 TB.
    let o = gyrotol(&["check", &f]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("3000 line(s) × 1000000 frequencies"),
        "{}",
        o.stderr
    );
}
