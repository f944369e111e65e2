//! The gyrotol command line: parse, call the library, print for people.

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use gyrotol::analysis::monte_carlo::{McResult, SamplingOverrides};
use gyrotol::analysis::point::{self, PointRow};
use gyrotol::model::factors::Factor;
use gyrotol::output::monte_carlo::Summary;
use gyrotol::output::report;
use gyrotol::run::{RunOptions, RunReport};
use gyrotol::sampling::distributions::Distribution;
use gyrotol::study::{BackendName, DesignName, Samples};
use gyrotol::units::{self, Kind};
use gyrotol::{Error, Study};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod bench;

#[derive(Parser)]
#[command(
    name = "gyrotol",
    version,
    about = "Tolerances for the bench test of a DTG rate sensor's dynamic error"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a study file and print what it would compute.
    Check { study: PathBuf },
    /// Evaluate one combination of factors across a frequency grid.
    Point(Box<PointArgs>),
    /// Run a study and write its files.
    Run(RunArgs),
    /// Time a backend on the main study's shape (1000 frequencies, seven random factors).
    Bench(BenchArgs),
    /// List the GPU adapters wgpu sees and which one each backend choice would use.
    Devices,
}

#[derive(Args)]
struct PointArgs {
    /// Study file for the gyro, bench, grid and defects (default: MG-4 on the paper's bench).
    study: Option<PathBuf>,
    /// Rotation of the case about the spin axis, e.g. 5deg.
    #[arg(long, allow_hyphen_values = true)]
    phi: Option<String>,
    /// Offset of the rotor centre of mass from the oscillation axis, e.g. 1cm.
    #[arg(long, allow_hyphen_values = true)]
    d: Option<String>,
    /// Azimuth of that offset, e.g. 90deg.
    #[arg(long, allow_hyphen_values = true)]
    psi: Option<String>,
    /// Tilt of the spin axis about x, e.g. 10arcmin.
    #[arg(long, allow_hyphen_values = true)]
    alpha1: Option<String>,
    /// Tilt of the spin axis about y, e.g. 10arcmin.
    #[arg(long, allow_hyphen_values = true)]
    alpha2: Option<String>,
    /// Gain error of the bench reference, e.g. 0.1%.
    #[arg(long, allow_hyphen_values = true)]
    kappa: Option<String>,
    /// Delay of the bench reference, e.g. 1ms.
    #[arg(long, allow_hyphen_values = true)]
    tau: Option<String>,
    /// Pendulosity Δz, e.g. 0.37um.
    #[arg(long, allow_hyphen_values = true)]
    dz: Option<String>,
    /// Drift sensitivity from pendulosity, e.g. 15deg/h/g.
    #[arg(long = "sigma-z", allow_hyphen_values = true)]
    sigma_z: Option<String>,
    /// Quadrature coefficient q, e.g. 0.37um.
    #[arg(long, allow_hyphen_values = true)]
    q: Option<String>,
    /// Drift sensitivity from quadrature, e.g. 15deg/h/g.
    #[arg(long = "sigma-q", allow_hyphen_values = true)]
    sigma_q: Option<String>,
    /// Anisoelasticity η, e.g. 0.01um/N.
    #[arg(long, allow_hyphen_values = true)]
    eta: Option<String>,
    /// Drift sensitivity from anisoelasticity, e.g. 2deg/h/g^2.
    #[arg(long = "sigma-eta", allow_hyphen_values = true)]
    sigma_eta: Option<String>,
    /// Bench amplitude Ω0, e.g. 50deg/s.
    #[arg(long, allow_hyphen_values = true)]
    amplitude: Option<String>,
    /// Frequencies: START:STOP:POINTS (Hz, linear; add :log for log spacing) or a list 10,20,40.
    #[arg(long, allow_hyphen_values = true)]
    freq: Option<String>,
    /// Write every row to FILE.parquet or FILE.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct RunArgs {
    study: PathBuf,
    /// Output directory (overrides outputs.dir).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite results already in the output directory.
    #[arg(long)]
    force: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Samples: a number (1e6 allowed) or "auto"; overrides study.samples.
    #[arg(long)]
    samples: Option<String>,
    /// Seed of the draws; overrides study.seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Design: mc, lhs or sobol; overrides study.design.
    #[arg(long)]
    design: Option<String>,
    /// CPU threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// auto (a hardware GPU if present, else the CPU), gpu (any adapter, lavapipe too) or cpu.
    #[arg(long)]
    backend: Option<String>,
}

