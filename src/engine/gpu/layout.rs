//! The structures shared with WGSL (`shaders/layout.wgsl`), in one place:
//! `#[repr(C)]`, bytemuck Pod, explicit padding. src/engine/gpu/layout_tests.rs parses the
//! WGSL with naga and checks every size and field offset against these.

use bytemuck::{Pod, Zeroable};

/// Terms, samples per thread and factors the shaders hold at most.
pub const MAX_TERMS: usize = crate::engine::plan::MAX_TERMS;
pub const MAX_SAMPLES_PER_THREAD: u32 = 16;
pub const MAX_RANDOM_FACTORS: usize = crate::limits::MAX_RANDOM_FACTORS;
/// Threads of the per-sample stages (evaluate, band_worst, sensitivity).
pub const WORKGROUP: u32 = 256;
/// Threads of the per-row and per-sample helper stages (reduce, the dump_* stages).
pub const SMALL_WORKGROUP: u32 = 64;
/// Histogram bins privatized per workgroup.
pub const WINDOW: u32 = 2048;
pub const SOBOL_WORDS: usize = 2048;
/// The model slots a sample sets (`Model::constants`, shaders' `sample_slots`).
pub const MODEL_SLOTS: u32 = 10;
/// Matrices A, B and AB_i of a sensitivity sample the shader holds at most.
pub const MAX_MATRICES: u32 = 12;
/// Specs the shaders hold at most (`Model::specs`): the study's own limit.
pub const MAX_SPECS: usize = crate::limits::MAX_SPECS;
/// Calibration frequencies of the axis-corrected reduction (`Model::calibration`).
pub const MAX_CALIBRATION: usize = crate::limits::MAX_CALIBRATION;
/// Varied corners of a lot's loops the shaders hold (`LotParams::corners`).
pub const MAX_LOT_CORNERS: usize = 8;
/// Coefficients of one loop's fixed numerator or denominator (`LotParams::fixed`).
pub const LOOP_POLY: usize = 16;
/// Coefficients of the characteristic polynomial den_x·den_y·Δ the Routh test holds.
pub const LOT_POLY: usize = 2 * LOOP_POLY;
/// No random factor sets this lot quantity: its nominal value (`LotParams`).
pub const LOT_NONE: u32 = u32::MAX;
/// The bit of a sample's failure mask that says its loop is unstable (lot plans):
/// set by `evaluate`, read by `band_worst`, stripped on the host.
pub const UNSTABLE_BIT: u32 = 1 << 31;
const _: () = assert!(MAX_SPECS < 31);
const _: () = assert!(LOOP_POLY > crate::model::validity::MAX_LOOP_DEGREE);

/// The model slot a factor's draw sets (`FactorParams::slot`).
pub struct Slot;
impl Slot {
    pub const PHI: u32 = 0;
    pub const OFFSET: u32 = 1;
    pub const OFFSET_AZIMUTH: u32 = 2;
    pub const ALPHA1: u32 = 3;
    pub const ALPHA2: u32 = 4;
    pub const KAPPA: u32 = 5;
    pub const TAU: u32 = 6;
    pub const SIGMA_Z: u32 = 7;
    pub const SIGMA_Q: u32 = 8;
    pub const SIGMA_ETA: u32 = 9;
    /// A lot parameter: it sets the sample's gyro (`LotParams`), no model slot.
    pub const LOT: u32 = 100;
}

/// A random factor's distribution (`FactorParams::dist`).
pub struct DistCode;
impl DistCode {
    pub const CONSTANT: u32 = 0;
    pub const UNIFORM: u32 = 1;
    pub const NORMAL: u32 = 2;
    pub const TRUNCATED_NORMAL: u32 = 3;
    pub const TRIANGULAR: u32 = 4;
    pub const LOGNORMAL: u32 = 5;
}

/// Where a uniform distribution is drawn from (`FactorParams::p[0].z`, an f32);
/// the shader takes any value but MIN and MAX for the centre.
pub struct AnchorCode;
impl AnchorCode {
    pub const CENTER: f32 = 0.0;
    pub const MIN: f32 = 1.0;
    pub const MAX: f32 = 2.0;
}

/// A term of the plan (`Model::terms`); β_k is k itself, 1..=8.
pub struct TermKind;
impl TermKind {
    pub const CONSTANT: u32 = 0;
    pub const KAPPA: u32 = 9;
}

