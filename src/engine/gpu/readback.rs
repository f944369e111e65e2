//! Waiting for the queue and reading mapped buffers back to the host.

use super::device::{lock, GpuContext};
use crate::error::{Error, Result};
use std::sync::{Arc, Mutex};

impl GpuContext {
    /// Wait for the queue and copy `buffers` (READ_BACK usage) to the host.
    pub fn read_back(&self, buffers: &[&wgpu::Buffer]) -> Result<Vec<Vec<u8>>> {
        let mut out = Vec::with_capacity(buffers.len());
        self.read_mapped(buffers, |_, bytes| out.push(bytes.to_vec()))?;
        Ok(out)
    }

    /// Wait for the queue and hand each of `buffers` (READ_BACK usage), in
    /// order, to `read` while it is mapped: large read-backs (the histograms)
    /// are added up where they lie, with no copy on the host.
    pub fn read_mapped(
        &self,
        buffers: &[&wgpu::Buffer],
        mut read: impl FnMut(usize, &[u8]),
    ) -> Result<()> {
        let mapped = self.map_all(buffers)?;
        if !mapped {
            return Err(Error::Gpu(format!(
                "{}: reading results back failed",
                self.info.name
            )));
        }
        for (i, b) in buffers.iter().enumerate() {
            let view = b
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("mapping a result buffer: {e}")))?;
            read(i, &view);
            drop(view);
            b.unmap();
        }
        Ok(())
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