#[derive(Args)]
struct BenchArgs {
    /// Study to time (default: the built-in copy of studies/mg4_bench.toml).
    #[arg(long)]
    study: Option<PathBuf>,
    /// Samples per timed run.
    #[arg(long, default_value = "1048576")]
    samples: String,
    /// CPU threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// cpu, gpu or auto.
    #[arg(long, default_value = "cpu")]
    backend: String,
    /// Timed repetitions; the best is reported.
    #[arg(long, default_value_t = 3)]
    repeat: u32,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { study } => check(&study),
        Command::Point(args) => point_command(*args),
        Command::Run(args) => run_command(args),
        Command::Bench(args) => bench::bench_command(args),
        Command::Devices => bench::devices_command(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            // User input errors exit 2; failures while computing or writing exit 1.
            let user_error = match e.downcast_ref::<Error>() {
                Some(Error::Output { .. } | Error::Gpu(_)) => false,
                Some(_) => true,
                None => false,
            };
            ExitCode::from(if user_error { 2 } else { 1 })
        }
    }
}

fn check(path: &Path) -> anyhow::Result<()> {
    let study = Study::load(path)?;
    print!("{}", report::describe(&study));
    println!("ok: {} is valid", path.display());
    Ok(())
}

fn run_command(args: RunArgs) -> anyhow::Result<()> {
    let study = Study::load(&args.study)?;
    let sampling = SamplingOverrides {
        samples: args.samples.as_deref().map(parse_samples).transpose()?,
        seed: args.seed,
        design: args.design.as_deref().map(parse_design).transpose()?,
    };
    let options = RunOptions {
        out_dir: args.out,
        force: args.force,
        quiet: args.quiet,
        sampling,
        threads: args.threads,
        backend: args.backend.as_deref().map(parse_backend).transpose()?,
    };
    let report = gyrotol::run::run(&study, &options)?;
    match report {
        RunReport::Point { dir, files, rows } => {
            println!("{}", point_table(&rows, 12));
            println!("wrote {} in {}", files.join(", "), dir.display());
        }
        RunReport::Sweep { dir, files, lines } => {
            let rows: Vec<Vec<String>> = lines
                .iter()
                .map(|l| {
                    let worst = l
                        .rows
                        .iter()
                        .max_by(|a, b| a.err_complex.total_cmp(&b.err_complex));
                    let drift = l.rows.iter().map(|r| r.drift_deg_h).fold(0.0, f64::max);
                    vec![
                        l.case.clone(),
                        format!("{} = {} {}", l.factor, l.value, l.value_unit),
                        worst.map_or("-".into(), |r| format!("{:.4}", r.err_complex)),
                        worst.map_or("-".into(), |r| format!("{}", r.freq_hz)),
                        format!("{drift:.4}"),
                    ]
                })
                .collect();
            println!(
                "{}",
                report::table(
                    &[
                        "case",
                        "value",
                        "max err_complex",
                        "at Hz",
                        "max drift deg/h"
                    ],
                    &rows
                )
            );
            println!("wrote {} in {}", files.join(", "), dir.display());
        }
        RunReport::Allocate { dir, files, report } => {
            println!("{}", allocation_report(&report));
            println!("wrote {} in {}", files.join(", "), dir.display());
        }
        RunReport::MonteCarlo {
            dir,
            files,
            result,
            summary,
        } => {
            println!("{}", monte_carlo_report(&study, &result, &summary));
            println!("wrote {} in {}", files.join(", "), dir.display());
        }
    }
    Ok(())
}