/// A spec's error metric (`SpecParams::metric`).
pub struct MetricCode;
impl MetricCode {
    pub const COMPLEX: u32 = 0;
    pub const MAGNITUDE: u32 = 1;
    pub const PHASE: u32 = 2;
    pub const ABSOLUTE: u32 = 3;
    pub const DRIFT: u32 = 4;
}

/// The sampling design (`Model::design`).
pub struct DesignCode;
impl DesignCode {
    pub const MC: u32 = 0;
    pub const LHS: u32 = 1;
    pub const SOBOL: u32 = 2;
}

/// A WGSL module-scope constant's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WgslValue {
    U32(u32),
    I32(i32),
    F32(f32),
}

impl WgslValue {
    /// The literal and its type, e.g. `10u` and `u32`.
    fn literal(self) -> (String, &'static str) {
        match self {
            WgslValue::U32(v) => (format!("{v}u"), "u32"),
            WgslValue::I32(v) => (format!("{v}i"), "i32"),
            WgslValue::F32(v) => (format!("{v:?}f"), "f32"),
        }
    }
}

/// Every constant the shaders share with Rust, by its WGSL name. Rust is the
/// source: `pipelines::source` prepends these as `const` declarations, and the
/// shaders use the names, never the numbers.
pub fn shared_constants() -> Vec<(&'static str, WgslValue)> {
    use crate::stats::histogram;
    use WgslValue::{F32, I32, U32};
    vec![
        ("MAX_TERMS", U32(MAX_TERMS as u32)),
        ("RECORD_BASIS_WORDS", U32(RECORD_BASIS_WORDS as u32)),
        ("MAX_SAMPLES", U32(MAX_SAMPLES_PER_THREAD)),
        ("MAX_RANDOM_FACTORS", U32(MAX_RANDOM_FACTORS as u32)),
        ("COPULA_VECTORS", U32(COPULA_VECTORS as u32)),
        ("MAX_MATRICES", U32(MAX_MATRICES)),
        ("MAX_SPECS", U32(MAX_SPECS as u32)),
        ("MAX_CALIBRATION", U32(MAX_CALIBRATION as u32)),
        ("MODEL_SLOTS", U32(MODEL_SLOTS)),
        ("MAX_LOT_CORNERS", U32(MAX_LOT_CORNERS as u32)),
        ("LOOP_POLY", U32(LOOP_POLY as u32)),
        ("LOT_POLY", U32(LOT_POLY as u32)),
        ("LOT_NONE", U32(LOT_NONE)),
        ("UNSTABLE_BIT", U32(UNSTABLE_BIT)),
        ("SLOT_LOT", U32(Slot::LOT)),
        ("WORKGROUP", U32(WORKGROUP)),
        ("STREAM_NOISE", U32(crate::sampling::philox::stream::NOISE)),
        (
            "STREAM_CALIBRATION_NOISE",
            U32(crate::sampling::philox::stream::CALIBRATION_NOISE),
        ),
        ("SMALL_WORKGROUP", U32(SMALL_WORKGROUP)),
        ("SPAN", U32(crate::engine::SPAN as u32)),
        ("WINDOW", U32(WINDOW)),
        ("SOBOL_WORDS", U32(SOBOL_WORDS as u32)),
        ("BINS", U32(histogram::BINS as u32)),
        ("OVERFLOW_BIN", U32(histogram::OVERFLOW as u32)),
        ("SUB_BITS", U32(histogram::SUB_BITS)),
        ("F32_OFFSET", I32(histogram::F32_OFFSET as i32)),
        ("SLOT_PHI", U32(Slot::PHI)),
        ("SLOT_OFFSET", U32(Slot::OFFSET)),
        ("SLOT_OFFSET_AZIMUTH", U32(Slot::OFFSET_AZIMUTH)),
        ("SLOT_ALPHA1", U32(Slot::ALPHA1)),
        ("SLOT_ALPHA2", U32(Slot::ALPHA2)),
        ("SLOT_KAPPA", U32(Slot::KAPPA)),
        ("SLOT_TAU", U32(Slot::TAU)),
        ("SLOT_SIGMA_Z", U32(Slot::SIGMA_Z)),
        ("SLOT_SIGMA_Q", U32(Slot::SIGMA_Q)),
        ("SLOT_SIGMA_ETA", U32(Slot::SIGMA_ETA)),
        ("DIST_CONSTANT", U32(DistCode::CONSTANT)),
        ("DIST_UNIFORM", U32(DistCode::UNIFORM)),
        ("DIST_NORMAL", U32(DistCode::NORMAL)),
        ("DIST_TRUNCATED_NORMAL", U32(DistCode::TRUNCATED_NORMAL)),
        ("DIST_TRIANGULAR", U32(DistCode::TRIANGULAR)),
        ("DIST_LOGNORMAL", U32(DistCode::LOGNORMAL)),
        ("ANCHOR_MIN", F32(AnchorCode::MIN)),
        ("ANCHOR_MAX", F32(AnchorCode::MAX)),
        ("TERM_CONSTANT", U32(TermKind::CONSTANT)),
        (
            "FIRST_DRIFT_TERM",
            U32(crate::model::basis::FIRST_DRIFT_TERM as u32),
        ),
        (
            "LAST_DRIFT_TERM",
            U32(crate::model::basis::LAST_DRIFT_TERM as u32),
        ),
        ("BETA_TERMS", U32(crate::model::coefficients::TERMS as u32)),
        (
            "MATRIX_A",
            U32(crate::engine::sensitivity::Matrix::A as u32),
        ),
        (
            "MATRIX_B",
            U32(crate::engine::sensitivity::Matrix::B as u32),
        ),
        (
            "MATRIX_FIRST_AB",
            U32(crate::engine::sensitivity::Matrix::FIRST_AB as u32),
        ),
        (
            "SOBOL_F_A",
            U32(crate::stats::sobol_indices::Quantity::F_A as u32),
        ),
        (
            "SOBOL_F_A_SQUARE",
            U32(crate::stats::sobol_indices::Quantity::F_A_SQUARE as u32),
        ),
        (
            "SOBOL_F_B",
            U32(crate::stats::sobol_indices::Quantity::F_B as u32),
        ),
        (
            "SOBOL_F_B_SQUARE",
            U32(crate::stats::sobol_indices::Quantity::F_B_SQUARE as u32),
        ),
        (
            "SOBOL_FIRST_FACTOR",
            U32(crate::stats::sobol_indices::Quantity::FIRST_FACTOR as u32),
        ),
        ("TERM_KAPPA", U32(TermKind::KAPPA)),
        ("METRIC_COMPLEX", U32(MetricCode::COMPLEX)),
        ("METRIC_MAGNITUDE", U32(MetricCode::MAGNITUDE)),
        ("METRIC_PHASE", U32(MetricCode::PHASE)),
        ("METRIC_ABSOLUTE", U32(MetricCode::ABSOLUTE)),
        ("METRIC_DRIFT", U32(MetricCode::DRIFT)),
        ("DESIGN_MC", U32(DesignCode::MC)),
        ("DESIGN_LHS", U32(DesignCode::LHS)),
        ("DESIGN_SOBOL", U32(DesignCode::SOBOL)),
    ]
}

