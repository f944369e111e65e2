//! Files for programs: parquet tables, CSV, summary JSON, plots. A run's files are
//! staged and published together (`publish`); each file is written under a
//! temporary name and renamed (`files`), so an interrupted run never leaves a
//! half-written table or a mix of two runs.

pub mod console;
pub mod files;
pub mod html;
pub mod interrupt;
pub mod mc_figures;
pub mod monte_carlo;
pub mod plots;
pub mod point;
pub mod progress;
pub mod publish;
pub mod report;
pub mod sweep;
pub mod sweep_figures;
pub mod table;
pub mod test_hook;
pub mod ticks;
pub mod tolerance;

/// " (0.25 deg/s at the bench amplitude)" after an absolute spec's fraction,
/// nothing for the other metrics.
fn rate_at_amplitude(deg_s: Option<f64>) -> String {
    deg_s
        .map(|r| {
            format!(
                " ({} deg/s at the bench amplitude)",
                crate::units::Rounded(r)
            )
        })
        .unwrap_or_default()
}
