//! The gyrotol command line: parse, call the library, print for people.

use clap::Parser;
use cli::flags::{self as command_line, PointFlags, RunFlags};
use cli::{
    BenchArgs, Cli, Command, CompareArgs, FitArgs, MergeArgs, PointArgs, ReduceArgs, RunArgs,
    SelftestArgs, SimulateArgs,
};
use gyrotol::analysis::point;
use gyrotol::engine::gpu::device;
use gyrotol::engine::{select, timing};
use gyrotol::model::factors::Factor;
use gyrotol::output::notice::Notice;
use gyrotol::output::{console, describe};
use gyrotol::run::{RunOptions, RunReport};
use gyrotol::study::Samples;
use gyrotol::{Error, Study};
use std::path::Path;
use std::process::ExitCode;

mod cli;

// What gyrotol prints for people, with control characters made visible: a
// file name holding an escape sequence cannot redraw the terminal.
macro_rules! say {
    ($($t:tt)*) => { println!("{}", gyrotol::output::notice::printable(&format!($($t)*))) };
}
macro_rules! say_part {
    ($($t:tt)*) => { print!("{}", gyrotol::output::notice::printable(&format!($($t)*))) };
}
macro_rules! say_err {
    ($($t:tt)*) => { eprintln!("{}", gyrotol::output::notice::printable(&format!($($t)*))) };
}

fn main() -> ExitCode {
    // Before any thread starts: std::env::set_var races with readers elsewhere.
    device::quiet_window_system_probe();
    quiet_on_closed_pipe();
    gyrotol::output::notice::set_sink(|n| match n {
        Notice::Note(text) => say_err!("note: {text}"),
        Notice::Warning(text) => say_err!("warning: {text}"),
        Notice::Step(text) => say_err!("{text}"),
    });
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { study } => check(&study),
        Command::Point(args) => point_command(*args),
        Command::Run(args) => run_command(args),
        Command::Simulate(args) => simulate_command(args),
        Command::Reduce(args) => reduce_command(args),
        Command::Fit(args) => fit_command(args),
        Command::Merge(args) => merge_command(args),
        Command::Compare(args) => compare_command(args),
        Command::Bench(args) => bench_command(args),
        Command::Devices => devices_command(),
        Command::Selftest(args) => selftest_command(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let (message, code) = cli::errors::report(&e);
            say_err!("error: {message}");
            ExitCode::from(code)
        }
    }
}

/// `gyrotol run … | head` ends quietly when the reader goes, as Unix tools do,
/// instead of panicking in println!. Results are published before anything is
/// printed, and a run killed earlier leaves what the next run cleans up.
fn quiet_on_closed_pipe() {
    #[cfg(target_os = "linux")]
    // SAFETY: restoring a signal's default disposition, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn simulate_command(args: SimulateArgs) -> anyhow::Result<()> {
    gyrotol::output::interrupt::install();
    // Both paths are checked before anything is computed.
    command_line::out_file(&args.out)?;
    gyrotol::output::files::check_out_file(&args.out, args.force)?;
    let truth = gyrotol::output::record::truth_path(&args.out);
    if truth.exists() && !args.force {
        return Err(Error::FileExists { path: truth }.into());
    }
    if let Some(series) = &args.time_series {
        if series == &args.out || series == &truth {
            return Err(Error::invalid(
                "command line",
                "--time-series",
                series.display().to_string(),
                "is the record's own file (--out) or its truth: give the series a name of its own",
            )
            .into());
        }
        command_line::out_file_of("--time-series", series)?;
        gyrotol::output::files::check_out_file(series, args.force)?;
    }
    let study = Study::load(&args.study)?;
    let sample_rate = match (&args.time_series, study.measurement.sample_rate) {
        (Some(_), None) => {
            return Err(Error::invalid(
                "--time-series",
                "bench.sample_rate",
                "(missing)",
                format!(
                    "a time series is sampled at the bench's rate: give [bench] sample_rate in {}",
                    args.study.display()
                ),
            )
            .into())
        }
        (Some(_), Some(_)) if study.measurement.dwell.is_none() => {
            return Err(Error::invalid(
                "--time-series",
                "bench.dwell",
                "(missing)",
                format!(
                    "a time series lasts the dwell at each frequency: give [bench] dwell in {}",
                    args.study.display()
                ),
            )
            .into())
        }
        (_, rate) => rate,
    };
    warn(&study);
    let seed = args.seed.unwrap_or(study.sampling.seed);
    let s = gyrotol::analysis::simulate::simulate(&study, seed, args.nominal)?;
    gyrotol::output::record::write_simulated(&args.out, &s.record, &s.truth)?;
    if let (Some(series), Some(rate)) = (&args.time_series, sample_rate) {
        gyrotol::output::record::write_series(series, &s.record, rate)?;
        say!(
            "wrote {}: the time series at {} Hz",
            series.display(),
            gyrotol::units::plain(rate)
        );
    }
    say!(
        "{} frequencies of {} ({}, seed {seed}){}",
        s.record.rows.len(),
        study.name,
        if args.nominal {
            "factors at their nominal values"
        } else {
            "factors drawn once"
        },
        if study.measurement.is_noisy() {
            ", with the measurement noise of each dwell"
        } else {
            ", noiseless"
        }
    );
    say!("wrote {} and {}", args.out.display(), truth.display());
    Ok(())
}

