//! Files for programs: parquet tables, CSV, summary JSON, plots. Every file is
//! written under a temporary name and renamed, so an interrupted run never leaves
//! a half-written table that looks complete.

pub mod files;
pub mod interrupt;
pub mod monte_carlo;
pub mod plots;
pub mod progress;
pub mod report;
pub mod sweep_figures;
pub mod table;
pub mod test_hook;
pub mod tolerance;
