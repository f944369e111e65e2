//! Waiting for the queue and reading mapped buffers back to the host.

use super::device::{lock, GpuContext};
use crate::error::{Error, Result};
use std::sync::{Arc, Mutex};

impl GpuContext {
    /// Wait for the queue and copy `buffers` (READ_BACK usage) to the host.
    pub fn read_back(&self, buffers: &[&wgpu::Buffer]) -> Result<Vec<Vec<u8>>> {
        let mapped = self.map_all(buffers)?;
        if !mapped {
            return Err(Error::Gpu(format!(
                "{}: reading results back failed",
                self.info.name
            )));
        }
        buffers.iter().map(|b| copy_out(b)).collect()
    }

    /// Map every buffer and wait; true when every mapping succeeded.
    fn map_all(&self, buffers: &[&wgpu::Buffer]) -> Result<bool> {
        let status = Arc::new(Mutex::new(Vec::new()));
        for b in buffers {
            let s = status.clone();
            b.map_async(wgpu::MapMode::Read, .., move |r| lock(&s).push(r.is_ok()));
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("{}: waiting for the GPU: {e}", self.info.name)))?;
        self.check()?;
        let done = lock(&status);
        Ok(done.len() == buffers.len() && done.iter().all(|&ok| ok))
    }
}

fn copy_out(b: &wgpu::Buffer) -> Result<Vec<u8>> {
    let view = b
        .get_mapped_range(..)
        .map_err(|e| Error::Gpu(format!("mapping a result buffer: {e}")))?;
    let bytes = view.to_vec();
    drop(view);
    b.unmap();
    Ok(bytes)
}
