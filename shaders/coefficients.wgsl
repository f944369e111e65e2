// Per-sample coefficients, as src/engine/stages/coefficients.rs (Plan::factors, Plan::coefficients)
// and src/model/coefficients.rs (error_coefficients), in cancellation-free f32.

struct Sample {
    a: array<f32, MAX_TERMS>,  // coefficients of the plan's terms
    kappa: f32,
    tau: f32,
    phi_hat: f32,              // φ̂ of the axis-corrected reduction (0 for the direct one)
}

fn model_constant(slot: u32) -> f32 {
    return model.constants[slot / 4u][slot % 4u];
}

// Rᵀ v for R = R_z(φ) R_x(α1) R_y(α2), from the sines and cosines.
fn to_gyro(v: vec3<f32>, sp: f32, cp: f32, s1: f32, c1: f32, s2: f32, c2: f32) -> vec3<f32> {
    let r11 = cp * c2 - sp * s1 * s2;
    let r12 = -sp * c1;
    let r13 = cp * s2 + sp * s1 * c2;
    let r21 = sp * c2 + cp * s1 * s2;
    let r22 = cp * c1;
    let r23 = sp * s2 - cp * s1 * c2;
    let r31 = -c1 * s2;
    let r32 = s1;
    let r33 = c1 * c2;
    return vec3<f32>(r11 * v.x + r21 * v.y + r31 * v.z, r12 * v.x + r22 * v.y + r32 * v.z, r13 * v.x + r23 * v.y + r33 * v.z);
}

// A Monte Carlo sample rather than a pick-and-freeze matrix.
const PLAIN: u32 = 0xffffffffu;

// The model slots of one sample: constants, then each random factor's draw.
// For `matrix` = 1 (B) or 2 + g (AB_g, input g) a factor of input g draws from
// dimension k + dim (src/engine/sensitivity.rs: SensitivityPlan::values_for).
fn sample_slots(index_lo: u32, index_hi: u32, matrix: u32) -> array<f32, MODEL_SLOTS> {
    var slots: array<f32, MODEL_SLOTS>;
    for (var s = 0u; s < MODEL_SLOTS; s++) {
        slots[s] = model_constant(s);
    }
    let draws = factor_draws(index_lo, index_hi, matrix);
    for (var i = 0u; i < model.factor_count; i++) {
        let f = model.factors[i];
        // A lot parameter sets the sample's gyro (lot.wgsl `lot_gyro`), no slot.
        if (f.slot == SLOT_LOT) {
            continue;
        }
        if (f.slot >= MODEL_SLOTS) {
            slots[SLOT_PHI] = unknown_code();
            continue;
        }
        slots[f.slot] = f.model_scale * quantile(f, draws[i]);
    }
    return slots;
}

fn sample_coefficients(index_lo: u32, index_hi: u32) -> Sample {
    return matrix_coefficients(index_lo, index_hi, PLAIN);
}

fn matrix_coefficients(index_lo: u32, index_hi: u32, matrix: u32) -> Sample {
    var g: LotGyro;
    if (LOT == 1u) {
        g = lot_gyro(index_lo, index_hi, matrix);
    }
    return coefficients_for(index_lo, index_hi, matrix, g);
}

