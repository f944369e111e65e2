//! Checkpoints: a run killed with SIGKILL at several moments and resumed gives
//! the tables an uninterrupted run gives, bit for bit; `--resume` without a
//! checkpoint, or with another run's, is refused.

use crate::common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn body(seed: u64) -> String {
    body_with(seed, "samples = 4194304")
}

fn body_with(seed: u64, samples: &str) -> String {
    format!(
        "[study]\nname = \"checkpoints\"\nkind = \"monte_carlo\"\n{samples}\nseed = {seed}\ndesign = \"sobol\"\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 60\n\
         [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\nd = {{ dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }}\n\
         dz = {{ tol = \"0.37 um\", dist = \"normal\" }}\n\
         [spec]\nmetric = \"complex\"\nmax_error = \"2 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n\
         [outputs]\nsamples = 100\n"
    )
}

fn start(study: &str, out: &std::path::Path, resume: bool) -> std::process::Child {
    let mut args = vec![
        "run",
        study,
        "--backend",
        "cpu",
        "--quiet",
        "--force",
        "--checkpoint",
        "0.1s",
        "--out",
        out.to_str().unwrap(),
    ];
    if resume {
        args.push("--resume");
    }
    Command::new(env!("CARGO_BIN_EXE_gyrotol"))
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_run_killed_and_resumed_gives_the_uninterrupted_tables() {
    killed_and_resumed("checkpoint-kill", &body(5));
}

/// `samples = "auto"` resumes in the round it was killed in.
#[test]
fn an_automatic_run_resumes_too() {
    killed_and_resumed(
        "checkpoint-kill-auto",
        &body_with(
            5,
            "samples = \"auto\"\nhalf_width = 1e-5\nmax_samples = 4194304",
        ),
    );
}

fn killed_and_resumed(name: &str, text: &str) {
    let dir = scratch(name);
    let study = study_file(&dir, "c.toml", text);
    let reference = dir.join("reference");
    let o = gyrotol(&[
        "run",
        &study,
        "--backend",
        "cpu",
        "--quiet",
        "--checkpoint",
        "off",
        "--out",
        reference.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let out = dir.join("out");
    let checkpoint = dir.join(".out.gyrotol-checkpoint");
    // Killed a moment after its first checkpoint, then at other moments of the
    // resumed runs, then left to finish.
    let mut resume = false;
    for delay_ms in [0u64, 150, 400] {
        let mut child = start(&study, &out, resume);
        let started = Instant::now();
        while !checkpoint.exists() && started.elapsed() < Duration::from_secs(60) {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        resume = checkpoint.exists();
    }
    let mut args = vec![
        "run",
        &study,
        "--backend",
        "cpu",
        "--quiet",
        "--force",
        "--out",
    ];
    let out_s = out.to_str().unwrap().to_string();
    args.push(&out_s);
    // The evaluation time a checkpoint holds: saved only once 0.1 s have passed.
    let saved_s = checkpoint.exists().then(|| {
        args.push("--resume");
        let (h, _) = gyrotol::analysis::shard::read_header(&checkpoint, "checkpoint").unwrap();
        assert!(
            h.elapsed_s >= 0.1,
            "the checkpoint's evaluation time {}",
            h.elapsed_s
        );
        h.elapsed_s
    });
    let o = gyrotol(&args);
    assert_eq!(o.code, 0, "{}", o.stderr);
    // The resumed run's time counts the sessions before it, and its rate is
    // every evaluation over that time.
    let summary = read_json(&out.join("summary.json"));
    let (elapsed, rate) = (
        summary["elapsed_s"].as_f64().unwrap(),
        summary["evals_per_s"].as_f64().unwrap(),
    );
    assert!(
        elapsed >= saved_s.unwrap_or(0.0),
        "{elapsed} s after {saved_s:?} s saved"
    );
    let evaluations =
        summary["samples"].as_f64().unwrap() * summary["frequencies"].as_f64().unwrap();
    assert!(
        (rate * elapsed / evaluations - 1.0).abs() < 1e-9,
        "{rate}/s over {elapsed} s"
    );
    for f in ["frequency_stats.parquet", "samples.parquet"] {
        assert!(
            std::fs::read(reference.join(f)).unwrap() == std::fs::read(out.join(f)).unwrap(),
            "{f} differs after the kills"
        );
    }
    assert!(
        !checkpoint.exists(),
        "the finished run removes its checkpoint"
    );
}

#[test]
fn resume_needs_this_runs_checkpoint() {
    let dir = scratch("checkpoint-refusals");
    let study = study_file(&dir, "c.toml", &body(5));
    let out = dir.join("out");
    let o = gyrotol(&["run", &study, "--resume", "--out", out.to_str().unwrap()]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("--resume") && o.stderr.contains("no checkpoint"),
        "{}",
        o.stderr
    );
    // A checkpoint of this study, then a resume with another seed.
    let mut child = start(&study, &out, false);
    let checkpoint = dir.join(".out.gyrotol-checkpoint");
    let started = Instant::now();
    while !checkpoint.exists() && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(checkpoint.exists());
    let o = gyrotol(&[
        "run",
        &study,
        "--resume",
        "--seed",
        "6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("another run") && o.stderr.contains("seed 5"),
        "{}",
        o.stderr
    );
    for bad in ["5", "0.01s", "x"] {
        let o = gyrotol(&[
            "run",
            &study,
            "--checkpoint",
            bad,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 2, "{bad}: {}", o.stderr);
        assert!(o.stderr.contains("--checkpoint"), "{}", o.stderr);
    }
}

/// An interval in minutes reads `5m` as minutes (never metres); other lengths
/// are refused.
#[test]
fn a_checkpoint_interval_in_minutes_is_accepted() {
    let dir = scratch("checkpoint-minutes");
    let study = study_file(&dir, "c.toml", &body_with(5, "samples = 4096"));
    let out = dir.join("out");
    let out_s = out.to_str().unwrap();
    for interval in ["5m", "1.5 m", "2min"] {
        let o = gyrotol(&[
            "run",
            &study,
            "--quiet",
            "--force",
            "--checkpoint",
            interval,
            "--out",
            out_s,
        ]);
        assert_eq!(o.code, 0, "{interval}: {}", o.stderr);
    }
    refused(
        &["run", &study, "--checkpoint", "5mm", "--out", out_s],
        &["--checkpoint", "5mm", "an interval"],
    );
}
