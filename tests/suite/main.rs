//! The integration tests, one binary: each file is a module, so polars and wgpu are
//! linked once instead of once per file.

#![allow(dead_code)]

mod common;
mod allocation;
mod cli_bad_input;
mod cli_devices;
mod cli_monte_carlo;
mod cli_point_sweep;
mod determinism;
mod golden;
mod gpu_layout;
mod gpu_parity;
mod identities;
mod independent_model;
mod paper_approximations;
mod plan_consistency;
mod sampling_reference;
mod sensitivity;
mod stability;
mod statistics;
mod validity;
