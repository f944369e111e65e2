//! The integration tests, one binary: each file is a module, so polars and wgpu are
//! linked once instead of once per file.

#![allow(dead_code)]

mod allocation;
mod cli_bad_input;
mod cli_devices;
mod cli_monte_carlo;
mod cli_point_sweep;
mod common;
mod determinism;
mod fuzz_studies;
mod golden;
mod gpu_layout;
mod gpu_parity;
mod identities;
mod independent_model;
mod input_handling;
mod memory;
mod paper_approximations;
mod plan_consistency;
mod results_dir;
mod review_fixes;
mod sampling_reference;
mod sensitivity;
mod stability;
mod statistics;
mod validity;