/// A unit people use for each factor, and the factor from SI.
fn display_unit(factor: Factor) -> (&'static str, f64) {
    let arcmin = 180.0 * 60.0 / std::f64::consts::PI;
    let deg_h = 180.0 * 3600.0 / std::f64::consts::PI;
    match factor {
        Factor::Phi | Factor::Psi | Factor::Alpha1 | Factor::Alpha2 => ("arcmin", arcmin),
        Factor::D => ("mm", 1e3),
        Factor::Dz | Factor::Q => ("um", 1e6),
        Factor::Eta => ("um/N", 1e6),
        Factor::SigmaZ | Factor::SigmaQ => ("deg/h/g", deg_h),
        Factor::SigmaEta => ("deg/h/g^2", deg_h),
        Factor::Kappa => ("%", 100.0),
        Factor::Tau => ("ms", 1e3),
    }
}

/// A Sobol' index with its interval, in scientific notation when small.
fn index(v: f64, lo: f64, hi: f64) -> String {
    if v.abs() >= 1e-3 || v == 0.0 {
        format!("{v:.3} [{lo:.3}, {hi:.3}]")
    } else {
        format!("{v:.1e} [{lo:.1e}, {hi:.1e}]")
    }
}

fn allocation_report(r: &gyrotol::run::AllocationReport) -> String {
    let s = &r.summary;
    let a = &s.allocation;
    let mut out = format!(
        "{}: spec {} error ≤ {} over {}–{} Hz with probability {} ({} backend, {})\n",
        s.study,
        s.metric,
        s.max_error,
        s.band_hz[0],
        s.band_hz[1],
        s.probability,
        s.backend,
        s.adapter
    );
    out += &format!(
        "at the study's tolerances: yield {:.5} [{:.5}, {:.5}] over {} samples\n\n",
        s.baseline.yield_, s.baseline.yield_lo, s.baseline.yield_hi, s.baseline_samples
    );
    let show = |v: f64, scale: f64| -> String {
        if v.is_infinite() {
            "no limit".into()
        } else if v == 0.0 {
            "unreachable".into()
        } else {
            format!("{:.3}", v * scale)
        }
    };
    let rows: Vec<Vec<String>> = r
        .rows
        .iter()
        .zip(&r.plan.random)
        .map(|(row, f)| {
            let (unit, scale) = display_unit(f.factor);
            vec![
                format!("{} [{unit}]", row.factor),
                show(row.study_tolerance, scale),
                index(row.st, row.st_lo, row.st_hi),
                format!("{:.1}", row.contribution_pct),
                format!("{:.2}", row.worst_case_share),
                format!("{:.2}", row.rss_share),
                show(row.max_tolerance_alone, scale),
                show(row.tolerance_joint, scale),
                show(row.tolerance_weighted, scale),
                if row.verified_yield.is_nan() {
                    "-".into()
                } else {
                    format!(
                        "{:.4}{}",
                        row.verified_yield_lo,
                        if row.verified { " ok" } else { " NO" }
                    )
                },
            ]
        })
        .collect();
    out += &report::table(
        &[
            "factor",
            "study tol",
            "ST [95 %]",
            "contrib %",
            "wc share",
            "rss share",
            "alone",
            "joint",
            "weighted",
            "verified lo",
        ],
        &rows,
    );
    let verdict = |v: &Option<gyrotol::analysis::allocation::Verification>| match v {
        Some(v) => format!(
            "yield {:.5} [{:.5}, {:.5}] over {} new samples: {}",
            v.yield_,
            v.yield_lo,
            v.yield_hi,
            v.samples,
            if v.verified {
                "verified"
            } else {
                "NOT verified"
            }
        ),
        None => "not reachable".into(),
    };
    out += &format!(
        "\n\njoint: every allocated tolerance × {:.3}; {}\n",
        a.joint.scale,
        verdict(&a.verify_joint)
    );
    let weights: Vec<String> = r
        .plan
        .random
        .iter()
        .zip(&a.weights)
        .zip(&a.allocated)
        .filter(|(_, &on)| on)
        .map(|((f, w), _)| format!("{} {w}", f.factor.key()))
        .collect();
    out += &format!(
        "cost-weighted (weights: {}): {}\n",
        weights.join(", "),
        verdict(&a.verify_weighted)
    );
    let l = &s.linearized;
    out += &format!(
        "linearized: worst case {:.4} at {} Hz vs Monte Carlo max {:.4} (×{:.2}); RSS {:.4} at {} Hz vs Monte Carlo p{} {:.4} (×{:.2})",
        l.worst_case,
        l.worst_case_frequency_hz,
        l.monte_carlo_max,
        l.worst_case / l.monte_carlo_max,
        l.rss,
        l.rss_frequency_hz,
        s.probability,
        l.monte_carlo_quantile,
        l.rss / l.monte_carlo_quantile
    );
    out
}

