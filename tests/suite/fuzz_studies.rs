//! A mutation fuzzer over the example studies: every mutated study is given to
//! `gyrotol check` with a time and memory bound. It must answer 0 (valid) or 2
//! (refused, with a message), never panic, hang or abort; and a study it accepts
//! must evaluate to finite numbers. Deterministic: the same cases every run.

use crate::common::*;
use gyrotol::analysis::point;
use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::plan::Plan;
use gyrotol::engine::Backend;
use gyrotol::stats::accumulator::Accumulators;
use gyrotol::study::StudyKind;
use gyrotol::Study;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// splitmix64: a tiny generator that is the same on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.below(items.len())]
    }
}

/// Numbers at and beyond the edges of every range.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "1.5",
    "-1e-300",
    "1e-300",
    "1e-100",
    "1e300",
    "1e308",
    "-1e308",
    "1e30",
    "1e-30",
    "3e9",
    "5e9",
    "1e50",
    "1e-50",
    "0.999999",
    "1.000001",
    "65",
    "-90",
    "360",
    "18446744073709551615",
    "9007199254740993",
    "nan",
    "inf",
    "-inf",
    "1e6",
    "1e7",
];

/// Unit strings, plausible and absurd.
const UNITS: &[&str] = &[
    "",
    "Hz",
    "deg/s/sqrt(Hz)",
    "deg/sqrt(h)",
    "sqrt(furlong)",
    "deg",
    "rad",
    "arcmin",
    "mm",
    "um",
    "m",
    "s",
    "deg/s",
    "%",
    "cN*cm*s",
    "g*cm^2/s",
    "cN*cm*s^2",
    "deg/h/g",
    "deg/h/g^2",
    "um/N",
    "1/s",
    "Hz^2",
    "s^-1",
    "rad^999",
    "s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4",
    "m^2147483647",
    "m^-2147483648*m^-1",
    "kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg*kg",
    "deg/",
    "/",
    "**",
    "^",
    "Hz Hz",
    "é",
];

/// Whole values of other types and shapes.
const VALUES: &[&str] = &[
    "{}",
    "[]",
    "\"\"",
    "\"x\"",
    "true",
    "-1",
    "1.5",
    "nan",
    "inf",
    "\"auto\"",
    "[1, 2, 3]",
    "[\"1 Hz\"]",
    "{ dist = \"normal\" }",
    "{ dist = \"lognormal\", median = \"1 mm\", sigma = 1000 }",
    "{ dist = \"uniform\", min = \"5 deg\", max = \"-5 deg\" }",
    "{ tol = \"-1 deg\", dist = \"normal\" }",
    "{ dist = \"truncated_normal\", mean = \"0 deg\", sd = \"1 deg\", min = \"2 deg\", max = \"3 deg\" }",
    "{ freq = \"1e-100 Hz\", damping = 0.47 }",
    "\"1e308 cm\"",
    "\"1e-200 Hz\"",
    "\"1e30 Hz\"",
];

/// Lines that open sections or add keys the examples lack.
const LINES: &[&str] = &[
    "[gyro.loop]\nfilter = \"1e-100 Hz\"",
    "[gyro.loop]\nnumerator = [1.0]\ndenominator = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\ncoefficients = \"ascending\"\ngain = \"219 1/s\"",
    "[gyro.loop_x]\nzeros = [\"10 Hz\"]\npoles = [{ freq = \"190 Hz\", damping = 0.01 }, \"56 Hz\"]",
    "[gyro]\nangular_momentum = \"1e50 cN*cm*s\"",
    "[gyro]\ninertia = \"1e-100 cN*cm*s^2\"",
    "[bench]\naxis = \"horizontal\"\nup = \"y\"\nlatitude = \"56 deg\"",
    "[bench.cross_axis]\nmagnitude = 0.01\nphase = \"90 deg\"",
    "[grid]\nstart = \"1e-300 Hz\"\nstop = \"1 Hz\"\npoints = 3",
    "[grid]\nhz = [1e30, 1e-200]",
    "[[sweep]]\nfactor = \"d\"\nvalues = [\"1 cm\"]\nset = { d = \"1e308 cm\" }",
    "[[plot]]\nfile = \"x.png\"\nquantity = \"err_phase_deg\"\nlog_y = true\nmark_hz = [nan, -1]",
    "[outputs]\nsamples = 1e7",
    "[study]\nsamples = \"auto\"\nmax_samples = 5000",
    "[defects]\nkappa = \"5 s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4*s^4\"",
    "[defects]\nphi = \"5 rad*rad*rad*rad*rad*rad*rad*rad*rad*rad*rad*rad*rad*rad*rad*rad\"",
    "[spec]\nmax_error = 3\nprobability = 0.9973",
    "[noise]\ndensity = \"1e300 deg/s/sqrt(Hz)\"\nquantization = \"1e-300 arcsec\"",
    "[bench]\ndwell_cycles = nan",
];

