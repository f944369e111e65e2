//! The GPU backend: the WGSL stages of `shaders/` through wgpu, f32, sample for
//! sample the CPU backend's draws. Only accumulators come back to the host:
//! histogram counts, yield counts and maxima at the end, per-chunk sums per row.
//!
//! Work is cut by the adapter's limits: frequencies into groups whose histograms
//! fit a storage binding, samples into chunks whose per-sample band-worst buffer
//! and per-tile partial sums fit one, tiles into a 2-D dispatch within the
//! workgroups allowed per dimension. The shaders guard every bound.

pub mod device;
pub mod layout;
pub mod pipelines;
pub mod upload;

use super::plan::Plan;
use super::sensitivity::{self, SensitivityPlan};
use super::{Backend, BackendInfo};
use crate::error::{Error, Result};
use crate::stats::accumulator::Accumulators;
use crate::stats::histogram::BINS;
use crate::stats::sobol_indices::{self, quantities, SobolSums};
use device::GpuContext;
use layout::{Dispatch, MAX_MATRICES, SMALL_WORKGROUP, WORKGROUP};
use pipelines::Pipelines;
use std::ops::Range;
use wgpu::util::DeviceExt;

// The sensitivity shader takes one sample per thread, so a workgroup is one
// tile of the Sobol' batches.
const _: () = assert!(crate::stats::sobol_indices::TILE == WORKGROUP as u64);

/// At most this many samples per chunk (one submission); fewer where limits say.
const MAX_CHUNK: u64 = 1 << 22;
/// Histogram counts are u32 on the GPU: flush them to the host before this many samples.
const FLUSH_SAMPLES: u64 = 1 << 31;

pub struct GpuBackend {
    ctx: GpuContext,
    /// Compiled pipelines by (terms, samples per thread).
    pipelines: std::sync::Mutex<std::collections::HashMap<(u32, u32), std::sync::Arc<Pipelines>>>,
    /// Caps below the limits-derived sizes, for tests that must span several chunks or groups.
    max_chunk: u64,
    max_group: u64,
}

/// Buffers of one frequency group.
struct Group {
    first: u32,
    count: u32,
    rows: u64,
    dispatch: wgpu::Buffer,
    hist: wgpu::Buffer,
    counters: wgpu::Buffer,
    /// Per-tile partial sums; per group, since every group's pass runs before any reduction.
    _partials: wgpu::Buffer,
    sums: wgpu::Buffer,
    sums_read: wgpu::Buffer,
    bind: wgpu::BindGroup,
}

impl GpuBackend {
    pub fn new(ctx: GpuContext) -> Self {
        GpuBackend {
            ctx,
            pipelines: Default::default(),
            max_chunk: MAX_CHUNK,
            max_group: u64::MAX,
        }
    }

    /// At most `samples` per chunk (rounded to whole tiles).
    pub fn with_max_chunk(mut self, samples: u64) -> Self {
        self.max_chunk = samples.max(1);
        self
    }

