//! Streaming, mergeable statistics: log-binned histograms, exact sums, intervals.

pub mod accumulator;
pub mod coverage;
pub(crate) mod exact_sum;
pub mod histogram;
pub mod interval;
pub mod memory;
pub mod sobol_indices;
pub(crate) mod state;
