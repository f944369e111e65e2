//! gyrotol plans the bench test of a two-axis DTG rate sensor: how precisely each
//! installation factor must be held so that the measured dynamic error stays
//! within spec. `docs/model.md` holds the physics, `README.md` the tool.
//!
//! # Using the library
//!
//! A study is read and validated once ([`Study::load`], [`Study::parse`]);
//! [`run::run`] runs it as the command line does (its files into a results
//! directory) and returns a [`RunReport`]. To evaluate without files, make a
//! [`Plan`] of a Monte Carlo study and hand sample ranges to a [`Backend`]
//! ([`CpuBackend`], f64, the reference; [`GpuBackend`], f32 WGSL through wgpu)
//! with [`Accumulators`] to stream them into; every backend draws the same
//! samples, and accumulators merge exactly, so ranges can be split across
//! threads, processes and machines.
//!
//! ```no_run
//! use gyrotol::{Accumulators, Backend, CpuBackend, Plan, Study};
//! let study = Study::load("studies/mg4_bench.toml".as_ref())?;
//! let plan = Plan::new(&study, 65536, study.sampling.seed, study.sampling.design)?;
//! let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
//! CpuBackend::new(None, None)?.evaluate(&plan, 0..65536, &mut acc, &|_| {})?;
//! println!("joint yield {:?}", acc.joint.yield_interval());
//! # Ok::<(), gyrotol::Error>(())
//! ```
//!
//! # Modules, from the bottom up
//!
//! - [`units`], [`limits`], [`names`], [`error`], [`machine`]: quantities in
//!   SI, shared limits, option names, errors, what the machine allows.
//! - [`model`]: the physics in f64, the one source of truth (docs/model.md).
//! - [`sampling`]: Philox, the designs (Monte Carlo, LHS, scrambled Sobol')
//!   and the distributions' inverse CDFs.
//! - [`study`]: study files, validated into a [`Study`] with SI values.
//! - [`engine`]: the [`Plan`] and the backends, one CPU twin per WGSL stage.
//! - [`stats`]: mergeable accumulators, intervals, Sobol' sums.
//! - [`analysis`]: Monte Carlo runs, sensitivity, allocations, shards,
//!   comparisons; [`run`] puts a study's files in place.
//! - [`output`]: parquet, JSON, figures and the report; the console's text.
//! - [`selftest`]: the built-in studies the backends are checked on.

pub mod analysis;
pub mod engine;
pub mod error;
pub mod limits;
pub mod machine;
pub mod model;
pub mod names;
pub mod output;
pub mod record;
pub mod run;
pub mod sampling;
pub mod selftest;
pub mod stats;
pub mod study;
pub mod units;

pub use engine::cpu::CpuBackend;
pub use engine::gpu::GpuBackend;
pub use engine::plan::Plan;
pub use engine::{Backend, BackendInfo};
pub use error::{Error, Result};
pub use run::{RunOptions, RunReport};
pub use stats::accumulator::Accumulators;
pub use study::Study;
