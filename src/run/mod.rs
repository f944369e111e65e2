//! Running a study: stage the output directory, compute, write its files, publish.

use crate::analysis::allocation;
use crate::analysis::monte_carlo::{self, McResult, SamplingOverrides, Summary};
use crate::analysis::point;
use crate::analysis::provenance::{Provenance, PARQUET_KEY};
use crate::analysis::samples;
use crate::analysis::sweep;
use crate::engine::select;
use crate::error::Result;
use crate::output::files::CreatedDirs;
use crate::output::monte_carlo as mc_output;
use crate::output::progress::Progress;
use crate::output::publish::Staged;
use crate::output::test_hook;
use crate::output::tolerance as tolerance_output;
use crate::output::{html, plots, sweep_figures};
use crate::stats::memory;
use crate::study::{BackendName, Study, StudyKind};
use std::path::{Path, PathBuf};

mod checkpoint;
mod shards;

pub use crate::names::OptionNames;
use checkpoint::checkpoint_of;
pub use checkpoint::checkpoint_path;
pub use shards::{merge, run_shard};

#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Overrides `outputs.dir`.
    pub out_dir: Option<PathBuf>,
    /// Overwrite results already in the directory.
    pub force: bool,
    /// No progress bars.
    pub quiet: bool,
    pub sampling: SamplingOverrides,
    /// The caller's options that changed the file's sampling, in words, for
    /// the report ("--samples 2000 (the file: 3000)"); empty: none did.
    pub overridden: Vec<String>,
    /// CPU threads (None: all cores).
    pub threads: Option<usize>,
    /// Overrides study.backend.
    pub backend: Option<BackendName>,
    /// Save a Monte Carlo run's accumulators this often (None: never).
    pub checkpoint: Option<std::time::Duration>,
    /// Continue from the checkpoint a killed run left.
    pub resume: bool,
    /// Where the output directory came from, for messages ("the output
    /// directory: --out, or the study's outputs.dir").
    pub named: &'static str,
    /// What the caller calls these options, for messages.
    pub names: OptionNames,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            out_dir: None,
            force: false,
            quiet: false,
            sampling: Default::default(),
            overridden: Vec::new(),
            threads: None,
            backend: None,
            checkpoint: None,
            resume: false,
            named: "the output directory: out_dir, or the study's outputs.dir",
            names: OptionNames::FIELDS,
        }
    }
}

pub use crate::analysis::outcome::RunReport;

/// What a run checks of a study before it computes anything, beyond what the
/// study file's own validation checks: that its results fit in the memory this
/// process may use. `check` runs it too.
pub fn preflight(study: &Study) -> Result<()> {
    let frequencies = study.grid.len() as u64;
    let (needed, what) = match study.kind {
        StudyKind::MonteCarlo | StudyKind::Allocate | StudyKind::Dwell => {
            let copies = match study.kind {
                StudyKind::Allocate => memory::ALLOCATE_PEAK_COPIES,
                _ => memory::PEAK_COPIES,
            };
            (
                memory::run_bytes(study.grid.len() * study.specs.len(), copies),
                format!(
                    "keeps a histogram of {} per frequency and spec ({} spec(s), {copies} copies at the peak)",
                    crate::machine::human_bytes(memory::BYTES_PER_FREQUENCY),
                    study.specs.len(),
                ),
            )
        }
        StudyKind::Uncertainty => (
            study.grid.len() as u64 * memory::UNCERTAINTY_BYTES_PER_FREQUENCY,
            format!(
                "keeps three histograms and a budget of {} per frequency",
                crate::machine::human_bytes(memory::UNCERTAINTY_BYTES_PER_FREQUENCY)
            ),
        ),
        StudyKind::Point | StudyKind::Sweep => {
            let lines: u64 = match study.kind {
                StudyKind::Sweep => study.sweeps.iter().map(|c| c.values.len() as u64).sum(),
                _ => 1,
            };
            (
                lines * frequencies * memory::BYTES_PER_ROW,
                format!(
                    "holds {lines} line(s) × {frequencies} frequencies in memory, \
                     about {} a row",
                    crate::machine::human_bytes(memory::BYTES_PER_ROW)
                ),
            )
        }
    };
    let Some(usable) = crate::machine::usable() else {
        return Ok(());
    };
    if needed <= usable.bytes {
        return Ok(());
    }
    let most = usable.bytes / (needed / frequencies).max(1);
    Err(crate::Error::invalid(
        study.source.as_str(),
        "grid",
        format!("{frequencies} frequencies"),
        format!(
            "a {} study {what}: {} for this grid; this run may use {} ({}); \
             use at most {most} frequencies",
            study.kind.name(),
            crate::machine::human_bytes(needed),
            crate::machine::human_bytes(usable.bytes),
            usable.why,
        ),
    ))
}

