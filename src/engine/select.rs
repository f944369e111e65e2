//! Choosing a backend: `auto` takes a hardware GPU when there is one (a software
//! adapter such as lavapipe is slower than the CPU backend), `gpu` any adapter,
//! `cpu` the CPU.

use super::cpu::CpuBackend;
use super::gpu::device::{GpuContext, Selection};
use super::gpu::GpuBackend;
use super::Backend;
use crate::error::{Error, Result};
use crate::study::BackendName;

pub fn backend(choice: BackendName, threads: Option<usize>) -> Result<Box<dyn Backend>> {
    let cpu = || -> Result<Box<dyn Backend>> { Ok(Box::new(CpuBackend::new(threads, None)?)) };
    let (backend, why): (Box<dyn Backend>, String) = match choice {
        BackendName::Cpu => (cpu()?, "--backend cpu".into()),
        BackendName::Gpu => match GpuContext::acquire(Selection::Any)? {
            Some(ctx) => (
                Box::new(GpuBackend::new(ctx)),
                "--backend gpu: the first adapter wgpu lists, hardware first".into(),
            ),
            None => return Err(Error::NoGpuAdapter),
        },
        BackendName::Auto => match GpuContext::acquire(Selection::Hardware) {
            Ok(Some(ctx)) => {
                let why = format!(
                    "auto: a hardware GPU ({:?}), which runs the study faster than the CPU",
                    ctx.info.device_type
                );
                (Box::new(GpuBackend::new(ctx)), why)
            }
            Ok(None) => {
                let software: Vec<String> = super::gpu::device::adapters()
                    .iter()
                    .map(|a| a.get_info().name)
                    .collect();
                let why = if software.is_empty() {
                    "auto: wgpu finds no GPU adapter".to_string()
                } else {
                    format!(
                        "auto: no hardware GPU; wgpu sees only software adapters ({}), slower \
                         than the CPU backend (--backend gpu runs on them)",
                        software.join(", ")
                    )
                };
                (cpu()?, why)
            }
            Err(e) => (cpu()?, format!("auto: the GPU could not be opened ({e})")),
        },
    };
    Ok(Box::new(Chosen {
        inner: backend,
        why,
    }))
}

/// A backend with the reason it was chosen, reported in its `info`.
struct Chosen {
    inner: Box<dyn Backend>,
    why: String,
}

impl Backend for Chosen {
    fn info(&self) -> super::BackendInfo {
        super::BackendInfo {
            choice: self.why.clone(),
            ..self.inner.info()
        }
    }

    fn evaluate(
        &self,
        plan: &super::plan::Plan,
        range: std::ops::Range<u64>,
        acc: &mut crate::stats::accumulator::Accumulators,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<()> {
        self.inner.evaluate(plan, range, acc, progress)
    }

    fn evaluate_sensitivity(
        &self,
        plan: &super::sensitivity::SensitivityPlan,
        range: std::ops::Range<u64>,
        sums: &mut crate::stats::sobol_indices::SobolSums,
    ) -> Result<()> {
        self.inner.evaluate_sensitivity(plan, range, sums)
    }
}
