//! The integration tests, one binary: each file is a module, so polars and wgpu are
//! linked once instead of once per file. The tests that run on every backend
//! (statistics, determinism, sensitivity, allocation, GPU parity and stage dumps)
//! are in the second binary, tests/backends (libtest-mimic, so that a GPU test
//! without an adapter counts as ignored).

#![allow(dead_code)]

mod allocation;
mod axis_corrected;
mod checkpoints;
mod cli_bad_input;
mod cli_devices;
mod cli_monte_carlo;
mod cli_point_sweep;
mod common;
mod compare;
mod correlation;
mod determinism;
mod figures;
mod fit;
mod fuzz_studies;
mod golden;
mod identities;
mod independent_model;
mod input_handling;
mod lot;
mod memory;
mod messages;
mod noise;
mod output_safety;
mod paper_approximations;
mod plan_consistency;
mod provenance;
mod record;
mod results_dir;
mod sampling_reference;
mod sensitivity;
mod shards;
mod signals;
mod specs;
mod stability;
mod study_warnings;
mod uncertainty;
mod validity;
mod value_stability;
