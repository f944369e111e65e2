//! Provenance: summary.json, allocation.json and every parquet file a run writes
//! record the gyrotol version, the study file and its SHA-256 and the resolved
//! study in SI; the JSON summaries also the command line. The parquet metadata
//! holds nothing that differs between runs of the same results.

use crate::common::*;
use gyrotol::study::sha256_hex;
use std::path::Path;

/// The JSON value of a parquet file's `gyrotol.provenance` key, from its footer.
fn parquet_provenance(path: &Path) -> serde_json::Value {
    let metadata = parquet_metadata(path);
    let value = metadata
        .get(gyrotol::analysis::provenance::PARQUET_KEY)
        .unwrap_or_else(|| panic!("{}: no provenance in the metadata", path.display()));
    serde_json::from_str(value).unwrap()
}

#[test]
fn a_monte_carlo_run_records_where_it_came_from() {
    let dir = scratch("provenance-mc");
    let out = dir.join("mc");
    let study = "studies/mg4_bench.toml";
    let o = gyrotol(&[
        "run",
        study,
        "--samples",
        "auto",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let sha = sha256_hex(&std::fs::read(study).unwrap());
    let summary = read_json(&out.join("summary.json"));
    let p = &summary["provenance"];
    assert_eq!(p["gyrotol_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["study_path"], study);
    assert_eq!(p["study_sha256"], sha.as_str());
    let args: Vec<&str> = p["command_line"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert_eq!(&args[1..4], &["run", study, "--samples"], "{args:?}");
    // The resolved study, in SI.
    let s = &p["study"];
    assert_eq!(s["gyro"]["angular_momentum_n_m_s"], 1.5e-3);
    assert_eq!(s["gyro"]["inertia_kg_m2"], 1.4e-6);
    assert_eq!(s["gyro"]["loop"]["both"]["gain_per_s"], 219.0);
    assert_rel(
        "bench amplitude",
        s["bench"]["amplitude_rad_s"].as_f64().unwrap(),
        50f64.to_radians(),
        1e-12,
    );
    assert_eq!(s["grid"]["points"], 1000);
    assert_eq!(s["grid"]["spacing"], "linear");
    assert_eq!(s["defects"]["phi"]["dist"], "normal");
    assert_rel(
        "phi sd",
        s["defects"]["phi"]["sd"].as_f64().unwrap(),
        (10.0f64 / 60.0).to_radians() / 3.0,
        1e-12,
    );
    assert_eq!(s["specs"][0]["band_hz"], serde_json::json!([10.0, 100.0]));
    assert_eq!(s["specs"][0]["max_error"], 0.05);
    assert_eq!(s["probability"], 0.9973);
    // samples = "auto": asked for and where it stopped.
    assert!(s["sampling"]["samples"]["auto"].is_object(), "{s}");
    let run = &p["sampling_run"];
    assert_eq!(run["samples"], summary["samples"]);
    assert_eq!(run["auto"]["samples"], summary["samples"]);
    assert!(run["auto"]["reached"].is_boolean(), "{run}");
    // Both parquet files carry the same provenance, less the command line.
    for file in ["frequency_stats.parquet", "samples.parquet"] {
        let t = parquet_provenance(&out.join(file));
        assert!(t.get("command_line").is_none(), "{file}: {t}");
        let mut expected = p.clone();
        expected.as_object_mut().unwrap().remove("command_line");
        assert_eq!(t, expected, "{file}");
    }
}

#[test]
fn an_allocation_and_a_sweep_record_their_provenance_too() {
    let dir = scratch("provenance-alloc");
    let body = "[study]\nname = \"t\"\nkind = \"allocate\"\nsamples = 4096\n\
                [grid]\nhz = [10, 40, 100]\n\
                [defects]\nphi = { tol = \"5 arcmin\", dist = \"normal\" }\n\
                alpha1 = { tol = \"10 arcmin\", dist = \"normal\" }\n\
                [spec]\nmax_error = \"5 %\"\nprobability = 0.9973\n\
                [allocation]\nsamples = 2000\nverify_samples = 4000\n\
                [sensitivity]\nsamples = 1024\nbootstrap = 20\n";
    let f = dir.join("a.toml");
    std::fs::write(&f, body).unwrap();
    let out = dir.join("out");
    let o = gyrotol(&[
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let a = read_json(&out.join("allocation.json"));
    let p = &a["provenance"];
    assert_eq!(p["study_sha256"], sha256_hex(body.as_bytes()).as_str());
    assert!(p["command_line"].is_array());
    assert_eq!(
        p["study"]["grid"]["hz"],
        serde_json::json!([10.0, 40.0, 100.0])
    );
    assert_eq!(p["study"]["allocation"]["samples"], 2000);
    for file in [
        "tolerance_table.parquet",
        "sensitivity_by_frequency.parquet",
    ] {
        let t = parquet_provenance(&out.join(file));
        assert_eq!(t["study_sha256"], p["study_sha256"], "{file}");
        assert_eq!(t["study"], p["study"], "{file}");
    }
    // A sweep's table carries it as well.
    let out = dir.join("sweep");
    let o = gyrotol(&[
        "run",
        "studies/paper_figures.toml",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let t = parquet_provenance(&out.join("sweep.parquet"));
    assert_eq!(t["study"]["kind"], "sweep");
    assert!(t["study"]["sweeps"].is_array());
}

/// The report's inputs section says which options overrode which of the
/// file's sampling keys, and nothing where none did or one repeats the file.
#[test]
fn the_report_names_the_options_that_overrode_the_file_s_sampling() {
    let dir = scratch("provenance-overrides");
    let study = study_file(
        &dir,
        "s.toml",
        "[study]\nname = \"o\"\nkind = \"monte_carlo\"\nsamples = 3000\nseed = 5\n\
         [grid]\nhz = [10, 40]\n[defects]\nphi = { tol = \"1 deg\", dist = \"normal\" }\n\
         [[spec]]\nmetric = \"complex\"\nmax_error = 0.02\nband = [\"10 Hz\", \"40 Hz\"]\nprobability = 0.9\n",
    );
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec![
            "run",
            study.as_str(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = gyrotol(&args);
        assert_eq!(o.code, 0, "{}", o.stderr);
        std::fs::read_to_string(out.join("report.html")).unwrap()
    };
    let plain = run("plain", &[]);
    let line = "override the file's sampling";
    assert!(!plain.contains(line), "no option, no override line");
    let same = run("same", &["--seed", "5"]);
    assert!(!same.contains(line), "--seed 5 repeats the file's seed");
    let changed = run(
        "changed",
        &["--samples", "2000", "--seed", "9", "--design", "mc"],
    );
    assert!(
        changed.contains(
            "(its options override the file's sampling: --samples 2000 (the file: 3000), \
             --seed 9 (the file: 5))"
        ),
        "{}",
        &changed[changed.find("command line").unwrap()..][..400]
    );
}
