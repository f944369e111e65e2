// Helpers of several stages: the workgroup reduction, the tile and sample
// indexing of a chunk, and the histogram's bin of an m².

// Terms of the plan and samples per thread, set per pipeline (pipelines.rs).
override TERMS: u32 = 4u;
override SAMPLES: u32 = 8u;

// Yield count and largest m² of the workgroup for the current row (evaluate, band_worst).
var<workgroup> wg_pass: atomic<u32>;
var<workgroup> wg_max: atomic<u32>;
// Scratch of workgroup_sum.
var<workgroup> reduce_sum: array<vec4<f32>, WORKGROUP>;

// What a `switch` on a code returns for a code it does not know (only a bug
// can send one): a NaN, which turns every metric it reaches non-finite, so
// that the run stops with an error instead of computing something else.
fn unknown_code() -> f32 {
    return bitcast<f32>(0x7fc00000u);
}

// histogram::bin_of_square_f32.
fn bin_of_square(m2: f32) -> u32 {
    let raw = i32(bitcast<u32>(m2) >> (23u - SUB_BITS)) - F32_OFFSET;
    return u32(clamp(raw, 0, i32(OVERFLOW_BIN)));
}

// Σ over the workgroup of each thread's four values, returned to every thread.
// Every stage's reduction goes through here. Call it in uniform control flow:
// it holds barriers.
fn workgroup_sum(mine: vec4<f32>, lid: u32) -> vec4<f32> {
    reduce_sum[lid] = mine;
    workgroupBarrier();
    for (var stride = WORKGROUP / 2u; stride > 0u; stride = stride / 2u) {
        if (lid < stride) {
            reduce_sum[lid] = reduce_sum[lid] + reduce_sum[lid + stride];
        }
        workgroupBarrier();
    }
    let total = reduce_sum[0];
    workgroupBarrier();
    return total;
}

fn tile_index(wg: vec3<u32>) -> u32 {
    return wg.x + wg.y * dispatch.tiles_x;
}

// The chunk-local index of a thread's s-th sample; consecutive threads, consecutive samples.
fn local_sample(tile: u32, s: u32, lid: u32) -> u32 {
    return tile * WORKGROUP * SAMPLES + s * WORKGROUP + lid;
}

// Absolute index (lo, hi) of a chunk-local sample.
fn absolute_index(local: u32) -> vec2<u32> {
    let lo = dispatch.start_lo + local;
    return vec2<u32>(lo, dispatch.start_hi + select(0u, 1u, lo < local));
}
