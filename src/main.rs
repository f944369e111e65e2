//! The gyrotol command line: parse, call the library, print for people.

use clap::{Args, Parser, Subcommand};
use gyrotol::analysis::monte_carlo::{AutoOutcome, McResult};
use gyrotol::analysis::point::{self, PointRow};
use gyrotol::model::factors::Factor;
use gyrotol::output::monte_carlo::Summary;
use gyrotol::output::report;
use gyrotol::run::{RunOptions, RunReport};
use gyrotol::sampling::distributions::Distribution;
use gyrotol::study::command_line::{self, RunFlags};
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
    // allow_hyphen_values: `--samples -1` is a bad value to refuse as such, not an unknown flag.
    /// Samples: a number (1e6 allowed) or "auto"; overrides study.samples.
    #[arg(long, allow_hyphen_values = true)]
    samples: Option<String>,
    /// Seed of the draws; overrides study.seed.
    #[arg(long, allow_hyphen_values = true)]
    seed: Option<u64>,
    /// Design: mc, lhs or sobol; overrides study.design.
    #[arg(long, allow_hyphen_values = true)]
    design: Option<String>,
    /// CPU threads (default: all cores).
    #[arg(long, allow_hyphen_values = true)]
    threads: Option<usize>,
    /// auto (a hardware GPU if present, else the CPU), gpu (any adapter, lavapipe too) or cpu.
    #[arg(long, allow_hyphen_values = true)]
    backend: Option<String>,
}

#[derive(Args)]
struct BenchArgs {
    /// Study to time (default: the built-in copy of studies/mg4_bench.toml).
    #[arg(long)]
    study: Option<PathBuf>,
    /// Samples per timed run.
    #[arg(long, default_value = "1048576", allow_hyphen_values = true)]
    samples: String,
    /// CPU threads (default: all cores).
    #[arg(long, allow_hyphen_values = true)]
    threads: Option<usize>,
    /// cpu, gpu or auto.
    #[arg(long, default_value = "cpu", allow_hyphen_values = true)]
    backend: String,
    /// Timed repetitions; the best is reported.
    #[arg(long, default_value_t = 3)]
    repeat: u32,
}

fn main() -> ExitCode {
    // Before any thread starts: std::env::set_var races with readers elsewhere.
    quiet_window_system_probe();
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
            eprintln!("error: {e:#}{}", hint(&e));
            // User input errors exit 2; failures while computing or writing exit 1.
            let user_error = match e.downcast_ref::<Error>() {
                Some(Error::Output { .. } | Error::Gpu(_) | Error::NoGpuAdapter) => false,
                Some(_) => true,
                None => false,
            };
            ExitCode::from(if user_error { 2 } else { 1 })
        }
    }
}

/// What the user can do about an engine error, in the CLI's flag names.
fn hint(e: &anyhow::Error) -> &'static str {
    match e.downcast_ref::<Error>() {
        Some(Error::NoGpuAdapter) => "; use --backend cpu or auto",
        _ => "",
    }
}

/// Mesa's Vulkan drivers print "XDG_RUNTIME_DIR is invalid" on every start when
/// the variable is unset (headless machines, CI); a private directory quiets them.
/// Call only while the process has one thread.
fn quiet_window_system_probe() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    // One directory per user, reused across runs.
    let uid = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .and_then(|l| l.split_whitespace().nth(1).map(String::from))
        })
        .unwrap_or_else(|| "user".into());
    let dir = std::env::temp_dir().join(format!("gyrotol-runtime-{uid}"));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

/// Say on stderr what the study asks that gyrotol does differently.
fn warn(study: &Study) {
    for w in &study.warnings {
        eprintln!("warning: {w}");
    }
}

fn check(path: &Path) -> anyhow::Result<()> {
    let study = Study::load(path)?;
    warn(&study);
    print!("{}", report::describe(&study));
    println!("ok: {} is valid", path.display());
    Ok(())
}

