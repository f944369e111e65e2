// Structures shared with Rust (src/engine/gpu/layout.rs) and the bindings every
// stage sees. Sizes and offsets are checked against Rust by src/engine/gpu/layout_tests.rs.
//
// The constants (MAX_TERMS, WORKGROUP, BINS, WINDOW, the DIST_/TERM_/METRIC_/
// DESIGN_/SLOT_ codes, ...) are not declared here: Rust prepends them
// (layout.rs `shared_constants`), so both sides read one definition.

// One dispatch: a chunk of samples and a group of frequencies.
struct Dispatch {
    start_lo: u32,        // absolute index of the chunk's first sample
    start_hi: u32,
    count: u32,           // samples in the chunk
    freq_first: u32,      // first frequency of the group
    freq_count: u32,      // frequencies in the group; per spec, row freq_count is the band-worst
    tiles: u32,           // workgroup tiles of the chunk
    tiles_x: u32,         // tiles per row of the 2-D dispatch
    dump_count: u32,      // samples to dump (parity tests)
    dump_spec: u32,       // the spec dump_error evaluates
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// A random factor: which model slot it sets, its design dimension and distribution.
struct FactorParams {
    slot: u32,            // SLOT_PHI .. SLOT_SIGMA_ETA
    dim: u32,
    dist: u32,            // DIST_CONSTANT .. DIST_LOGNORMAL
    dim_key: u32,         // LHS permutation key or Sobol' scramble seed
    p: array<vec4<f32>, 2>,
    model_scale: f32,
    dim_key_b: u32,       // key of dimension factor_count + dim (sensitivity matrix B)
    group: u32,           // the factor's input of the Sobol' indices (Plan::groups)
    correlated: u32,      // 1: its draw goes through the Gaussian copula
}

// A spec: its metric, threshold and band.
struct SpecParams {
    metric: u32,          // METRIC_COMPLEX .. METRIC_DRIFT
    threshold_square: f32, // max_error²
    band_first: u32,      // absolute frequency indices of the band, inclusive (first > last: empty)
    band_last: u32,
    max_error: f32,       // the sensitivity's joint failure compares |m| with it
    band_shift: f32,      // the band-worst row's sums are of m − band_shift (FrequencyParams.shift)
    pad1: u32,
    pad2: u32,
}

// Everything constant over a run.
struct Model {
    constants: array<vec4<f32>, 3>,   // the MODEL_SLOTS slots at their constant values
    cross_up: vec4<f32>,              // e × u in N coordinates (zero for a vertical axis)
    up: vec4<f32>,                    // u in N coordinates
    cross_earth: vec4<f32>,           // e × Ω_E in N coordinates, rad/s
    terms: array<vec4<u32>, 3>,       // term kinds: TERM_CONSTANT, k = 1..8 β_k, TERM_KAPPA
    key: vec2<u32>,                   // Philox key (the seed)
    design: u32,                      // DESIGN_MC, DESIGN_LHS, DESIGN_SOBOL
    design_samples: u32,              // N, the LHS strata
    factor_count: u32,
    term_count: u32,
    spec_count: u32,
    frequencies: u32,                 // F: freqs holds spec_count × F entries, spec-major
    per_sample_delay: u32,
    gravity: f32,
    calibration_count: u32,           // calibration frequencies of the axis-corrected reduction; 0: direct
    input_count: u32,                 // Sobol' inputs (factor groups); < factor_count: correlated, copula applies
    factors: array<FactorParams, MAX_RANDOM_FACTORS>,
    directions: array<u32, SOBOL_WORDS>,     // Sobol' direction numbers, 32 per dimension
    specs: array<SpecParams, MAX_SPECS>,
    calibration: array<CalibrationParams, MAX_CALIBRATION>,
    lot: LotParams,                   // the lot's gyro parameters (lot plans; zero otherwise)
    copula: array<vec4<f32>, COPULA_VECTORS>, // the copula's Cholesky factor, row-major, 4 to a vector
}

// A corner of a loop's w(s) that a lot varies: loop (0 x, 1 y), zero or pole,
// real or pair, the factors that set ω and ζ (LOT_NONE: nominal), nominal ω (rad/s), ζ.
struct LotCorner {
    loop_index: u32,
    zero: u32,
    pair: u32,
    freq_factor: u32,
    damping_factor: u32,
    omega: f32,
    damping: f32,
    pad0: u32,
}

// A lot's gyro (layout.rs LotParams): the factors that set H, A, m and the
// gains (LOT_NONE: nominal), the nominal values, whether σ_z, σ_q, σ_η come from
// the physical Δz, q, η, each loop's fixed num and den in s̄ of the nominal gyro
// (num_x, den_x, num_y, den_y; ascending powers) and the varied corners.
struct LotParams {
    h_factor: u32,
    a_factor: u32,
    m_factor: u32,
    gain_x_factor: u32,
    gain_y_factor: u32,
    corner_count: u32,
    physical_z: u32,
    physical_q: u32,
    physical_eta: u32,
    h0: f32,
    a0: f32,
    m0: f32,
    k0_x: f32,
    k0_y: f32,
    pad0: u32,
    pad1: u32,
    degrees: array<u32, 4>,
    fixed: array<array<f32, LOOP_POLY>, 4>,
    corners: array<LotCorner, MAX_LOT_CORNERS>,
}

// One calibration frequency of the axis-corrected reduction (docs/model.md §9): both
// outputs' folded bases, W_y0 and W_xx, and ν = 2πf.
struct CalibrationParams {
    y_basis: array<vec2<f32>, MAX_TERMS>,
    x_basis: array<vec2<f32>, MAX_TERMS>,
    w_y: vec2<f32>,
    w_x: vec2<f32>,
    nu: f32,
    pad0: u32,
    eps: vec2<f32>,       // ε(f), the cross-axis coupling
    w_loop_x: vec2<f32>,  // the nominal gyro's w_x(jν), w_y(jν) (lot samples' bases)
    w_loop_y: vec2<f32>,
    noise: vec2<f32>,     // (σ_y, σ_x) of the outputs' noise (noise.wgsl); zero: noiseless
}

// One (spec, frequency), at freqs[spec * F + frequency]: the spec's folded basis
// (a drift spec's holds only the drift terms), W_y0, what multiplies |e|² into
// m² (1/|W_y0|², 1 or the drift scale²), the privatized histogram window; for
// the axis-corrected reduction the x output's basis (a drift spec's: its drift
// terms) and W_xx (zero for the direct one).
struct FrequencyParams {
    basis: array<vec2<f32>, MAX_TERMS>,
    w: vec2<f32>,
    inv_w_square: f32,
    w_abs: f32,
    nu: f32,
    window_lo: u32,
    x_basis: array<vec2<f32>, MAX_TERMS>,
    w_x: vec2<f32>,
    shift: f32,           // the row's tile sums are of m − shift and its square (layout.rs)
    pad0: f32,
    eps: vec2<f32>,       // ε(f), the cross-axis coupling
    w_loop_x: vec2<f32>,  // the nominal gyro's w_x(jν), w_y(jν) (lot samples' bases)
    w_loop_y: vec2<f32>,
    noise: vec2<f32>,     // (σ_y, σ_x) of the outputs' noise (noise.wgsl); zero: noiseless
}

@group(0) @binding(0) var<uniform> dispatch: Dispatch;
@group(0) @binding(1) var<storage, read> model: Model;
@group(0) @binding(2) var<storage, read> freqs: array<FrequencyParams>;
// rows × BINS counts; rows = spec_count × (freq_count + 1), spec-major, the last
// row of each spec's block its band-worst.
@group(0) @binding(3) var<storage, read_write> hist: array<atomic<u32>>;
// Per row: yield count, then the f32 bits of the largest m².
@group(0) @binding(4) var<storage, read_write> counters: array<atomic<u32>>;
// Per spec and sample of the chunk (band[spec * count + sample]): f32 bits of the
// sample's band-worst m²; then, at band[spec_count * count + sample], the
// sample's mask of failed specs (bit s: spec s).
@group(0) @binding(5) var<storage, read_write> band: array<atomic<u32>>;
// Per (tile, row): Σ m and Σ m² of the tile.
@group(0) @binding(6) var<storage, read_write> partials: array<vec2<f32>>;
// Per row: the chunk's Σ m and Σ m².
@group(0) @binding(7) var<storage, read_write> sums: array<vec2<f32>>;
// The stage dumps' records (src/engine/gpu/layout.rs): binding 8 holds the
// records of the one dump entry point a pipeline runs, so each declares it as
// its own record type.
struct DrawRecord {
    bits: u32,
    lower: f32,
    upper: f32,
    centered: f32,
}

struct CoefficientsRecord {
    a: array<f32, MAX_TERMS>,
    kappa: f32,
    tau: f32,
    phi_hat: f32,
}

struct ErrorRecord {
    re: f32,
    im: f32,
    metric: f32,
}

struct LotRecord {
    stable: u32,
    w_y0: array<f32, 2>,
    w_xx: array<f32, 2>,
    y: array<f32, RECORD_BASIS_WORDS>,
    x: array<f32, RECORD_BASIS_WORDS>,
}

@group(0) @binding(8) var<storage, read_write> draw_records: array<DrawRecord>;
@group(0) @binding(8) var<storage, read_write> value_records: array<f32>;
@group(0) @binding(8) var<storage, read_write> coefficient_records: array<CoefficientsRecord>;
@group(0) @binding(8) var<storage, read_write> error_records: array<ErrorRecord>;
@group(0) @binding(8) var<storage, read_write> lot_records: array<LotRecord>;