    /// At most `frequencies` per group.
    pub fn with_max_group(mut self, frequencies: u64) -> Self {
        self.max_group = frequencies.max(1);
        self
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    fn pipelines(&self, plan: &Plan) -> Result<std::sync::Arc<Pipelines>> {
        let key = (plan.terms.len() as u32, Self::samples_per_thread(plan));
        if let Some(p) = self
            .pipelines
            .lock()
            .ok()
            .and_then(|m| m.get(&key).cloned())
        {
            return Ok(p);
        }
        let p = std::sync::Arc::new(Pipelines::new(&self.ctx, key.0, key.1)?);
        if let Ok(mut m) = self.pipelines.lock() {
            m.insert(key, p.clone());
        }
        Ok(p)
    }

    /// Samples per thread: fewer when many terms would crowd the registers.
    fn samples_per_thread(plan: &Plan) -> u32 {
        if plan.terms.len() <= 6 {
            8
        } else {
            4
        }
    }

    fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(16),
            usage,
            mapped_at_creation: false,
        })
    }

    fn init(&self, label: &str, bytes: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
        self.ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage,
            })
    }

    /// Wait for the queue and map `buffers` for reading.
    fn read(&self, buffers: &[&wgpu::Buffer]) -> Result<Vec<Vec<u8>>> {
        let status = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        for b in buffers {
            let s = status.clone();
            b.map_async(wgpu::MapMode::Read, .., move |r| {
                if let Ok(mut v) = s.lock() {
                    v.push(r.is_ok());
                }
            });
        }
        self.ctx
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("{}: waiting for the GPU: {e}", self.ctx.info.name)))?;
        self.ctx.check()?;
        let ok = status
            .lock()
            .map(|v| v.len() == buffers.len() && v.iter().all(|&x| x))
            .unwrap_or(false);
        if !ok {
            return Err(Error::Gpu(format!(
                "{}: reading results back failed",
                self.ctx.info.name
            )));
        }
        let mut out = Vec::with_capacity(buffers.len());
        for b in buffers {
            let view = b
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("mapping a result buffer: {e}")))?;
            out.push(view.to_vec());
            drop(view);
            b.unmap();
        }
        Ok(out)
    }

    /// Draw bits and factor values of the first `count` samples, for parity tests:
    /// per sample, one u32 per random factor, then one f32 per random factor.
    pub fn dump(&self, plan: &Plan, start: u64, count: u32) -> Result<(Vec<u32>, Vec<f32>)> {
        let k = plan.random.len() as u64;
        let model = upload::model(plan)?;
        let pipes = self.pipelines(plan)?;
        let storage = wgpu::BufferUsages::STORAGE;
        let dispatch = Dispatch {
            start_lo: start as u32,
            start_hi: (start >> 32) as u32,
            dump_count: count,
            ..bytemuck::Zeroable::zeroed()
        };
        let dispatch_buf = self.init(
            "dispatch",
            bytemuck::bytes_of(&dispatch),
            wgpu::BufferUsages::UNIFORM,
        );
        let model_buf = self.init("model", bytemuck::bytes_of(&model), storage);
        let freqs = upload::frequencies(plan, &vec![0; plan.freqs.len()]);
        let freq_buf = self.init("freqs", bytemuck::cast_slice(&freqs), storage);
        let bytes = count as u64 * 2 * k * 4;
        let dump = self.buffer("dump", bytes, storage | wgpu::BufferUsages::COPY_SRC);
        let read = self.buffer(
            "dump read",
            bytes,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        let bind = self.bind_partial(
            &pipes,
            [&dispatch_buf, &model_buf, &freq_buf],
            None,
            Some(&dump),
        );
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipes.dump);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(count.div_ceil(SMALL_WORKGROUP), 1, 1);
        }
        enc.copy_buffer_to_buffer(&dump, 0, &read, 0, bytes.max(16));
        self.ctx.queue.submit([enc.finish()]);
        let data = self.read(&[&read])?.remove(0);
        let words: &[u32] = bytemuck::cast_slice(&data[..bytes as usize]);
        let (mut bits, mut values) = (Vec::new(), Vec::new());
        for i in 0..count as usize {
            let row = &words[i * 2 * k as usize..(i + 1) * 2 * k as usize];
            bits.extend_from_slice(&row[..k as usize]);
            values.extend(row[k as usize..].iter().map(|&w| f32::from_bits(w)));
        }
        Ok((bits, values))
    }

    /// A bind group for a stage that writes only partial sums or only the dump:
    /// the bindings it leaves alone get 16-byte placeholders.
    fn bind_partial(
        &self,
        pipes: &Pipelines,
        inputs: [&wgpu::Buffer; 3],
        partials: Option<&wgpu::Buffer>,
        dump: Option<&wgpu::Buffer>,
    ) -> wgpu::BindGroup {
        let placeholder = |name: &str| self.buffer(name, 16, wgpu::BufferUsages::STORAGE);
        let (hist, counters, band, sums) = (
            placeholder("hist"),
            placeholder("counters"),
            placeholder("band"),
            placeholder("sums"),
        );
        let (unused_partials, unused_dump) = (placeholder("partials"), placeholder("dump"));
        let [dispatch, model, freqs] = inputs;
        self.bind(
            pipes,
            dispatch,
            model,
            freqs,
            &hist,
            &counters,
            &band,
            partials.unwrap_or(&unused_partials),
            &sums,
            dump.unwrap_or(&unused_dump),
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn bind(
        &self,
        pipes: &Pipelines,
        dispatch: &wgpu::Buffer,
        model: &wgpu::Buffer,
        freqs: &wgpu::Buffer,
        hist: &wgpu::Buffer,
        counters: &wgpu::Buffer,
        band: &wgpu::Buffer,
        partials: &wgpu::Buffer,
        sums: &wgpu::Buffer,
        dump: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let buffers = [
            dispatch, model, freqs, hist, counters, band, partials, sums, dump,
        ];
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        self.ctx
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("gyrotol"),
                layout: &pipes.layout,
                entries: &entries,
            })
    }
}

