//! What a study computes from the model: one point, the paper's sweeps.

pub mod point;
pub mod sweep;