fn run_command(args: RunArgs) -> anyhow::Result<()> {
    let study = Study::load(&args.study)?;
    let applied = RunFlags {
        samples: args.samples.as_deref(),
        seed: args.seed,
        design: args.design.as_deref(),
        backend: args.backend.as_deref(),
        threads: args.threads,
    }
    .apply(&study)?;
    let study = applied.study;
    warn(&study);
    let options = RunOptions {
        out_dir: args.out,
        force: args.force,
        quiet: args.quiet,
        sampling: Default::default(),
        threads: applied.threads,
        backend: None,
    };
    let report = gyrotol::run::run(&study, &options)?;
    // `--backend auto` may pick a GPU, which has no use for --threads.
    let ran_on = match &report {
        RunReport::MonteCarlo { summary, .. } => summary.backend.as_str(),
        RunReport::Allocate { report, .. } => report.summary.backend.as_str(),
        _ => "cpu",
    };
    if options.threads.is_some() && ran_on == "gpu" {
        eprintln!("warning: --threads sets CPU threads; the run used the gpu backend, which does not use them");
    }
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
            warn_auto(report.summary.baseline_auto.as_ref());
            println!("wrote {} in {}", files.join(", "), dir.display());
        }
        RunReport::MonteCarlo {
            dir,
            files,
            result,
            summary,
        } => {
            println!("{}", monte_carlo_report(&study, &result, &summary));
            warn_auto(summary.auto.as_ref());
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
        "at the study's tolerances: yield {:.5} [{:.5}, {:.5}] over {} samples\n",
        s.baseline.yield_, s.baseline.yield_lo, s.baseline.yield_hi, s.baseline_samples
    );
    out += &auto_line(s.baseline_auto.as_ref());
    out += "\n";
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

/// How a `samples = "auto"` run ended, one line; empty for a fixed count.
fn auto_line(auto: Option<&AutoOutcome>) -> String {
    match auto {
        None => String::new(),
        Some(a) if a.reached => format!(
            "  auto: 95 % half-width {:.2e} ≤ target {:.2e} after {} samples\n",
            a.achieved_half_width, a.target_half_width, a.samples
        ),
        Some(a) => format!(
            "  auto: TARGET NOT REACHED: 95 % half-width {:.2e} > target {:.2e} after {} samples, the study's max_samples ({})\n",
            a.achieved_half_width, a.target_half_width, a.samples, a.max_samples
        ),
    }
}

/// The stderr warning of an automatic run that stopped at max_samples.
fn warn_auto(auto: Option<&AutoOutcome>) {
    if let Some(a) = auto.filter(|a| !a.reached) {
        eprintln!(
            "warning: samples = \"auto\" stopped at max_samples = {} with the headline yield's 95 % half-width {:.2e}, above its target {:.2e}",
            a.max_samples, a.achieved_half_width, a.target_half_width
        );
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
        "  p50 {:.4}  p95 {:.4}  p99 {:.4}  p99.73 {:.4}  max {:.4}{unit}\n",
        b.p50, b.p95, b.p99, b.p99_73, b.max
    );
    out += &auto_line(s.auto.as_ref());
    out += "\n";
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
    warn(&study);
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
        study
            .defects
            .set(factor, Distribution::constant(q.si), text.clone());
    }
    if let Some(text) = &args.amplitude {
        let q = units::parse(text, Kind::AngularRate)
            .map_err(|e| Error::invalid("command line", "--amplitude", text, e.to_string()))?;
        if q.si <= 0.0 {
            return Err(
                Error::invalid("command line", "--amplitude", text, "must be positive").into(),
            );
        }
        study.bench.amplitude = q.si;
    }
    if let Some(text) = &args.freq {
        study.grid = command_line::freq(text)?;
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
    println!("{}", point_table(&rows, 12));
    if let Some(out) = &args.out {
        gyrotol::output::files::check_out_file(out, args.force)?;
        point::table(&rows).write(out)?;
        println!("wrote {} rows to {}", rows.len(), out.display());
    }
    Ok(())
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
