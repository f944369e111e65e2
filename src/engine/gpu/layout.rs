//! The structures shared with WGSL (`shaders/layout.wgsl`), in one place:
//! `#[repr(C)]`, bytemuck Pod, explicit padding. tests/suite/gpu_layout.rs parses the
//! WGSL with naga and checks every size and field offset against these.

use bytemuck::{Pod, Zeroable};

/// Terms, samples per thread and factors the shaders hold at most.
pub const MAX_TERMS: usize = 10;
pub const MAX_SAMPLES_PER_THREAD: u32 = 16;
pub const MAX_FACTORS: usize = 16;
pub const WORKGROUP: u32 = 256;
/// Histogram bins privatized per workgroup.
pub const WINDOW: u32 = 2048;
pub const SOBOL_WORDS: usize = 2048;

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct Dispatch {
    pub start_lo: u32,
    pub start_hi: u32,
    pub count: u32,
    pub freq_first: u32,
    pub freq_count: u32,
    pub band_first: u32,
    pub band_last: u32,
    pub tiles: u32,
    pub tiles_x: u32,
    pub dump_count: u32,
    pub pad0: u32,
    pub pad1: u32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct FactorParams {
    pub slot: u32,
    pub dim: u32,
    pub dist: u32,
    pub dim_key: u32,
    pub p: [[f32; 4]; 2],
    pub model_scale: f32,
    /// The key of dimension k + dim (matrix B of a sensitivity study).
    pub dim_key_b: u32,
    pub pad1: f32,
    pub pad2: f32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct Model {
    pub constants: [[f32; 4]; 3],
    pub cross_up: [f32; 4],
    pub up: [f32; 4],
    pub cross_earth: [f32; 4],
    pub terms: [[u32; 4]; 3],
    pub key: [u32; 2],
    pub design: u32,
    pub design_samples: u32,
    pub factor_count: u32,
    pub term_count: u32,
    pub metric: u32,
    pub per_sample_delay: u32,
    pub threshold_square: f32,
    pub gravity: f32,
    pub pad0: u32,
    pub pad1: u32,
    pub factors: [FactorParams; MAX_FACTORS],
    pub directions: [u32; SOBOL_WORDS],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct FrequencyParams {
    pub basis: [[f32; 2]; MAX_TERMS],
    pub w: [f32; 2],
    pub inv_w_square: f32,
    pub w_abs: f32,
    pub nu: f32,
    pub window_lo: u32,
}

/// Size and field offsets of a shared struct, for the layout test.
pub struct StructLayout {
    pub name: &'static str,
    pub size: usize,
    pub fields: Vec<(&'static str, usize)>,
}

macro_rules! layout {
    ($t:ident { $($f:ident),* $(,)? }) => {
        StructLayout {
            name: stringify!($t),
            size: std::mem::size_of::<$t>(),
            fields: vec![$((stringify!($f), std::mem::offset_of!($t, $f))),*],
        }
    };
}

pub fn shared_layouts() -> Vec<StructLayout> {
    vec![
        layout!(Dispatch {
            start_lo,
            start_hi,
            count,
            freq_first,
            freq_count,
            band_first,
            band_last,
            tiles,
            tiles_x,
            dump_count,
            pad0,
            pad1
        }),
        layout!(FactorParams {
            slot,
            dim,
            dist,
            dim_key,
            p,
            model_scale,
            dim_key_b,
            pad1,
            pad2
        }),
        layout!(Model {
            constants,
            cross_up,
            up,
            cross_earth,
            terms,
            key,
            design,
            design_samples,
            factor_count,
            term_count,
            metric,
            per_sample_delay,
            threshold_square,
            gravity,
            pad0,
            pad1,
            factors,
            directions
        }),
        layout!(FrequencyParams {
            basis,
            w,
            inv_w_square,
            w_abs,
            nu,
            window_lo
        }),
    ]
}