pub fn run(study: &Study, options: &RunOptions) -> Result<RunReport> {
    run_staged(study, options).map_err(crate::output::publish::as_published_error)
}

fn run_staged(study: &Study, options: &RunOptions) -> Result<RunReport> {
    preflight(study)?;
    if options.resume && study.kind != StudyKind::MonteCarlo {
        return Err(crate::error::Error::invalid(
            options.names.location,
            options.names.resume,
            "(given)",
            format!(
                "resumes a monte_carlo run; this study is kind = \"{}\"",
                study.kind.name()
            ),
        ));
    }
    let dir = options
        .out_dir
        .clone()
        .unwrap_or_else(|| study.outputs.dir.clone());
    match study.kind {
        StudyKind::Point => {
            let files = vec!["point.parquet".to_string(), html::FILE.to_string()];
            let staged = begin(&dir, &files, options)?;
            let rows = point::of_study(study);
            point::check_finite(&rows)?;
            crate::output::point::table(&rows)
                .with_metadata(PARQUET_KEY, Provenance::of(study, None).for_tables())
                .write_parquet(&staged.path().join("point.parquet"))?;
            html::write(
                staged.path(),
                study,
                &html::Content::Point { rows: &rows },
                &[],
                &[],
            )?;
            staged.publish()?;
            let phi_hat = point::phi_hat(
                &study.gyro,
                &study.bench,
                &study.defects.nominal(&study.gyro),
                study.reduction.calibration(),
            );
            Ok(RunReport::Point {
                dir,
                files,
                rows,
                phi_hat,
            })
        }
        StudyKind::Sweep => {
            let mut files = vec!["sweep.parquet".to_string()];
            files.extend(study.plots.iter().map(|p| p.file.clone()));
            files.push(html::FILE.to_string());
            let staged = begin(&dir, &files, options)?;
            let out = staged.path();
            let lines = sweep::run(study);
            for line in &lines {
                point::check_finite(&line.rows)?;
            }
            crate::output::sweep::table(&lines)
                .with_metadata(PARQUET_KEY, Provenance::of(study, None).for_tables())
                .write_parquet(&out.join("sweep.parquet"))?;
            for plot in &study.plots {
                let figure = sweep_figures::figure(plot, &lines);
                for note in figure.panels.iter().flat_map(|p| &p.notes) {
                    if note.contains("refine the grid") {
                        crate::output::notice::warning(format!("{}: {note}", plot.file));
                    }
                }
                plots::draw(&out.join(&plot.file), &figure)?;
            }
            let figures: Vec<html::Embed> = study
                .plots
                .iter()
                .map(|p| html::Embed::new(&p.file, &p.title))
                .collect();
            html::write(
                out,
                study,
                &html::Content::Sweep { lines: &lines },
                &figures,
                &[],
            )?;
            staged.publish()?;
            Ok(RunReport::Sweep { dir, files, lines })
        }
        StudyKind::MonteCarlo => {
            let files = with_report(&mc_output::files(study.measurement.is_noisy()));
            let backend =
                select::backend(options.backend.unwrap_or(study.backend), options.threads)?;
            let staged = begin(&dir, &files, options)?;
            let checkpoint = checkpoint_of(study, options, &dir, backend.info())?;
            let bar = progress_bar(study, options);
            let result = monte_carlo::run_saving(
                study,
                backend.as_ref(),
                options.sampling,
                &|k| bar.advance(k),
                checkpoint.as_ref(),
            )?;
            bar.finish();
            let failures = crate::analysis::attribution::attribute(&result.plan, &result.acc);
            let summary = Summary::of(study, &result, failures);
            let kept = samples::batches(&result.plan, study.outputs.samples.min(result.samples))?;
            mc_output::write(staged.path(), &result, &summary, kept)?;
            monte_carlo_page(staged.path(), study, &result, &summary, &options.overridden)?;
            staged.publish()?;
            // The results are out: the checkpoint has served (or, with
            // --force and no interval, was discarded: it is another run's).
            if checkpoint.is_some() || options.force {
                let _ = std::fs::remove_file(checkpoint_path(&dir));
            }
            Ok(RunReport::MonteCarlo {
                dir,
                files,
                result: Box::new(result),
                summary: Box::new(summary),
            })
        }
        StudyKind::Uncertainty => {
            let files = with_report(&crate::output::uncertainty::FILES);
            if options.backend.unwrap_or(study.backend) == crate::study::BackendName::Gpu {
                crate::output::notice::note(
                    "an uncertainty study runs on the CPU backend (in f64); the GPU backend is not used",
                );
            }
            let staged = begin(&dir, &files, options)?;
            let bar = Progress::new(
                monte_carlo::planned_samples(study, options.sampling),
                "uncertainty",
                options.quiet,
            );
            let result =
                crate::analysis::uncertainty::run(study, options.sampling, &|k| bar.advance(k))?;
            bar.finish();
            crate::output::uncertainty::write(staged.path(), study, &result)?;
            write_report(
                staged.path(),
                study,
                &html::Content::Uncertainty { result: &result },
                &crate::output::uncertainty::FIGURE_CAPTIONS,
                &options.overridden,
            )?;
            staged.publish()?;
            Ok(RunReport::Uncertainty {
                dir,
                files,
                result: Box::new(result),
            })
        }
        StudyKind::Allocate => {
            let noisy = study.measurement.is_noisy();
            let files: Vec<String> = tolerance_output::FILES
                .iter()
                .chain(&crate::output::mc_figures::files(noisy))
                .chain([&html::FILE])
                .map(|s| s.to_string())
                .collect();
            let backend =
                select::backend(options.backend.unwrap_or(study.backend), options.threads)?;
            let staged = begin(&dir, &files, options)?;
            let bar = progress_bar(study, options);
            let say = |what: &str| {
                if !options.quiet {
                    bar.println(what);
                }
            };
            let report = allocation::run(
                study,
                backend.as_ref(),
                options.sampling,
                &|k| bar.advance(k),
                &say,
            )?;
            bar.finish();
            tolerance_output::write(
                staged.path(),
                &report.plan,
                &report.sensitivity,
                &report.rows,
                &report.summary,
            )?;
            mc_output::write_figures(
                staged.path(),
                &report.baseline,
                report.summary.probability,
                &report.summary.study,
            )?;
            let figures: Vec<html::Embed> = tolerance_output::FIGURE_CAPTIONS
                .into_iter()
                .chain(crate::output::mc_figures::captions(noisy))
                .map(|(file, caption)| html::Embed::new(file, caption))
                .collect();
            html::write(
                staged.path(),
                study,
                &html::Content::Allocate { report: &report },
                &figures,
                &options.overridden,
            )?;
            staged.publish()?;
            Ok(RunReport::Allocate {
                dir,
                files,
                report: Box::new(report),
            })
        }
        StudyKind::Dwell => {
            let files = with_report(&crate::output::dwell::FILES);
            let backend =
                select::backend(options.backend.unwrap_or(study.backend), options.threads)?;
            let staged = begin(&dir, &files, options)?;
            let say = |what: &str| {
                if !options.quiet {
                    eprintln!("{what}");
                }
            };
            say("searching the dwell plan…");
            let plan = crate::analysis::dwell::plan(study, backend.as_ref(), &say)?;
            crate::output::dwell::write(staged.path(), study, &plan)?;
            write_report(
                staged.path(),
                study,
                &html::Content::Dwell { plan: &plan },
                &crate::output::dwell::FIGURE_CAPTIONS,
                &[],
            )?;
            staged.publish()?;
            Ok(RunReport::Dwell {
                dir,
                files,
                plan: Box::new(plan),
            })
        }
    }
}

