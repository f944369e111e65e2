//! Random and quasi-random draws: counter-based Philox, the designs, and the
//! distributions they feed.

pub mod copula;
pub mod design;
pub mod distributions;
pub mod lhs;
pub mod noise;
pub mod philox;
pub mod sobol;
pub(crate) mod unit_draw;

pub use unit_draw::UnitDraw;
