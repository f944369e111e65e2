//! Buffers and bind groups: every stage sees the nine bindings of
//! shaders/layout.wgsl, in binding order.

use super::device::GpuContext;
use super::pipelines::Pipelines;
use wgpu::util::DeviceExt;

pub const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE;
/// A buffer the host maps to read what the GPU copied into it.
pub const READ_BACK: wgpu::BufferUsages =
    wgpu::BufferUsages::MAP_READ.union(wgpu::BufferUsages::COPY_DST);
/// A dispatch uniform, rewritten per chunk.
pub const DISPATCH: wgpu::BufferUsages =
    wgpu::BufferUsages::UNIFORM.union(wgpu::BufferUsages::COPY_DST);

impl GpuContext {
    /// A zeroed buffer; at least 16 bytes, since a binding may not be empty.
    pub fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(16),
            usage,
            mapped_at_creation: false,
        })
    }

    pub fn buffer_init(
        &self,
        label: &str,
        bytes: &[u8],
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage,
            })
    }

    pub fn dispatch_buffer(&self) -> wgpu::Buffer {
        let size = std::mem::size_of::<super::layout::Dispatch>() as u64;
        self.buffer("dispatch", size, DISPATCH)
    }
}

/// The buffers of one bind group, named as in shaders/layout.wgsl.
pub struct Bindings<'a> {
    pub dispatch: &'a wgpu::Buffer,
    pub model: &'a wgpu::Buffer,
    pub freqs: &'a wgpu::Buffer,
    pub hist: &'a wgpu::Buffer,
    pub counters: &'a wgpu::Buffer,
    pub band: &'a wgpu::Buffer,
    pub partials: &'a wgpu::Buffer,
    pub sums: &'a wgpu::Buffer,
    pub dump: &'a wgpu::Buffer,
}

impl Bindings<'_> {
    pub fn bind_group(&self, ctx: &GpuContext, pipes: &Pipelines) -> wgpu::BindGroup {
        let buffers = [
            self.dispatch,
            self.model,
            self.freqs,
            self.hist,
            self.counters,
            self.band,
            self.partials,
            self.sums,
            self.dump,
        ];
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gyrotol"),
            layout: &pipes.layout,
            entries: &entries,
        })
    }
}

/// A bind group for a stage that writes only partial sums (sensitivity) or only
/// a dump stage (`dump_*`): the bindings it does not use get 16-byte buffers, since
/// a bind group must bind every entry of the shared layout.
pub fn bind_partial(
    ctx: &GpuContext,
    pipes: &Pipelines,
    [dispatch, model, freqs]: [&wgpu::Buffer; 3],
    partials: Option<&wgpu::Buffer>,
    dump: Option<&wgpu::Buffer>,
) -> wgpu::BindGroup {
    let unbound = |name: &str| ctx.buffer(name, 16, STORAGE);
    let (hist, counters, band, sums) = (
        unbound("hist"),
        unbound("counters"),
        unbound("band"),
        unbound("sums"),
    );
    let (unused_partials, unused_dump) = (unbound("partials"), unbound("dump"));
    Bindings {
        dispatch,
        model,
        freqs,
        hist: &hist,
        counters: &counters,
        band: &band,
        partials: partials.unwrap_or(&unused_partials),
        sums: &sums,
        dump: dump.unwrap_or(&unused_dump),
    }
    .bind_group(ctx, pipes)
}
