//! One CPU function per WGSL stage, of the same name, so that a GPU mismatch is
//! bisected stage by stage (vello's habit). The draws' stages have their twins
//! in `crate::sampling`; the shaders' stage dumps (`shaders/dump.wgsl`) are
//! compared with these functions in `tests/backends/stages.rs`.
//!
//! | WGSL stage | CPU twin |
//! |---|---|
//! | `philox.wgsl`: `philox_block`, `philox_draw` | `sampling::philox` |
//! | `designs.wgsl`: `design_bits`, `design_draw` | `sampling::design::Design::{bits, draw}` |
//! | `distributions.wgsl`: `quantile` | `sampling::distributions::Distribution::quantile` |
//! | `lot.wgsl`: `lot_gyro`, `lot_stable`, `lot_closed_loop`, `lot_fold` | `coefficients` (`Plan::gyro_of`), `model::stability::is_stable`, `lot` (`folded`) |
//! | `coefficients.wgsl`: `sample_slots`, `coefficients_for`, `phi_hat`, `reduction_turn` | `coefficients` |
//! | `evaluate.wgsl`: `sample_error`, `with_reference`, `metric_value`, `evaluate` | `evaluate` (`Plan::sample_error`, `with_reference`, `MetricKind`, `evaluate`) |
//! | `band_worst.wgsl`: `band_worst` | `band_worst` |
//! | `sensitivity.wgsl`: `sobol_quantity`, `sensitivity` | `stats::sobol_indices::accumulate`, `sensitivity::sensitivity` |

pub mod band_worst;
pub mod coefficients;
pub mod evaluate;
pub mod lot;
pub mod sensitivity;
