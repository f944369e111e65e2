//! A sharded run on a real Slurm cluster (`studies/cluster/slurm`): the array
//! of shards and the merge job that depends on it give the tables of an
//! unsharded run, bit for bit. Needs `sbatch` and a running cluster (CI starts
//! a one-node one with tests/cluster/slurm-up.sh); without them the test is
//! ignored, unless GYROTOL_REQUIRE_SLURM=1 says to fail.

use crate::common::*;
use std::process::Command;

pub fn require() -> bool {
    std::env::var("GYROTOL_REQUIRE_SLURM").is_ok_and(|v| v == "1")
}

/// Whether `sbatch` is installed and a cluster answers.
pub fn available() -> bool {
    Command::new("sinfo")
        .args(["-h", "-o", "%t"])
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.is_empty())
}

pub fn slurm_array_and_merge_match_an_unsharded_run() {
    assert!(
        available(),
        "no Slurm cluster answers `sinfo` (start one with tests/cluster/slurm-up.sh)"
    );
    let dir = scratch("slurm-array");
    let study = study_file(
        &dir,
        "s.toml",
        "[study]\nname = \"slurm\"\nkind = \"monte_carlo\"\nsamples = 200000\nseed = 11\ndesign = \"sobol\"\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 40\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\nd = { dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }\n\
         dz = { tol = \"0.37 um\", dist = \"normal\" }\n\
         [spec]\nmetric = \"complex\"\nmax_error = \"2 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n\
         [outputs]\nsamples = 500\n",
    );
    let single = dir.join("single");
    run_on_cpu(&study, &single);
    let submit = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/cluster/slurm/submit.sh"
    );
    let out = Command::new(submit)
        .args([
            study.as_str(),
            dir.join("parts").to_str().unwrap(),
            dir.join("merged").to_str().unwrap(),
            "3",
            "--wait",
        ])
        .env("GYROTOL", env!("CARGO_BIN_EXE_gyrotol"))
        .output()
        .expect("submit.sh runs");
    assert!(
        out.status.success(),
        "submit.sh: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    for k in 0..3 {
        assert!(
            dir.join(format!("parts/part-{k}-of-3.gyropart")).exists(),
            "part {k}"
        );
    }
    for f in ["frequency_stats.parquet", "samples.parquet"] {
        assert!(
            std::fs::read(single.join(f)).unwrap()
                == std::fs::read(dir.join("merged").join(f)).unwrap(),
            "{f} differs between the Slurm run and the unsharded one"
        );
    }
    // A shard that fails (its part's path is taken by a directory) cancels the
    // merge; --wait then says so and exits 1, and the previous results stay.
    let before = std::fs::read(dir.join("merged/frequency_stats.parquet")).unwrap();
    std::fs::create_dir_all(dir.join("parts2/part-1-of-3.gyropart/taken")).unwrap();
    let submit_to = |parts: &str, out: &str| {
        Command::new(submit)
            .args([study.as_str(), parts, out, "3", "--wait"])
            .env("GYROTOL", env!("CARGO_BIN_EXE_gyrotol"))
            .output()
            .expect("submit.sh runs")
    };
    let failed = submit_to(
        dir.join("parts2").to_str().unwrap(),
        dir.join("merged").to_str().unwrap(),
    );
    let stderr = String::from_utf8_lossy(&failed.stderr);
    assert_eq!(failed.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("a shard failed"), "{stderr}");
    assert!(std::fs::read(dir.join("merged/frequency_stats.parquet")).unwrap() == before);
    // A comma would split sbatch's --export: refused before anything is queued.
    let comma = submit_to(
        dir.join("parts,3").to_str().unwrap(),
        dir.join("merged").to_str().unwrap(),
    );
    assert_eq!(comma.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&comma.stderr).contains("comma"));
    assert!(!dir.join("parts,3").exists());
}
