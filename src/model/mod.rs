//! The physics of docs/model.md in f64: the single source of truth for every backend.

pub mod atan;
pub mod basis;
pub mod bench;
pub mod coefficients;
pub mod estimate;
pub mod factors;
pub mod gyro;
pub mod lanes;
pub mod loops;
pub mod lot;
pub mod metrics;
pub mod noise;
pub mod orientation;
pub mod polynomial;
pub mod reduction;
pub mod stability;
pub mod transfer;
pub mod validity;

/// Complex numbers in f64.
pub type C64 = nalgebra::Complex<f64>;

/// Angular frequency ν = 2πf of a frequency in Hz.
pub fn angular_frequency(freq_hz: f64) -> f64 {
    std::f64::consts::TAU * freq_hz
}
