//! Bad input: a clear message naming file, key and value, exit code 2, no panic,
//! and nothing already written lost.

use crate::common::*;

const HEAD: &str =
    "[study]\nname = \"t\"\nkind = \"sweep\"\n[[sweep]]\nfactor = \"phi\"\nvalues = [\"5 deg\"]\n";

#[test]
fn unknown_key() {
    let dir = scratch("unknown-key");
    let f = study_file(
        &dir,
        "s.toml",
        &format!("{HEAD}[bench]\namplitude = \"50 deg/s\"\namplitud = 3\n"),
    );
    refused(
        &["check", &f],
        &[&format!("{f}:9:1"), "unknown field `amplitud`"],
    );
    let f = study_file(
        &dir,
        "d.toml",
        &format!("{HEAD}[defects]\nphy = \"5 deg\"\n"),
    );
    refused(&["check", &f], &[&f, "defects.phy", "unknown factor"]);
}

#[test]
fn wrong_unit() {
    let dir = scratch("wrong-unit");
    let f = study_file(
        &dir,
        "s.toml",
        &format!("{HEAD}[defects]\nalpha1 = \"10 mm\"\n"),
    );
    refused(
        &["check", &f],
        &[
            &format!("{f}:8:10"),
            "defects.alpha1",
            "\"10 mm\"",
            "wrong dimension",
            "arcmin",
        ],
    );
    let f = study_file(
        &dir,
        "u.toml",
        &format!("{HEAD}[defects]\nd = \"1 furlong\"\n"),
    );
    refused(
        &["check", &f],
        &["defects.d", "unknown unit `furlong`", "mm"],
    );
    refused(
        &["point", "--phi", "5 m"],
        &["--phi", "5 m", "wrong dimension"],
    );
}

#[test]
fn negative_distance() {
    let dir = scratch("negative-distance");
    let f = study_file(&dir, "s.toml", &format!("{HEAD}[defects]\nd = \"-1 cm\"\n"));
    refused(&["check", &f], &["defects.d", "must not be negative"]);
    refused(
        &["point", "--d", "-1cm"],
        &["--d", "-1cm", "must not be negative"],
    );
}

#[test]
fn grid_point_at_zero_hz() {
    let dir = scratch("zero-hz");
    let f = study_file(&dir, "s.toml", &format!("{HEAD}[grid]\nhz = [0, 10, 20]\n"));
    refused(&["check", &f], &["grid.hz", "above 0 Hz"]);
    let f = study_file(
        &dir,
        "t.toml",
        &format!("{HEAD}[grid]\nstart = \"0 Hz\"\nstop = \"10 Hz\"\npoints = 11\n"),
    );
    refused(&["check", &f], &["grid.start", "above 0 Hz"]);
    refused(&["point", "--freq", "0:10:11"], &["--freq", "above 0 Hz"]);
    refused(&["point", "--freq", "nan"], &["--freq", "nan", "finite"]);
}

#[test]
fn missing_file() {
    refused(
        &["run", "studies/no_such_study.toml"],
        &["studies/no_such_study.toml", "No such file"],
    );
    refused(
        &["check", "studies/no_such_study.toml"],
        &["no_such_study.toml"],
    );
}

#[test]
fn existing_results_are_kept_without_force() {
    let dir = scratch("existing");
    let out = dir.join("results");
    let out_s = out.display().to_string();
    let first = gyrotol(&["run", "studies/paper_figures.toml", "--out", &out_s]);
    assert_eq!(first.code, 0, "{}", first.stderr);
    let sweep = out.join("sweep.parquet");
    let before = std::fs::read(&sweep).unwrap();
    std::fs::write(out.join("note.txt"), "mine").unwrap();
    refused(
        &["run", "studies/paper_figures.toml", "--out", &out_s],
        &["already holds results", "sweep.parquet", "--force"],
    );
    assert_eq!(
        std::fs::read(&sweep).unwrap(),
        before,
        "the refused run must not touch the old table"
    );
    let forced = gyrotol(&[
        "run",
        "studies/paper_figures.toml",
        "--out",
        &out_s,
        "--force",
    ]);
    assert_eq!(forced.code, 0, "{}", forced.stderr);
    assert_eq!(
        std::fs::read_to_string(out.join("note.txt")).unwrap(),
        "mine"
    );
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn bad_distribution_parameters_name_the_key() {
    let dir = scratch("bad-dist");
    let f = study_file(
        &dir,
        "s.toml",
        &format!(
            "{HEAD}[defects]\nphi = {{ dist = \"normal\", mean = \"0 deg\", sd = \"-1 deg\" }}\n"
        ),
    );
    refused(
        &["check", &f],
        &["defects.phi.sd", "\"-1 deg\"", "must not be negative"],
    );
    let f = study_file(
        &dir,
        "t.toml",
        &format!(
            "{HEAD}[defects]\nphi = {{ dist = \"uniform\", min = \"5 deg\", max = \"1 deg\" }}\n"
        ),
    );
    refused(
        &["check", &f],
        &["defects.phi.min", "min must not exceed max"],
    );
    let f = study_file(&dir, "u.toml", &format!("{HEAD}[defects]\nphi = {{ dist = \"triangular\", min = \"0 deg\", mode = \"5 deg\", max = \"1 deg\" }}\n"));
    refused(&["check", &f], &["defects.phi.mode", "within [min, max]"]);
    let f = study_file(&dir, "v.toml", &format!("{HEAD}[defects]\nphi = {{ dist = \"uniform\", min = \"0 deg\", max = \"1 deg\", sd = \"1 deg\" }}\n"));
    refused(&["check", &f], &["defects.phi.sd", "does not apply"]);
}
