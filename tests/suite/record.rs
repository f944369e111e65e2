//! Bench records and `gyrotol simulate` (docs/record.md): a noiseless record
//! is the first-principles model's outputs, the noise is σ per part as
//! MODEL.md §11 gives it, and a bad record is refused by file, row and column.

use crate::common::*;
use crate::independent_model::independent_outputs;
use gyrotol::model::C64;
use gyrotol::record::BenchRecord;
use gyrotol::study::Study;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// A study whose installation is fixed (every factor a constant), with `rest`.
fn fixed_study(rest: &str) -> String {
    format!(
        "[study]\nname = \"rec\"\nkind = \"point\"\n\
         [grid]\nhz = [2, 7.5, 40, 90]\n\
         [defects]\nphi = \"30 arcmin\"\nd = \"3 mm\"\npsi = \"40 deg\"\nalpha1 = \"10 arcmin\"\n\
         alpha2 = \"-5 arcmin\"\nkappa = \"0.2 %\"\ntau = \"0.5 ms\"\ndz = \"0.3 um\"\n\
         {rest}"
    )
}

/// `gyrotol reduce RECORD --study STUDY --out OUT`.
fn reduce_cli(record: &str, study: &str, out: &str) -> Output {
    gyrotol(&["reduce", record, "--study", study, "--out", out])
}

