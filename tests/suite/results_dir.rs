//! A results directory always holds one complete run: runs killed at every stage,
//! interrupted by SIGINT/SIGTERM, or started twice into one directory never leave
//! a mix of two runs, and leave no temporaries behind them.
//!
//! The kills are placed with the binary's test hook `GYROTOL_TEST_PAUSE_AT`
//! (src/output/test_hook.rs): the run says "paused at STAGE" and waits there.

use crate::common::*;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};

const STUDY: &str = "studies/mg4_bench.toml";
const RESULTS: [&str; 8] = [
    "frequency_stats.parquet",
    "samples.parquet",
    "summary.json",
    "quantiles.png",
    "yield.png",
    "band_worst.png",
    "report.html",
    ".gyrotol-run.json",
];

fn run_args(out: &Path, seed: u64) -> Vec<String> {
    [
        "run",
        STUDY,
        "--samples",
        "4096",
        "--backend",
        "cpu",
        "--quiet",
        "--force",
        "--seed",
        &seed.to_string(),
        "--out",
        &out.display().to_string(),
    ]
    .map(String::from)
    .to_vec()
}

fn run(args: &[String]) -> Output {
    gyrotol(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// Start gyrotol with `env`, and wait until it reports that it paused at `stage`.
fn start_paused(args: &[String], env: &[(&str, &str)], stage: &str) -> (Child, Vec<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gyrotol"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("GYROTOL_TEST_PAUSE_AT", stage)
        .envs(env.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the gyrotol binary starts");
    let mut stderr = BufReader::new(child.stderr.take().expect("stderr is piped"));
    let mut lines = Vec::new();
    loop {
        let mut line = String::new();
        let n = stderr.read_line(&mut line).unwrap();
        assert!(
            n > 0,
            "gyrotol {args:?} ended before pausing at {stage}:\n{}",
            lines.join("")
        );
        lines.push(line.clone());
        if line.contains(&format!("paused at {stage}")) {
            break;
        }
    }
    // Keep reading so that the child never blocks on a full pipe.
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    (child, lines)
}

/// Start, pause, and collect the rest of stderr after `signal` ends the run.
fn signalled(args: &[String], stage: &str, signal: &str) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gyrotol"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("GYROTOL_TEST_PAUSE_AT", stage)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the gyrotol binary starts");
    let mut stderr = BufReader::new(child.stderr.take().expect("stderr is piped"));
    let mut text = String::new();
    loop {
        let mut line = String::new();
        assert!(
            stderr.read_line(&mut line).unwrap() > 0,
            "gyrotol {args:?} ended before pausing at {stage}:\n{text}"
        );
        text += &line;
        if line.contains(&format!("paused at {stage}")) {
            break;
        }
    }
    let sent = Command::new("kill")
        .args(["-s", signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    std::io::Read::read_to_string(&mut stderr, &mut text).unwrap();
    let status = child.wait().unwrap();
    (status.code().unwrap_or(-1), text)
}

/// Every entry of `dir` by name, with the bytes of the files.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return BTreeMap::new();
    };
    entries
        .map(|e| {
            let e = e.unwrap();
            let bytes = std::fs::read(e.path()).unwrap_or_default();
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect()
}

fn seed_of(files: &BTreeMap<String, Vec<u8>>) -> u64 {
    let summary: serde_json::Value =
        serde_json::from_slice(&files["summary.json"]).expect("summary.json is complete JSON");
    summary["seed"]
        .as_u64()
        .expect("summary.json names its seed")
}

/// A complete run: every file, readable, all from the run with `seed`.
fn assert_complete(dir: &Path, files: &BTreeMap<String, Vec<u8>>, seed: u64) {
    for name in RESULTS {
        assert!(
            files.contains_key(name),
            "{name} missing: {:?}",
            files.keys()
        );
    }
    assert_eq!(seed_of(files), seed);
    let stats = read_parquet(&dir.join("frequency_stats.parquet"));
    assert_eq!(stats.height(), 1000);
    let samples = read_parquet(&dir.join("samples.parquet"));
    assert_eq!(samples.height(), 4096);
}

/// Entries beside `dir` that a run leaves only while it runs.
fn siblings(dir: &Path) -> Vec<String> {
    let name = dir.file_name().unwrap().to_string_lossy().into_owned();
    std::fs::read_dir(dir.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&format!(".{name}.gyrotol")))
        .collect()
}

fn temporaries(dir: &Path) -> Vec<String> {
    snapshot(dir)
        .into_keys()
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

#[test]
fn a_run_killed_at_any_stage_leaves_the_previous_or_the_new_results() {
    let out = scratch("kill").join("out");
    let first = run(&run_args(&out, 1));
    assert_eq!(first.code, 0, "{}", first.stderr);
    std::fs::write(out.join("note.txt"), "mine").unwrap();
    let mut current = snapshot(&out);
    let mut seed = 1;
    assert_complete(&out, &current, seed);
    let stages = [
        "evaluate",
        "writing:frequency_stats.parquet",
        "after:frequency_stats.parquet",
        "writing:samples.parquet",
        "after:summary.json",
        "publish",
        "exchanged",
    ];
    let mut stale_seen = 0;
    for (i, stage) in stages.iter().enumerate() {
        let new_seed = 10 + i as u64;
        let (mut child, lines) = start_paused(&run_args(&out, new_seed), &[], stage);
        stale_seen += lines.iter().filter(|l| l.contains("removed")).count();
        child.kill().unwrap();
        child.wait().unwrap();
        let now = snapshot(&out);
        assert_eq!(now["note.txt"], b"mine", "killed at {stage}");
        if now == current {
            assert!(*stage != "exchanged", "killed after the swap: new results");
        } else {
            assert_complete(&out, &now, new_seed);
            assert_eq!(*stage, "exchanged", "new results appeared before the swap");
            seed = new_seed;
            current = now;
        }
        assert!(
            !siblings(&out).is_empty(),
            "killed at {stage}: nothing left?"
        );
        assert_eq!(seed_of(&current), seed);
    }
    assert!(
        stale_seen >= stages.len() - 1,
        "each run notes the stale ones"
    );
    // A temporary an older gyrotol left inside the directory (its pid is gone).
    let legacy = ".samples.parquet.tmp-4999999";
    std::fs::write(out.join(legacy), "half").unwrap();
    let last = run(&run_args(&out, 99));
    assert_eq!(last.code, 0, "{}", last.stderr);
    assert!(
        last.stderr.contains("left by an interrupted gyrotol run"),
        "{}",
        last.stderr
    );
    assert!(last.stderr.contains(legacy), "{}", last.stderr);
    assert_complete(&out, &snapshot(&out), 99);
    assert_eq!(std::fs::read(out.join("note.txt")).unwrap(), b"mine");
    assert!(siblings(&out).is_empty(), "{:?}", siblings(&out));
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
}

#[test]
fn a_killed_point_out_leaves_its_file_intact_and_the_next_one_removes_the_temporary() {
    let dir = scratch("kill-point");
    let file = dir.join("p.parquet");
    let args = |phi: &str| -> Vec<String> {
        [
            "point",
            "--phi",
            phi,
            "--force",
            "--out",
            &file.display().to_string(),
        ]
        .map(String::from)
        .to_vec()
    };
    let first = run(&args("5deg"));
    assert_eq!(first.code, 0, "{}", first.stderr);
    let before = std::fs::read(&file).unwrap();
    let (mut child, _) = start_paused(&args("1deg"), &[], "writing:p.parquet");
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(std::fs::read(&file).unwrap(), before);
    assert_eq!(temporaries(&dir).len(), 1, "{:?}", temporaries(&dir));
    let next = run(&args("2deg"));
    assert_eq!(next.code, 0, "{}", next.stderr);
    assert!(
        next.stderr.contains("left by an interrupted gyrotol run"),
        "{}",
        next.stderr
    );
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    assert_ne!(std::fs::read(&file).unwrap(), before);
}

#[test]
fn a_run_killed_between_two_renames_leaves_nothing_then_the_previous_results() {
    let out = scratch("two-renames").join("out");
    let first = run(&run_args(&out, 1));
    assert_eq!(first.code, 0, "{}", first.stderr);
    let before = snapshot(&out);
    let (mut child, _) = start_paused(
        &run_args(&out, 2),
        &[("GYROTOL_TEST_TWO_RENAMES", "1")],
        "between-renames",
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.exists(), "between the renames there are no results");
    // Without --force the next run puts the previous results back, then refuses.
    let args: Vec<String> = run_args(&out, 3)
        .into_iter()
        .filter(|a| a != "--force")
        .collect();
    let next = run(&args);
    assert_eq!(next.code, 2, "{}", next.stderr);
    assert!(
        next.stderr.contains("put back the previous results"),
        "{}",
        next.stderr
    );
    assert!(
        next.stderr.contains("already holds results"),
        "{}",
        next.stderr
    );
    assert_eq!(snapshot(&out), before);
    assert!(siblings(&out).is_empty(), "{:?}", siblings(&out));
    let forced = run(&run_args(&out, 4));
    assert_eq!(forced.code, 0, "{}", forced.stderr);
    assert_complete(&out, &snapshot(&out), 4);
}

#[test]
fn a_second_run_into_a_directory_in_use_is_refused() {
    let dir = scratch("in-use");
    let out = dir.join("out");
    let resume = dir.join("resume");
    let resume_s = resume.display().to_string();
    let (mut first, _) = start_paused(
        &run_args(&out, 5),
        &[("GYROTOL_TEST_RESUME", &resume_s)],
        "evaluate",
    );
    let second = run(&run_args(&out, 6));
    assert_eq!(second.code, 2, "{}", second.stderr);
    let out_s = out.display().to_string();
    assert!(second.stderr.contains(&out_s), "{}", second.stderr);
    assert!(second.stderr.contains("in use"), "{}", second.stderr);
    assert!(
        second.stderr.contains(&format!("pid {}", first.id())),
        "{}",
        second.stderr
    );
    std::fs::write(&resume, "").unwrap();
    assert!(first.wait().unwrap().success());
    assert_complete(&out, &snapshot(&out), 5);
    assert!(siblings(&out).is_empty(), "{:?}", siblings(&out));

    // Started together with no hook: one publishes, the other is refused.
    let fresh = dir.join("fresh");
    let spawn = |seed: u64| {
        Command::new(env!("CARGO_BIN_EXE_gyrotol"))
            .args(run_args(&fresh, seed).iter().filter(|a| *a != "--force"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(7), spawn(8));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let codes = [a.status.code(), b.status.code()];
    assert!(
        codes == [Some(0), Some(2)] || codes == [Some(2), Some(0)],
        "{codes:?}: {} {}",
        String::from_utf8_lossy(&a.stderr),
        String::from_utf8_lossy(&b.stderr)
    );
    let files = snapshot(&fresh);
    let winner = if codes[0] == Some(0) { 7 } else { 8 };
    assert_complete(&fresh, &files, winner);
    assert_eq!(files.len(), RESULTS.len(), "{:?}", files.keys());
}

#[test]
fn sigint_and_sigterm_stop_with_a_message_and_leave_the_previous_results() {
    let out = scratch("signals").join("out");
    let first = run(&run_args(&out, 1));
    assert_eq!(first.code, 0, "{}", first.stderr);
    let before = snapshot(&out);
    let out_s = out.display().to_string();
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        for stage in [
            "evaluate",
            "writing:samples.parquet",
            "after:frequency_stats.parquet",
        ] {
            let (status, stderr) = signalled(&run_args(&out, 2), stage, signal);
            assert_eq!(status, code, "SIG{signal} at {stage}: {stderr}");
            assert!(
                stderr.contains(&format!(
                    "interrupted: no results written; previous results in {out_s} are unchanged"
                )),
                "SIG{signal} at {stage}: {stderr}"
            );
            assert_eq!(snapshot(&out), before, "SIG{signal} at {stage}");
            assert!(siblings(&out).is_empty(), "{:?}", siblings(&out));
        }
    }

    let dir = scratch("signals-point");
    let file = dir.join("p.parquet");
    let args: Vec<String> = [
        "point",
        "--phi",
        "5deg",
        "--out",
        &file.display().to_string(),
    ]
    .map(String::from)
    .to_vec();
    let (status, stderr) = signalled(&args, "writing:p.parquet", "TERM");
    assert_eq!(status, 143, "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(snapshot(&dir).is_empty(), "{:?}", snapshot(&dir).keys());
}

#[test]
fn output_paths_that_cannot_hold_results_exit_2() {
    let dir = scratch("bad-out");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let file_s = file.display().to_string();
    let refused = |args: &[&str], expect: &[&str]| {
        let out = gyrotol(args);
        assert_eq!(out.code, 2, "{args:?}: {}", out.stderr);
        for e in expect {
            assert!(
                out.stderr.contains(e),
                "{args:?}: lacks {e:?}: {}",
                out.stderr
            );
        }
        out.stderr
    };
    let stderr = refused(&["run", STUDY, "--out", &file_s], &["not a directory"]);
    assert_eq!(stderr.matches(&file_s).count(), 1, "{stderr}");
    let missing = dir.join("missing").join("x.parquet");
    let missing_s = missing.display().to_string();
    let stderr = refused(
        &["point", "--out", &missing_s],
        &["not an existing directory"],
    );
    assert_eq!(stderr.matches(&missing_s).count(), 1, "{stderr}");
    refused(
        &["point", "--out", &dir.display().to_string()],
        &["is a directory"],
    );
    refused(&["run", STUDY, "--out", "."], &["as a whole"]);

    // A directory gyrotol did not write inside the output directory is named.
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("mine")).unwrap();
    std::fs::write(out.join("mine").join("data"), "keep").unwrap();
    refused(
        &[
            "run",
            STUDY,
            "--samples",
            "64",
            "--out",
            &out.display().to_string(),
        ],
        &["mine", "did not write"],
    );
    assert_eq!(
        std::fs::read(out.join("mine").join("data")).unwrap(),
        b"keep"
    );

    // The current directory cannot be replaced under the user.
    let inner = dir.join("inner");
    std::fs::create_dir_all(&inner).unwrap();
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join(STUDY);
    let o = Command::new(env!("CARGO_BIN_EXE_gyrotol"))
        .arg("run")
        .arg(&study)
        .arg("--out")
        .arg(&inner)
        .current_dir(&inner)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("current directory"), "{stderr}");
    assert!(snapshot(&inner).is_empty());
}

/// `check` refuses an outputs.dir that `run` could not write, naming the key;
/// `run` names the output directory as what it cannot use.
#[test]
fn check_refuses_an_output_directory_run_could_not_use() {
    let dir = scratch("outputs-dir");
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/mg4_bench.toml"
    ))
    .unwrap();
    assert!(base.contains("\ndir = \"results/mg4_bench\""));
    let file = dir.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let file_s = file.to_str().unwrap().to_string();
    let under = format!("{file_s}/sub");
    for (value, reason) in [
        ("", "name a directory"),
        (".", "name a sub-directory"),
        (file_s.as_str(), "is a file, not a directory"),
        (under.as_str(), "not a directory"),
    ] {
        let body = base.replace(
            "\ndir = \"results/mg4_bench\"",
            &format!("\ndir = \"{value}\""),
        );
        let study = study_file(&dir, "s.toml", &body);
        refused(&["check", &study], &[&study, "`outputs.dir`", reason]);
    }
    let o = refused(
        &["run", STUDY, "--samples", "4096", "--out", &file_s],
        &[&file_s, "output directory", "--out"],
    );
    assert_eq!(std::fs::read(&file).unwrap(), b"x", "{}", o.stderr);
}

/// A run whose --out is several folders that do not exist yet makes them,
/// publishes and exits (it once waited forever on its own interrupt lock
/// when the made folders' guard dropped inside the publish).
#[test]
fn a_run_into_new_nested_folders_finishes() {
    let root = scratch("nested-new");
    for (kind, study) in [
        ("mc", small_mc("", PHI_SD_1DEG)),
        (
            "uncertainty",
            "[study]\nname = \"u\"\nkind = \"uncertainty\"\nsamples = 2000\n[grid]\nhz = [10]\n\
             [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n"
                .to_string(),
        ),
    ] {
        let path = study_file(&root, &format!("{kind}.toml"), &study);
        let out = root.join(kind).join("a").join("b");
        let o = gyrotol_within(
            &["run", &path, "--out", out.to_str().unwrap(), "--quiet"],
            std::time::Duration::from_secs(60),
        );
        assert_eq!(o.code, 0, "{kind}: {}", o.stderr);
        assert!(out.join("report.html").is_file(), "{kind}");
    }
}