/// One mutation of a study's text.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let i = rng.below(lines.len().max(1));
    match rng.below(9) {
        // A number in a line, replaced by an extreme.
        0 | 1 => {
            let line = &lines[i];
            let spans = number_spans(line);
            if !spans.is_empty() {
                let (a, b) = spans[rng.below(spans.len())];
                lines[i] = format!("{}{}{}", &line[..a], rng.pick(NUMBERS), &line[b..]);
            }
        }
        // The unit of a quantity string.
        2 => {
            let line = &lines[i];
            if let Some(q) = line.find('"') {
                if let Some(end) = line[q + 1..].find('"') {
                    let inner = &line[q + 1..q + 1 + end];
                    if let Some(space) = inner.find(' ') {
                        lines[i] = format!(
                            "{}\"{} {}\"{}",
                            &line[..q],
                            &inner[..space],
                            rng.pick(UNITS),
                            &line[q + 2 + end..]
                        );
                    }
                }
            }
        }
        // A whole value of another type.
        3 => {
            if let Some(eq) = lines[i].find(" = ") {
                lines[i] = format!("{} = {}", &lines[i][..eq], rng.pick(VALUES));
            }
        }
        4 => {
            lines.remove(i.min(lines.len().saturating_sub(1)));
        }
        5 => {
            let copy = lines[i].clone();
            lines.insert(i, copy);
        }
        6 => lines.push(rng.pick(LINES).to_string()),
        // A truncated file.
        7 => {
            let joined = lines.join("\n");
            let mut cut = rng.below(joined.len().max(1));
            while !joined.is_char_boundary(cut) {
                cut -= 1;
            }
            return joined[..cut].to_string();
        }
        _ => {
            let garbage = ["\u{0}", "=", "[", "]]", "\"", "{", "\\u", "'''", "\u{FEFF}"];
            let line = &lines[i];
            let mut at = rng.below(line.len() + 1);
            while !line.is_char_boundary(at) {
                at -= 1;
            }
            lines[i] = format!("{}{}{}", &line[..at], rng.pick(&garbage), &line[at..]);
        }
    }
    lines.join("\n") + "\n"
}