fn simulate(dir: &std::path::Path, study: &str, out: &str, extra: &[&str]) -> BenchRecord {
    let path = study_file(dir, "s.toml", study);
    let out = dir.join(out);
    let mut args = vec!["simulate", path.as_str(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = gyrotol(&args);
    assert_eq!(o.code, 0, "{}", o.stderr);
    BenchRecord::read(&out).expect("the record reads back")
}

#[test]
fn a_noiseless_record_is_the_first_principles_outputs() {
    let dir = scratch("record_noiseless");
    let text = fixed_study("");
    let study = Study::parse(&text, "s.toml", "s").unwrap();
    let factors = study.defects.nominal(&study.gyro);
    for out in ["r.csv", "r.parquet"] {
        let record = simulate(&dir, &text, out, &[]);
        assert_eq!(record.frequencies(), vec![2.0, 7.5, 40.0, 90.0]);
        for row in &record.rows {
            let (e, _, x) = independent_outputs(&study.gyro, &study.bench, &factors, row.freq_hz);
            let w = gyrotol::model::transfer::ClosedLoop::at(&study.gyro, row.freq_hz).w_yx;
            let y = w + e;
            assert!(
                (row.y_ratio() - y).norm() < 1e-12 * y.norm(),
                "{out} ŷ at {}",
                row.freq_hz
            );
            assert!(
                (row.x_ratio() - x).norm() < 1e-12 * x.norm(),
                "{out} x̂ at {}",
                row.freq_hz
            );
            // The reference reads Ω0 (1 + κ).
            assert_rel("reference", row.ref_amplitude_deg_s, 50.0 * 1.002, 1e-14);
            assert!(row.u_y_amplitude_deg_s.is_none() && row.dwell_s.is_none());
        }
        assert_eq!(record.header["format"], gyrotol::record::FORMAT);
        assert_eq!(record.header["amplitude"], "50 deg/s");
        let truth = read_json(&dir.join(format!("{out}.truth.json")));
        let phi = truth["factors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["key"] == "phi")
            .expect("φ in the truth");
        assert_rel(
            "φ",
            phi["value"].as_f64().unwrap(),
            30.0 / 60.0 * DEG,
            1e-14,
        );
        let w0 = &truth["frequencies"][2]["w_y0"];
        let w = gyrotol::model::transfer::ClosedLoop::at(&study.gyro, 40.0).w_yx;
        assert_rel("W_y0 re", w0[0].as_f64().unwrap(), w.re, 1e-14);
    }
}

#[test]
fn a_simulated_record_carries_the_noise_of_each_dwell_and_its_draws() {
    // Noise on, one factor drawn: the truth names the drawn value, each row
    // states its dwell and u, and the noise (ŷ − ŷ_noiseless)/σ over 200
    // frequencies is standard normal in each part.
    let dir = scratch("record_noisy");
    let text = "[study]\nname = \"rec\"\nkind = \"monte_carlo\"\nseed = 3\n\
         [grid]\nstart = \"5 Hz\"\nstop = \"100 Hz\"\npoints = 200\n\
         [bench]\ndwell = \"2 s\"\n[noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n\
         [defects]\nphi = { tol = \"30 arcmin\", dist = \"normal\" }\n";
    let record = simulate(&dir, text, "r.csv", &["--seed", "11"]);
    let truth = read_json(&dir.join("r.csv.truth.json"));
    assert_eq!(truth["seed"], 11);
    assert_eq!(truth["factors"][0]["drawn"], true);
    let mut z = Vec::new();
    for (row, t) in record
        .rows
        .iter()
        .zip(truth["frequencies"].as_array().unwrap())
    {
        // √G/(Ω0 √T) over the dwell in whole periods (MODEL.md §11).
        let dwell = t["dwell_s"].as_f64().unwrap();
        assert_rel("dwell", row.dwell_s.unwrap(), dwell, 1e-15);
        let sigma = 0.01 / (50.0 * dwell.sqrt());
        assert_rel("σ", t["noise_sigma_y"].as_f64().unwrap(), sigma, 1e-12);
        let y0 = C64::new(
            t["y_noiseless"][0].as_f64().unwrap(),
            t["y_noiseless"][1].as_f64().unwrap(),
        );
        let n = row.y_ratio() - y0;
        z.push(n.re / sigma);
        z.push(n.im / sigma);
        assert!(row.dwell_s.unwrap() >= 2.0 && row.u_y_amplitude_deg_s.is_some());
    }
    let k = z.len() as f64;
    let mean = z.iter().sum::<f64>() / k;
    let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    assert!(mean.abs() < 4.0 / k.sqrt(), "mean {mean}");
    assert!((var - 1.0).abs() < 4.0 * (2.0 / k).sqrt(), "variance {var}");
    // Another seed draws another installation and other noise.
    let other = simulate(&dir, text, "o.csv", &["--seed", "12"]);
    assert_ne!(other.rows[0].y_phase_deg, record.rows[0].y_phase_deg);
}

#[test]
fn a_calibration_frequency_off_the_grid_is_recorded_too() {
    let dir = scratch("record_calibration");
    let text = fixed_study("[reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n");
    let record = simulate(&dir, &text, "r.csv", &[]);
    assert_eq!(record.frequencies(), vec![1.0, 2.0, 7.5, 40.0, 90.0]);
}

#[test]
fn bad_records_are_refused_by_file_row_and_column() {
    let dir = scratch("record_bad");
    let header =
        "freq_hz,ref_amplitude_deg_s,y_amplitude_deg_s,y_phase_deg,x_amplitude_deg_s,x_phase_deg";
    let good = "10,50,1.2,-80,49.5,-3";
    let cases: [(&str, String, &[&str]); 16] = [
        ("dup", format!("{header}\n{good}\n20,50,1,1,49,1\n{good}\n"), &["dup.csv:4", "freq_hz", "twice", "line 2"]),
        ("nan", format!("{header}\n10,50,NaN,1,49,1\n"), &["nan.csv:2", "y_amplitude_deg_s", "finite"]),
        ("text", format!("{header}\n10,50,abc,1,49,1\n"), &["text.csv:2", "y_amplitude_deg_s", "abc", "number"]),
        ("unit", format!("freq_hz,ref_amplitude_deg_s,y_amplitude_rad_s,y_phase_deg,x_amplitude_deg_s,x_phase_deg\n{good}\n"), &["y_amplitude_rad_s", "deg/s", "y_amplitude_deg_s"]),
        ("missing", "freq_hz,ref_amplitude_deg_s,y_amplitude_deg_s,y_phase_deg\n10,50,1,1\n".into(), &["x_amplitude_deg_s", "(missing)"]),
        ("short", format!("{header}\n10,50,1\n"), &["short.csv:2", "3 cells", "6 columns"]),
        ("zero", format!("{header}\n0,50,1,1,49,1\n"), &["zero.csv:2", "freq_hz", "positive"]),
        ("format", format!("# format = something else\n{header}\n{good}\n"), &["header.format", "gyrotol bench record 1"]),
        ("tiny", format!("{header}\n10,1e-320,1.2,-80,49.5,-3\n"), &["tiny.csv:2", "ref_amplitude_deg_s", "overflows"]),
        ("gaps", format!("{header}\n{good}\n\n# a note\n20,50,x,1,49,1\n"), &["gaps.csv:5", "y_amplitude_deg_s"]),
        ("turns", format!("{header}\n10,50,1.2,1e300,49.5,-3\n"), &["turns.csv:2", "y_phase_deg", "1e300", "not a phase"]),
        ("ratio", format!("{header}\n10,50,1e6,1,49,1\n"), &["ratio.csv:2", "y_amplitude_deg_s", "times the reference"]),
        ("far", format!("{header}\n1e9,50,1.2,-80,49.5,-3\n"), &["far.csv:2", "freq_hz", "Hz"]),
        ("small", format!("{header}\n10,50,1e-300,1,49,1\n"), &["small.csv:2", "y_amplitude_deg_s", "below 1e-12"]),
        ("colon", format!("# sensor: MG-4 no. 17\n{header}\n{good}\n"), &["colon.csv:1", "header.sensor", "# sensor = …"]),
        ("after", format!("{header}\n# axis = vertical\n{good}\n"), &["after.csv:2", "header.axis", "after the column names"]),
    ];
    for (name, text, needles) in &cases {
        let path = dir.join(format!("{name}.csv"));
        std::fs::write(&path, text).unwrap();
        let e = BenchRecord::read(&path).expect_err(name).to_string();
        for n in *needles {
            assert!(e.contains(n), "{name}: {n:?} in {e}");
        }
    }
    // A good one reads, its header lines too.
    let path = dir.join("good.csv");
    std::fs::write(
        &path,
        format!("# sensor = MG-4 no. 17\n# axis = vertical\n# free words: a comment\n{header}\n# a note\n{good}\n"),
    )
    .unwrap();
    let r = BenchRecord::read(&path).unwrap();
    assert_eq!(r.header["sensor"], "MG-4 no. 17");
    assert_rel("|ŷ|", r.rows[0].y_ratio().norm(), 1.2 / 50.0, 1e-15);
}

#[test]
fn simulate_refuses_an_existing_record_and_keeps_it() {
    let dir = scratch("record_exists");
    let text = fixed_study("");
    simulate(&dir, &text, "r.csv", &[]);
    let before = std::fs::read(dir.join("r.csv")).unwrap();
    let path = study_file(&dir, "s.toml", &text);
    let out = dir.join("r.csv");
    let o = gyrotol(&[
        "simulate",
        path.as_str(),
        "--out",
        out.to_str().unwrap(),
        "--seed",
        "9",
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("r.csv"), "{}", o.stderr);
    assert_eq!(std::fs::read(dir.join("r.csv")).unwrap(), before);
    let o = gyrotol(&[
        "simulate",
        path.as_str(),
        "--out",
        dir.join("r.txt").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains(".csv"), "{}", o.stderr);
}

#[test]
fn the_example_record_is_what_its_study_simulates() {
    // studies/mg4_record.csv, as its study's comment says it was made.
    let dir = scratch("record_example");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let study = root.join("studies/mg4_record.toml");
    let out = dir.join("r.csv");
    let o = gyrotol(&[
        "simulate",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--seed",
        "17",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let fresh = BenchRecord::read(&out).unwrap();
    let shipped = BenchRecord::read(&root.join("studies/mg4_record.csv")).unwrap();
    assert_eq!(fresh.header, shipped.header);
    assert_eq!(fresh.frequencies(), shipped.frequencies());
    for (a, b) in fresh.rows.iter().zip(&shipped.rows) {
        for (x, y) in a.values().iter().zip(b.values()) {
            let (x, y) = (x.unwrap(), y.unwrap());
            assert!(
                (x - y).abs() <= 1e-12 * y.abs().max(1e-300),
                "{x} against {y}"
            );
        }
    }
}

#[test]
fn a_time_series_reduces_to_the_table_of_the_same_record() {
    // The sine correlation over whole periods of uniformly sampled sinusoids
    // is exact (the 2ν terms sum to zero), so the series gives the table's
    // ratios back to rounding, noise and all.
    let dir = scratch("record_series");
    let text = fixed_study(
        // 2.05 s rounds up to whole periods that 1 kHz does not sample in a
        // whole number of samples: the sine fit is exact all the same.
        "[bench]\ndwell = \"2.05 s\"\nsample_rate = \"1 kHz\"\n[noise]\ndensity = \"0.02 deg/s/sqrt(Hz)\"\n",
    );
    let series = dir.join("ts.csv");
    let table = simulate(
        &dir,
        &text,
        "r.csv",
        &["--time-series", series.to_str().unwrap()],
    );
    let reduced = BenchRecord::read(&series).expect("the series reads");
    assert_eq!(reduced.frequencies(), table.frequencies());
    assert_eq!(reduced.header, table.header);
    for (a, b) in reduced.rows.iter().zip(&table.rows) {
        assert!(
            (a.y_ratio() - b.y_ratio()).norm() < 1e-12 * b.y_ratio().norm(),
            "ŷ at {}",
            b.freq_hz
        );
        assert!(
            (a.x_ratio() - b.x_ratio()).norm() < 1e-12,
            "x̂ at {}",
            b.freq_hz
        );
        assert_rel(
            "reference",
            a.ref_amplitude_deg_s,
            b.ref_amplitude_deg_s,
            1e-12,
        );
        // The series lasts its whole samples: within a sample of the dwell.
        assert!(
            (a.dwell_s.unwrap() - b.dwell_s.unwrap()).abs() <= 1e-3,
            "dwell at {}",
            b.freq_hz
        );
    }
    // The series may not take the record's own name.
    let path = study_file(&dir, "same.toml", &text);
    let o = gyrotol(&[
        "simulate",
        path.as_str(),
        "--out",
        dir.join("x.csv").to_str().unwrap(),
        "--time-series",
        dir.join("x.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("--time-series"), "{}", o.stderr);
    // The series needs the bench's sample rate.
    let path = study_file(
        &dir,
        "nofs.toml",
        &fixed_study("[bench]\ndwell = \"2 s\"\n"),
    );
    let o = gyrotol(&[
        "simulate",
        path.as_str(),
        "--out",
        dir.join("n.csv").to_str().unwrap(),
        "--time-series",
        dir.join("n-ts.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("bench.sample_rate"), "{}", o.stderr);
    assert!(!dir.join("n.csv").exists());
}

#[test]
fn bad_time_series_are_refused_by_line_and_column() {
    let dir = scratch("record_series_bad");
    let head = "t_s,freq_hz,reference_deg_s,x_deg_s,y_deg_s";
    let samples = |fs: f64, f: f64, n: usize, skip: Option<usize>| -> String {
        (0..n)
            .filter(|k| Some(*k) != skip)
            .map(|k| {
                let t = k as f64 / fs;
                let c = (std::f64::consts::TAU * f * t).cos();
                format!("{t},{f},{},{},{}\n", 50.0 * c, 49.0 * c, 1.0 * c)
            })
            .collect()
    };
    let cases: [(&str, String, &[&str]); 5] = [
        (
            "uneven",
            format!("{head}\n{}", samples(100.0, 5.0, 40, Some(7))),
            &["uneven.csv:9", "t_s", "evenly spaced"],
        ),
        (
            "alias",
            format!("{head}\n{}", samples(9.0, 5.0, 40, None)),
            &["alias.csv:2", "twice the frequency"],
        ),
        (
            "every",
            format!("{head}\n0,5,1,1,1\n0.01,6,1,1,1\n"),
            &["every.csv:2", "freq_hz", "at least four"],
        ),
        (
            "short",
            format!("{head}\n{}", samples(100.0, 5.0, 10, None)),
            &["short.csv:2", "less than one period"],
        ),
        (
            "extra",
            format!("{head},z_deg_s\n0,5,1,1,1,1\n"),
            &["z_deg_s", "time-series"],
        ),
    ];
    for (name, text, needles) in &cases {
        let path = dir.join(format!("{name}.csv"));
        std::fs::write(&path, text).unwrap();
        let e = BenchRecord::read(&path).expect_err(name).to_string();
        for n in *needles {
            assert!(e.contains(n), "{name}: {n:?} in {e}");
        }
    }
}

fn reduce_in_process(
    record: &std::path::Path,
    study: &Study,
) -> gyrotol::analysis::reduce::Reduced {
    let r = BenchRecord::read(record).unwrap();
    gyrotol::analysis::reduce::reduce(&r, study, "r.csv").expect("a reduction")
}

#[test]
fn a_record_without_noise_or_installation_reduces_to_w_y0() {
    // Both reductions: the record is the gyro's own responses, and the
    // axis-corrected reduction's residual at its calibration is corrected
    // (docs/model.md §9), so W_y0 comes back to rounding.
    let dir = scratch("reduce_exact");
    for reduction in [
        "",
        "[reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n",
    ] {
        let text = format!(
            "[study]\nname = \"ideal\"\nkind = \"point\"\n[grid]\nhz = [2, 10, 40, 95]\n{reduction}"
        );
        simulate(&dir, &text, "r.csv", &["--force"]);
        let study = Study::parse(&text, "s.toml", "s").unwrap();
        let reduced = reduce_in_process(&dir.join("r.csv"), &study);
        assert_eq!(
            reduced.frequencies.len(),
            4,
            "the calibration-only 1 Hz is not a result"
        );
        for f in &reduced.frequencies {
            let w = gyrotol::model::transfer::ClosedLoop::at(&study.gyro, f.freq_hz).w_yx;
            assert!(
                (f.value - w).norm() < 1e-12 * w.norm(),
                "{reduction}: {} Hz: {} against {w}",
                f.freq_hz,
                f.value
            );
            assert_eq!(f.u_re, 0.0);
        }
    }
}

#[test]
fn the_stated_region_covers_the_true_w_y0_at_its_probability() {
    // Installation and noise drawn per seed; each reduction states W with the
    // covariance of e and the Monte Carlo region's factor k at p = 0.95, so
    // (W_true − W)ᵀ C⁻¹ (W_true − W) ≤ k² about 95 % of the time.
    let dir = scratch("reduce_coverage");
    let text = "[study]\nname = \"cov\"\nkind = \"uncertainty\"\nsamples = 20000\nseed = 1\n\
         [grid]\nhz = [5, 40]\n[bench]\ndwell = \"2 s\"\n[noise]\ndensity = \"0.05 deg/s/sqrt(Hz)\"\n\
         [defects]\nphi = { tol = \"20 arcmin\", dist = \"normal\" }\nalpha1 = { tol = \"1 deg\", dist = \"uniform\" }\n";
    let study = Study::parse(text, "s.toml", "s").unwrap();
    let path = study_file(&dir, "s.toml", text);
    let mut covered = 0;
    let mut total = 0;
    let first = reduce_in_process(
        &{
            let out = dir.join("r0.csv");
            let o = gyrotol(&[
                "simulate",
                path.as_str(),
                "--out",
                out.to_str().unwrap(),
                "--seed",
                "1000",
            ]);
            assert_eq!(o.code, 0, "{}", o.stderr);
            out
        },
        &study,
    );
    for seed in 1000..1150u64 {
        let s = gyrotol::analysis::simulate::simulate(&study, seed, false).unwrap();
        let reduced = gyrotol::analysis::reduce::reduce(&s.record, &study, "r").unwrap();
        for (f, t) in reduced.frequencies.iter().zip(&s.truth.frequencies) {
            let d = C64::new(t.w_y0[0], t.w_y0[1]) - f.value;
            let (a, b, r) = (f.u_re, f.u_im, f.r_re_im);
            let det = a * a * b * b * (1.0 - r * r);
            let m2 =
                (b * b * d.re * d.re - 2.0 * r * a * b * d.re * d.im + a * a * d.im * d.im) / det;
            covered += (m2 <= f.region_k * f.region_k) as u32;
            total += 1;
        }
    }
    assert_eq!(first.frequencies.len(), 2);
    let rate = covered as f64 / total as f64;
    // 300 checks, correlated in pairs: ±5 points holds the binomial's 4σ.
    assert!((rate - 0.95).abs() < 0.05, "coverage {rate} over {total}");
}

#[test]
fn reduce_writes_the_measured_value_and_refuses_a_record_of_another_bench() {
    let dir = scratch("reduce_cli");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let record = root.join("studies/mg4_record.csv");
    let study = root.join("studies/mg4_record.toml");
    let out = dir.join("out");
    let o = reduce_cli(
        record.to_str().unwrap(),
        study.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("φ̂ ="), "{}", o.stdout);
    let df = read_parquet(&out.join("measured.parquet"));
    assert_eq!(f64_column(&df, "freq_hz").len(), 30);
    let (w_re, lo, hi, m) = (
        f64_column(&df, "w_re"),
        f64_column(&df, "magnitude_lo"),
        f64_column(&df, "magnitude_hi"),
        f64_column(&df, "magnitude"),
    );
    assert!(w_re.iter().all(|v| v.is_finite()));
    assert!(
        (0..m.len()).all(|i| lo[i] < m[i] && m[i] < hi[i]),
        "{lo:?} {m:?} {hi:?}"
    );
    for f in ["report.html", "uncertainty.parquet", "budget.parquet"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // Another bench amplitude: the record's reference is named.
    let other = study_file(
        &dir,
        "other.toml",
        &std::fs::read_to_string(&study)
            .unwrap()
            .replace("amplitude = \"50 deg/s\"", "amplitude = \"30 deg/s\""),
    );
    let o = reduce_cli(
        record.to_str().unwrap(),
        other.as_str(),
        dir.join("o").to_str().unwrap(),
    );
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("header.amplitude") && o.stderr.contains("30 deg/s"),
        "{}",
        o.stderr
    );
    assert!(!dir.join("o").join("measured.parquet").exists());
    // Without the header's amplitude, the rows' reference readings say it.
    let text = std::fs::read_to_string(&record).unwrap();
    let bare: String = text
        .lines()
        .filter(|l| !l.starts_with("# amplitude"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("bare.csv"), bare).unwrap();
    let o = reduce_cli(
        dir.join("bare.csv").to_str().unwrap(),
        other.as_str(),
        dir.join("o").to_str().unwrap(),
    );
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("ref_amplitude_deg_s") && o.stderr.contains("30 deg/s"),
        "{}",
        o.stderr
    );
    // A calibration frequency the record lacks.
    let text = std::fs::read_to_string(&record).unwrap();
    let without: String = text
        .lines()
        .filter(|l| !l.starts_with("1,"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("no1.csv"), without).unwrap();
    let o = reduce_cli(
        dir.join("no1.csv").to_str().unwrap(),
        study.to_str().unwrap(),
        dir.join("n").to_str().unwrap(),
    );
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("no1.csv") && o.stderr.contains("1 Hz"),
        "{}",
        o.stderr
    );
}

/// The record's measurement against the study's model of it: a dwell that
/// is not the study's, or stated u's under a study without noise, are
/// refused (the certificate would state another test's uncertainty); a u far
/// from the study's noise, a y amplitude in rad/s and x phases in radians are
/// warned of, on the console and on the certificate.
#[test]
fn reduce_holds_the_record_s_dwell_noise_and_units_to_the_study() {
    let dir = scratch("reduce_measurement");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let record = root.join("studies/mg4_record.csv");
    let study_text = std::fs::read_to_string(root.join("studies/mg4_record.toml")).unwrap();
    let reduce = |record: &str, study: &str, out: &str| {
        reduce_cli(record, study, dir.join(out).to_str().unwrap())
    };
    let refused = |o: &Output, out: &str, words: &[&str]| {
        assert_eq!(o.code, 2, "{}", o.stderr);
        for w in words {
            assert!(o.stderr.contains(w), "{w}: {}", o.stderr);
        }
        assert!(!dir.join(out).exists(), "nothing written");
    };
    // The bench dwelt 5 s where the study plans 10 s.
    let short = study_file(
        &dir,
        "short.toml",
        &study_text.replace("dwell = \"10 s\"", "dwell = \"5 s\""),
    );
    let o = reduce(record.to_str().unwrap(), &short, "a");
    refused(
        &o,
        "a",
        &["mg4_record.csv", "dwell_s at 10 Hz", "10", "5 s"],
    );
    // A study without noise, and a record that states its u's.
    let quiet = study_file(
        &dir,
        "quiet.toml",
        &study_text.replace("[noise]\narw = \"0.05 deg/sqrt(h)\"\n", ""),
    );
    let o = reduce(record.to_str().unwrap(), &quiet, "b");
    refused(&o, "b", &["u_y_* at 1 Hz", "models no noise"]);
    // The study's noise three times the sensor's: warned of, by frequency.
    let loud = study_file(
        &dir,
        "loud.toml",
        &study_text.replace("arw = \"0.05 deg/sqrt(h)\"", "arw = \"0.15 deg/sqrt(h)\""),
    );
    let o = reduce(record.to_str().unwrap(), &loud, "c");
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stderr.contains("stated u") && o.stderr.contains("0.333×"),
        "{}",
        o.stderr
    );
    let report = std::fs::read_to_string(dir.join("c").join("report.html")).unwrap();
    assert!(
        report.contains("Warning: "),
        "the certificate carries the warning"
    );
    // The y amplitudes in rad/s, then the x phases in radians.
    let text = std::fs::read_to_string(&record).unwrap();
    let columns = |f: &dyn Fn(&mut Vec<String>)| -> String {
        text.lines()
            .map(|l| {
                if l.starts_with('#') || l.starts_with("freq_hz") {
                    return format!("{l}\n");
                }
                let mut cells: Vec<String> = l.split(',').map(String::from).collect();
                f(&mut cells);
                format!("{}\n", cells.join(","))
            })
            .collect()
    };
    let radians = |c: &str| (c.parse::<f64>().unwrap().to_radians()).to_string();
    let same = study_file(&dir, "same.toml", &study_text);
    std::fs::write(dir.join("rad_s.csv"), columns(&|c| c[2] = radians(&c[2]))).unwrap();
    let o = reduce(dir.join("rad_s.csv").to_str().unwrap(), &same, "d");
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stderr.contains("the y output is far"), "{}", o.stderr);
    std::fs::write(dir.join("rad.csv"), columns(&|c| c[5] = radians(&c[5]))).unwrap();
    let o = reduce(dir.join("rad.csv").to_str().unwrap(), &same, "e");
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stderr.contains("the x output is far"), "{}", o.stderr);
    // The record as it is: no warning.
    let o = reduce(record.to_str().unwrap(), &same, "f");
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(!o.stderr.contains("warning"), "{}", o.stderr);
}

#[test]
fn mutated_records_are_read_or_refused_never_a_panic() {
    // Cells, lines and headers of the example record (and of a small time
    // series) replaced, dropped or doubled at random: each reads to finite
    // rows or is refused with a message.
    let dir = scratch("record_fuzz");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let table = std::fs::read_to_string(root.join("studies/mg4_record.csv")).unwrap();
    let series: String =
        std::iter::once("t_s,freq_hz,reference_deg_s,x_deg_s,y_deg_s\n".to_string())
            .chain((0..60).map(|k| {
                let t = k as f64 / 100.0;
                let c = (std::f64::consts::TAU * 5.0 * t).cos();
                format!("{t},5,{},{},{}\n", 50.0 * c, 49.0 * c, c)
            }))
            .collect();
    let odd = [
        "",
        "nan",
        "inf",
        "-1",
        "0",
        "1e308",
        "-1e308",
        "x",
        "\"",
        "1,2",
        "#",
        "# format = 2",
        "1e-320",
    ];
    let mut state = 12345u64;
    let mut next = |n: usize| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) as usize) % n.max(1)
    };
    for case in 0..600 {
        let base = if case % 3 == 0 { &series } else { &table };
        let mut lines: Vec<String> = base.lines().map(String::from).collect();
        for _ in 0..1 + next(3) {
            let i = next(lines.len());
            match next(4) {
                0 => {
                    let mut cells: Vec<String> = lines[i].split(',').map(String::from).collect();
                    let c = next(cells.len());
                    cells[c] = odd[next(odd.len())].to_string();
                    lines[i] = cells.join(",");
                }
                1 => {
                    lines.remove(i);
                }
                2 => {
                    let l = lines[i].clone();
                    lines.insert(i, l);
                }
                _ => lines[i] = odd[next(odd.len())].to_string(),
            }
            if lines.is_empty() {
                break;
            }
        }
        let path = dir.join(format!("case-{case}.csv"));
        std::fs::write(&path, lines.join("\n")).unwrap();
        match std::panic::catch_unwind(|| BenchRecord::read(&path)) {
            Err(_) => panic!("{}: the reader panicked", path.display()),
            Ok(Ok(r)) => {
                for row in &r.rows {
                    let ok = row.values().iter().flatten().all(|v| v.is_finite())
                        && row.y_ratio().norm().is_finite()
                        && row.x_ratio().norm().is_finite();
                    assert!(ok, "{}: a non-finite value read: {row:?}", path.display());
                }
            }
            Ok(Err(e)) => assert!(!e.to_string().is_empty()),
        }
    }
}

#[test]
fn a_record_of_the_calibration_alone_is_refused() {
    let dir = scratch("reduce_calibration_only");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("studies/mg4_record.csv")).unwrap();
    let only: String = text
        .lines()
        .filter(|l| l.starts_with('#') || l.starts_with("freq_hz") || l.starts_with("1,"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("cal.csv"), only).unwrap();
    let study = root.join("studies/mg4_record.toml");
    let o = reduce_cli(
        dir.join("cal.csv").to_str().unwrap(),
        study.to_str().unwrap(),
        dir.join("o").to_str().unwrap(),
    );
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("beside the calibration"), "{}", o.stderr);
}

#[test]
fn a_parquet_record_of_integers_and_f32_is_read_and_text_is_refused() {
    use polars::prelude::*;
    let dir = scratch("record_parquet_types");
    let write = |name: &str, mut df: DataFrame| {
        let path = dir.join(name);
        ParquetWriter::new(std::fs::File::create(&path).unwrap())
            .finish(&mut df)
            .unwrap();
        path
    };
    let numbers = df!(
        "freq_hz" => [10i64, 20],
        "ref_amplitude_deg_s" => [50f32, 50.0],
        "y_amplitude_deg_s" => [1.25f64, 2.5],
        "y_phase_deg" => [-80f64, -70.0],
        "x_amplitude_deg_s" => [49.5f64, 49.0],
        "x_phase_deg" => [-3f64, -5.0]
    )
    .unwrap();
    let r = BenchRecord::read(&write("n.parquet", numbers)).expect("numbers of any type");
    assert_eq!(r.frequencies(), vec![10.0, 20.0]);
    assert_rel("|ŷ|", r.rows[0].y_ratio().norm(), 1.25 / 50.0, 1e-15);
    let text = df!(
        "freq_hz" => ["10"],
        "ref_amplitude_deg_s" => [50f64],
        "y_amplitude_deg_s" => [1.0f64],
        "y_phase_deg" => [1.0f64],
        "x_amplitude_deg_s" => [49f64],
        "x_phase_deg" => [1.0f64]
    )
    .unwrap();
    let e = BenchRecord::read(&write("t.parquet", text))
        .expect_err("text")
        .to_string();
    assert!(e.contains("freq_hz") && e.contains("numbers"), "{e}");
}

#[test]
fn a_record_that_is_a_fifo_huge_or_not_text_is_refused_with_nothing_written() {
    let dir = scratch("record_faults");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let study = root.join("studies/mg4_record.toml");
    let fifo = dir.join("ff.csv");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(
        made.is_ok_and(|s| s.success()),
        "mkfifo (coreutils) makes a FIFO"
    );
    let huge = dir.join("huge.csv");
    // Sparse: 300 MiB of zeros on no disk.
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(300 << 20)
        .unwrap();
    let binary = dir.join("bin.csv");
    std::fs::write(&binary, [0xffu8, 0xfe, 0x00, 0x41]).unwrap();
    let cases = [(&fifo, "FIFO"), (&huge, "larger"), (&binary, "UTF-8")];
    for ((path, needle), command) in cases
        .iter()
        .flat_map(|c| ["reduce", "fit"].map(|command| (*c, command)))
    {
        let out = dir.join("out");
        let o = gyrotol_within(
            &[
                command,
                path.to_str().unwrap(),
                "--study",
                study.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            std::time::Duration::from_secs(30),
        );
        assert_eq!(o.code, 2, "{command} {}: {}", path.display(), o.stderr);
        assert!(o.stderr.contains(needle), "{needle:?} in {}", o.stderr);
        assert!(
            !out.exists(),
            "{command}: nothing written for {}",
            path.display()
        );
    }
}

/// Noise alone at one frequency, the direct reduction: e is complex normal
/// with σ per part, so P(|e|/|W_y0| ≤ m) = 1 − exp(−(m|W_y0|)²/(2σ²)), the
/// Rayleigh law; reduce's conformity is that probability.
#[test]
fn conformity_is_the_rayleigh_probability_for_noise_alone() {
    let dir = scratch("record_conformity");
    let f = 40.0;
    let body = |max_error: f64| {
        format!(
            "[study]\nname = \"c\"\nkind = \"monte_carlo\"\nsamples = 200000\nseed = 4\n\
             [bench]\naxis = \"vertical\"\namplitude = \"50 deg/s\"\ndwell = \"1 s\"\n\
             [grid]\nhz = [{f}]\n[noise]\narw = \"0.05 deg/sqrt(h)\"\n\
             [[spec]]\nmetric = \"complex\"\nmax_error = {max_error}\nband = [\"{f} Hz\", \"{f} Hz\"]\n\
             probability = 0.5\n"
        )
    };
    let probe = Study::parse(&body(0.01), "c.toml", "c").unwrap();
    let w = gyrotol::model::transfer::ClosedLoop::at(&probe.gyro, f).w_yx;
    let m = &probe.measurement;
    let sigma = m.sigma(f, m.dwell_at(f), probe.bench.amplitude, w.norm());
    // A limit that the noise meets with probability 0.6.
    let max_error = (2.0 * sigma * sigma * -(0.4f64.ln())).sqrt() / w.norm();
    let study = study_file(&dir, "c.toml", &body(max_error));
    let record = simulate(&dir, &body(max_error), "r.csv", &[]);
    assert_eq!(record.rows.len(), 1);
    let out = dir.join("reduced");
    let o = reduce_cli(
        dir.join("r.csv").to_str().unwrap(),
        &study,
        out.to_str().unwrap(),
    );
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("conforms"), "{}", o.stdout);
    let c = read_json(&out.join("conformity.json"));
    let spec = &c["specs"][0];
    let p = spec["probability"].as_f64().unwrap();
    // 200 000 samples: σ_p = 0.0011; 4σ.
    assert!((p - 0.6).abs() < 0.0044, "P = {p}, expected 0.6");
    assert_eq!(spec["frequencies"], 1);
    // Its lower bound is above the 0.5 asked.
    assert_eq!(spec["conforms"], true);
}

/// A constant case rotation φ = 2° and noise, the direct reduction, a band of
/// two frequencies: e = e_φ + n at each, so the certificate's value Ŵ − Ē
/// leaves n − n̄ ≈ n, and the probability that it meets the complex spec at
/// both frequencies is the product of their Rayleigh probabilities (the
/// noises of separate dwells are independent). The uncorrected estimate's
/// error, e_φ ≈ 0.035 |W_xx| against a limit near 2σ/|W|, never would.
#[test]
fn conformity_is_of_the_corrected_value_across_the_band() {
    let dir = scratch("record_conformity_corrected");
    let body = |max_error: f64| {
        format!(
            "[study]\nname = \"c\"\nkind = \"monte_carlo\"\nsamples = 200000\nseed = 8\n\
             [bench]\naxis = \"vertical\"\namplitude = \"50 deg/s\"\ndwell = \"1 s\"\n\
             [grid]\nhz = [40, 60]\n[defects]\nphi = \"2 deg\"\n\
             [noise]\narw = \"0.05 deg/sqrt(h)\"\n\
             [[spec]]\nmetric = \"complex\"\nmax_error = {max_error}\nband = [\"40 Hz\", \"60 Hz\"]\n\
             probability = 0.2\n"
        )
    };
    let probe = Study::parse(&body(0.01), "c.toml", "c").unwrap();
    let m = &probe.measurement;
    let at = |f: f64| {
        let cl = gyrotol::model::transfer::ClosedLoop::at(&probe.gyro, f);
        let w = cl.w_yx.norm();
        (w, m.sigma(f, m.dwell_at(f), probe.bench.amplitude, w))
    };
    let ((w40, s40), (w60, s60)) = (at(40.0), at(60.0));
    // A limit the noise at 40 Hz meets with probability 0.6.
    let max_error = (2.0 * s40 * s40 * -(0.4f64.ln())).sqrt() / w40;
    let rayleigh = |w: f64, s: f64| 1.0 - (-(max_error * w).powi(2) / (2.0 * s * s)).exp();
    let expected = rayleigh(w40, s40) * rayleigh(w60, s60);
    assert!(
        expected > 0.22 && expected < 0.6,
        "a probability the test can resolve: {expected}"
    );
    let study = study_file(&dir, "c.toml", &body(max_error));
    simulate(&dir, &body(max_error), "r.csv", &[]);
    let out = dir.join("reduced");
    let o = reduce_cli(
        dir.join("r.csv").to_str().unwrap(),
        &study,
        out.to_str().unwrap(),
    );
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stdout.contains("the corrected value meets it"),
        "{}",
        o.stdout
    );
    let c = read_json(&out.join("conformity.json"));
    let spec = &c["specs"][0];
    assert_eq!(spec["error_of"], "corrected_value");
    assert_eq!(spec["frequencies"], 2);
    let p = spec["probability"].as_f64().unwrap();
    // 200 000 samples: σ_p ≤ 0.0012; 4σ.
    assert!(
        (p - expected).abs() < 0.0048,
        "P = {p}, expected {expected}"
    );
    assert_eq!(spec["conforms"], true);
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        report.contains("the corrected value"),
        "the certificate says what it is of"
    );
}

/// reduce's report.html is the certificate: the item and the record by its
/// SHA-256, the bench, today's date, the method, a results row per
/// frequency, the uncertainty statement, the budget and the assumptions.
#[test]
fn reduce_s_report_reads_as_the_certificate() {
    use sha2::Digest;
    let dir = scratch("record_certificate");
    let out = dir.join("reduced");
    let o = reduce_cli(
        "studies/mg4_record.csv",
        "studies/mg4_record.toml",
        out.to_str().unwrap(),
    );
    assert_eq!(o.code, 0, "{}", o.stderr);
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    let bytes = std::fs::read("studies/mg4_record.csv").unwrap();
    let sha: String = sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let today = String::from_utf8(
        std::process::Command::new("date")
            .args(["-u", "+%F"])
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    for needle in [
        "Calibration certificate",
        sha.as_str(),
        today.trim(),
        "axis vertical, rate amplitude 50 deg/s",
        "the axis-corrected reduction",
        "JCGM 101",
        "<h2>Results</h2>",
        "<h2>Uncertainty statement</h2>",
        "Uncertainty budget at",
        "<h2>Assumptions</h2>",
    ] {
        assert!(page.contains(needle), "report.html lacks {needle:?}");
    }
    // One results row per reduced frequency (the grid's 30; 1 Hz calibrates).
    let results = &page[page.find("<h2>Results</h2>").unwrap()..];
    let results = &results[..results.find("</table>").unwrap()];
    assert_eq!(results.matches("<tr>").count(), 1 + 30);
}

/// `.CSV` is `.csv` when writing a record too, as when reading one.
#[test]
fn simulate_writes_a_record_named_in_capitals() {
    let dir = scratch("record_capitals");
    let record = simulate(&dir, &fixed_study(""), "r.CSV", &[]);
    assert_eq!(record.frequencies(), vec![2.0, 7.5, 40.0, 90.0]);
    let text = std::fs::read_to_string(dir.join("r.CSV")).unwrap();
    assert!(
        text.starts_with("# format = gyrotol bench record 1"),
        "{text}"
    );
}