// The coefficients of a sample whose gyro is `gyro` (lot plans; ignored otherwise):
// σ_z, σ_q, σ_η given as Δz, q, η follow its m and H (Plan::factors_of), and φ̂ is
// calibrated on its own outputs (Plan::coefficients_for).
fn coefficients_for(index_lo: u32, index_hi: u32, matrix: u32, gyro: LotGyro) -> Sample {
    var x = sample_slots(index_lo, index_hi, matrix);
    if (LOT == 1u) {
        x[SLOT_SIGMA_Z] = x[SLOT_SIGMA_Z] * gyro.drift.x;
        x[SLOT_SIGMA_Q] = x[SLOT_SIGMA_Q] * gyro.drift.y;
        x[SLOT_SIGMA_ETA] = x[SLOT_SIGMA_ETA] * gyro.drift.z;
    }
    let phi = x[SLOT_PHI];
    let d = x[SLOT_OFFSET];
    let psi = x[SLOT_OFFSET_AZIMUTH];
    let sz = x[SLOT_SIGMA_Z];
    let sq = x[SLOT_SIGMA_Q];
    let se = x[SLOT_SIGMA_ETA];
    let rp = sin_cos(phi);
    let r1 = sin_cos(x[SLOT_ALPHA1]);
    let r2 = sin_cos(x[SLOT_ALPHA2]);
    let sp = rp.x;
    let cp = rp.y;
    let s1 = r1.x;
    let c1 = r1.y;
    let s2 = r2.x;
    let c2 = r2.y;
    // c_x − 1 = −2 sin²(φ/2) cos α2 − 2 sin²(α2/2) − sin φ sin α1 sin α2
    let half_phi = sin_cos(0.5 * phi).x;
    let half_a2 = sin_cos(0.5 * x[SLOT_ALPHA2]).x;
    let cx_m1 = -2.0 * half_phi * half_phi * c2 - 2.0 * half_a2 * half_a2 - sp * s1 * s2;
    let cy = -sp * c1;
    let sps = sin_cos(psi);
    let g = to_gyro(model.up.xyz, sp, cp, s1, c1, s2, c2);
    let p = to_gyro(vec3<f32>(0.0, -d * sps.y, -d * sps.x), sp, cp, s1, c1, s2, c2);
    let h = to_gyro(model.cross_up.xyz, sp, cp, s1, c1, s2, c2);
    let earth = to_gyro(model.cross_earth.xyz, sp, cp, s1, c1, s2, c2);
    var beta: array<f32, BETA_TERMS + 1u>;
    beta[1] = cx_m1;
    beta[2] = cy;
    beta[3] = (sq * p.y - sz * p.x - se * (g.x * p.z + p.x * g.z)) / model.gravity;
    beta[4] = (-sq * p.x - sz * p.y - se * (g.y * p.z + p.y * g.z)) / model.gravity;
    beta[5] = -(sq * h.y - sz * h.x - se * (g.x * h.z + h.x * g.z));
    beta[6] = -(-sq * h.x - sz * h.y - se * (g.y * h.z + h.y * g.z));
    beta[7] = -earth.x;
    beta[8] = -earth.y;
    let kappa = x[SLOT_KAPPA];
    var r = 1.0 / (1.0 + kappa);
    if (model.per_sample_delay == 1u) {
        r = 1.0;
    }
    var out: Sample;
    for (var t = 0u; t < model.term_count; t++) {
        let kind = model.terms[t / 4u][t % 4u];
        if (kind == TERM_CONSTANT) {
            out.a[t] = r;
        } else if (kind == TERM_KAPPA) {
            out.a[t] = r * kappa;
        } else if (kind >= 1u && kind <= BETA_TERMS) {
            out.a[t] = r * beta[kind];
        } else {
            out.a[t] = unknown_code();
        }
    }
    out.kappa = kappa;
    out.tau = x[SLOT_TAU];
    if (model.calibration_count > 0u) {
        if (LOT == 1u) {
            out.phi_hat = phi_hat_lot(out.a, kappa, out.tau, gyro, vec2<u32>(index_lo, index_hi));
        } else {
            out.phi_hat = phi_hat(out.a, kappa, out.tau, vec2<u32>(index_lo, index_hi));
        }
    }
    return out;
}

// Plan::phi_hat: φ̂ = atan2(−Σ Re ŷ, Σ Re x̂) over the calibration frequencies
// (docs/model.md §9), each output W + Σ a_t b_t with the reference ratio where it is
// per sample (with that output's own W: W_y0 for y, W_xx for x), and sample
// `index`'s noise at each calibration frequency (calibration_noise).
fn phi_hat(a_in: array<f32, MAX_TERMS>, kappa: f32, tau: f32, index: vec2<u32>) -> f32 {
    var a = a_in;
    var y = 0.0;
    var x = 0.0;
    for (var c = 0u; c < model.calibration_count; c++) {
        var ey = vec2<f32>(0.0, 0.0);
        var ex = vec2<f32>(0.0, 0.0);
        for (var t = 0u; t < TERMS; t++) {
            ey = ey + a[t] * model.calibration[c].y_basis[t];
            ex = ex + a[t] * model.calibration[c].x_basis[t];
        }
        let nu = model.calibration[c].nu;
        let wy = model.calibration[c].w_y;
        let wx = model.calibration[c].w_x;
        if (model.per_sample_delay == 1u) {
            ey = with_reference(ey, kappa, tau, nu, wy);
            ex = with_reference(ex, kappa, tau, nu, wx);
        }
        let n = calibration_noise(index, c);
        y = y + n.x;
        x = x + n.y;
        y = y + (wy.x + ey.x);
        x = x + (wx.x + ex.x);
    }
    return atan2_accurate(-y, x);
}

// (cos φ̂, sin φ̂, 2 sin²(φ̂/2)): what e^c turns by (stages/coefficients.rs: reduction_turn, the block's cos_phi,
// sin_phi and vers_phi columns); vers from the half angle, cancellation-free.
fn reduction_turn(phi_hat: f32) -> vec3<f32> {
    let sc = sin_cos(phi_hat);
    let h = sin_cos(0.5 * phi_hat).x;
    return vec3<f32>(sc.y, sc.x, 2.0 * h * h);
}
