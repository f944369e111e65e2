//! Files for programs: parquet tables, CSV, summary JSON, plots. A run's files are
//! staged and published together (`publish`); each file is written under a
//! temporary name and renamed (`files`), so an interrupted run never leaves a
//! half-written table or a mix of two runs.

pub(crate) mod certificate;
pub mod compare;
pub mod console;
pub mod describe;
pub mod dwell;
pub mod files;
pub mod fit;
pub mod fitted_study;
pub(crate) mod html;
pub mod interrupt;
pub(crate) mod mc_figures;
pub(crate) mod monte_carlo;
pub mod notice;
pub(crate) mod plots;
pub(crate) mod point;
pub(crate) mod progress;
pub mod publish;
pub mod record;
pub mod reduce;
pub(crate) mod sweep;
pub(crate) mod sweep_figures;
pub(crate) mod table;
pub mod test_hook;
pub(crate) mod ticks;
pub(crate) mod tolerance;
pub(crate) mod uncertainty;

/// A spec's limit: "0.05", "2 deg/h", or an absolute spec's fraction with its
/// rate at the bench amplitude, "0.005 (0.25 deg/s)".
pub(crate) fn limit_text(max_error: f64, unit: &str, rate_deg_s: Option<f64>) -> String {
    use crate::units::Rounded;
    match (unit, rate_deg_s) {
        (_, Some(r)) => format!("{} ({} deg/s)", Rounded(max_error), Rounded(r)),
        ("1", None) => Rounded(max_error).to_string(),
        (unit, None) => format!("{} {unit}", Rounded(max_error)),
    }
}
