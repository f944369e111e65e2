//! What the console shows people, one file per command's output, each from
//! the result structs (files are for programs): a Monte Carlo run's headline
//! and tables, an allocation's, a point's and a sweep's, the bench, the
//! devices and the selftest. The report's page shows the same tables.

mod allocation;
mod bench;
mod devices;
mod fit;
mod monte_carlo;
mod point;
mod reduce;
mod selftest;
mod uncertainty;

pub use allocation::{allocation_report, printed_index, tolerance_cells, trade_cells};
pub use bench::bench_report;
pub use devices::devices_table;
pub use fit::fit_report;
pub use monte_carlo::{auto_line, auto_warning, failures_text, monte_carlo_report, spec_cells};
pub use point::{phi_hat_line, point_table, sweep_table};
pub use reduce::{error_of_text, reduce_report};
pub use selftest::{selftest_legend, selftest_line, selftest_summary};
pub use uncertainty::{budget_cells, certificate_cells, uncertainty_report, worst};

use crate::analysis::outcome::RunReport;
use crate::model::factors::Factor;
use crate::study::Study;
use crate::units::sig;

/// The report of a finished run, ending with the files it wrote.
pub fn render(study: &Study, run: &RunReport) -> String {
    let (body, dir, files) = match run {
        RunReport::Point {
            dir,
            files,
            rows,
            phi_hat,
        } => {
            let phi = phi_hat.map_or(String::new(), |p| {
                phi_hat_line(p, study.reduction.calibration()) + "\n"
            });
            (phi + &point_table(rows, 12), dir, files)
        }
        RunReport::Sweep { dir, files, lines } => (sweep_table(lines), dir, files),
        RunReport::Allocate { dir, files, report } => (allocation_report(report), dir, files),
        RunReport::MonteCarlo {
            dir,
            files,
            result,
            summary,
        } => (monte_carlo_report(study, result, summary), dir, files),
        RunReport::Uncertainty { dir, files, result } => (uncertainty_report(result), dir, files),
        RunReport::Dwell { dir, files, plan } => (crate::output::dwell::text(plan), dir, files),
    };
    format!("{body}\nwrote {} in {}", files.join(", "), dir.display())
}

/// What a finished run should warn about, one line each.
pub fn warnings(run: &RunReport) -> Vec<String> {
    let auto = match run {
        RunReport::Allocate { report, .. } => report.summary.baseline_auto.as_ref(),
        RunReport::MonteCarlo { summary, .. } => summary.auto.as_ref(),
        _ => None,
    };
    let mut all: Vec<String> = auto_warning(auto).into_iter().collect();
    if let RunReport::MonteCarlo { result, .. } = run {
        all.extend(result.warnings.iter().cloned());
    }
    if let RunReport::Uncertainty { result, .. } = run {
        all.extend(result.warnings.iter().cloned());
        if let Some(a) = result
            .adaptive
            .as_ref()
            .filter(|a| !a.unsettled_hz.is_empty())
        {
            all.push(format!(
                "samples = \"auto\" stopped at study.max_samples ({} samples) before {} \
                 {} stable to the numerical tolerance (first {} Hz); raise study.max_samples \
                 or lower study.digits",
                result.samples,
                crate::units::count(a.unsettled_hz.len(), "frequency", "frequencies"),
                if a.unsettled_hz.len() == 1 {
                    "was"
                } else {
                    "were"
                },
                crate::units::plain(a.unsettled_hz[0])
            ));
        }
    }
    all
}

/// A unit people use for each factor, and the factor from SI.
pub fn display_unit(factor: Factor) -> (&'static str, f64) {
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
        Factor::Lot(p) => {
            use crate::model::lot::{CornerPart, LotParameter as L};
            match p {
                L::AngularMomentum => ("cN*cm*s", 1e4),
                L::Inertia => ("g*cm^2", 1e7),
                L::RotorMass => ("g", 1e3),
                L::Gain(_) => ("1/s", 1.0),
                L::Lag(_) | L::Filter(_) => ("Hz", 1.0),
                L::Zero(.., CornerPart::Frequency) | L::Pole(.., CornerPart::Frequency) => {
                    ("Hz", 1.0)
                }
                L::FilterDamping(_) | L::Zero(..) | L::Pole(..) => ("1", 1.0),
            }
        }
    }
}

/// A quantile, or "> 1024" where it lies above what the histogram resolves.
/// A quantile of a metric that was measured: three significant figures, or
/// "> ceiling" above the histogram; "—" where nothing was measured.
fn quantile_text(q: Option<f64>, measured: bool) -> String {
    match q {
        _ if !measured => "—".into(),
        Some(v) => sig(v, 3),
        None => format!("> {}", crate::stats::histogram::ceiling()),
    }
}

/// 1204 → "1 204".
fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// Rows of strings as an aligned table with a header rule.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |cells: Vec<String>| -> String {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
    };
    let mut out = line(header.iter().map(|s| s.to_string()).collect());
    out.push('\n');
    out.push_str(
        &widths
            .iter()
            .map(|w| "-".repeat(*w))
            .collect::<Vec<_>>()
            .join("  "),
    );
    for row in rows {
        out.push('\n');
        out.push_str(&line(row.clone()));
    }
    out
}
