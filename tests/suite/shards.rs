//! `run --shard K/N` and `merge`: the merged tables are the bits one run
//! writes; parts that do not belong together, or are damaged, are refused
//! naming the part, and nothing in `--out` is touched.

use crate::common::*;

const STUDY: &str = "[study]\nname = \"shards\"\nkind = \"monte_carlo\"\nsamples = 200000\nseed = 3\ndesign = \"sobol\"\n\
    [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 50\n\
    [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\nd = { dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }\n\
    dz = { tol = \"0.37 um\", dist = \"normal\" }\n\
    [[spec]]\nmetric = \"complex\"\nmax_error = \"2 %\"\nband = [\"10 Hz\", \"100 Hz\"]\nprobability = 0.99\n\
    [[spec]]\nmetric = \"drift\"\nmax_error = \"1 deg/h\"\nband = [\"10 Hz\", \"100 Hz\"]\n\
    [outputs]\nsamples = 3000\n";

fn shard(study: &str, k: u64, n: u64, out: &std::path::Path) -> Output {
    gyrotol(&[
        "run",
        study,
        "--backend",
        "cpu",
        "--quiet",
        "--shard",
        &format!("{k}/{n}"),
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn merged_shards_give_the_tables_of_one_run() {
    let dir = scratch("shards-merge");
    let study = study_file(&dir, "s.toml", STUDY);
    let single = dir.join("single");
    run_on_cpu(&study, &single);
    let parts = dir.join("parts");
    for k in [2, 0, 1] {
        let o = shard(&study, k, 3, &parts);
        assert_eq!(o.code, 0, "{}", o.stderr);
    }
    let merged = dir.join("merged");
    let o = gyrotol(&[
        "merge",
        parts.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("headline"), "{}", o.stdout);
    for f in ["frequency_stats.parquet", "samples.parquet"] {
        assert!(
            std::fs::read(single.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let (mut a, mut b) = (
        read_json(&single.join("summary.json")),
        read_json(&merged.join("summary.json")),
    );
    for v in [&mut a, &mut b] {
        let m = v.as_object_mut().unwrap();
        m.remove("elapsed_s");
        m.remove("evals_per_s");
        m["provenance"]
            .as_object_mut()
            .unwrap()
            .remove("command_line");
    }
    assert_eq!(a, b);
}

#[test]
fn bad_shards_and_parts_are_refused_naming_them() {
    let dir = scratch("shards-bad");
    let study = study_file(&dir, "s.toml", STUDY);
    for (spec, needle) in [
        ("3/3", "below N = 3"),
        ("0/0", "at least 1"),
        ("x", "K/N"),
        ("0/1000", "at most"),
    ] {
        let o = gyrotol(&[
            "run",
            &study,
            "--shard",
            spec,
            "--out",
            dir.join("p").to_str().unwrap(),
        ]);
        assert_eq!(o.code, 2, "{spec}: {}", o.stderr);
        assert!(
            o.stderr.contains("--shard") && o.stderr.contains(needle),
            "{spec}: {}",
            o.stderr
        );
    }
    let parts = dir.join("parts");
    for k in 0..3 {
        assert_eq!(shard(&study, k, 3, &parts).code, 0);
    }
    // An output directory with results in it, which no refused merge may touch.
    let out = dir.join("out");
    run_on_cpu(&study, &out);
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let merge = |dirs: &[&std::path::Path]| {
        let mut args = vec!["merge".to_string()];
        args.extend(dirs.iter().map(|d| d.to_str().unwrap().to_string()));
        args.extend([
            "--out".into(),
            out.to_str().unwrap().into(),
            "--force".into(),
        ]);
        gyrotol(&args.iter().map(|s| s.as_str()).collect::<Vec<_>>())
    };
    let refused = |o: Output, needles: &[&str]| {
        assert_eq!(o.code, 2, "{}", o.stderr);
        for n in needles {
            assert!(o.stderr.contains(n), "lacks {n}: {}", o.stderr);
        }
        assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    };
    // A missing shard.
    let two = dir.join("two");
    std::fs::create_dir_all(&two).unwrap();
    for k in [0, 2] {
        let f = format!("part-{k}-of-3.gyropart");
        std::fs::copy(parts.join(&f), two.join(&f)).unwrap();
    }
    refused(merge(&[&two]), &["1/3", "missing"]);
    // A shard given twice.
    refused(merge(&[&parts, &two]), &["part-0-of-3.gyropart", "twice"]);
    // A part of another run (another seed); a shard keeps no checkpoint, and
    // says so when one is asked for.
    let other = dir.join("other");
    let o = gyrotol(&[
        "run",
        &study,
        "--backend",
        "cpu",
        "--quiet",
        "--seed",
        "4",
        "--shard",
        "1/3",
        "--checkpoint",
        "5s",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stderr.contains("--checkpoint is ignored with --shard"),
        "{}",
        o.stderr
    );
    let mixed = dir.join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    for (from, k) in [(&parts, 0), (&other, 1), (&parts, 2)] {
        let f = format!("part-{k}-of-3.gyropart");
        std::fs::copy(from.join(&f), mixed.join(&f)).unwrap();
    }
    refused(merge(&[&mixed]), &["part-1-of-3.gyropart", "seed"]);
    // A part renamed to another shard's name.
    let renamed = dir.join("renamed");
    std::fs::create_dir_all(&renamed).unwrap();
    for (k, as_k) in [(0, 0), (1, 2), (2, 1)] {
        std::fs::copy(
            parts.join(format!("part-{k}-of-3.gyropart")),
            renamed.join(format!("part-{as_k}-of-3.gyropart")),
        )
        .unwrap();
    }
    refused(
        merge(&[&renamed]),
        &["part-1-of-3.gyropart", "2/3", "renamed"],
    );
    // GPU parts of two adapters: their f32 arithmetic may round differently.
    let adapters = dir.join("adapters");
    std::fs::create_dir_all(&adapters).unwrap();
    for (k, gpu) in [(0, "adapter A"), (1, "adapter B"), (2, "adapter A")] {
        let f = format!("part-{k}-of-3.gyropart");
        let (mut h, acc) = gyrotol::analysis::shard::read(&parts.join(&f), "part").unwrap();
        h.backend.kind = "gpu".into();
        h.backend.name = gpu.into();
        gyrotol::analysis::shard::write_to(&adapters.join(&f), &h, &acc).unwrap();
    }
    refused(
        merge(&[&adapters]),
        &[
            "part-1-of-3.gyropart",
            "adapter B",
            "adapter A",
            "--mixed-backends",
        ],
    );
    // A corrupted and a truncated part.
    let bytes = std::fs::read(parts.join("part-1-of-3.gyropart")).unwrap();
    let damaged = dir.join("damaged");
    std::fs::create_dir_all(&damaged).unwrap();
    for k in [0, 2] {
        let f = format!("part-{k}-of-3.gyropart");
        std::fs::copy(parts.join(&f), damaged.join(&f)).unwrap();
    }
    let mut flipped = bytes.clone();
    let last = flipped.len() - 20;
    flipped[last] ^= 0x40;
    std::fs::write(damaged.join("part-1-of-3.gyropart"), &flipped).unwrap();
    refused(merge(&[&damaged]), &["part-1-of-3.gyropart", "corrupted"]);
    std::fs::write(
        damaged.join("part-1-of-3.gyropart"),
        &bytes[..bytes.len() / 2],
    )
    .unwrap();
    refused(merge(&[&damaged]), &["part-1-of-3.gyropart", "truncated"]);
    std::fs::write(damaged.join("part-1-of-3.gyropart"), b"not a part").unwrap();
    refused(
        merge(&[&damaged]),
        &["part-1-of-3.gyropart", "not a gyrotol part file"],
    );
    // An empty directory.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    refused(merge(&[&empty]), &["no part"]);
    // One byte of the header changed (the spec in the study text it carries):
    // the checksum covers the header too.
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let at = text
        .find("max_error = \\\"2 %")
        .expect("the study text in the header")
        + 14;
    let mut edited = bytes.clone();
    edited[at] = b'9';
    std::fs::write(damaged.join("part-1-of-3.gyropart"), &edited).unwrap();
    refused(merge(&[&damaged]), &["part-1-of-3.gyropart", "corrupted"]);
    // The same directory given twice is one set of parts.
    let twice = dir.join("twice");
    let o = gyrotol(&[
        "merge",
        parts.to_str().unwrap(),
        parts.to_str().unwrap(),
        "--out",
        twice.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    // A part copied over a checkpoint is not resumed from.
    let resumed = dir.join("resumed");
    std::fs::copy(
        parts.join("part-1-of-3.gyropart"),
        dir.join(".resumed.gyrotol-checkpoint"),
    )
    .unwrap();
    let o = gyrotol(&[
        "run",
        &study,
        "--backend",
        "cpu",
        "--quiet",
        "--resume",
        "--out",
        resumed.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("not a checkpoint of a whole run"),
        "{}",
        o.stderr
    );
    // --resume needs checkpoints on.
    let o = gyrotol(&[
        "run",
        &study,
        "--resume",
        "--checkpoint",
        "off",
        "--out",
        resumed.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("--checkpoint") && o.stderr.contains("--resume"),
        "{}",
        o.stderr
    );
    // --out of a shard that is a file: refused before anything is computed.
    let file = dir.join("a-file");
    std::fs::write(&file, "hi").unwrap();
    let o = shard(&study, 0, 3, &file);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("is a file"), "{}", o.stderr);
}

/// Shards run with the command line's sampling overrides merge to the tables
/// of one run with the same overrides.
#[test]
fn shards_with_overrides_merge_too() {
    let dir = scratch("shards-overrides");
    let study = study_file(&dir, "s.toml", STUDY);
    let flags = ["--seed", "9", "--samples", "140000", "--design", "mc"];
    let parts = dir.join("parts");
    for k in 0..2 {
        let mut args = vec!["run", &study, "--backend", "cpu", "--quiet"];
        args.extend(flags);
        let shard = format!("{k}/2");
        args.extend(["--shard", &shard, "--out", parts.to_str().unwrap()]);
        let o = gyrotol(&args);
        assert_eq!(o.code, 0, "{}", o.stderr);
    }
    let merged = dir.join("merged");
    let o = gyrotol(&[
        "merge",
        parts.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let single = dir.join("single");
    let mut args = vec![
        "run",
        &study,
        "--backend",
        "cpu",
        "--quiet",
        "--checkpoint",
        "off",
    ];
    args.extend(flags);
    args.extend(["--out", single.to_str().unwrap()]);
    let o = gyrotol(&args);
    assert_eq!(o.code, 0, "{}", o.stderr);
    for f in ["frequency_stats.parquet", "samples.parquet"] {
        assert!(
            std::fs::read(single.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
            "{f}"
        );
    }
}

/// Parts of two studies whose grids differ by less than the resolved study's
/// grid form shows (1e-9) are refused: the study hash holds the grid's bits
/// (merged, half the samples had been judged over another band).
#[test]
fn parts_of_grids_that_differ_in_their_last_digits_are_refused() {
    let dir = scratch("shards-grid-bits");
    let text = |third: &str| {
        format!(
            "[study]\nname = \"g\"\nkind = \"monte_carlo\"\nsamples = 131072\n\
             [grid]\nhz = [10, 20, {third}, 40]\n\
             [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
             [spec]\nmax_error = \"5 %\"\nband = [\"10 Hz\", \"30 Hz\"]\nprobability = 0.99\n"
        )
    };
    let a = study_file(&dir, "a.toml", &text("30"));
    let b = study_file(&dir, "b.toml", &text("30.00000002"));
    let parts = dir.join("parts");
    assert_eq!(shard(&a, 0, 2, &parts).code, 0);
    assert_eq!(shard(&b, 1, 2, &parts).code, 0);
    let out = dir.join("merged");
    let o = gyrotol(&[
        "merge",
        parts.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("part-1-of-2.gyropart") && o.stderr.contains("study"),
        "{}",
        o.stderr
    );
    assert!(!out.join("summary.json").exists());
}
