//! The GPU backend: the WGSL stages of `shaders/` through wgpu, f32, sample for
//! sample the CPU backend's draws. Only accumulators come back to the host:
//! histogram counts, yield counts and maxima at the end, per-chunk sums per row,
//! and per chunk each sample's mask of failed specs (for the joint count).
//!
//! Every spec is evaluated in the same dispatch from the same coefficients: a
//! group's rows are one block of (frequencies + 1) rows per spec, spec-major, the
//! last row of a block that spec's band-worst.
//!
//! Work is cut by the adapter's limits (`cuts`); the shaders guard every bound.
//! The device comes from `device`, apart from the work, so tests pass their own.

pub(crate) mod buffers;
pub(crate) mod cuts;
pub mod device;
pub(crate) mod layout;
pub(crate) mod pipelines;
pub(crate) mod readback;
pub(crate) mod upload;

mod dumps;
#[cfg(test)]
mod layout_tests;
#[cfg(test)]
mod scratch_free_tests;
mod sensitivity_pass;
use sensitivity_pass::add_sensitivity_partials;

pub use dumps::{StageCoefficients, StageDraw, StageError, StageLot};

use super::plan::Plan;
use super::sensitivity::{self, SensitivityPlan};
use super::{Backend, BackendInfo, SPAN};
use crate::error::{Error, Result};
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
use crate::stats::histogram::BINS;
use crate::stats::sobol_indices::{self, quantities, SobolSums};
use buffers::{bind_partial, Bindings, READ_BACK, STORAGE};
use cuts::{EvaluationCuts, TileGrid};
use device::{lock, GpuContext};
use layout::{Dispatch, MAX_MATRICES, SMALL_WORKGROUP, UNSTABLE_BIT, WORKGROUP};
use pipelines::Pipelines;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::{Arc, Mutex};

// The sensitivity shader takes one sample per thread, so a workgroup is one
// tile of the Sobol' batches.
const _: () = assert!(sobol_indices::TILE == WORKGROUP as u64);

/// At most this many samples per chunk (one submission); fewer where limits say.
const MAX_CHUNK: u64 = 1 << 22;
/// The same on a CPU adapter (lavapipe).
const MAX_CHUNK_CPU_ADAPTER: u64 = 1 << 20;
/// Histogram counts are u32 on the GPU: flush them to the host before this many samples.
const FLUSH_SAMPLES: u64 = 1 << 31;

/// The most bytes of histogram read back at once (on an integrated GPU or
/// lavapipe, host memory beside the device's own copy).
pub const STAGE_BYTES: u64 = 8 << 20;

pub struct GpuBackend {
    ctx: GpuContext,
    /// Compiled pipelines by (terms, samples per thread, lot).
    pipelines: Mutex<HashMap<(u32, u32, bool), Arc<Pipelines>>>,
    /// Caps below the limits-derived sizes, for tests that must span several chunks or groups.
    max_chunk: u64,
    max_group: u64,
}

/// Buffers of one frequency group.
struct Group {
    first: u32,
    count: u32,
    /// specs × (count + 1).
    rows: u64,
    dispatch: wgpu::Buffer,
    hist: wgpu::Buffer,
    counters: wgpu::Buffer,
    /// Per-tile partial sums; per group, since every group's pass runs before any reduction.
    _partials: wgpu::Buffer,
    /// Per block of SPAN samples (`blocks`), each row's sums.
    sums: wgpu::Buffer,
    sums_read: wgpu::Buffer,
    bind: wgpu::BindGroup,
}

impl Group {
    /// The host accumulators of spec `s`'s frequencies of the group.
    fn frequencies<'a>(&self, acc: &'a mut Accumulators, s: usize) -> &'a mut [MetricAccumulator] {
        &mut acc.specs[s].frequencies[self.first as usize..(self.first + self.count) as usize]
    }

    /// The row of spec `s`'s frequency j of the group (j = count: its band-worst).
    fn row(&self, s: usize, j: usize) -> usize {
        s * (self.count as usize + 1) + j
    }
}

/// What `evaluate` allocates once per run. The shared buffers are held here so
/// that they live as long as the groups' bind groups that name them.
struct EvaluationBuffers {
    groups: Vec<Group>,
    /// What each row's f32 sums are taken about (S × F, spec-major; per spec
    /// for the band-worst rows): added back on the host.
    shifts: Vec<f32>,
    band_shifts: Vec<f32>,
    _model: wgpu::Buffer,
    _freqs: wgpu::Buffer,
    /// Per spec and sample the band-worst m², then per sample the failure mask.
    band: wgpu::Buffer,
    masks_read: wgpu::Buffer,
    _dump: wgpu::Buffer,
}