/// The WGSL declarations of `shared_constants`, one per line.
pub fn wgsl_prelude() -> String {
    let mut s = String::from("// Generated from src/engine/gpu/layout.rs (shared_constants).\n");
    for (name, value) in shared_constants() {
        let (literal, ty) = value.literal();
        s.push_str(&format!("const {name}: {ty} = {literal};\n"));
    }
    s
}

/// The records the stage dumps of `shaders/dump.wgsl` write, one struct per
/// stage on both sides (the layout test holds their fields and sizes to the
/// WGSL's), so that neither side counts words.
///
/// `dump_draws`: per sample and random factor, the draw's 32 bits and the unit
/// draw's three forms (u, 1 − u, 2u − 1).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct DrawRecord {
    pub bits: u32,
    pub lower: f32,
    pub upper: f32,
    pub centered: f32,
}

/// `dump_coefficients`: per sample, the coefficients a_t (zero past the
/// plan's terms), κ, τ and φ̂.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct CoefficientsRecord {
    pub a: [f32; MAX_TERMS],
    pub kappa: f32,
    pub tau: f32,
    pub phi_hat: f32,
}

/// `dump_error`: per sample, e and the spec's metric value.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct ErrorRecord {
    pub re: f32,
    pub im: f32,
    pub metric: f32,
}

/// Words of a record's folded basis: MAX_TERMS complex terms as (re, im).
pub const RECORD_BASIS_WORDS: usize = 2 * MAX_TERMS;