impl Backend for GpuBackend {
    fn info(&self) -> BackendInfo {
        let i = &self.ctx.info;
        BackendInfo {
            kind: "gpu".into(),
            name: i.name.clone(),
            device_type: format!("{:?}", i.device_type),
            driver: format!("{:?}, {} {}", i.backend, i.driver, i.driver_info)
                .trim()
                .to_string(),
        }
    }

    fn evaluate_sensitivity(
        &self,
        sp: &SensitivityPlan,
        range: Range<u64>,
        sums: &mut SobolSums,
    ) -> Result<()> {
        if range.is_empty() {
            return Ok(());
        }
        let plan = &sp.plan;
        let tile = sobol_indices::TILE;
        sensitivity::check_start(&range)?;
        if sensitivity::matrices(sp.factors) > MAX_MATRICES as usize {
            return Err(Error::Gpu(format!(
                "{} random factors; the sensitivity shader holds {}",
                sp.factors,
                MAX_MATRICES - 2
            )));
        }
        let limits = &self.ctx.limits;
        let outputs = sp.outputs() as u64;
        let pairs = (quantities(sp.factors) / 2) as u64;
        let binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let per_dim = limits.max_compute_workgroups_per_dimension as u64;
        let tiles_max = (binding / (outputs * pairs * 8))
            .min(per_dim * per_dim)
            .min(self.max_chunk.div_ceil(tile))
            .max(1);
        let pipes = self.pipelines(plan)?;
        let scope = self
            .ctx
            .device
            .push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let storage = wgpu::BufferUsages::STORAGE;
        let model_buf = self.init("model", bytemuck::bytes_of(&upload::model(plan)?), storage);
        let freq_buf = self.init(
            "freqs",
            bytemuck::cast_slice(&upload::frequencies(plan, &vec![0; plan.freqs.len()])),
            storage,
        );
        let dispatch_buf = self.buffer(
            "dispatch",
            std::mem::size_of::<Dispatch>() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let bytes = tiles_max * outputs * pairs * 8;
        let partials = self.buffer("partials", bytes, storage | wgpu::BufferUsages::COPY_SRC);
        let read = self.buffer(
            "partials read",
            bytes,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        let bind = self.bind_partial(
            &pipes,
            [&dispatch_buf, &model_buf, &freq_buf],
            Some(&partials),
            None,
        );
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "{}: cannot allocate the sensitivity buffers ({e})",
                self.ctx.info.name
            )));
        }
        let (band_first, band_last) = band_range(plan);
        let q = quantities(sp.factors);
        let mut partial = vec![0.0f64; q];
        let mut start = range.start;
        while start < range.end {
            let count = (tiles_max * tile).min(range.end - start);
            let tiles = count.div_ceil(tile);
            let tiles_x = tiles.min(per_dim);
            let d = Dispatch::chunk(
                start,
                count,
                (0, plan.freqs.len() as u32),
                (band_first, band_last),
                (tiles, tiles_x),
            );
            self.ctx
                .queue
                .write_buffer(&dispatch_buf, 0, bytemuck::bytes_of(&d));
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipes.sensitivity);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(tiles_x as u32, tiles.div_ceil(tiles_x) as u32, 1);
            }
            let used = tiles * outputs * pairs * 8;
            enc.copy_buffer_to_buffer(&partials, 0, &read, 0, used);
            self.ctx.queue.submit([enc.finish()]);
            let data = self.read(&[&read])?.remove(0);
            let values: &[f32] = bytemuck::cast_slice(&data[..used as usize]);
            for t in 0..tiles {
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
            start += count;
        }
        Ok(())
    }

    fn evaluate(
        &self,
        plan: &Plan,
        range: Range<u64>,
        acc: &mut Accumulators,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<()> {
        if range.is_empty() {
            return Ok(());
        }
        let limits = &self.ctx.limits;
        let spt = Self::samples_per_thread(plan);
        let per_tile = (WORKGROUP * spt) as u64;
        let binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        // Frequencies per group: rows × BINS counts must fit one binding.
        let max_rows = binding / (BINS as u64 * 4);
        if max_rows < 2 {
            return Err(Error::Gpu(format!(
                "{}: storage bindings of {binding} bytes cannot hold one histogram",
                self.ctx.info.name
            )));
        }
        let freqs = plan.freqs.len() as u64;
        let group_size = freqs.min(max_rows - 1).min(self.max_group);
        let rows_max = group_size + 1;
        // Samples per chunk: the band buffer (4 B per sample) and the partial sums
        // (8 B per tile and row) must fit one binding; tiles fit a 2-D dispatch.
        let per_dim = limits.max_compute_workgroups_per_dimension as u64;
        let mut chunk = self.max_chunk.min(binding / 4);
        chunk = chunk.min(binding / (8 * rows_max) * per_tile);
        chunk = chunk.min(per_dim * per_dim * per_tile);
        chunk = (chunk / per_tile).max(1) * per_tile;
        let tiles_max = chunk / per_tile;

        let scope = self
            .ctx
            .device
            .push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let pipes = self.pipelines(plan)?;
        let model = upload::model(plan)?;
        let windows = upload::windows(plan)?;
        let storage = wgpu::BufferUsages::STORAGE;
        let copy = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let model_buf = self.init("model", bytemuck::bytes_of(&model), storage);
        let freq_buf = self.init(
            "freqs",
            bytemuck::cast_slice(&upload::frequencies(plan, &windows)),
            storage,
        );
        let band = self.buffer("band", chunk * 4, storage);
        let dump = self.buffer("dump", 16, storage);
        let mut groups = Vec::new();
        let mut first = 0u64;
        while first < freqs {
            let count = group_size.min(freqs - first);
            let rows = count + 1;
            let dispatch = self.buffer(
                "dispatch",
                std::mem::size_of::<Dispatch>() as u64,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            );
            let hist = self.buffer("hist", rows * BINS as u64 * 4, storage | copy);
            let counters = self.buffer("counters", rows * 8, storage | copy);
            let partials = self.buffer("partials", tiles_max * rows * 8, storage);
            let sums = self.buffer("sums", rows * 8, storage | copy);
            let sums_read = self.buffer(
                "sums read",
                rows * 8,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            );
            let bind = self.bind(
                &pipes, &dispatch, &model_buf, &freq_buf, &hist, &counters, &band, &partials,
                &sums, &dump,
            );
            groups.push(Group {
                first: first as u32,
                count: count as u32,
                rows,
                dispatch,
                hist,
                counters,
                _partials: partials,
                sums,
                sums_read,
                bind,
            });
            first += count;
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "{}: cannot allocate the buffers ({e}); try fewer frequencies",
                self.ctx.info.name
            )));
        }
        self.ctx.check()?;

        let (band_first, band_last) = band_range(plan);
        let mut start = range.start;
        let mut since_flush = 0u64;
        while start < range.end {
            let count = chunk.min(range.end - start);
            let tiles = count.div_ceil(per_tile);
            let tiles_x = tiles.min(per_dim);
            let tiles_y = tiles.div_ceil(tiles_x);
            for g in &groups {
                let d = Dispatch::chunk(
                    start,
                    count,
                    (g.first, g.count),
                    (band_first, band_last),
                    (tiles, tiles_x),
                );
                self.ctx
                    .queue
                    .write_buffer(&g.dispatch, 0, bytemuck::bytes_of(&d));
            }
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            for g in &groups {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipes.evaluate);
                pass.set_bind_group(0, &g.bind, &[]);
                pass.dispatch_workgroups(tiles_x as u32, tiles_y as u32, 1);
            }
            {
                // The band-worst row belongs to the first group.
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipes.band_worst);
                pass.set_bind_group(0, &groups[0].bind, &[]);
                pass.dispatch_workgroups(tiles_x as u32, tiles_y as u32, 1);
            }
            for g in &groups {
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_pipeline(&pipes.reduce);
                    pass.set_bind_group(0, &g.bind, &[]);
                    pass.dispatch_workgroups((g.rows as u32).div_ceil(SMALL_WORKGROUP), 1, 1);
                }
                enc.copy_buffer_to_buffer(&g.sums, 0, &g.sums_read, 0, g.rows * 8);
            }
            self.ctx.queue.submit([enc.finish()]);
            let reads: Vec<&wgpu::Buffer> = groups.iter().map(|g| &g.sums_read).collect();
            let data = self.read(&reads)?;
            for (gi, (g, bytes)) in groups.iter().zip(&data).enumerate() {
                let sums: &[[f32; 2]] = bytemuck::cast_slice(&bytes[..(g.rows * 8) as usize]);
                let group = &mut acc.frequencies[g.first as usize..(g.first + g.count) as usize];
                for (a, s) in group.iter_mut().zip(sums) {
                    a.sum.add(s[0] as f64);
                    a.sum_sq.add(s[1] as f64);
                    a.n += count;
                }
                if gi == 0 {
                    let bw = sums[g.count as usize];
                    acc.band_worst.sum.add(bw[0] as f64);
                    acc.band_worst.sum_sq.add(bw[1] as f64);
                    acc.band_worst.n += count;
                }
            }
            start += count;
            since_flush += count;
            progress(count);
            if since_flush + chunk > FLUSH_SAMPLES || start >= range.end {
                self.flush(&groups, acc)?;
                since_flush = 0;
            }
        }
        Ok(())
    }
}

