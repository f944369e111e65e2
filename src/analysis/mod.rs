//! What a study computes from the model: one point, the paper's sweeps.

pub mod monte_carlo;
pub mod point;
pub mod sweep;
