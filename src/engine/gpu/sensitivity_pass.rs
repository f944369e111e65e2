//! A sensitivity study's pick-and-freeze sums on the GPU
//! (`shaders/sensitivity.wgsl`): its buffers, one chunk of base samples, and
//! the partial sums added exactly into the Sobol' sums.

use super::*;

/// What a sensitivity run allocates once, and how its chunks are sized.
pub(super) struct SensitivityBuffers {
    pipes: Arc<Pipelines>,
    dispatch: wgpu::Buffer,
    _model: wgpu::Buffer,
    _freqs: wgpu::Buffer,
    partials: wgpu::Buffer,
    read: wgpu::Buffer,
    bind: wgpu::BindGroup,
    pub(super) tiles_max: u64,
    /// Bytes of one tile's partial sums: per output, the quantities in f32 pairs.
    tile_bytes: u64,
}

impl GpuBackend {
    pub(super) fn sensitivity_buffers(&self, sp: &SensitivityPlan) -> Result<SensitivityBuffers> {
        let plan = &sp.plan;
        let ctx = &self.ctx;
        let pairs = (quantities(sp.inputs) / 2) as u64;
        let tile_bytes = sp.outputs() as u64 * pairs * 8;
        let tile = sobol_indices::TILE;
        let tiles_max = cuts::sensitivity_tiles(&ctx.limits, tile_bytes, tile, self.max_chunk);
        let pipes = self.pipelines(plan)?;
        let scope = self.out_of_memory_scope();
        let model = ctx.buffer_init("model", bytemuck::bytes_of(&upload::model(plan)?), STORAGE);
        let freqs = upload::frequencies(plan, None);
        let freqs = ctx.buffer_init("freqs", bytemuck::cast_slice(&freqs), STORAGE);
        let dispatch = ctx.dispatch_buffer();
        let bytes = tiles_max * tile_bytes;
        let partials = ctx.buffer("partials", bytes, STORAGE | wgpu::BufferUsages::COPY_SRC);
        let read = ctx.buffer("partials read", bytes, READ_BACK);
        let inputs = [&dispatch, &model, &freqs];
        let bind = bind_partial(ctx, &pipes, inputs, Some(&partials), None);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "{}: cannot allocate the sensitivity buffers ({e})",
                ctx.info.name
            )));
        }
        Ok(SensitivityBuffers {
            pipes,
            dispatch,
            _model: model,
            _freqs: freqs,
            partials,
            read,
            bind,
            tiles_max,
            tile_bytes,
        })
    }

    /// Run one chunk of `count` base samples from `start`; its tiles' partial sums.
    pub(super) fn sensitivity_chunk(
        &self,
        sp: &SensitivityPlan,
        run: &SensitivityBuffers,
        start: u64,
        count: u64,
    ) -> Result<Vec<f32>> {
        let ctx = &self.ctx;
        let grid = TileGrid::new(
            count,
            sobol_indices::TILE,
            ctx.limits.max_compute_workgroups_per_dimension as u64,
        );
        let freqs = (0, sp.plan.freqs.len() as u32);
        let d = Dispatch::chunk(start, count, freqs, grid);
        ctx.queue
            .write_buffer(&run.dispatch, 0, bytemuck::bytes_of(&d));
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let workgroups = (grid.x as u32, grid.y as u32);
        Self::pass(&mut enc, &run.pipes.sensitivity, &run.bind, workgroups);
        let used = grid.tiles * run.tile_bytes;
        enc.copy_buffer_to_buffer(&run.partials, 0, &run.read, 0, used);
        ctx.queue.submit([enc.finish()]);
        let data = ctx.read_back(&[&run.read])?.remove(0);
        Ok(bytemuck::cast_slice(&data[..used as usize]).to_vec())
    }
}

/// Add a chunk's per-tile partial sums to the Sobol' sums, each tile to its batch.
pub(super) fn add_sensitivity_partials(
    sp: &SensitivityPlan,
    values: &[f32],
    start: u64,
    count: u64,
    sums: &mut SobolSums,
) {
    let tile = sobol_indices::TILE;
    let outputs = sp.outputs() as u64;
    let pairs = (quantities(sp.inputs) / 2) as u64;
    let q = quantities(sp.inputs);
    let mut partial = vec![0.0f64; q];
    for t in 0..count.div_ceil(tile) {
        let batch = ((start / tile + t) % sp.batches as u64) as usize;
        sums.add_count(batch, (count - t * tile).min(tile));
        for o in 0..outputs {
            let base = ((t * outputs + o) * pairs * 2) as usize;
            for (p, &v) in partial.iter_mut().zip(&values[base..base + q]) {
                *p = v as f64;
            }
            sums.add(batch, o as usize, &partial);
        }
    }
}
