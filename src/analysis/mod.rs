//! What each kind of study computes, above the engine and below the files: one
//! point and the paper's sweeps, the Monte Carlo yields (`monte_carlo`, and its
//! samples and shards), the Sobol' indices (`sensitivity`), the tolerance table
//! and the allocation searches, and the comparison of two runs. Each returns
//! values (an `outcome`); `output` writes them and `console` prints them.

pub mod allocation;
pub(crate) mod attribution;
pub mod compare;
pub mod correlation;
pub mod dwell;
pub mod fit;
pub(crate) mod linearized;
pub mod monte_carlo;
pub mod noise_share;
pub mod outcome;
pub mod point;
pub mod provenance;
pub mod reduce;
pub mod samples;
pub mod sensitivity;
pub mod shard;
pub mod simulate;
pub mod sweep;
pub(crate) mod tolerance;
pub mod uncertainty;
