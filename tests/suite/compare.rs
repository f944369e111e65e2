//! `gyrotol compare`: two seeds of one study differ within the interval; a
//! wider φ tolerance lowers the yield beyond chance, with the right sign; runs
//! of different grids or specs are refused with the reason.

use crate::common::*;

fn study(phi: &str, points: u32, max_error: &str) -> String {
    format!(
        "[study]\nname = \"phi {phi}\"\nkind = \"monte_carlo\"\nsamples = 40000\nseed = 1\n\
         [grid]\nstart = \"5 Hz\"\nstop = \"100 Hz\"\npoints = {points}\n\
         [defects]\nphi = {{ tol = \"{phi}\", dist = \"normal\" }}\nd = {{ dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }}\n\
         [spec]\nmetric = \"complex\"\nmax_error = \"{max_error}\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n"
    )
}

fn run(dir: &std::path::Path, name: &str, text: &str, seed: &str) -> String {
    let path = study_file(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let o = gyrotol(&[
        "run",
        &path,
        "--backend",
        "cpu",
        "--quiet",
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    out.to_str().unwrap().to_string()
}

/// The joint difference's (estimate, lo, hi) from the console's "A − B" line.
fn difference(stdout: &str) -> (f64, f64, f64) {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("A − B:"))
        .expect("an A − B line");
    let nums: Vec<f64> = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .filter_map(|t| t.parse().ok())
        .collect();
    (nums[0], nums[1], nums[2])
}

#[test]
fn compare_finds_real_differences_and_only_those() {
    let dir = scratch("compare");
    let a = run(&dir, "a", &study("10 arcmin", 30, "2 %"), "1");
    let a2 = run(&dir, "a2", &study("10 arcmin", 30, "2 %"), "2");
    let wide = run(&dir, "wide", &study("20 arcmin", 30, "2 %"), "1");

    // Two seeds of one study: no difference beyond chance.
    let out = dir.join("seeds");
    let o = gyrotol(&["compare", &a, &a2, "--out", out.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (d, lo, hi) = difference(&o.stdout);
    assert!(lo <= 0.0 && 0.0 <= hi && d.abs() < 0.01, "{}", o.stdout);
    assert!(
        o.stdout.contains("no difference beyond chance"),
        "{}",
        o.stdout
    );
    for f in ["compare.parquet", "compare.png", "compare.html"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // An earlier comparison is replaced only with --force.
    let o = gyrotol(&["compare", &a, &a2, "--out", out.to_str().unwrap()]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("--force"), "{}", o.stderr);
    // Nor into a run's own directory, even with --force: its next run would carry
    // the comparison along beside results it no longer describes.
    let before = std::fs::read_dir(&a).unwrap().count();
    let o = gyrotol(&["compare", &a, &a2, "--out", &a, "--force"]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("--out") && o.stderr.contains("results directory"),
        "{}",
        o.stderr
    );
    assert_eq!(std::fs::read_dir(&a).unwrap().count(), before);
    let df = read_parquet(&out.join("compare.parquet"));
    assert_eq!(df.height(), 30);
    // Its rows: yield A − yield B, each inside its own interval.
    let (ya, yb) = (f64_column(&df, "yield_a"), f64_column(&df, "yield_b"));
    let (dd, dlo, dhi) = (
        f64_column(&df, "difference"),
        f64_column(&df, "difference_lo"),
        f64_column(&df, "difference_hi"),
    );
    for i in 0..df.height() {
        assert!((dd[i] - (ya[i] - yb[i])).abs() < 1e-15 && dlo[i] <= dd[i] && dd[i] <= dhi[i]);
    }
    // The p99.73 columns' unit is the spec's, as run A's table gives it per row,
    // and the file names both runs with their provenance.
    let stats_a = read_parquet(&std::path::Path::new(&a).join("frequency_stats.parquet"));
    assert_eq!(
        str_column(&df, "metric_unit"),
        str_column(&stats_a, "metric_unit")
    );
    let metadata = parquet_metadata(&out.join("compare.parquet"));
    let units: serde_json::Value = serde_json::from_str(&metadata["gyrotol.units"]).unwrap();
    assert_eq!(
        units["p99_73_a"],
        str_column(&stats_a, "metric_unit")[0].as_str()
    );
    let runs: serde_json::Value = serde_json::from_str(&metadata["gyrotol.compare"]).unwrap();
    let summary_a = read_json(&std::path::Path::new(&a).join("summary.json"));
    assert_eq!(runs["a"]["provenance"], summary_a["provenance"]);
    let absolute = std::fs::canonicalize(&a2).unwrap();
    assert_eq!(runs["b"]["dir"], absolute.to_str().unwrap());

    // φ held to 10′ against 20′: A's yield is higher, beyond chance.
    let o = gyrotol(&[
        "compare",
        &a,
        &wide,
        "--out",
        dir.join("phi").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (d, lo, _) = difference(&o.stdout);
    assert!(d > 0.0 && lo > 0.0, "{}", o.stdout);
    assert!(o.stdout.contains("A's yield is higher"), "{}", o.stdout);
    let o = gyrotol(&[
        "compare",
        &wide,
        &a,
        "--out",
        dir.join("phi-b").to_str().unwrap(),
    ]);
    let (d, _, hi) = difference(&o.stdout);
    assert!(d < 0.0 && hi < 0.0, "{}", o.stdout);

    // Another grid, another spec: refused, with the reason.
    let grid = run(&dir, "grid", &study("10 arcmin", 31, "2 %"), "1");
    let o = gyrotol(&[
        "compare",
        &a,
        &grid,
        "--out",
        dir.join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("grid"), "{}", o.stderr);
    let spec = run(&dir, "spec", &study("10 arcmin", 30, "3 %"), "1");
    let o = gyrotol(&[
        "compare",
        &a,
        &spec,
        "--out",
        dir.join("y").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("max_error"), "{}", o.stderr);
    let o = gyrotol(&["compare", &a, dir.to_str().unwrap()]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("summary.json"), "{}", o.stderr);
}