/// First and last frequency index of the band (the grid is ascending); with no
/// frequency in the band, an empty range (first > last), as the CPU sees it.
fn band_range(plan: &Plan) -> (u32, u32) {
    let first = plan.in_band.iter().position(|&b| b);
    let last = plan.in_band.iter().rposition(|&b| b);
    match (first, last) {
        (Some(first), Some(last)) => (first as u32, last as u32),
        _ => (1, 0),
    }
}

impl Dispatch {
    /// A chunk of `count` samples from `start`, over frequencies `first..first + freqs`.
    fn chunk(
        start: u64,
        count: u64,
        freq: (u32, u32),
        band: (u32, u32),
        tiles: (u64, u64),
    ) -> Dispatch {
        Dispatch {
            start_lo: start as u32,
            start_hi: (start >> 32) as u32,
            count: count as u32,
            freq_first: freq.0,
            freq_count: freq.1,
            band_first: band.0,
            band_last: band.1,
            tiles: tiles.0 as u32,
            tiles_x: tiles.1 as u32,
            dump_count: 0,
            pad0: 0,
            pad1: 0,
        }
    }
}

impl GpuBackend {
    /// Add the GPU's counts and maxima to the host accumulators and clear them.
    fn flush(&self, groups: &[Group], acc: &mut Accumulators) -> Result<()> {
        let map = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
        let staging: Vec<(wgpu::Buffer, wgpu::Buffer)> = groups
            .iter()
            .map(|g| {
                (
                    self.buffer("hist read", g.rows * BINS as u64 * 4, map),
                    self.buffer("counters read", g.rows * 8, map),
                )
            })
            .collect();
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        for (g, (h, c)) in groups.iter().zip(&staging) {
            enc.copy_buffer_to_buffer(&g.hist, 0, h, 0, g.rows * BINS as u64 * 4);
            enc.copy_buffer_to_buffer(&g.counters, 0, c, 0, g.rows * 8);
            enc.clear_buffer(&g.hist, 0, None);
            enc.clear_buffer(&g.counters, 0, None);
        }
        self.ctx.queue.submit([enc.finish()]);
        let list: Vec<&wgpu::Buffer> = staging.iter().flat_map(|(h, c)| [h, c]).collect();
        let data = self.read(&list)?;
        for (gi, g) in groups.iter().enumerate() {
            let hist: &[u32] = bytemuck::cast_slice(&data[2 * gi]);
            let counters: &[u32] = bytemuck::cast_slice(&data[2 * gi + 1]);
            let row = |r: usize| &hist[r * BINS..(r + 1) * BINS];
            let apply = |a: &mut crate::stats::accumulator::MetricAccumulator, r: usize| {
                for (c, &x) in a.counts.iter_mut().zip(row(r)) {
                    *c += x as u64;
                }
                a.pass += counters[2 * r] as u64;
                let m = f32::from_bits(counters[2 * r + 1]) as f64;
                if m > a.max_square {
                    a.max_square = m;
                }
            };
            for j in 0..g.count as usize {
                apply(&mut acc.frequencies[g.first as usize + j], j);
            }
            if gi == 0 {
                apply(&mut acc.band_worst, g.count as usize);
            }
        }
        Ok(())
    }
}
