//! The command line's arguments (the binary's, not the library's): what each
//! command takes, for clap; their values are read and checked, against the
//! study they apply to, in `flags`.

pub mod errors;
pub mod flags;

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "gyrotol",
    version,
    about = "Tolerances for the bench test of a DTG rate sensor's dynamic error"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Validate a study file and print what it would compute.
    Check { study: PathBuf },
    /// Evaluate one combination of factors across a frequency grid.
    Point(Box<PointArgs>),
    /// Run a study and write its files (or one shard's part file).
    Run(RunArgs),
    /// Write what a bench would record for a study's gyro and installation
    /// (drawn once, with its noise), and the truth beside it.
    Simulate(SimulateArgs),
    /// Reduce a bench record under a study: the measured dynamic error per
    /// frequency with its correction and uncertainty.
    Reduce(ReduceArgs),
    /// Fit the installed unit to its bench record: the loop's parameters and
    /// φ with their uncertainties and correlations, and fitted.toml, the
    /// study on the fitted unit.
    Fit(FitArgs),
    /// Merge the part files of a sharded run into the files one run writes.
    Merge(MergeArgs),
    /// Compare two Monte Carlo runs of studies with the same grid and specs.
    Compare(CompareArgs),
    /// Time a backend on the main study's shape (1000 frequencies, seven random factors), or another.
    Bench(BenchArgs),
    /// List the GPU adapters wgpu sees and which one each backend choice would use.
    Devices,
    /// Check this machine's backends on built-in studies: the GPU against the
    /// CPU, the CPU against the f64 model; exit 0 only when every check passes.
    Selftest(SelftestArgs),
}

#[derive(Args)]
pub struct SelftestArgs {
    /// gpu (against the CPU), cpu (against the f64 model), or auto (a
    /// hardware GPU when there is one, else the CPU).
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub backend: String,
}

#[derive(Args)]
pub struct PointArgs {
    /// Study file for the gyro, bench, grid and defects (default: MG-4 on the paper's bench).
    pub study: Option<PathBuf>,
    /// Rotation of the case about the spin axis, e.g. 5deg.
    #[arg(long, allow_hyphen_values = true)]
    pub phi: Option<String>,
    /// Offset of the rotor centre of mass from the oscillation axis, e.g. 1cm.
    #[arg(long, allow_hyphen_values = true)]
    pub d: Option<String>,
    /// Azimuth of that offset, e.g. 90deg.
    #[arg(long, allow_hyphen_values = true)]
    pub psi: Option<String>,
    /// Tilt of the spin axis about x, e.g. 10arcmin.
    #[arg(long, allow_hyphen_values = true)]
    pub alpha1: Option<String>,
    /// Tilt of the spin axis about y, e.g. 10arcmin.
    #[arg(long, allow_hyphen_values = true)]
    pub alpha2: Option<String>,
    /// Gain error of the bench reference, e.g. 0.1%.
    #[arg(long, allow_hyphen_values = true)]
    pub kappa: Option<String>,
    /// Delay of the bench reference, e.g. 1ms.
    #[arg(long, allow_hyphen_values = true)]
    pub tau: Option<String>,
    /// Pendulosity Δz, e.g. 0.37um.
    #[arg(long, allow_hyphen_values = true)]
    pub dz: Option<String>,
    /// Drift sensitivity from pendulosity, e.g. 15deg/h/g.
    #[arg(long = "sigma-z", allow_hyphen_values = true)]
    pub sigma_z: Option<String>,
    /// Quadrature coefficient q, e.g. 0.37um.
    #[arg(long, allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Drift sensitivity from quadrature, e.g. 15deg/h/g.
    #[arg(long = "sigma-q", allow_hyphen_values = true)]
    pub sigma_q: Option<String>,
    /// Anisoelasticity η, e.g. 0.01um/N.
    #[arg(long, allow_hyphen_values = true)]
    pub eta: Option<String>,
    /// Drift sensitivity from anisoelasticity, e.g. 2deg/h/g^2.
    #[arg(long = "sigma-eta", allow_hyphen_values = true)]
    pub sigma_eta: Option<String>,
    /// Bench amplitude Ω0, e.g. 50deg/s.
    #[arg(long, allow_hyphen_values = true)]
    pub amplitude: Option<String>,
    /// Frequencies: START:STOP:POINTS (Hz, linear; add :log for log spacing) or a list 10,20,40.
    #[arg(long, allow_hyphen_values = true)]
    pub freq: Option<String>,
    /// Data reduction: direct (the paper's estimate) or axis_corrected.
    #[arg(long)]
    pub reduction: Option<String>,
    /// Calibration frequencies of the axis-corrected reduction, e.g. 1Hz or 0.5Hz,1Hz.
    #[arg(long, allow_hyphen_values = true)]
    pub calibration: Option<String>,
    /// Write every row to FILE.parquet or FILE.csv.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct RunArgs {
    pub study: PathBuf,
    /// Output directory (overrides outputs.dir).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite results already in the output directory.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    // allow_hyphen_values: `--samples -1` is a bad value to refuse as such, not an unknown flag.
    /// Samples: a number (1e6 allowed) or "auto"; overrides study.samples.
    #[arg(long, allow_hyphen_values = true)]
    pub samples: Option<String>,
    /// Seed of the draws; overrides study.seed.
    #[arg(long, allow_hyphen_values = true, value_parser = seed)]
    pub seed: Option<u64>,
    /// Design: mc, lhs or sobol; overrides study.design.
    #[arg(long, allow_hyphen_values = true)]
    pub design: Option<String>,
    /// CPU threads (default: all cores).
    #[arg(long, allow_hyphen_values = true, value_parser = threads)]
    pub threads: Option<usize>,
    /// auto (a hardware GPU if present, else the CPU), gpu (any adapter, lavapipe too) or cpu.
    #[arg(long, allow_hyphen_values = true)]
    pub backend: Option<String>,
    /// Evaluate shard K of N (K from 0) of a monte_carlo study and write its part
    /// file into --out; `gyrotol merge` writes the tables.
    #[arg(long, allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// Save a monte_carlo run's state this often, e.g. 60s, 5m or 0.5s; off for
    /// never [default: 60s].
    #[arg(long, allow_hyphen_values = true)]
    pub checkpoint: Option<String>,
    /// Continue a killed monte_carlo run from its checkpoint.
    #[arg(long)]
    pub resume: bool,
}