/// `dump_lot`: per lot sample at one frequency, its stability (1 or 0), W_y0,
/// W_xx, and the y and x bases, (re, im) per term.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct LotRecord {
    pub stable: u32,
    pub w_y0: [f32; 2],
    pub w_xx: [f32; 2],
    pub y: [f32; RECORD_BASIS_WORDS],
    pub x: [f32; RECORD_BASIS_WORDS],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct Dispatch {
    pub start_lo: u32,
    pub start_hi: u32,
    pub count: u32,
    pub freq_first: u32,
    pub freq_count: u32,
    pub tiles: u32,
    pub tiles_x: u32,
    pub dump_count: u32,
    /// The spec whose error `dump_error` writes.
    pub dump_spec: u32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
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
    /// The factor's input of the Sobol' indices (`Plan::groups`).
    pub group: u32,
    /// 1: its draw goes through the Gaussian copula.
    pub correlated: u32,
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
    pub spec_count: u32,
    /// F, the plan's frequencies: `freqs` holds spec_count × F entries, spec-major.
    pub frequencies: u32,
    pub per_sample_delay: u32,
    pub gravity: f32,
    /// Calibration frequencies of the axis-corrected reduction; 0: the direct one.
    pub calibration_count: u32,
    /// The inputs of the Sobol' indices (the factors' groups); fewer than
    /// the factors where some are correlated, and then the copula applies.
    pub input_count: u32,
    pub factors: [FactorParams; MAX_RANDOM_FACTORS],
    pub directions: [u32; SOBOL_WORDS],
    pub specs: [SpecParams; MAX_SPECS],
    pub calibration: [CalibrationParams; MAX_CALIBRATION],
    /// The lot's gyro parameters (lot plans; zero otherwise).
    pub lot: LotParams,
    /// The copula's Cholesky factor L, row-major over MAX_RANDOM_FACTORS²
    /// entries, four to a vector.
    pub copula: [[f32; 4]; COPULA_VECTORS],
}

/// The vectors of `Model::copula`.
pub const COPULA_VECTORS: usize = MAX_RANDOM_FACTORS * MAX_RANDOM_FACTORS / 4;

/// One corner of a loop's w(s) that a lot varies (docs/model.md §10): which loop,
/// a zero or a pole, a real corner or a pair, the random factors that set its
/// frequency and damping (LOT_NONE: nominal), and its nominal ω (rad/s) and ζ.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct LotCorner {
    pub loop_index: u32,
    pub zero: u32,
    pub pair: u32,
    pub freq_factor: u32,
    pub damping_factor: u32,
    pub omega: f32,
    pub damping: f32,
    pub pad0: u32,
}

/// A lot's gyro: the random factors that set H, A, m and each loop's gain
/// (LOT_NONE: nominal), their nominal values, whether σ_z, σ_q, σ_η come from
/// the physical Δz, q, η (so follow the sample's m and H), each loop's fixed
/// numerator and denominator (the corners the lot does not vary, or the whole
/// rational w) in s̄ = s/ω_n of the nominal gyro, ascending powers, and the
/// varied corners.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct LotParams {
    pub h_factor: u32,
    pub a_factor: u32,
    pub m_factor: u32,
    pub gain_x_factor: u32,
    pub gain_y_factor: u32,
    pub corner_count: u32,
    pub physical_z: u32,
    pub physical_q: u32,
    pub physical_eta: u32,
    pub h0: f32,
    pub a0: f32,
    pub m0: f32,
    pub k0_x: f32,
    pub k0_y: f32,
    pub pad0: u32,
    pub pad1: u32,
    /// Degrees of num_x, den_x, num_y, den_y (`fixed`).
    pub degrees: [u32; 4],
    pub fixed: [[f32; LOOP_POLY]; 4],
    pub corners: [LotCorner; MAX_LOT_CORNERS],
}

/// One calibration frequency of the axis-corrected reduction (docs/model.md §9),
/// folded like `FrequencyParams::basis`: both outputs' bases, their true
/// responses W_y0 and W_xx, and ν = 2πf.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct CalibrationParams {
    pub y_basis: [[f32; 2]; MAX_TERMS],
    pub x_basis: [[f32; 2]; MAX_TERMS],
    pub w_y: [f32; 2],
    pub w_x: [f32; 2],
    pub nu: f32,
    pub pad0: u32,
    /// ε(f), the bench's cross-axis coupling, and the nominal gyro's w_x(jν),
    /// w_y(jν): what a lot sample's bases are computed from.
    pub eps: [f32; 2],
    pub w_loop_x: [f32; 2],
    pub w_loop_y: [f32; 2],
    /// (σ_y, σ_x) of the outputs' noise here, with the calibration's dwell
    /// (zero: noiseless).
    pub noise: [f32; 2],
}

