//! Nothing a user writes is ignored, misread or read without bound: each input
//! is refused with exit code 2 and a message naming file, key and value, or does
//! what it says. Expected keys and positions are written from the fixtures here,
//! not copied from the program's output.

use crate::common::*;
use std::path::Path;

/// `line:column` (1-based) of the first `needle` in `text`.
fn position(text: &str, needle: &str) -> String {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle:?} in fixture"));
    let before = &text[..at];
    let line = before.lines().count() + usize::from(before.ends_with('\n') || before.is_empty());
    let column = at - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("{line}:{column}")
}

const SWEEP: &str =
    "[study]\nname = \"t\"\nkind = \"sweep\"\n[[sweep]]\nfactor = \"phi\"\nvalues = [\"5 deg\"]\n";
const MC: &str = "[study]\nname = \"t\"\nkind = \"monte_carlo\"\n";
const PHI: &str = "[defects]\nphi = { tol = \"1 deg\", dist = \"normal\" }\n";

// Class 5: `samples = "auto"` says whether it reached its target.

fn auto_study(dir: &Path, half_width: &str) -> String {
    study_file(
        dir,
        "auto.toml",
        &format!(
            "{MC}samples = \"auto\"\nhalf_width = {half_width}\nmax_samples = 65536\ndesign = \"mc\"\n\
             [grid]\nhz = [30]\n\
             [defects]\nphi = {{ tol = \"1 deg\", dist = \"uniform\" }}\n\
             [spec]\nmax_error = \"5 %\"\nprobability = 0.9\n"
        ),
    )
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn auto_sampling_that_hits_max_samples_says_so() {
    let dir = scratch("auto-miss");
    let f = auto_study(&dir, "0.001");
    let out = dir.join("o");
    let o = gyrotol(&[
        "run",
        &f,
        "--quiet",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("TARGET NOT REACHED"), "{}", o.stdout);
    assert!(
        o.stderr.contains("warning") && o.stderr.contains("max_samples = 65536"),
        "{}",
        o.stderr
    );
    let s = summary(&out);
    let auto = &s["auto"];
    assert_eq!(auto["reached"], false);
    assert_eq!(auto["samples"], 65536);
    assert_eq!(auto["max_samples"], 65536);
    assert_eq!(auto["target_half_width"], 0.001);
    // The half-width 65536 samples give, from the normal approximation: far above 0.001.
    let y = s["band_worst"]["yield"].as_f64().unwrap();
    assert!(y > 0.2 && y < 0.9, "yield {y}");
    let wald = 1.96 * (y * (1.0 - y) / 65536.0).sqrt();
    assert_rel(
        "achieved half-width",
        auto["achieved_half_width"].as_f64().unwrap(),
        wald,
        0.02,
    );
}

#[test]
fn auto_sampling_that_reaches_its_target_says_so() {
    let dir = scratch("auto-hit");
    let f = auto_study(&dir, "0.01");
    let out = dir.join("o");
    let o = gyrotol(&[
        "run",
        &f,
        "--quiet",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(!o.stdout.contains("NOT REACHED"), "{}", o.stdout);
    let auto = &summary(&out)["auto"];
    assert_eq!(auto["reached"], true);
    assert!(auto["achieved_half_width"].as_f64().unwrap() <= 0.01);
    // A fixed count has no auto record.
    let fixed = dir.join("fixed");
    let o = gyrotol(&[
        "run",
        &f,
        "--quiet",
        "--samples",
        "2048",
        "--out",
        fixed.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(summary(&fixed).get("auto").is_none());
}

// Class 6: `check` refuses what `run` refuses.

#[test]
fn check_refuses_what_run_refuses() {
    let dir = scratch("check-run");
    let cases: [(&str, String, &[&str]); 6] = [
        (
            "constant.toml",
            format!("{MC}[defects]\nphi = \"1 deg\"\n"),
            &["defects", "at least one factor with a distribution"],
        ),
        (
            "alloc-constant.toml",
            "[study]\nname = \"t\"\nkind = \"allocate\"\n[defects]\nphi = \"1 deg\"\n\
             [spec]\nmax_error = \"5 %\"\nprobability = 0.9\n"
                .to_string(),
            &["defects", "kind allocate", "at least one factor"],
        ),
        (
            "lhs.toml",
            format!("{MC}samples = 3e9\ndesign = \"lhs\"\n{PHI}"),
            &["study.samples", "3000000000", "2^31"],
        ),
        (
            "sobol.toml",
            format!("{MC}samples = 5e9\ndesign = \"sobol\"\n{PHI}"),
            &["study.samples", "5000000000", "2^32"],
        ),
        (
            "auto-lhs.toml",
            format!("{MC}samples = \"auto\"\ndesign = \"lhs\"\n{PHI}"),
            &["study.samples", "\"auto\"", "Latin hypercube"],
        ),
        (
            "verify.toml",
            "[study]\nname = \"t\"\nkind = \"allocate\"\ndesign = \"sobol\"\n\
             [defects]\nphi = { tol = \"1 deg\", dist = \"normal\" }\n\
             [spec]\nmax_error = \"5 %\"\nprobability = 0.9\n\
             [allocation]\nverify_samples = 5e9\n"
                .to_string(),
            &["allocation.verify_samples", "5000000000", "2^32"],
        ),
    ];
    for (name, body, expect) in cases {
        let f = study_file(&dir, name, &body);
        let check = refused(&["check", &f], expect);
        let out = dir.join(format!("{name}.out"));
        let run = refused(&["run", &f, "--out", out.to_str().unwrap()], expect);
        assert_eq!(check.stderr, run.stderr, "check and run disagree on {name}");
        assert!(
            !out.exists(),
            "{name}: a refused run wrote {}",
            out.display()
        );
    }
    // The line of the key at fault.
    let body = format!("{MC}samples = 3e9\ndesign = \"lhs\"\n{PHI}");
    let f = study_file(&dir, "lhs.toml", &body);
    refused(
        &["check", &f],
        &[&format!("{f}:{}", position(&body, "3e9"))],
    );
}

#[test]
fn overrides_are_checked_as_the_keys_they_replace_and_blame_the_flag() {
    let dir = scratch("override-checks");
    let out = dir.join("o");
    let out = out.to_str().unwrap();
    // mg4_bench is a Sobol' study: 2^32 samples at most.
    let o = refused(
        &[
            "run",
            "studies/mg4_bench.toml",
            "--samples",
            "5e9",
            "--out",
            out,
        ],
        &["command line", "--samples", "5e9", "2^32"],
    );
    assert!(!o.stderr.contains("study.samples"), "{}", o.stderr);
    let f = study_file(
        &dir,
        "big.toml",
        &format!("{MC}samples = 3e9\ndesign = \"sobol\"\n{PHI}"),
    );
    let o = refused(
        &["run", &f, "--design", "lhs", "--out", out],
        &["command line", "--design", "lhs", "2^31"],
    );
    assert!(!o.stderr.contains("study.samples"), "{}", o.stderr);
    refused(
        &[
            "run",
            &f,
            "--samples",
            "auto",
            "--design",
            "lhs",
            "--out",
            out,
        ],
        &["--samples", "Latin hypercube"],
    );
    refused(
        &[
            "run",
            "studies/mg4_bench.toml",
            "--samples",
            "-1",
            "--out",
            out,
        ],
        &["--samples", "-1", "at least 1"],
    );
    refused(
        &[
            "run",
            "studies/mg4_bench.toml",
            "--seed",
            "-1",
            "--out",
            out,
        ],
        &["--seed", "-1"],
    );
    assert!(!Path::new(out).exists());
}

// Class 8: deserializer refusals name the key.

#[test]
fn deserializer_refusals_name_the_key_and_value() {
    let dir = scratch("deser-keys");
    // (section text appended to a valid study head, the value as written, the key.)
    let cases: &[(&str, &str, &str, &str, &str)] = &[
        (SWEEP, "[grid]\nstart = \"1 Hz\"\nstop = \"2 Hz\"\npoints = -1\n", "-1", "grid.points", "is negative"),
        (SWEEP, "[grid]\nstart = \"1 Hz\"\nstop = \"2 Hz\"\npoints = 1.5\n", "1.5", "grid.points", "not a whole number"),
        (SWEEP, "[grid]\nhz = [10, \"20\"]\n", "\"20\"", "grid.hz[1]", "invalid type"),
        (MC, "[outputs]\nsamples = { n = 1 }\n", "{ n = 1 }", "outputs.samples", "invalid type"),
        (SWEEP, "[bench]\naxis = \"sideways\"\n", "\"sideways\"", "bench.axis", "unknown variant"),
        (SWEEP, "[gyro.loop]\nfilter_damping = \"x\"\n", "\"x\"", "gyro.loop.filter_damping", "does not start with a number"),
        (SWEEP, "[bench]\ncross_axis = { magnitude = 1e-3, phase = [1] }\n", "[1]", "bench.cross_axis.phase", "invalid type"),
        (MC, "[defects]\nphi = { dist = \"gaussian\", tol = \"1 deg\" }\n", "\"gaussian\"", "defects.phi.dist", "unknown variant"),
        (MC, "[defects]\nphi = { dist = \"lognormal\", median = \"1 deg\", sigma = \"x\" }\n", "\"x\"", "defects.phi.sigma", "invalid type"),
        (MC, "[defects]\nphi = true\n", "true", "defects.phi", "invalid type"),
        ("[study]\nname = \"t\"\nkind = \"sweep\"\n[[sweep]]\nfactor = \"phi\"\nvalues = [\"5 deg\"]\n[[sweep]]\nfactor = \"d\"\n", "values = [\"1 cm\", true]\n", "true", "sweep[1].values[1]", "invalid type"),
        (SWEEP, "[[plot]]\nfile = \"a.png\"\nquantity = \"transfer_ratio\"\nmark_hz = [\"30\"]\n", "\"30\"", "plot[0].mark_hz[0]", "invalid type"),
        (SWEEP, "[[plot]]\nfile = \"a.png\"\nquantity = \"transfer_ratio\"\nmark_max = 1\n", "1", "plot[0].mark_max", "invalid type"),
        (MC, "[spec]\nmax_error = inf\nprobability = 0.9\n", "inf", "spec.max_error", "finite fraction"),
    ];
    for (i, (head, section, value, key, message)) in cases.iter().enumerate() {
        let body = format!("{head}{section}");
        let f = study_file(&dir, &format!("c{i}.toml"), &body);
        let at = body.rfind(value).unwrap();
        let line = body[..at].matches('\n').count() + 1;
        let column = at - body[..at].rfind('\n').map_or(0, |j| j + 1) + 1;
        refused(
            &["check", &f],
            &[
                &format!("{f}:{line}:{column}"),
                &format!("`{key}`"),
                value,
                message,
            ],
        );
    }
    // Keys of [study] and the whole-number counts of other sections.
    let header_cases: &[(&str, &str, &str)] = &[
        ("seed = -1\n", "-1", "study.seed"),
        ("seed = \"x\"\n", "\"x\"", "study.seed"),
        ("samples = -5\n", "-5", "study.samples"),
        ("max_samples = 2.5\n", "2.5", "study.max_samples"),
        ("half_width = \"x\"\n", "\"x\"", "study.half_width"),
        ("kind2 = 1\n", "kind2", "study.kind2"),
    ];
    for (i, (line, value, key)) in header_cases.iter().enumerate() {
        let body = format!("{MC}{line}{PHI}");
        let f = study_file(&dir, &format!("h{i}.toml"), &body);
        refused(&["check", &f], &[&f, &format!("`{key}`"), value]);
    }
    for (i, (section, key)) in [
        ("[sensitivity]\nbootstrap = -5\n", "sensitivity.bootstrap"),
        // One batch of 256: a bootstrap over it gives intervals of no width.
        ("[sensitivity]\nsamples = 256\n", "sensitivity.samples"),
        ("[allocation]\nsamples = 1e2.5\n", "allocation.samples"),
        (
            "[allocation]\nweights = { phi = \"x\" }\n",
            "allocation.weights.phi",
        ),
    ]
    .iter()
    .enumerate()
    {
        let body = format!(
            "[study]\nname = \"t\"\nkind = \"allocate\"\n{PHI}[spec]\nmax_error = \"5 %\"\nprobability = 0.9\n{section}"
        );
        let f = study_file(&dir, &format!("a{i}.toml"), &body);
        let o = gyrotol(&["check", &f]);
        assert_eq!(o.code, 2, "{body}\n{}", o.stderr);
        // `1e2.5` is not TOML at all: then the line is what can be named.
        if !section.contains("1e2.5") {
            assert!(o.stderr.contains(&format!("`{key}`")), "{}", o.stderr);
        } else {
            assert!(o.stderr.contains(&f), "{}", o.stderr);
        }
    }
}

#[test]
fn a_repeated_key_or_table_is_named() {
    let dir = scratch("duplicates");
    let body = format!("{SWEEP}[bench]\naxis = \"vertical\"\naxis = \"horizontal\"\n");
    let f = study_file(&dir, "dup.toml", &body);
    let second = body.rfind("axis").unwrap();
    let line = body[..second].matches('\n').count() + 1;
    refused(
        &["check", &f],
        &[&format!("{f}:{line}:1"), "`bench.axis`", "duplicate key"],
    );
    let body = format!("{SWEEP}[grid]\nhz = [10]\n[grid]\nhz = [20]\n");
    let f = study_file(&dir, "dup-table.toml", &body);
    refused(&["check", &f], &["`grid`", "duplicate"]);
    let body = format!("{SWEEP}[defects]\nphi = \"1 deg\"\nphi = \"2 deg\"\n");
    let f = study_file(&dir, "dup-factor.toml", &body);
    refused(&["check", &f], &["`defects.phi`", "duplicate key"]);
}

// Class 9: input is honoured or refused, never ignored.

fn csv_column(path: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn freq_honours_its_spacing_field_and_refuses_the_rest() {
    let dir = scratch("freq-fields");
    for (spec, expected) in [
        ("1:100:10:lin", linspace(1.0, 100.0, 10)),
        ("1:100:10", linspace(1.0, 100.0, 10)),
        (
            "1:100:3:log",
            vec![1.0, 10.0, 100.0], // a ratio of 10 per step
        ),
    ] {
        let out = dir.join(format!("{}.csv", spec.replace(':', "_")));
        let o = gyrotol(&["point", "--freq", spec, "--out", out.to_str().unwrap()]);
        assert_eq!(o.code, 0, "{spec}: {}", o.stderr);
        assert_all_close(spec, &csv_column(&out, "freq_hz"), &expected, 1e-12, 0.0);
    }
    for bad in [
        "1:100:10:lin:x",
        "1:100:10:cubic",
        "1:100",
        "5:5:10",
        "1:2:1",
    ] {
        refused(&["point", "--freq", bad], &["--freq", bad]);
    }
}

#[test]
fn sampling_flags_on_a_study_that_does_not_sample_are_refused() {
    let dir = scratch("flags-kind");
    let out = dir.join("o");
    for (flag, value) in [
        ("--samples", "1000"),
        ("--seed", "7"),
        ("--design", "mc"),
        ("--backend", "cpu"),
        ("--threads", "1"),
    ] {
        refused(
            &[
                "run",
                "studies/paper_figures.toml",
                flag,
                value,
                "--out",
                out.to_str().unwrap(),
            ],
            &[
                flag,
                value,
                "the study is of kind sweep",
                &format!("{flag} applies to monte_carlo, allocate and uncertainty studies"),
            ],
        );
    }
    assert!(!out.exists());
}

#[test]
fn sections_a_study_kind_does_not_use_are_refused() {
    let dir = scratch("sections-kind");
    let spec = "[spec]\nmax_error = \"5 %\"\nprobability = 0.9\n";
    let cases: [(String, &str, &str); 7] = [
        (format!("{SWEEP}{spec}"), "spec", "kind sweep"),
        (
            format!("[study]\nname = \"t\"\nkind = \"point\"\n{spec}"),
            "spec",
            "kind point",
        ),
        (
            format!("{MC}{PHI}[allocation]\nsamples = 1000\n"),
            "allocation",
            "kind monte_carlo",
        ),
        (
            format!("{MC}{PHI}[sensitivity]\nsamples = 1024\n"),
            "sensitivity",
            "kind monte_carlo",
        ),
        (
            format!("{MC}{PHI}[[sweep]]\nfactor = \"phi\"\nvalues = [\"1 deg\"]\n"),
            "sweep",
            "kind monte_carlo",
        ),
        (
            "[study]\nname = \"t\"\nkind = \"sweep\"\nsamples = 1000\n[[sweep]]\nfactor = \"phi\"\nvalues = [\"5 deg\"]\n".to_string(),
            "study.samples",
            "kind sweep",
        ),
        (
            format!("[study]\nname = \"t\"\nkind = \"allocate\"\n{PHI}{spec}[outputs]\nsamples = 10\n"),
            "outputs.samples",
            "kind allocate",
        ),
    ];
    for (i, (body, key, kind)) in cases.iter().enumerate() {
        let f = study_file(&dir, &format!("s{i}.toml"), body);
        refused(
            &["check", &f],
            &[&f, &format!("`{key}`"), kind, "applies to"],
        );
    }
    // The line of the section's header.
    let body = format!("{SWEEP}{spec}");
    let f = study_file(&dir, "at.toml", &body);
    refused(
        &["check", &f],
        &[&format!("{f}:{}", position(&body, "[spec]"))],
    );
}

#[test]
fn every_shipped_study_is_still_valid() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/studies")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let p = path.to_str().unwrap();
            let o = gyrotol(&["check", p]);
            assert_eq!(o.code, 0, "{p}: {}", o.stderr);
            assert!(!o.stderr.contains("warning"), "{p}: {}", o.stderr);
        }
    }
}

fn plot_study(plot: &str) -> String {
    // A 1 Hz grid from 1 to 100 Hz (the default grid).
    format!("{SWEEP}[[plot]]\nfile = \"a.png\"\ncases = [\"phi\"]\n{plot}")
}

#[test]
fn marks_off_the_grid_are_refused_and_between_points_are_said() {
    let dir = scratch("marks");
    for (i, mark) in ["nan", "-5", "0", "500", "100.5"].iter().enumerate() {
        let f = study_file(
            &dir,
            &format!("m{i}.toml"),
            &plot_study(&format!("quantity = \"err_complex\"\nmark_hz = [{mark}]\n")),
        );
        refused(&["check", &f], &["plot[0].mark_hz[0]", "within the grid"]);
    }
    let f = study_file(
        &dir,
        "between.toml",
        &plot_study("quantity = \"err_complex\"\nmark_hz = [30, 30.4]\n"),
    );
    let o = gyrotol(&["check", &f]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stderr.contains("warning")
            && o.stderr.contains("plot[0].mark_hz[1]")
            && o.stderr.contains("30.4 Hz")
            && o.stderr.contains("nearest, 30 Hz"),
        "{}",
        o.stderr
    );
    assert!(!o.stderr.contains("mark_hz[0]"), "{}", o.stderr);
}

#[test]
fn log_y_on_a_quantity_that_can_be_negative_is_refused() {
    let dir = scratch("log-y");
    for q in ["err_magnitude", "err_phase_deg", "dynamic_error"] {
        let f = study_file(
            &dir,
            &format!("{q}.toml"),
            &plot_study(&format!("quantity = \"{q}\"\nlog_y = true\n")),
        );
        refused(&["check", &f], &["plot[0].log_y", q, "negative"]);
    }
    let f = study_file(
        &dir,
        "ok.toml",
        &plot_study("quantity = \"err_complex\"\nlog_y = true\n"),
    );
    assert_eq!(gyrotol(&["check", &f]).code, 0);
}

#[test]
fn a_grid_of_one_frequency_repeated_is_refused() {
    let dir = scratch("grid-repeat");
    let body = format!("{SWEEP}[grid]\nstart = \"50 Hz\"\nstop = \"50 Hz\"\npoints = 10\n");
    let f = study_file(&dir, "g.toml", &body);
    refused(
        &["check", &f],
        &[
            &format!("{f}:{}", position(&body, "10\n")),
            "grid.points",
            "start = stop",
        ],
    );
}

#[test]
fn threads_are_bounded() {
    let dir = scratch("threads");
    let out = dir.join("o");
    let out = out.to_str().unwrap();
    let cores = std::thread::available_parallelism().unwrap().get();
    let limit = (4 * cores).clamp(64, 1024);
    for n in ["0", "100000", &(limit + 1).to_string()] {
        refused(
            &[
                "run",
                "studies/mg4_bench.toml",
                "--threads",
                n,
                "--out",
                out,
            ],
            &["--threads", n, &format!("between 1 and {limit}")],
        );
    }
    refused(
        &["bench", "--threads", "100000"],
        &["--threads", &format!("between 1 and {limit}")],
    );
    refused(
        &["bench", "--repeat", "0"],
        &["--repeat", "0", "at least one"],
    );
    refused(
        &["bench", "--threads", "-1"],
        &["--threads", "whole number"],
    );
    // A sweep has no evaluations to time: its kind is named, not --samples.
    refused(
        &["bench", "--study", "studies/paper_figures.toml"],
        &["studies/paper_figures.toml", "`study.kind`", "sweep"],
    );
    refused(
        &[
            "run",
            "studies/mg4_bench.toml",
            "--threads",
            "1",
            "--backend",
            "gpu",
            "--out",
            out,
        ],
        &["--threads", "gpu backend"],
    );
    assert!(!Path::new(out).exists());
}

// Class 10: the study file is read with a bound.

#[test]
fn unbounded_or_unreadable_study_paths_are_refused() {
    let dir = scratch("bounded-read");
    if Path::new("/dev/zero").exists() {
        refused(
            &["check", "/dev/zero"],
            &["/dev/zero", "is a character device, not a study file"],
        );
    }
    let big = dir.join("big.toml");
    let mut text = String::from(SWEEP);
    while text.len() <= 1 << 20 {
        text.push_str("# a comment line to make the file large\n");
    }
    std::fs::write(&big, &text).unwrap();
    refused(
        &["check", big.to_str().unwrap()],
        &[big.to_str().unwrap(), "larger than 1048576 bytes"],
    );
    // Just under the limit is read.
    let fits = dir.join("fits.toml");
    std::fs::write(&fits, &text[..(1 << 20) - 100]).unwrap();
    let o = gyrotol(&["check", fits.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);

    let latin1 = dir.join("latin1.toml");
    let mut bytes = SWEEP.as_bytes().to_vec();
    bytes.extend_from_slice(b"# caf\xe9\n");
    std::fs::write(&latin1, &bytes).unwrap();
    let line = SWEEP.lines().count() + 1;
    refused(
        &["check", latin1.to_str().unwrap()],
        &[
            latin1.to_str().unwrap(),
            "not UTF-8",
            "0xe9",
            &format!("{line}:6"),
        ],
    );
    refused(
        &["check", dir.to_str().unwrap()],
        &[dir.to_str().unwrap(), "is a directory"],
    );
    refused(&["run", dir.to_str().unwrap()], &["is a directory"]);
    refused(&["point", dir.to_str().unwrap()], &["is a directory"]);
}

#[test]
fn a_spec_band_beyond_the_grid_is_refused_with_the_grid_span() {
    let dir = scratch("band-beyond");
    let body = format!(
        "{MC}{PHI}[spec]\nmax_error = \"5 %\"\nband = [\"10 Hz\", \"200 Hz\"]\nprobability = 0.9\n"
    );
    let f = study_file(&dir, "b.toml", &body);
    // The default grid: 1 to 100 Hz in 1 Hz steps.
    let at = format!("{f}:{}", position(&body, "[\"10 Hz\""));
    for command in ["check", "run"] {
        refused(
            &[command, &f],
            &[
                &at,
                "`spec.band`",
                "[10 Hz, 200 Hz]",
                "reaches beyond the grid",
                "the grid spans 1 to 100 Hz",
            ],
        );
    }
    // A band with no grid frequency is refused.
    let f = study_file(
        &dir,
        "none.toml",
        &format!("{MC}{PHI}[spec]\nmax_error = \"5 %\"\nband = [\"150 Hz\", \"200 Hz\"]\nprobability = 0.9\n"),
    );
    refused(&["check", &f], &["spec.band", "holds no grid frequency"]);
}
