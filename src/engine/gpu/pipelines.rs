//! The WGSL stages assembled into one module, and their compute pipelines.

use super::device::GpuContext;
use super::layout::wgsl_prelude;
use crate::error::{Error, Result};

/// The stages, in dependency order; each is named after the CPU code it mirrors.
pub const STAGES: [(&str, &str); 12] = [
    ("layout.wgsl", include_str!("../../../shaders/layout.wgsl")),
    ("common.wgsl", include_str!("../../../shaders/common.wgsl")),
    ("math.wgsl", include_str!("../../../shaders/math.wgsl")),
    ("philox.wgsl", include_str!("../../../shaders/philox.wgsl")),
    ("noise.wgsl", include_str!("../../../shaders/noise.wgsl")),
    (
        "designs.wgsl",
        include_str!("../../../shaders/designs.wgsl"),
    ),
    (
        "distributions.wgsl",
        include_str!("../../../shaders/distributions.wgsl"),
    ),
    ("lot.wgsl", include_str!("../../../shaders/lot.wgsl")),
    (
        "coefficients.wgsl",
        include_str!("../../../shaders/coefficients.wgsl"),
    ),
    (
        "evaluate.wgsl",
        include_str!("../../../shaders/evaluate.wgsl"),
    ),
    (
        "band_worst.wgsl",
        include_str!("../../../shaders/band_worst.wgsl"),
    ),
    (
        "sensitivity.wgsl",
        include_str!("../../../shaders/sensitivity.wgsl"),
    ),
];

pub const DUMP_STAGE: &str = include_str!("../../../shaders/dump.wgsl");

/// The entry points of `dump.wgsl`, one per stage, for the stage-level parity tests.
#[cfg(test)]
pub const DUMP_ENTRIES: [&str; 5] = [
    "dump_draws",
    "dump_values",
    "dump_coefficients",
    "dump_error",
    "dump_lot",
];

/// lot.wgsl's names without its work, for plans without a lot.
pub const LOT_STUB: &str = include_str!("../../../shaders/lot_stub.wgsl");

/// The whole module: the constants shared with Rust, every stage, then the
/// dump entry points.
#[cfg(test)]
pub fn source() -> String {
    source_for(true)
}

/// The module a pipeline compiles: for a plan without a lot (`lot` false),
/// lot.wgsl replaced by `LOT_STUB`, so that the nominal pipelines compile
/// no per-sample transfer functions or Routh test (all behind LOT == 1).
pub fn source_for(lot: bool) -> String {
    let mut s = wgsl_prelude();
    for (name, text) in STAGES {
        let (name, text) = if name == "lot.wgsl" && !lot {
            ("lot_stub.wgsl", LOT_STUB)
        } else {
            (name, text)
        };
        s.push_str(&format!("// ---- {name}\n"));
        s.push_str(text);
        s.push('\n');
    }
    s.push_str("// ---- dump.wgsl\n");
    s.push_str(DUMP_STAGE);
    s
}

pub struct Pipelines {
    pub layout: wgpu::BindGroupLayout,
    pub evaluate: wgpu::ComputePipeline,
    pub band_worst: wgpu::ComputePipeline,
    pub reduce: wgpu::ComputePipeline,
    pub sensitivity: wgpu::ComputePipeline,
    /// Kept for the dump entry points, which are compiled only when a test asks.
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    terms: u32,
    samples: u32,
    /// Compiled for a lot plan (the LOT override): per-sample gyros.
    lot: bool,
}

fn entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The one layout every stage shares (shaders/layout.wgsl): the dispatch
/// uniform, two read-only inputs, six read-write outputs. One explicit layout,
/// rather than one derived per pipeline, lets a frequency group's single bind
/// group serve evaluate, band_worst and reduce alike.
fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let read = wgpu::BufferBindingType::Storage { read_only: true };
    let write = wgpu::BufferBindingType::Storage { read_only: false };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("gyrotol"),
        entries: &[
            entry(0, wgpu::BufferBindingType::Uniform),
            entry(1, read),
            entry(2, read),
            entry(3, write),
            entry(4, write),
            entry(5, write),
            entry(6, write),
            entry(7, write),
            entry(8, write),
        ],
    })
}

impl Pipelines {
    /// Compile for a plan's number of terms and samples per thread, and for
    /// per-sample gyros (`lot`, a lot plan) or the nominal one.
    pub fn new(ctx: &GpuContext, terms: u32, samples: u32, lot: bool) -> Result<Pipelines> {
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("gyrotol"),
            source: wgpu::ShaderSource::Wgsl(source_for(lot).into()),
        });
        let layout = bind_group_layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gyrotol"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |name: &str| {
            compile(
                device,
                &module,
                &pipeline_layout,
                (terms, samples, lot),
                name,
            )
        };
        let pipelines = Pipelines {
            evaluate: pipeline("evaluate"),
            band_worst: pipeline("band_worst"),
            reduce: pipeline("reduce"),
            sensitivity: pipeline("sensitivity"),
            layout,
            module: module.clone(),
            pipeline_layout: pipeline_layout.clone(),
            terms,
            samples,
            lot,
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "the shaders do not compile on {}: {e}",
                ctx.info.name
            )));
        }
        ctx.check()?;
        Ok(pipelines)
    }

    /// Compile one entry point of `dump.wgsl` (DUMP_ENTRIES) for these constants.
    pub fn dump_stage(&self, ctx: &GpuContext, name: &str) -> Result<wgpu::ComputePipeline> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let p = compile(
            &ctx.device,
            &self.module,
            &self.pipeline_layout,
            (self.terms, self.samples, self.lot),
            name,
        );
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "the dump stage {name} does not compile on {}: {e}",
                ctx.info.name
            )));
        }
        ctx.check()?;
        Ok(p)
    }
}

fn compile(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    (terms, samples, lot): (u32, u32, bool),
    name: &str,
) -> wgpu::ComputePipeline {
    let constants = [
        ("TERMS", terms as f64),
        ("SAMPLES", samples as f64),
        ("LOT", lot as u32 as f64),
    ];
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(name),
        layout: Some(layout),
        module,
        entry_point: Some(name),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &constants,
            zero_initialize_workgroup_memory: true,
        },
        cache: None,
    })
}