fn parse_samples(text: &str) -> anyhow::Result<Samples> {
    if text == "auto" {
        return Ok(Samples::Auto {
            half_width: 1e-3,
            max: 100_000_000,
        });
    }
    let n: f64 = text.parse().map_err(|_| {
        Error::invalid(
            "command line",
            "--samples",
            text,
            "give a whole number such as 1000000 or 1e6, or \"auto\"",
        )
    })?;
    if !(n >= 1.0 && n.fract() == 0.0 && n < 1.8e19) {
        return Err(Error::invalid(
            "command line",
            "--samples",
            text,
            "must be a whole number of at least 1",
        )
        .into());
    }
    Ok(Samples::Fixed(n as u64))
}

pub fn parse_backend(text: &str) -> anyhow::Result<BackendName> {
    match text {
        "auto" => Ok(BackendName::Auto),
        "gpu" => Ok(BackendName::Gpu),
        "cpu" => Ok(BackendName::Cpu),
        _ => Err(Error::invalid(
            "command line",
            "--backend",
            text,
            "must be auto, gpu or cpu",
        )
        .into()),
    }
}

fn parse_design(text: &str) -> anyhow::Result<DesignName> {
    match text {
        "mc" => Ok(DesignName::Mc),
        "lhs" => Ok(DesignName::Lhs),
        "sobol" => Ok(DesignName::Sobol),
        _ => {
            Err(Error::invalid("command line", "--design", text, "must be mc, lhs or sobol").into())
        }
    }
}

fn monte_carlo_report(study: &Study, r: &McResult, s: &Summary) -> String {
    let b = &s.band_worst;
    let unit = if s.metric_unit == "1" {
        String::new()
    } else {
        format!(" {}", s.metric_unit)
    };
    let mut out = format!(
        "{}: {} samples ({}, seed {}), {} frequencies, {:.1} s on {} [{}] ({:.3e} evaluations/s)\n\n",
        study.name,
        s.samples,
        format!("{:?}", s.design).to_lowercase(),
        s.seed,
        s.frequencies,
        s.elapsed_s,
        s.backend,
        s.adapter.name,
        s.evals_per_s
    );
    out += &format!(
        "headline: worst {} error over {}–{} Hz\n  yield P(error ≤ {}{unit}) = {:.5}  [{:.5}, {:.5}] (95 %), required {}: {}\n",
        s.metric,
        s.band_hz[0],
        s.band_hz[1],
        s.max_error,
        b.yield_,
        b.yield_lo,
        b.yield_hi,
        s.probability,
        if s.pass { "PASS" } else { "FAIL" }
    );
    out += &format!(
        "  p50 {:.4}  p95 {:.4}  p99 {:.4}  p99.73 {:.4}  max {:.4}{unit}\n\n",
        b.p50, b.p95, b.p99, b.p99_73, b.max
    );
    let mut order: Vec<usize> = (0..r.plan.freqs.len())
        .filter(|&i| r.plan.in_band[i])
        .collect();
    order.sort_by(|&a, &b| {
        let ya = r.acc.frequencies[a].yield_interval().0;
        let yb = r.acc.frequencies[b].yield_interval().0;
        ya.total_cmp(&yb).then(
            r.acc.frequencies[b]
                .quantile(0.9973)
                .total_cmp(&r.acc.frequencies[a].quantile(0.9973)),
        )
    });
    let rows: Vec<Vec<String>> = order
        .iter()
        .take(5)
        .map(|&i| {
            let a = &r.acc.frequencies[i];
            let (y, lo, hi) = a.yield_interval();
            vec![
                format!("{:.2}", r.plan.freqs[i]),
                format!("{:.4}", a.quantile(0.5)),
                format!("{:.4}", a.quantile(0.9973)),
                format!("{:.4}", a.max()),
                format!("{y:.5}"),
                format!("[{lo:.5}, {hi:.5}]"),
            ]
        })
        .collect();
    out += "worst frequencies in the band\n";
    out += &report::table(
        &["freq Hz", "p50", "p99.73", "max", "yield", "95 % interval"],
        &rows,
    );
    out
}