fn reduce_command(args: ReduceArgs) -> anyhow::Result<()> {
    gyrotol::output::interrupt::install();
    let study = Study::load(&args.study)?;
    let record = gyrotol::record::BenchRecord::read(&args.record)?;
    warn(&study);
    let reduced = gyrotol::run::reduce_record(
        &record,
        &args.record,
        &study,
        &args.out,
        args.force,
        ("--out", &command_line::FLAGS),
    )?;
    for w in &reduced.warnings {
        say_err!("warning: {w}");
    }
    say!("{}", console::reduce_report(&reduced));
    say!("wrote the results in {}", args.out.display());
    Ok(())
}

fn fit_command(args: FitArgs) -> anyhow::Result<()> {
    use gyrotol::analysis::fit;
    gyrotol::output::interrupt::install();
    let record = gyrotol::record::BenchRecord::read(&args.record)?;
    let shown = args.record.display().to_string();
    let study = match &args.study {
        Some(path) => Study::load(path)?,
        None => fit::study_of_header(&record, &shown)?,
    };
    warn(&study);
    let parameters = match &args.parameters {
        Some(list) => fit::parameters::parse(list, &study)?,
        None => fit::parameters::default_parameters(&study),
    };
    let fitted = gyrotol::run::fit_record(
        &record,
        &args.record,
        &study,
        &fit::FitRequest {
            parameters,
            max_iterations: args.max_iterations,
        },
        &args.out,
        args.force,
        ("--out", &command_line::FLAGS),
    )?;
    say!("{}", console::fit_report(&fitted));
    for w in &fitted.warnings {
        say_err!("warning: {w}");
    }
    say!(
        "wrote {} in {}",
        gyrotol::output::fit::FILES.join(", "),
        args.out.display()
    );
    Ok(())
}

fn compare_command(args: CompareArgs) -> anyhow::Result<()> {
    use gyrotol::analysis::compare;
    let a = compare::load(&args.run_a)?;
    let b = compare::load(&args.run_b)?;
    // Named from the runs' own directories (`.` or `A/` name none), beside A.
    let real = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (a_dir, b_dir) = (real(&args.run_a), real(&args.run_b));
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into())
    };
    let out = args.out.unwrap_or_else(|| {
        let parent = a_dir.parent().unwrap_or(Path::new("."));
        parent.join(format!("compare-{}-vs-{}", name(&a_dir), name(&b_dir)))
    });
    let c = compare::compare(a, b)?;
    let named = "the comparison's directory: --out, or compare-A-vs-B beside run A";
    let files =
        gyrotol::output::compare::write(&out, &c, args.force, (&command_line::FLAGS, named))?;
    say_part!("{}", c.text());
    say!("wrote {} into {}", files.join(", "), out.display());
    Ok(())
}

/// Say on stderr what the study asks that gyrotol does differently.
fn warn(study: &Study) {
    for w in study.all_warnings() {
        say_err!("warning: {w}");
    }
}

