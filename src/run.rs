//! Running a study: compute, then write its files into the output directory.

use crate::analysis::monte_carlo::{self, McResult, SamplingOverrides};
use crate::analysis::point::{self, PointRow};
use crate::analysis::sweep::{self, SweepLine};
use crate::engine::select;
use crate::error::Result;
use crate::output::files::prepare_dir;
use crate::output::monte_carlo::{self as mc_output, Summary};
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
            point::table(&rows).write_parquet(&dir.join("point.parquet"))?;
            Ok(RunReport::Point { dir, files, rows })
        }
        StudyKind::Sweep => {
            let mut files = vec!["sweep.parquet".to_string()];
            files.extend(study.plots.iter().map(|p| p.file.clone()));
            prepare_dir(&dir, &names(&files), options.force)?;
            let lines = sweep::run(study);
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
        StudyKind::Allocate => Err(crate::Error::Unsupported(format!(
            "{}: kind \"{}\" is not available in this build",
            study.source,
            study.kind.name()
        ))),
    }
}

fn names(files: &[String]) -> Vec<&str> {
    files.iter().map(|s| s.as_str()).collect()
}
