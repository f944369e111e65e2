//! What a run computed, for the console and the caller: the results of each
//! kind of study, with the directory and the files written.

use super::allocation::AllocationReport;
use super::monte_carlo::{McResult, Summary};
use super::point::PointRow;
use super::sweep::SweepLine;
use std::path::PathBuf;

#[derive(Debug)]
pub enum RunReport {
    Point {
        dir: PathBuf,
        files: Vec<String>,
        rows: Vec<PointRow>,
        /// φ̂ under the axis-corrected reduction.
        phi_hat: Option<f64>,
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
    Uncertainty {
        dir: PathBuf,
        files: Vec<String>,
        result: Box<super::uncertainty::UncertaintyResult>,
    },
    Dwell {
        dir: PathBuf,
        files: Vec<String>,
        plan: Box<super::dwell::DwellPlan>,
    },
}
