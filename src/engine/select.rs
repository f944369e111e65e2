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
    match choice {
        BackendName::Cpu => Ok(Box::new(CpuBackend::new(threads, None)?)),
        BackendName::Gpu => match GpuContext::acquire(Selection::Any)? {
            Some(ctx) => Ok(Box::new(GpuBackend::new(ctx))),
            None => Err(Error::NoGpuAdapter),
        },
        BackendName::Auto => match GpuContext::acquire(Selection::Hardware) {
            Ok(Some(ctx)) => Ok(Box::new(GpuBackend::new(ctx))),
            Ok(None) => Ok(Box::new(CpuBackend::new(threads, None)?)),
            Err(e) => {
                eprintln!("note: {e}; using the CPU backend");
                Ok(Box::new(CpuBackend::new(threads, None)?))
            }
        },
    }
}