fn check(path: &Path) -> anyhow::Result<()> {
    let study = Study::load(path)?;
    gyrotol::run::preflight(&study)?;
    if let Some(reason) = gyrotol::output::publish::refusal(&study.outputs.dir) {
        return Err(Error::invalid(
            path.display().to_string(),
            "outputs.dir",
            study.outputs.dir.display().to_string(),
            reason,
        )
        .into());
    }
    warn(&study);
    say_part!("{}", describe::describe(&study));
    say!("ok: {} is valid", path.display());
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
        overridden: applied.overridden,
        threads: applied.threads,
        backend: None,
        checkpoint: command_line::checkpoint(args.checkpoint.as_deref().unwrap_or("60s"))?,
        resume: args.resume,
        named: command_line::RUN_OUT,
        names: command_line::FLAGS,
    };
    if let Some(text) = &args.shard {
        let shard = command_line::shard(text)?;
        if args.resume {
            return Err(Error::invalid(
                command_line::LOCATION,
                "--resume",
                "(given)",
                "a shard is rerun whole, not resumed: drop --resume",
            )
            .into());
        }
        if options.checkpoint.is_some() && args.checkpoint.is_some() {
            say_err!(
                "warning: --checkpoint is ignored with --shard: a shard keeps no checkpoint; \
                 one that stops is rerun whole"
            );
        }
        let path = gyrotol::run::run_shard(&study, &options, shard)?;
        say!(
            "shard {}/{}: wrote {}; `gyrotol merge` writes the tables once every shard is done",
            shard.0,
            shard.1,
            path.display()
        );
        return Ok(());
    }
    let report = gyrotol::run::run(&study, &options)?;
    // `--backend auto` may pick a GPU, which has no use for --threads.
    let ran_on = match &report {
        RunReport::MonteCarlo { summary, .. } => summary.backend.as_str(),
        RunReport::Allocate { report, .. } => report.summary.backend.as_str(),
        _ => "cpu",
    };
    if options.threads.is_some() && ran_on == "gpu" {
        say_err!("warning: --threads sets CPU threads; the run used the gpu backend, which does not use them");
    }
    for w in console::warnings(&report) {
        say_err!("warning: {w}");
    }
    say!("{}", console::render(&study, &report));
    Ok(())
}

