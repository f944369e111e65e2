//! Random and quasi-random draws: counter-based Philox, the designs, and the
//! distributions they feed.

pub mod distributions;
pub mod unit_draw;