impl GpuBackend {
    pub fn new(ctx: GpuContext) -> Self {
        // A CPU adapter's device memory is the host's, and its chunks take
        // seconds each: smaller ones cost no speed and a quarter of the memory.
        let max_chunk = if ctx.info.device_type == wgpu::DeviceType::Cpu {
            MAX_CHUNK_CPU_ADAPTER
        } else {
            MAX_CHUNK
        };
        GpuBackend {
            ctx,
            pipelines: Default::default(),
            max_chunk,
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

    fn pipelines(&self, plan: &Plan) -> Result<Arc<Pipelines>> {
        let key = (
            plan.terms.len() as u32,
            Self::samples_per_thread(plan),
            plan.per_sample_gyro,
        );
        if let Some(p) = lock(&self.pipelines).get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(Pipelines::new(&self.ctx, key.0, key.1, key.2)?);
        lock(&self.pipelines).insert(key, p.clone());
        Ok(p)
    }

    /// Samples per thread: fewer when many terms would crowd the registers,
    /// and for a lot, whose per-sample gyros and transfer functions do.
    fn samples_per_thread(plan: &Plan) -> u32 {
        if plan.per_sample_gyro {
            2
        } else if plan.terms.len() <= 6 {
            8
        } else {
            4
        }
    }

    /// Encode `pass` over `grid`'s workgroups with `pipeline` and `bind`.
    fn pass(
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        bind: &wgpu::BindGroup,
        workgroups: (u32, u32),
    ) {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind, &[]);
        pass.dispatch_workgroups(workgroups.0, workgroups.1, 1);
    }

    fn out_of_memory_scope(&self) -> wgpu::ErrorScopeGuard {
        self.ctx
            .device
            .push_error_scope(wgpu::ErrorFilter::OutOfMemory)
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
            choice: String::new(),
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
        sensitivity::check_start(&range)?;
        if sensitivity::matrices(sp.inputs) > MAX_MATRICES as usize {
            return Err(Error::Gpu(format!(
                "{} random factors; the sensitivity shader holds {}",
                sp.factors,
                MAX_MATRICES - 2
            )));
        }
        let run = self.sensitivity_buffers(sp)?;
        let mut start = range.start;
        while start < range.end {
            let count = (run.tiles_max * sobol_indices::TILE).min(range.end - start);
            let values = self.sensitivity_chunk(sp, &run, start, count)?;
            add_sensitivity_partials(sp, &values, start, count, sums);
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
        if !range.start.is_multiple_of(super::TILE) {
            return Err(Error::Unsupported(format!(
                "sample ranges start on a multiple of {} (got {}); split runs at tile boundaries",
                super::TILE,
                range.start
            )));
        }
        if range.is_empty() {
            return Ok(());
        }
        let cuts = EvaluationCuts::new(
            &self.ctx.limits,
            &self.ctx.info.name,
            (plan.freqs.len() as u64, plan.specs.len() as u64),
            Self::samples_per_thread(plan),
            (self.max_chunk, self.max_group),
        )?;
        let pipes = self.pipelines(plan)?;
        let run = self.evaluation_buffers(plan, &pipes, &cuts)?;
        let specs = plan.specs.len();
        let mut start = range.start;
        let mut since_flush = 0u64;
        while start < range.end {
            let count = cuts.chunk.min(range.end - start);
            let grid = TileGrid::new(count, cuts.per_tile, cuts.per_dim);
            let blocks = blocks(start, count, cuts.per_tile);
            let (sums, mut masks) =
                self.evaluation_chunk(&pipes, &run, specs, (start, count), (grid, blocks))?;
            add_chunk_sums(&run, &sums, specs, (blocks, &masks), acc);
            strip_unstable(&mut masks, specs);
            acc.joint.add(start, &masks);
            start += count;
            since_flush += count;
            progress(count);
            if since_flush + cuts.chunk > FLUSH_SAMPLES || start >= range.end {
                self.flush(&run.groups, acc)?;
                since_flush = 0;
            }
        }
        Ok(())
    }
}

impl GpuBackend {
    /// The model, the frequencies with their histogram windows, the band buffer,
    /// and each frequency group's buffers and bind group.
    fn evaluation_buffers(
        &self,
        plan: &Plan,
        pipes: &Pipelines,
        cuts: &EvaluationCuts,
    ) -> Result<EvaluationBuffers> {
        let ctx = &self.ctx;
        let scope = self.out_of_memory_scope();
        let mut model = upload::model(plan)?;
        let pilot = upload::pilot(plan);
        for (spec, &shift) in model.specs.iter_mut().zip(&pilot.band_shifts) {
            spec.band_shift = shift;
        }
        let model = ctx.buffer_init("model", bytemuck::bytes_of(&model), STORAGE);
        let freqs = upload::frequencies(plan, Some(&pilot));
        let freqs = ctx.buffer_init("freqs", bytemuck::cast_slice(&freqs), STORAGE);
        let specs = plan.specs.len() as u64;
        let band_usage = STORAGE | wgpu::BufferUsages::COPY_SRC;
        let band = ctx.buffer("band", (specs + 1) * cuts.chunk * 4, band_usage);
        let masks_read = ctx.buffer("masks read", cuts.chunk * 4, READ_BACK);
        let dump = ctx.buffer("dump", 16, STORAGE);
        let shared = (&model, &freqs, &band, &dump);
        let groups = cuts
            .groups(plan.freqs.len() as u64)
            .into_iter()
            .map(|g| self.group(pipes, shared, (cuts.tiles_max, cuts.per_tile), specs, g))
            .collect();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "{}: cannot allocate the buffers ({e}); try fewer frequencies",
                ctx.info.name
            )));
        }
        ctx.check()?;
        Ok(EvaluationBuffers {
            groups,
            shifts: pilot.shifts,
            band_shifts: pilot.band_shifts,
            _model: model,
            _freqs: freqs,
            band,
            masks_read,
            _dump: dump,
        })
    }

    /// One frequency group's buffers: per spec, `count` rows and the band-worst row.
    fn group(
        &self,
        pipes: &Pipelines,
        (model, freqs, band, dump): (&wgpu::Buffer, &wgpu::Buffer, &wgpu::Buffer, &wgpu::Buffer),
        (tiles_max, per_tile): (u64, u64),
        specs: u64,
        (first, count): (u64, u64),
    ) -> Group {
        let ctx = &self.ctx;
        let copy = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let rows = specs * (count + 1);
        let dispatch = ctx.dispatch_buffer();
        let hist = ctx.buffer("hist", rows * BINS as u64 * 4, STORAGE | copy);
        let counters = ctx.buffer("counters", rows * 8, STORAGE | copy);
        let partials = ctx.buffer("partials", tiles_max * rows * 8, STORAGE);
        // A chunk of whole tiles starting anywhere spans at most this many blocks.
        let blocks_max = tiles_max * per_tile / SPAN + 2;
        let sums = ctx.buffer("sums", blocks_max * rows * 8, STORAGE | copy);
        let sums_read = ctx.buffer("sums read", blocks_max * rows * 8, READ_BACK);
        let bind = Bindings {
            dispatch: &dispatch,
            model,
            freqs,
            hist: &hist,
            counters: &counters,
            band,
            partials: &partials,
            sums: &sums,
            dump,
        }
        .bind_group(ctx, pipes);
        Group {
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
        }
    }

    /// Run one chunk, `(start, count)` samples, over every group: evaluate, the
    /// band-worst rows and failure masks, the per-row reduction of each of its
    /// `blocks`. Returns each group's row sums, block-major, and each sample's
    /// mask of failed specs.
    fn evaluation_chunk(
        &self,
        pipes: &Pipelines,
        run: &EvaluationBuffers,
        specs: usize,
        (start, count): (u64, u64),
        (grid, blocks): (TileGrid, usize),
    ) -> Result<(Vec<Vec<u8>>, Vec<u32>)> {
        let ctx = &self.ctx;
        let groups = &run.groups;
        for g in groups {
            let d = Dispatch::chunk(start, count, (g.first, g.count), grid);
            ctx.queue
                .write_buffer(&g.dispatch, 0, bytemuck::bytes_of(&d));
        }
        let workgroups = (grid.x as u32, grid.y as u32);
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        for g in groups {
            Self::pass(&mut enc, &pipes.evaluate, &g.bind, workgroups);
        }
        // The band-worst rows belong to the first group.
        Self::pass(&mut enc, &pipes.band_worst, &groups[0].bind, workgroups);
        for g in groups {
            let rows = ((g.rows as u32).div_ceil(SMALL_WORKGROUP), blocks as u32);
            Self::pass(&mut enc, &pipes.reduce, &g.bind, rows);
            let bytes = blocks as u64 * g.rows * 8;
            enc.copy_buffer_to_buffer(&g.sums, 0, &g.sums_read, 0, bytes);
        }
        // The masks follow the specs' band-worst values: band[specs × count + i].
        let masks_at = specs as u64 * count * 4;
        enc.copy_buffer_to_buffer(&run.band, masks_at, &run.masks_read, 0, count * 4);
        ctx.queue.submit([enc.finish()]);
        let mut reads: Vec<&wgpu::Buffer> = groups.iter().map(|g| &g.sums_read).collect();
        reads.push(&run.masks_read);
        let mut data = ctx.read_back(&reads)?;
        let masks = data.pop().unwrap_or_default();
        let masks = bytemuck::cast_slice::<u8, u32>(&masks)[..count as usize].to_vec();
        Ok((data, masks))
    }

    /// Add the GPU's counts and maxima to the host accumulators and clear them:
    /// the counters of every group, then the histograms through one staging
    /// buffer of at most STAGE_BYTES, added up where they are mapped.
    fn flush(&self, groups: &[Group], acc: &mut Accumulators) -> Result<()> {
        let ctx = &self.ctx;
        let counter_reads: Vec<wgpu::Buffer> = groups
            .iter()
            .map(|g| ctx.buffer("counters read", g.rows * 8, READ_BACK))
            .collect();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        for (g, c) in groups.iter().zip(&counter_reads) {
            enc.copy_buffer_to_buffer(&g.counters, 0, c, 0, g.rows * 8);
            enc.clear_buffer(&g.counters, 0, None);
        }
        ctx.queue.submit([enc.finish()]);
        let counters: Vec<Vec<u32>> = ctx
            .read_back(&counter_reads.iter().collect::<Vec<_>>())?
            .iter()
            .map(|b| bytemuck::cast_slice(b).to_vec())
            .collect();
        let row_bytes = BINS as u64 * 4;
        let most = groups.iter().map(|g| g.rows).max().unwrap_or(0);
        let piece = (STAGE_BYTES / row_bytes).clamp(1, most.max(1));
        let stage = ctx.buffer("hist read", piece * row_bytes, READ_BACK);
        for (gi, (g, counters)) in groups.iter().zip(&counters).enumerate() {
            for first in (0..g.rows).step_by(piece as usize) {
                let rows = piece.min(g.rows - first);
                let mut enc = ctx.device.create_command_encoder(&Default::default());
                enc.copy_buffer_to_buffer(&g.hist, first * row_bytes, &stage, 0, rows * row_bytes);
                ctx.queue.submit([enc.finish()]);
                ctx.read_mapped(&[&stage], |_, bytes| {
                    let hist: &[u32] = bytemuck::cast_slice(bytes);
                    for r in first as usize..(first + rows) as usize {
                        let (s, j) = (r / (g.count as usize + 1), r % (g.count as usize + 1));
                        let a = if j < g.count as usize {
                            &mut g.frequencies(acc, s)[j]
                        } else if gi == 0 {
                            &mut acc.specs[s].band_worst
                        } else {
                            continue;
                        };
                        let at = (r - first as usize) * BINS;
                        add_counts(a, &hist[at..at + BINS], counters, r);
                    }
                })?;
            }
        }
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        for g in groups {
            enc.clear_buffer(&g.hist, 0, None);
        }
        ctx.queue.submit([enc.finish()]);
        Ok(())
    }
}