#[derive(Args)]
pub struct MergeArgs {
    /// Directories holding the part files of one sharded run.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged run's files go.
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite results already in the output directory.
    #[arg(long)]
    pub force: bool,
    /// Merge parts evaluated on different backends (they agree statistically,
    /// not bit for bit).
    #[arg(long)]
    pub mixed_backends: bool,
}

#[derive(Args)]
pub struct SimulateArgs {
    pub study: PathBuf,
    /// The record to write: RECORD.csv or RECORD.parquet (its truth goes to
    /// RECORD.csv.truth.json beside it).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the installation's and the noise's draws (default: the study's).
    #[arg(long, allow_hyphen_values = true, value_parser = seed)]
    pub seed: Option<u64>,
    /// Every random factor at its nominal value (its distribution's centre)
    /// instead of drawn; the noise is still drawn.
    #[arg(long)]
    pub nominal: bool,
    /// Also write the time series the bench would have sampled (at the
    /// study's [bench] sample_rate) to FILE.csv or FILE.parquet.
    #[arg(long)]
    pub time_series: Option<PathBuf>,
    /// Overwrite the record and its truth if they exist.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct ReduceArgs {
    /// The bench record (.csv or .parquet; a table or a time series).
    pub record: PathBuf,
    /// The study the test was planned with: its gyro, bench, reduction,
    /// installation factors and noise.
    #[arg(long)]
    pub study: PathBuf,
    /// The output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite results already in the output directory.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct FitArgs {
    /// The bench record (.csv or .parquet; a table or a time series).
    pub record: PathBuf,
    /// The study the test was planned with (default: the MG-4 on the bench
    /// the record's header states, vertical axis).
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// The output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// The keys to fit, comma-separated (default: the loop's parameters as
    /// the study writes its loop, and phi).
    #[arg(long, allow_hyphen_values = true)]
    pub parameters: Option<String>,
    /// Levenberg–Marquardt iterations before the fit is said not to converge.
    #[arg(long, default_value_t = gyrotol::analysis::fit::DEFAULT_MAX_ITERATIONS, value_parser = iterations)]
    pub max_iterations: usize,
    /// Overwrite results already in the output directory.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct CompareArgs {
    /// The output directory of the first run (A).
    pub run_a: PathBuf,
    /// The output directory of the second run (B).
    pub run_b: PathBuf,
    /// Where compare.parquet, compare.png and compare.html go (default:
    /// compare-A-vs-B beside A).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite an earlier comparison in the output directory.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct BenchArgs {
    /// Study to time (default: the built-in copy of studies/mg4_bench.toml).
    #[arg(long, conflicts_with = "shape")]
    pub study: Option<PathBuf>,
    /// A built-in shape: main, two_specs, axis_corrected, lot or correlated (BENCHMARKS.md).
    #[arg(long, allow_hyphen_values = true)]
    pub shape: Option<String>,
    /// Samples per timed run.
    #[arg(long, default_value = "1048576", allow_hyphen_values = true)]
    pub samples: String,
    /// CPU threads (default: all cores).
    #[arg(long, allow_hyphen_values = true, value_parser = threads)]
    pub threads: Option<usize>,
    /// cpu, gpu or auto.
    #[arg(long, default_value = "cpu", allow_hyphen_values = true)]
    pub backend: String,
    /// Timed repetitions; the best is reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
}

/// `--seed`: a whole number from 0 to 2^64 − 1 (clap's own message names neither).
fn seed(text: &str) -> Result<u64, String> {
    text.trim()
        .parse::<u64>()
        .map_err(|_| "a seed is a whole number from 0 to 2^64 − 1 (18446744073709551615)".into())
}

/// `--max-iterations`: a whole number, 1 or more.
fn iterations(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err("a count of iterations is a whole number, 1 or more".into()),
    }
}

/// `--threads`: a whole number (its range is checked against the cores later).
fn threads(text: &str) -> Result<usize, String> {
    text.trim()
        .parse::<usize>()
        .map_err(|_| "a count of threads is a whole number, 1 or more".into())
}