/// Lock and stage the output directory before computing, so that a refusal
/// comes at once and the results appear together or not at all.
fn begin(dir: &std::path::Path, files: &[String], options: &RunOptions) -> Result<Staged> {
    let staged = Staged::begin(dir, files, options.force, (options.named, &options.names))?;
    test_hook::pause_at("evaluate");
    Ok(staged)
}

/// The bar of a Monte Carlo run: its length where the samples are known.
fn progress_bar(study: &Study, options: &RunOptions) -> Progress {
    let total = monte_carlo::planned_samples(study, options.sampling);
    Progress::new(total, "monte carlo", options.quiet)
}

/// `gyrotol reduce`: `record` under `study`, its files staged into `dir`:
/// measured.parquet, and with an uncertainty the uncertainty study's files
/// at the record's frequencies and report.html.
pub fn reduce_record(
    record: &crate::record::BenchRecord,
    record_path: &Path,
    study: &Study,
    dir: &Path,
    force: bool,
    names: (&'static str, &OptionNames),
) -> Result<crate::analysis::reduce::Reduced> {
    let record_name = record_path.display().to_string();
    let random = !study.defects.random().is_empty() || study.measurement.is_noisy();
    let mut files = vec![
        crate::output::reduce::MEASURED.to_string(),
        html::FILE.to_string(),
    ];
    if random {
        files.extend(
            crate::output::uncertainty::FILES
                .iter()
                .map(|f| f.to_string()),
        );
    }
    if random && study.spec_given {
        files.push(crate::output::reduce::CONFORMITY.to_string());
    }
    let staged = Staged::begin(dir, &files, force, names)?;
    let reduced = crate::analysis::reduce::reduce(record, study, &record_name)?;
    if random && study.spec_given {
        crate::output::files::write_json(
            &staged.path().join(crate::output::reduce::CONFORMITY),
            &crate::output::reduce::conformity(&reduced),
        )?;
    }
    let provenance = Provenance::of(study, None).for_tables();
    crate::output::reduce::table(&reduced)
        .with_metadata(PARQUET_KEY, provenance)
        .write_parquet(&staged.path().join(crate::output::reduce::MEASURED))?;
    let mut at_record = study.clone();
    let captions: &[(&str, &str)] = match &reduced.uncertainty {
        Some(u) => {
            at_record.grid = u.plan.freqs.clone();
            crate::output::uncertainty::write(staged.path(), &at_record, u)?;
            &crate::output::uncertainty::FIGURE_CAPTIONS
        }
        None => &[],
    };
    let item = crate::output::certificate::Item {
        record: record_name,
        record_sha256: record_sha256(record_path)?,
        header: record.header.clone(),
        issued: crate::output::certificate::today(),
    };
    write_report(
        staged.path(),
        &at_record,
        &html::Content::Certificate {
            reduced: &reduced,
            item: &item,
        },
        captions,
        &[],
    )?;
    staged.publish()?;
    Ok(reduced)
}

/// The SHA-256 of the record's file, for a result's provenance.
fn record_sha256(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
    Ok(crate::study::sha256_hex(&bytes))
}

/// `fit`: the unit fitted to `record` under `study`, its files staged in
/// `dir` and published together (fitted.toml read back as a study first).
pub fn fit_record(
    record: &crate::record::BenchRecord,
    record_path: &Path,
    study: &Study,
    request: &crate::analysis::fit::FitRequest,
    dir: &Path,
    force: bool,
    names: (&'static str, &OptionNames),
) -> Result<crate::analysis::fit::Fit> {
    use crate::output::{fit as fit_output, fitted_study};
    let shown = record_path.display().to_string();
    let files: Vec<String> = fit_output::FILES.iter().map(|s| s.to_string()).collect();
    let staged = Staged::begin(dir, &files, force, names)?;
    let fit = crate::analysis::fit::fit(record, study, &shown, request)?;
    let record_name = record_path
        .file_name()
        .map_or_else(|| shown.clone(), |n| n.to_string_lossy().into_owned());
    let results = format!("{}_fitted", study.outputs.dir.display());
    let text = fitted_study::text(study, &fit, &record_name, &results)?;
    let fitted_path = dir.join(fitted_study::FILE);
    let stem = "fitted";
    Study::parse(&text, &fitted_path.display().to_string(), stem).map_err(|e| {
        crate::Error::invalid(
            &shown,
            "fit",
            fit.parameters
                .iter()
                .map(|f| f.parameter.key())
                .collect::<Vec<_>>()
                .join(","),
            format!(
                "the fitted unit does not make a valid study (the fitted.toml it would \
                 write: {e}); the record may not be of this study's gyro"
            ),
        )
    })?;
    crate::output::files::write_atomically(&staged.path().join(fitted_study::FILE), |f| {
        std::io::Write::write_all(f, text.as_bytes())
    })?;
    crate::output::files::write_json(
        &staged.path().join(fit_output::JSON),
        &fit_output::json(&fit, &shown, &record_sha256(record_path)?, study),
    )?;
    fit_output::residuals(&fit)
        .with_metadata(PARQUET_KEY, Provenance::of(study, None).for_tables())
        .write_parquet(&staged.path().join(fit_output::RESIDUALS))?;
    plots::draw(
        &staged.path().join(fit_output::FIGURE),
        &fit_output::figure(&fit, &study.name),
    )?;
    staged.publish()?;
    Ok(fit)
}

/// `point --out FILE`, after `files::check_out_file`: the rows as parquet or CSV
/// (by the extension), with the study's provenance in the parquet metadata.
pub fn write_point(
    study: &Study,
    rows: &[point::PointRow],
    out: &std::path::Path,
    force: bool,
) -> Result<()> {
    // The path was checked before computing (files::check_out_file); only a file
    // that appeared meanwhile is new.
    if out.exists() && !force {
        return Err(crate::Error::FileExists {
            path: out.to_path_buf(),
        });
    }
    let provenance = crate::analysis::provenance::Provenance::of(study, None);
    crate::output::point::table(rows)
        .with_metadata(
            crate::analysis::provenance::PARQUET_KEY,
            provenance.for_tables(),
        )
        .write(out)
}

/// `files` and `report.html`.
/// report.html with `captions`' figures, as the run just wrote them.
fn write_report(
    dir: &std::path::Path,
    study: &Study,
    content: &html::Content,
    captions: &[(&str, &str)],
    overridden: &[String],
) -> Result<()> {
    let figures: Vec<html::Embed> = captions
        .iter()
        .map(|&(file, caption)| html::Embed::new(file, caption))
        .collect();
    html::write(dir, study, content, &figures, overridden)
}

fn with_report(files: &[&str]) -> Vec<String> {
    files
        .iter()
        .chain([&html::FILE])
        .map(|s| s.to_string())
        .collect()
}

/// `report.html` of a Monte Carlo run, with its figures.
fn monte_carlo_page(
    dir: &Path,
    study: &Study,
    result: &McResult,
    summary: &Summary,
    overridden: &[String],
) -> Result<()> {
    let figures: Vec<html::Embed> =
        crate::output::mc_figures::captions(result.noise_share.is_some())
            .into_iter()
            .map(|(file, caption)| html::Embed::new(file, caption))
            .collect();
    let content = html::Content::MonteCarlo { result, summary };
    html::write(dir, study, &content, &figures, overridden)
}