/// The blocks of SPAN absolute samples that a chunk of `count` samples from
/// `start` spans, as the `reduce` stage cuts them: a tile belongs to the block
/// its first sample is in.
fn blocks(start: u64, count: u64, per_tile: u64) -> usize {
    let last_tile = count.div_ceil(per_tile).max(1) - 1;
    ((start % SPAN + last_tile * per_tile) / SPAN + 1) as usize
}

/// Leave each unstable sample's mask (UNSTABLE_BIT, lot plans) with every
/// spec's bit, as the CPU sets it.
fn strip_unstable(masks: &mut [u32], specs: usize) {
    for m in masks.iter_mut() {
        if *m & UNSTABLE_BIT != 0 {
            *m = (1u32 << specs) - 1;
        }
    }
}

/// Add a chunk's row sums, block by block, to the host accumulators; the last
/// row of each spec's block in the first group is that spec's band-worst. The
/// samples `band_worst` flagged unstable in `masks` (lot plans) were left out
/// of every row: each row's n counts the others, its `unstable` those.
///
/// The rows hold Σ(m − c) and Σ(m − c)²: Σm = Σ(m − c) + n c and
/// Σm² = Σ(m − c)² + 2c Σ(m − c) + n c². Every term is exact in f64 (n c² as a
/// product and its error), so the exact sums do not depend on how the samples
/// were cut into chunks, only on the blocks' f32 sums.
fn add_chunk_sums(
    run: &EvaluationBuffers,
    data: &[Vec<u8>],
    specs: usize,
    (blocks, masks): (usize, &[u32]),
    acc: &mut Accumulators,
) {
    let unstable = masks.iter().filter(|&&m| m & UNSTABLE_BIT != 0).count() as u64;
    for b in 0..blocks {
        each_row(run, data, specs, b, acc, &mut |a, [d, d2], c| {
            let (d, d2, c) = (d as f64, d2 as f64, c as f64);
            a.sum.add(d);
            a.sum_sq.add(d2);
            a.sum_sq.add(2.0 * c * d);
        });
    }
    let n = masks.len() as u64 - unstable;
    acc.joint.unstable += unstable;
    // Any block's rows name each row's shift: the first one's.
    each_row(run, data, specs, 0, acc, &mut |a, _, c| {
        let (c, nf) = (c as f64, n as f64);
        let (c2, nc2) = (c * c, nf * (c * c));
        a.sum.add(nf * c);
        a.sum_sq.add(nc2);
        a.sum_sq.add(nf.mul_add(c2, -nc2));
        a.n += n;
        a.unstable += unstable;
    });
}