fn point_command(args: PointArgs) -> anyhow::Result<()> {
    let mut study = match &args.study {
        Some(path) => Study::load(path)?,
        None => Study::default_point(),
    };
    let flags: [(Factor, &str, &Option<String>); 13] = [
        (Factor::Phi, "--phi", &args.phi),
        (Factor::D, "--d", &args.d),
        (Factor::Psi, "--psi", &args.psi),
        (Factor::Alpha1, "--alpha1", &args.alpha1),
        (Factor::Alpha2, "--alpha2", &args.alpha2),
        (Factor::Kappa, "--kappa", &args.kappa),
        (Factor::Tau, "--tau", &args.tau),
        (Factor::Dz, "--dz", &args.dz),
        (Factor::SigmaZ, "--sigma-z", &args.sigma_z),
        (Factor::Q, "--q", &args.q),
        (Factor::SigmaQ, "--sigma-q", &args.sigma_q),
        (Factor::Eta, "--eta", &args.eta),
        (Factor::SigmaEta, "--sigma-eta", &args.sigma_eta),
    ];
    for (factor, flag, value) in flags {
        let Some(text) = value else { continue };
        if let Some(other) = factor.alternative() {
            if flags.iter().any(|(f, _, v)| *f == other && v.is_some()) {
                return Err(Error::invalid(
                    "command line",
                    flag,
                    text,
                    format!(
                        "give --{} or {flag}, not both",
                        other.key().replace('_', "-")
                    ),
                )
                .into());
            }
        }
        let q = units::parse(text, factor.kind())
            .map_err(|e| Error::invalid("command line", flag, text, e.to_string()))?;
        if factor == Factor::D && q.si < 0.0 {
            return Err(Error::invalid(
                "command line",
                flag,
                text,
                "d is a distance and must not be negative",
            )
            .into());
        }
        if factor == Factor::Kappa && q.si <= -1.0 {
            return Err(Error::invalid(
                "command line",
                flag,
                text,
                "the reference gain 1 + kappa must stay positive",
            )
            .into());
        }
        gyrotol::model::validity::factor(factor)
            .check(q.si)
            .map_err(|reason| Error::invalid("command line", flag, text, reason))?;
        study
            .defects
            .set(factor, Distribution::constant(q.si), text.clone());
    }
    if let Some(text) = &args.amplitude {
        let q = units::parse(text, Kind::AngularRate)
            .map_err(|e| Error::invalid("command line", "--amplitude", text, e.to_string()))?;
        gyrotol::model::validity::AMPLITUDE
            .check(q.si)
            .map_err(|reason| Error::invalid("command line", "--amplitude", text, reason))?;
        study.bench.amplitude = q.si;
    }
    if let Some(text) = &args.freq {
        study.grid = parse_freq(text)?;
    }
    let random: Vec<&str> = study
        .defects
        .random()
        .iter()
        .map(|d| d.factor.key())
        .collect();
    if !random.is_empty() {
        eprintln!(
            "note: {} vary in the study; point uses their nominal values",
            random.join(", ")
        );
    }
    let factors = study.defects.nominal(&study.gyro);
    let rows = point::evaluate(&study.gyro, &study.bench, &factors, &study.grid);
    point::check_finite(&rows)?;
    println!("{}", point_table(&rows, 12));
    if let Some(out) = &args.out {
        if out.exists() && !args.force {
            return Err(Error::OutputExists {
                dir: out.parent().map(PathBuf::from).unwrap_or_default(),
                file: out.display().to_string(),
            }
            .into());
        }
        point::table(&rows)
            .write(out)
            .with_context(|| format!("writing {}", out.display()))?;
        println!("wrote {} rows to {}", rows.len(), out.display());
    }
    Ok(())
}