fn point_command(args: PointArgs) -> anyhow::Result<()> {
    // A signal while the grid is computed is reported, as one while writing is.
    gyrotol::output::interrupt::install();
    // The output path is checked before anything is computed.
    if let Some(out) = &args.out {
        command_line::out_file(out)?;
        gyrotol::output::files::check_out_file(out, args.force)?;
    }
    let study = match &args.study {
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
    let study = PointFlags {
        factors: flags
            .iter()
            .filter_map(|(f, flag, v)| v.as_deref().map(|v| (*f, *flag, v)))
            .collect(),
        amplitude: args.amplitude.as_deref(),
        freq: args.freq.as_deref(),
        reduction: args.reduction.as_deref(),
        calibration: args.calibration.as_deref(),
    }
    .apply(&study)?;
    warn(&study);
    for note in point::unused_inputs(&study) {
        say_err!("note: {note}");
    }
    gyrotol::output::test_hook::pause_at("point:evaluate");
    let rows = point::of_study(&study);
    point::check_finite(&rows)?;
    if let Some(phi) = point::phi_hat(
        &study.gyro,
        &study.bench,
        &study.defects.nominal(&study.gyro),
        study.reduction.calibration(),
    ) {
        say!(
            "{}",
            console::phi_hat_line(phi, study.reduction.calibration())
        );
    }
    say!("{}", console::point_table(&rows, 12));
    if let Some(out) = &args.out {
        gyrotol::run::write_point(&study, &rows, out, args.force)?;
        say!("wrote {} rows to {}", rows.len(), out.display());
    }
    Ok(())
}

fn bench_command(args: BenchArgs) -> anyhow::Result<()> {
    let study = match (&args.study, &args.shape) {
        (Some(p), _) => Study::load(p)?,
        (None, shape) => {
            let name = shape.as_deref().unwrap_or("main");
            let Some((path, text)) = timing::shape(name) else {
                let names: Vec<&str> = timing::SHAPES.iter().map(|s| s.0).collect();
                return Err(Error::invalid(
                    command_line::LOCATION,
                    "--shape",
                    name,
                    format!("no such shape (built in: {})", names.join(", ")),
                )
                .into());
            };
            Study::parse(text, &format!("{path} (built in)"), name)?
        }
    };
    use gyrotol::study::StudyKind;
    if !matches!(study.kind, StudyKind::MonteCarlo | StudyKind::Allocate) {
        let path = args
            .study
            .as_deref()
            .map_or("".into(), |p| p.display().to_string());
        return Err(Error::invalid(
            path,
            "study.kind",
            study.kind.name(),
            "bench times the evaluations of a monte_carlo or allocate study; name one with --study",
        )
        .into());
    }
    if args.repeat == 0 {
        return Err(Error::invalid(
            command_line::LOCATION,
            "--repeat",
            "0",
            "time at least one run",
        )
        .into());
    }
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
    let report = timing::time(&study, backend.as_ref(), samples, args.repeat)?;
    say!("{}", console::bench_report(&report));
    Ok(())
}

fn merge_command(args: MergeArgs) -> anyhow::Result<()> {
    let options = RunOptions {
        out_dir: Some(args.out),
        force: args.force,
        quiet: true,
        named: "the merged run's directory: --out",
        names: command_line::FLAGS,
        ..RunOptions::default()
    };
    let (study, report) = gyrotol::run::merge(&args.dirs, &options, args.mixed_backends)?;
    for w in console::warnings(&report) {
        say_err!("warning: {w}");
    }
    say!("{}", console::render(&study, &report));
    Ok(())
}

fn devices_command() -> anyhow::Result<()> {
    let adapters: Vec<_> = device::adapters().iter().map(device::summarize).collect();
    say!("{}", console::devices_table(&adapters));
    Ok(())
}

fn selftest_command(args: SelftestArgs) -> anyhow::Result<()> {
    use gyrotol::engine::cpu::SimdLevel;
    use gyrotol::engine::gpu::device::{GpuContext, Selection};
    use gyrotol::engine::gpu::GpuBackend;
    use gyrotol::engine::Backend;
    use gyrotol::selftest::{self, Subject};
    use gyrotol::study::BackendName;
    let choice = command_line::backend(&args.backend)?;
    // auto: a hardware GPU that is there but will not open is what a selftest
    // is for, so that is an error, not a quiet fall back to the CPU.
    let gpu = match choice {
        BackendName::Cpu => None,
        BackendName::Gpu => Some(GpuContext::acquire(Selection::Any)?.ok_or(Error::NoGpuAdapter)?),
        BackendName::Auto => GpuContext::acquire(Selection::Hardware)?,
    };
    let gpu = gpu.map(GpuBackend::new);
    let subject = match &gpu {
        Some(g) => Subject::Gpu(g),
        None => Subject::Cpu,
    };
    let checks = selftest::count(&subject);
    match &gpu {
        Some(g) => {
            let info = g.info();
            say!(
                "selftest: the GPU ({}, {}, {}) against the CPU backend (f64): {checks} checks on built-in studies",
                info.name, info.device_type, info.driver
            );
        }
        None => {
            let why = if choice == BackendName::Auto {
                let software = device::adapters().len();
                if software > 0 {
                    " (auto: no hardware GPU; --backend gpu checks the software adapter)"
                } else {
                    " (auto: wgpu finds no GPU adapter)"
                }
            } else {
                ""
            };
            say!(
                "selftest: the CPU backend ({} code) against the f64 model evaluated sample by sample, and \
                 against its own baseline code on one thread{why}: {checks} checks",
                SimdLevel::detect().name()
            );
        }
    }
    say!("{}\n", console::selftest_legend());
    let results = selftest::run(&subject, &mut |r| say!("{}", console::selftest_line(r)));
    say!("{}", console::selftest_summary(&results));
    if results.iter().all(|r| r.passed()) {
        Ok(())
    } else {
        anyhow::bail!("selftest: some checks failed (above)")
    }
}
