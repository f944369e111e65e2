//! The gyrotol command line: parse, call the library, print for people.

use clap::{Args, Parser, Subcommand};
use gyrotol::analysis::point;
use gyrotol::engine::gpu::device;
use gyrotol::engine::{bench, select};
use gyrotol::model::factors::Factor;
use gyrotol::output::{console, report};
use gyrotol::run::{RunOptions, RunReport};
use gyrotol::sampling::distributions::Distribution;
use gyrotol::study::command_line::{self, RunFlags};
use gyrotol::study::Samples;
use gyrotol::units::{self, Kind};
use gyrotol::{Error, Study};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { study } => check(&study),
        Command::Point(args) => point_command(*args),
        Command::Run(args) => run_command(args),
        Command::Bench(args) => bench_command(args),
        Command::Devices => devices_command(),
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
    for w in console::warnings(&report) {
        eprintln!("warning: {w}");
    }
    println!("{}", console::render(&study, &report));
    Ok(())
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
    point::check_finite(&rows)?;
    println!("{}", console::point_table(&rows, 12));
    if let Some(out) = &args.out {
        gyrotol::output::files::check_out_file(out, args.force)?;
        gyrotol::output::point::table(&rows).write(out)?;
        println!("wrote {} rows to {}", rows.len(), out.display());
    }
    Ok(())
}

fn bench_command(args: BenchArgs) -> anyhow::Result<()> {
    let study = match &args.study {
        Some(p) => Study::load(p)?,
        None => Study::parse(
            bench::MAIN_STUDY,
            "studies/mg4_bench.toml (built in)",
            "mg4_bench",
        )?,
    };
    let samples = match command_line::samples(&args.samples, &study.sampling)? {
        Samples::Fixed(n) => n,
        Samples::Auto { .. } => {
            return Err(Error::invalid(
                command_line::LOCATION,
                "--samples",
                &args.samples,
                "bench times a fixed number of samples",
            )
            .into())
        }
    };
    let threads = args.threads.map(command_line::threads).transpose()?;
    // The study's checks on the timed count, blaming --samples.
    let study = RunFlags {
        samples: Some(&args.samples),
        ..RunFlags::default()
    }
    .apply(&study)?
    .study;
    let backend = select::backend(command_line::backend(&args.backend)?, threads)?;
    let report = bench::time(&study, backend.as_ref(), samples, args.repeat)?;
    println!("{}", console::bench_report(&report));
    Ok(())
}

fn devices_command() -> anyhow::Result<()> {
    let adapters: Vec<_> = device::adapters().iter().map(device::summarize).collect();
    println!("{}", console::devices_table(&adapters));
    Ok(())
}
