//! Running a study: compute, then write its files into the output directory.

use crate::analysis::monte_carlo::{self, McResult, SamplingOverrides};
use crate::analysis::point::{self, PointRow};
use crate::analysis::sensitivity::{self, SensitivityResult};
use crate::analysis::sweep::{self, SweepLine};
use crate::analysis::tolerance::{self, ToleranceRow};
use crate::analysis::{allocation, linearized};
use crate::engine::select;
use crate::error::Result;
use crate::output::files::prepare_dir;
use crate::output::monte_carlo::{self as mc_output, BandWorst, Summary};
use crate::output::tolerance::{self as tolerance_output, AllocationSummary};
use crate::output::{plots, sweep_figures};
use crate::study::{BackendName, Study, StudyKind};
use std::path::PathBuf;

#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Overrides `outputs.dir`.
    pub out_dir: Option<PathBuf>,
    /// Overwrite results already in the directory.
    pub force: bool,
    /// No progress bars.
    pub quiet: bool,
    pub sampling: SamplingOverrides,
    /// CPU threads (None: all cores).
    pub threads: Option<usize>,
    /// Overrides study.backend.
    pub backend: Option<BackendName>,
}

#[derive(Debug)]
pub enum RunReport {
    Point {
        dir: PathBuf,
        files: Vec<String>,
        rows: Vec<PointRow>,
    },
    Sweep {
        dir: PathBuf,
        files: Vec<String>,
        lines: Vec<SweepLine>,
    },
    Allocate {
        dir: PathBuf,
        files: Vec<String>,
        report: Box<AllocationReport>,
    },
    MonteCarlo {
        dir: PathBuf,
        files: Vec<String>,
        result: Box<McResult>,
        summary: Box<Summary>,
    },
}

pub fn run(study: &Study, options: &RunOptions) -> Result<RunReport> {
    let dir = options
        .out_dir
        .clone()
        .unwrap_or_else(|| study.outputs.dir.clone());
    match study.kind {
        StudyKind::Point => {
            let files = vec!["point.parquet".to_string()];
            prepare_dir(&dir, &names(&files), options.force)?;
            let factors = study.defects.nominal(&study.gyro);
            let rows = point::evaluate(&study.gyro, &study.bench, &factors, &study.grid);
            point::check_finite(&rows)?;
            point::table(&rows).write_parquet(&dir.join("point.parquet"))?;
            Ok(RunReport::Point { dir, files, rows })
        }
        StudyKind::Sweep => {
            let mut files = vec!["sweep.parquet".to_string()];
            files.extend(study.plots.iter().map(|p| p.file.clone()));
            prepare_dir(&dir, &names(&files), options.force)?;
            let lines = sweep::run(study);
            for line in &lines {
                point::check_finite(&line.rows)?;
            }
            sweep::table(&lines).write_parquet(&dir.join("sweep.parquet"))?;
            for plot in &study.plots {
                plots::draw(&dir.join(&plot.file), &sweep_figures::figure(plot, &lines))?;
            }
            Ok(RunReport::Sweep { dir, files, lines })
        }
        StudyKind::MonteCarlo => {
            let files: Vec<String> = mc_output::FILES.iter().map(|s| s.to_string()).collect();
            let backend =
                select::backend(options.backend.unwrap_or(study.backend), options.threads)?;
            prepare_dir(&dir, &names(&files), options.force)?;
            let result =
                monte_carlo::run(study, backend.as_ref(), options.sampling, options.quiet)?;
            let summary = mc_output::write(&dir, study, &result)?;
            Ok(RunReport::MonteCarlo {
                dir,
                files,
                result: Box::new(result),
                summary: Box::new(summary),
            })
        }
        StudyKind::Allocate => {
            let files: Vec<String> = tolerance_output::FILES
                .iter()
                .map(|s| s.to_string())
                .collect();
            let backend =
                select::backend(options.backend.unwrap_or(study.backend), options.threads)?;
            prepare_dir(&dir, &names(&files), options.force)?;
            let report = allocate(study, backend.as_ref(), options)?;
            tolerance_output::write(
                &dir,
                &report.plan,
                &report.sensitivity,
                &report.rows,
                &report.summary,
            )?;
            Ok(RunReport::Allocate {
                dir,
                files,
                report: Box::new(report),
            })
        }
    }
}

fn names(files: &[String]) -> Vec<&str> {
    files.iter().map(|s| s.as_str()).collect()
}

/// Everything an allocation study computes.
#[derive(Debug)]
pub struct AllocationReport {
    pub plan: crate::engine::plan::Plan,
    pub sensitivity: SensitivityResult,
    pub rows: Vec<ToleranceRow>,
    pub summary: AllocationSummary,
}

fn allocate(
    study: &Study,
    backend: &dyn crate::engine::Backend,
    options: &RunOptions,
) -> Result<AllocationReport> {
    let started = std::time::Instant::now();
    let say = |what: &str| {
        if !options.quiet {
            eprintln!("{what}");
        }
    };
    say("monte carlo at the study's tolerances…");
    let baseline = monte_carlo::run(study, backend, options.sampling, options.quiet)?;
    say("sensitivity indices…");
    let sensitivity = sensitivity::run(study, backend, baseline.seed)?;
    let plan = crate::engine::plan::Plan::new(study, 1, baseline.seed, baseline.design)?;
    let lin = linearized::analyse(&plan, study.spec.probability);
    say("allocating tolerances…");
    let allocation = allocation::allocate(study, backend)?;
    let rows = tolerance::rows(&plan, &sensitivity, &lin, &allocation);
    let summary = AllocationSummary {
        study: study.name.clone(),
        backend: baseline.backend.kind.clone(),
        adapter: baseline.backend.name.clone(),
        metric: study.spec.metric.name().into(),
        max_error: study.spec.max_error,
        band_hz: [study.spec.band_hz.0, study.spec.band_hz.1],
        probability: study.spec.probability,
        baseline: BandWorst::of(&baseline.acc.band_worst),
        baseline_samples: baseline.samples,
        sensitivity_base_samples: sensitivity.base_samples,
        linearized: tolerance::compare(&plan, &lin, &baseline, study.spec.probability),
        allocation,
        table: rows.clone(),
        elapsed_s: started.elapsed().as_secs_f64(),
    };
    Ok(AllocationReport {
        plan,
        sensitivity,
        rows,
        summary,
    })
}