fn parse_freq(text: &str) -> anyhow::Result<Vec<f64>> {
    let bad = |reason: &str| Error::invalid("command line", "--freq", text, reason.to_string());
    let hz = |s: &str| -> Result<f64, Error> {
        let s = s.trim();
        let v = match s.parse::<f64>() {
            Ok(v) => v,
            Err(_) => {
                units::parse(s, Kind::Frequency)
                    .map_err(|e| Error::invalid("command line", "--freq", text, e.to_string()))?
                    .si
            }
        };
        if v.is_nan() || v <= 0.0 {
            return Err(bad(
                "every frequency must be above 0 Hz (W_y0 vanishes at 0 Hz)",
            ));
        }
        gyrotol::model::validity::FREQUENCY
            .check(v)
            .map_err(|reason| bad(&reason))
    };
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() >= 3 {
        let (start, stop) = (hz(parts[0])?, hz(parts[1])?);
        let points: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad("POINTS must be a whole number"))?;
        if points == 0 || points > 1_000_000 || stop < start || (points == 1 && stop != start) {
            return Err(bad(
                "use START:STOP:POINTS with 0 < START ≤ STOP and 1 ≤ POINTS ≤ 1000000",
            )
            .into());
        }
        let log = match parts.get(3).map(|s| s.trim()) {
            None | Some("lin") | Some("linear") => false,
            Some("log") => true,
            Some(_) => return Err(bad("the fourth field is the spacing: lin or log").into()),
        };
        let sq = |s: f64, e: f64, n| {
            if log {
                gyrotol::study::grid::logarithmic(s, e, n)
            } else {
                gyrotol::study::grid::linear(s, e, n)
            }
        };
        return Ok(sq(start, stop, points));
    }
    if parts.len() == 2 {
        return Err(bad("use START:STOP:POINTS or a comma-separated list").into());
    }
    let mut list = text
        .split(',')
        .map(hz)
        .collect::<Result<Vec<f64>, Error>>()?;
    list.sort_by(f64::total_cmp);
    list.dedup();
    Ok(list)
}

fn point_table(rows: &[PointRow], max_rows: usize) -> String {
    let step = rows.len().div_ceil(max_rows).max(1);
    let mut picked: Vec<&PointRow> = rows.iter().step_by(step).collect();
    if let Some(last) = rows.last() {
        if !std::ptr::eq(*picked.last().unwrap_or(&last), last) {
            picked.push(last);
        }
    }
    let cells: Vec<Vec<String>> = picked
        .iter()
        .map(|r| {
            vec![
                format!("{}", r.freq_hz),
                format!("{:.4}", r.w_y0.norm()),
                format!("{:.4e}", r.err_complex),
                format!("{:.4e}", r.err_magnitude),
                format!("{:.4}", r.err_phase_deg),
                format!("{:.4}", r.drift_deg_h),
            ]
        })
        .collect();
    let mut out = report::table(
        &[
            "freq Hz",
            "|W_y0|",
            "err_complex",
            "err_magnitude",
            "err_phase deg",
            "drift deg/h",
        ],
        &cells,
    );
    if picked.len() < rows.len() {
        out.push_str(&format!(
            "\n({} of {} frequencies shown; --out FILE writes all)",
            picked.len(),
            rows.len()
        ));
    }
    out
}