/// Byte ranges of the numbers in a line (digits with sign, point and exponent).
fn number_spans(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut j = i;
            while j < b.len() && (b[j].is_ascii_digit() || b"._eE".contains(&b[j])) {
                j += 1;
            }
            if j < b.len() && b[j] == b'-' && j > 0 && b"eE".contains(&b[j - 1]) {
                j += 1;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
            }
            spans.push((start, j));
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

/// What a bounded `gyrotol check` did.
enum Checked {
    Exit(Output),
    Hung,
}

/// `gyrotol check FILE` with at most `timeout` and 2 GB of address space.
fn bounded_check(file: &Path, timeout: Duration) -> Checked {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 2000000; exec \"$0\" check \"$1\"")
        .arg(env!("CARGO_BIN_EXE_gyrotol"))
        .arg(file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let started = Instant::now();
    loop {
        match child.try_wait().expect("the child can be waited on") {
            Some(_) => break,
            None if started.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                return Checked::Hung;
            }
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    let out = child.wait_with_output().expect("the child's output");
    Checked::Exit(Output {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    })
}

/// An accepted study must give finite numbers: its point at nominal values and,
/// for the Monte Carlo kinds, the statistics of a few samples.
fn evaluates_to_finite_numbers(study: &Study) -> Result<(), String> {
    let grid: Vec<f64> = study
        .grid
        .iter()
        .copied()
        .step_by(study.grid.len().div_ceil(64))
        .collect();
    let rows = point::evaluate(
        &study.gyro,
        &study.bench,
        &study.defects.nominal(&study.gyro),
        &grid,
    );
    for r in &rows {
        let values = [r.w_y0.norm(), r.err_complex, r.err_magnitude, r.drift_deg_h];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(format!("point at {} Hz: {values:?}", r.freq_hz));
        }
    }
    if matches!(
        study.kind,
        StudyKind::MonteCarlo | StudyKind::Allocate | StudyKind::Dwell
    ) && !study.defects.random().is_empty()
    {
        let plan = Plan::new(study, 1024, 7, gyrotol::study::DesignName::Mc)
            .map_err(|e| format!("plan: {e}"))?;
        let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
        let cpu = CpuBackend::new(Some(1), None).expect("one CPU thread");
        cpu.evaluate(&plan, 0..1024, &mut acc, &|_| {})
            .map_err(|e| format!("evaluation: {e}"))?;
        let b = &acc.specs[0].band_worst;
        let stats = [
            b.max(),
            b.mean(),
            b.std(),
            b.quantile(0.5),
            b.quantile(0.9973),
        ];
        if stats.iter().any(|v| !v.is_finite()) {
            return Err(format!("band-worst statistics {stats:?}"));
        }
    }
    Ok(())
}

#[test]
fn mutated_studies_are_refused_or_evaluate_to_finite_numbers() {
    let dir = scratch("fuzz-studies");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut seeds: Vec<String> = [
        "mg4_bench.toml",
        "mg4_allocation.toml",
        "paper_figures.toml",
    ]
    .iter()
    .map(|f| std::fs::read_to_string(root.join(f)).expect("the example study"))
    .collect();
    // A point study with every optional section, so that mutations reach them.
    seeds.push(
        "[study]\nname = \"every section\"\nkind = \"point\"\n[gyro]\nangular_momentum = \"15 cN*cm*s\"\n\
         inertia = \"0.014 cN*cm*s^2\"\nrotor_mass = \"30 g\"\nrange = \"100 deg/s\"\n[gyro.loop]\n\
         gain = \"219 1/s\"\nlag = \"56 Hz\"\nfilter = \"190 Hz\"\nfilter_damping = 0.47\n\
         [bench]\naxis = \"horizontal\"\nup = \"spin\"\namplitude = \"50 deg/s\"\nlatitude = \"56 deg\"\n\
         azimuth = \"10 deg\"\n[grid]\nstart = \"0.1 Hz\"\nstop = \"100 Hz\"\npoints = 50\nspacing = \"log\"\n\
         [defects]\nphi = \"5 deg\"\nd = \"1 cm\"\npsi = \"90 deg\"\nalpha1 = \"10 arcmin\"\n\
         alpha2 = \"10 arcmin\"\nkappa = \"0.1 %\"\ntau = \"1 ms\"\ndz = \"0.37 um\"\nq = \"0.37 um\"\n\
         eta = \"0.168 um/N\"\n"
            .to_string(),
    );
    // An uncertainty study with correlated factors and noise, so that
    // mutations reach its keys, [correlation] and the noise in its budget.
    seeds.push(
        "[study]\nname = \"u\"\nkind = \"uncertainty\"\nsamples = \"auto\"\nmax_samples = 20000\n\
         probability = 0.95\ndigits = 2\n[grid]\nhz = [1, 10, 100]\n\
         [bench]\ndwell = \"10 s\"\n[noise]\narw = \"0.05 deg/sqrt(h)\"\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         alpha1 = { tol = \"10 arcmin\", dist = \"uniform\" }\nalpha2 = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [correlation]\n\"alpha1, alpha2\" = 0.6\n\"phi, alpha2\" = -0.2\n"
            .to_string(),
    );
    // A noisy Monte Carlo study with the axis-corrected reduction, so that
    // mutations reach [noise] and the dwell keys.
    seeds.push(
        "[study]\nname = \"n\"\nkind = \"monte_carlo\"\nsamples = 4096\n[grid]\nhz = [1, 10, 100]\n\
         [bench]\ndwell = \"10 s\"\ncalibration_dwell = \"60 s\"\nsample_rate = \"1 kHz\"\nsettle = \"2 s\"\n\
         [noise]\ndensity = \"0.005 deg/s/sqrt(Hz)\"\nbias_instability = \"0.5 deg/h\"\n\
         quantization = \"1 arcsec\"\nreference_density = \"0.001 deg/s/sqrt(Hz)\"\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n"
            .to_string(),
    );
    // A dwell study and a dwell sweep, so that mutations reach the dwell
    // plan's keys and a sweep of the dwell.
    seeds.push(
        "[study]\nname = \"d\"\nkind = \"dwell\"\nseed = 5\n[grid]\nhz = [2, 10, 40]\n\
         [bench]\ndwell = \"4 s\"\nsettle = \"2 s\"\n[noise]\ndensity = \"0.05 deg/s/sqrt(Hz)\"\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [spec]\nmax_error = \"1 %\"\nband = [\"2 Hz\", \"40 Hz\"]\nprobability = 0.95\n\
         [allocation]\nsamples = 2000\nverify_samples = 10000\n"
            .to_string(),
    );
    // An allocation that trades tolerance against dwell.
    seeds.push(
        "[study]\nname = \"a\"\nkind = \"allocate\"\nsamples = 2048\n[grid]\nhz = [5, 50]\n\
         [bench]\ndwell = \"2 s\"\nsettle = \"1 s\"\n[noise]\ndensity = \"0.05 deg/s/sqrt(Hz)\"\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         [spec]\nmax_error = \"5 %\"\nprobability = 0.9\n\
         [allocation]\nsamples = 1000\nverify_samples = 2000\nbench_time_weight = 0.01\n"
            .to_string(),
    );
    seeds.push(
        "[study]\nname = \"ds\"\nkind = \"sweep\"\n[grid]\nhz = [2, 10, 40]\n[bench]\ndwell = \"4 s\"\n\
         [noise]\ndensity = \"0.01 deg/s/sqrt(Hz)\"\n\
         [[sweep]]\nname = \"dwell\"\nfactor = \"dwell\"\nvalues = [\"2 s\", \"8 s\"]\n"
            .to_string(),
    );
    let mut rng = Rng(2022);
    let cases_per_seed = 250;
    let (mut accepted, mut refused) = (0, 0);
    let mut failures = Vec::new();
    for (s, seed) in seeds.iter().enumerate() {
        for case in 0..cases_per_seed {
            let mut text = seed.clone();
            for _ in 0..1 + rng.below(3) {
                text = mutate(&text, &mut rng);
            }
            let file = dir.join(format!("case-{s}-{case}.toml"));
            std::fs::write(&file, &text).unwrap();
            match bounded_check(&file, Duration::from_secs(10)) {
                Checked::Hung => failures.push(format!("{}: check hung", file.display())),
                Checked::Exit(o) if o.code == 0 => {
                    accepted += 1;
                    match Study::parse(&text, &file.display().to_string(), "fuzz") {
                        Ok(study) => {
                            if let Err(why) = evaluates_to_finite_numbers(&study) {
                                failures.push(format!("{}: {why}", file.display()));
                            }
                        }
                        Err(e) => failures.push(format!(
                            "{}: check accepted it but the library refuses: {e}",
                            file.display()
                        )),
                    }
                }
                Checked::Exit(o) if o.code == 2 => {
                    refused += 1;
                    if o.stderr.contains("panicked") || !o.stderr.starts_with("error: ") {
                        failures.push(format!("{}: {}", file.display(), o.stderr));
                    }
                }
                Checked::Exit(o) => failures.push(format!(
                    "{}: exit {} stderr {}",
                    file.display(),
                    o.code,
                    o.stderr
                )),
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed ({accepted} accepted, {refused} refused); first:\n{}",
        failures.len(),
        seeds.len() * cases_per_seed,
        failures
            .iter()
            .take(12)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    // The fuzzer must reach both sides, or it tests nothing.
    assert!(
        accepted > 50 && refused > 200,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn unit_strings_never_panic_and_give_finite_values() {
    use gyrotol::units::{parse, Kind};
    let kinds = [
        Kind::Angle,
        Kind::Frequency,
        Kind::Length,
        Kind::AngularRate,
        Kind::Dimensionless,
        Kind::AngularMomentum,
        Kind::MomentOfInertia,
        Kind::Mass,
    ];
    let mut rng = Rng(7);
    for _ in 0..20_000 {
        let mut unit = String::new();
        for k in 0..1 + rng.below(6) {
            if k > 0 {
                unit.push_str(rng.pick(&["*", "/", " ", "^2*", "^-3/"]));
            }
            unit.push_str(rng.pick(UNITS));
        }
        let text = format!("{} {unit}", rng.pick(NUMBERS));
        let kind = kinds[rng.below(kinds.len())];
        if let Ok(q) = parse(&text, kind) {
            assert!(q.si.is_finite(), "{text:?} as {kind:?} gave {}", q.si);
        }
    }
}
