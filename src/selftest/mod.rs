//! `gyrotol selftest`: the checks a user runs on their own machine, GPU and
//! driver, without a Rust toolchain. On the GPU each built-in study
//! (`cases`) runs on both backends and the GPU's accumulators are held to
//! the CPU's (`parity`); on the CPU the kernel is held to the f64 model
//! evaluated sample by sample, and its bits to those of the narrowest vector
//! code on one thread in small blocks. The test suite runs the same checks.

pub mod cases;
pub mod parity;

use crate::engine::cpu::{CpuBackend, SimdLevel};
use crate::engine::gpu::GpuBackend;
use crate::engine::plan::Plan;
use crate::engine::{Backend, TILE};
use crate::error::Result;
use crate::stats::accumulator::Accumulators;
use cases::Case;
use parity::{Outcome, Tolerance};
use std::time::Instant;

/// The seed every check runs with.
pub const SEED: u64 = 77;

/// What was checked and how it came out.
#[derive(Debug, Clone)]
pub struct CheckResult {
    pub name: &'static str,
    /// "gpu" or "cpu": the backend held to the reference.
    pub candidate: &'static str,
    /// What it was held to.
    pub reference: &'static str,
    pub samples: u64,
    pub frequencies: usize,
    pub specs: usize,
    pub tolerance: Tolerance,
    pub outcome: Outcome,
    /// CPU checks: whether another SIMD level, thread count and block size
    /// gave the same bits (None on the GPU).
    pub identical_bits: Option<bool>,
    pub seconds: f64,
}

impl CheckResult {
    pub fn passed(&self) -> bool {
        self.outcome.passed() && self.identical_bits != Some(false)
    }
}

/// The backend the checks hold to a reference.
pub enum Subject<'a> {
    /// The CPU backend, against the f64 model and its own narrowest code.
    Cpu,
    /// A GPU, against the CPU backend.
    Gpu(&'a GpuBackend),
}

/// Every built-in check on `subject`, each reported to `each` as it ends.
pub fn run(subject: &Subject, each: &mut dyn FnMut(&CheckResult)) -> Result<Vec<CheckResult>> {
    let mut results = Vec::new();
    for case in cases::all() {
        let result = match subject {
            Subject::Cpu => check_cpu(&case)?,
            Subject::Gpu(gpu) => check_gpu(gpu, &case)?,
        };
        each(&result);
        results.push(result);
    }
    Ok(results)
}

fn plan(case: &Case) -> Result<Plan> {
    Plan::new(&case.study, case.samples, SEED, case.study.sampling.design)
}

fn evaluate(backend: &dyn Backend, plan: &Plan, case: &Case) -> Result<Accumulators> {
    let mut acc = Accumulators::new(plan.specs.len(), plan.freqs.len());
    backend.evaluate(plan, case.range.clone(), &mut acc, &|_| {})?;
    Ok(acc)
}

fn result(
    case: &Case,
    plan: &Plan,
    (candidate, reference): (&'static str, &'static str),
    tolerance: Tolerance,
    outcome: Outcome,
    identical_bits: Option<bool>,
    started: Instant,
) -> CheckResult {
    CheckResult {
        name: case.name,
        candidate,
        reference,
        samples: case.range.end - case.range.start,
        frequencies: plan.freqs.len(),
        specs: plan.specs.len(),
        tolerance,
        outcome,
        identical_bits,
        seconds: started.elapsed().as_secs_f64(),
    }
}

/// The GPU against the CPU backend on `case`.
pub fn check_gpu(gpu: &GpuBackend, case: &Case) -> Result<CheckResult> {
    let started = Instant::now();
    let plan = plan(case)?;
    let tol = case.gpu_tolerance;
    let cpu = evaluate(&CpuBackend::new(None, None)?, &plan, case)?;
    let pieces;
    let gpu: &GpuBackend = if case.pieces {
        pieces = GpuBackend::new(gpu.context().clone())
            .with_max_chunk(4096)
            .with_max_group(7);
        &pieces
    } else {
        gpu
    };
    let candidate = evaluate(gpu, &plan, case)?;
    let near = parity::reference(&plan, case.range.clone(), tol.near);
    let outcome = parity::compare(&plan, &cpu, &candidate, &near, tol);
    Ok(result(
        case,
        &plan,
        ("gpu", "the CPU backend (f64)"),
        tol,
        outcome,
        None,
        started,
    ))
}

/// The CPU backend against the f64 model on `case`, and against its own
/// narrowest code on one thread in blocks of three tiles, bit for bit.
pub fn check_cpu(case: &Case) -> Result<CheckResult> {
    let started = Instant::now();
    let plan = plan(case)?;
    let tol = Tolerance::CPU;
    let widest = CpuBackend::new(None, None)?;
    let candidate = evaluate(&widest, &plan, case)?;
    let narrowest =
        CpuBackend::new(Some(1), Some(3 * TILE as usize))?.with_simd(SimdLevel::Portable)?;
    let other = evaluate(&narrowest, &plan, case)?;
    let reference = parity::reference(&plan, case.range.clone(), tol.near);
    let outcome = parity::compare(&plan, &reference.model, &candidate, &reference, tol);
    Ok(result(
        case,
        &plan,
        ("cpu", "the f64 model, sample by sample"),
        tol,
        outcome,
        Some(other == candidate),
        started,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_is_a_monte_carlo_study_that_plans() {
        for case in cases::all() {
            let p = plan(&case).unwrap_or_else(|e| panic!("{}: {e}", case.name));
            assert!(case.range.end <= case.samples, "{}", case.name);
            assert!(case.range.start.is_multiple_of(TILE), "{}", case.name);
            assert!(!p.freqs.is_empty());
        }
    }
}