/// `f(accumulator, block b's sums of its row, the row's shift)` for every row
/// of every group: each spec's frequencies, and in the first group its band-worst.
fn each_row(
    run: &EvaluationBuffers,
    data: &[Vec<u8>],
    specs: usize,
    b: usize,
    acc: &mut Accumulators,
    f: &mut dyn FnMut(&mut MetricAccumulator, [f32; 2], f32),
) {
    let freqs = acc.specs.first().map_or(0, |s| s.frequencies.len());
    for (gi, (g, bytes)) in run.groups.iter().zip(data).enumerate() {
        let rows = g.rows as usize;
        let block: &[[f32; 2]] = bytemuck::cast_slice(&bytes[b * rows * 8..(b + 1) * rows * 8]);
        for s in 0..specs {
            let first = s * freqs + g.first as usize;
            let shifts = &run.shifts[first..first + g.count as usize];
            let row = &block[g.row(s, 0)..g.row(s, g.count as usize)];
            for ((a, &sums), &c) in g.frequencies(acc, s).iter_mut().zip(row).zip(shifts) {
                f(a, sums, c);
            }
            if gi == 0 {
                let band = block[g.row(s, g.count as usize)];
                f(&mut acc.specs[s].band_worst, band, run.band_shifts[s]);
            }
        }
    }
}

/// Add a row's histogram and row `r` of the group's counters (yield count, f32
/// bits of the largest m²) to `a`.
fn add_counts(a: &mut MetricAccumulator, hist: &[u32], counters: &[u32], r: usize) {
    // Empty bins are not written: their pages stay unallocated (`Accumulators::new`).
    for (c, &x) in a.counts.iter_mut().zip(hist) {
        if x != 0 {
            *c += x as u64;
        }
    }
    a.pass += counters[2 * r] as u64;
    let m = f32::from_bits(counters[2 * r + 1]) as f64;
    if m > a.max_square {
        a.max_square = m;
    }
}

impl Dispatch {
    /// A chunk of `count` samples from `start`, over frequencies `first..first + freqs`.
    fn chunk(start: u64, count: u64, freq: (u32, u32), grid: TileGrid) -> Dispatch {
        Dispatch {
            start_lo: start as u32,
            start_hi: (start >> 32) as u32,
            count: count as u32,
            freq_first: freq.0,
            freq_count: freq.1,
            tiles: grid.tiles as u32,
            tiles_x: grid.x as u32,
            dump_count: 0,
            dump_spec: 0,
            pad0: 0,
            pad1: 0,
            pad2: 0,
        }
    }
}