/// A spec: its metric, threshold and band (absolute frequency indices, inclusive;
/// first > last when no frequency lies in it).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct SpecParams {
    pub metric: u32,
    pub threshold_square: f32,
    pub band_first: u32,
    pub band_last: u32,
    /// max_error, for the sensitivity's joint failure (|m| against it).
    pub max_error: f32,
    /// What the band-worst row's f32 sums are taken about (`FrequencyParams::shift`).
    pub band_shift: f32,
    pub pad1: u32,
    pub pad2: u32,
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
    /// The x output's basis (a drift spec's: its drift terms), axis-corrected
    /// plans only (else zero).
    pub x_basis: [[f32; 2]; MAX_TERMS],
    /// W_xx.
    pub w_x: [f32; 2],
    /// The tile sums are of m − shift and (m − shift)² (the host adds the
    /// shift back in f64): about the pilot's mean, so that f32 keeps the
    /// spread of a metric whose spread is far below its mean.
    pub shift: f32,
    pub pad0: f32,
    /// As `CalibrationParams`: ε(f), w_x(jν) and w_y(jν) of the nominal gyro.
    pub eps: [f32; 2],
    pub w_loop_x: [f32; 2],
    pub w_loop_y: [f32; 2],
    /// (σ_y, σ_x) of the outputs' noise (`FrequencyNoise`); zero where the
    /// plan is noiseless and for a drift spec, whose drift is not measured.
    pub noise: [f32; 2],
}

/// Size and field offsets of a shared struct, for the layout test.
#[cfg(test)]
pub struct StructLayout {
    pub name: &'static str,
    pub size: usize,
    pub fields: Vec<(&'static str, usize)>,
}

#[cfg(test)]
macro_rules! layout {
    ($t:ident { $($f:ident),* $(,)? }) => {
        StructLayout {
            name: stringify!($t),
            size: std::mem::size_of::<$t>(),
            fields: vec![$((stringify!($f), std::mem::offset_of!($t, $f))),*],
        }
    };
}

#[cfg(test)]
pub fn shared_layouts() -> Vec<StructLayout> {
    vec![
        layout!(DrawRecord {
            bits,
            lower,
            upper,
            centered
        }),
        layout!(CoefficientsRecord {
            a,
            kappa,
            tau,
            phi_hat
        }),
        layout!(ErrorRecord { re, im, metric }),
        layout!(LotRecord {
            stable,
            w_y0,
            w_xx,
            y,
            x
        }),
        layout!(Dispatch {
            start_lo,
            start_hi,
            count,
            freq_first,
            freq_count,
            tiles,
            tiles_x,
            dump_count,
            dump_spec,
            pad0,
            pad1,
            pad2
        }),
        layout!(FactorParams {
            slot,
            dim,
            dist,
            dim_key,
            p,
            model_scale,
            dim_key_b,
            group,
            correlated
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
            spec_count,
            frequencies,
            per_sample_delay,
            gravity,
            calibration_count,
            input_count,
            factors,
            directions,
            specs,
            calibration,
            lot,
            copula
        }),
        layout!(LotCorner {
            loop_index,
            zero,
            pair,
            freq_factor,
            damping_factor,
            omega,
            damping,
            pad0
        }),
        layout!(LotParams {
            h_factor,
            a_factor,
            m_factor,
            gain_x_factor,
            gain_y_factor,
            corner_count,
            physical_z,
            physical_q,
            physical_eta,
            h0,
            a0,
            m0,
            k0_x,
            k0_y,
            pad0,
            pad1,
            degrees,
            fixed,
            corners
        }),
        layout!(CalibrationParams {
            y_basis,
            x_basis,
            w_y,
            w_x,
            nu,
            pad0,
            eps,
            w_loop_x,
            w_loop_y,
            noise
        }),
        layout!(SpecParams {
            metric,
            threshold_square,
            band_first,
            band_last,
            max_error,
            band_shift,
            pad1,
            pad2
        }),
        layout!(FrequencyParams {
            basis,
            w,
            inv_w_square,
            w_abs,
            nu,
            window_lo,
            x_basis,
            w_x,
            shift,
            pad0,
            eps,
            w_loop_x,
            w_loop_y,
            noise
        }),
    ]
}
