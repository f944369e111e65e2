// A lot sample's own gyro (docs/model.md §10; src/model/lot.rs, src/engine/stages/lot.rs and coefficients.rs
// `Plan::gyro_of`, `folded`): its lot factors drawn like any other factor, its
// loops l = K w(jν)/ω_n, the closed-loop responses (src/model/transfer.rs), the
// bases B_1..B_8 of both outputs folded as `plan::folded` folds them, and the
// Routh–Hurwitz test of den_x·den_y·Δ in s̄ = s/ω_n (src/model/stability.rs).
//
// w(jν) is the nominal gyro's (uploaded per frequency, f64 on the host) times,
// for each corner the lot varies, the ratio of its nominal factor to the
// sample's: exact for the corners that do not vary, and no expanded polynomial
// is evaluated. A rational loop varies only in its gain. Every part is used
// only where LOT is 1 (the pipelines of lot plans).

// 1 for a lot plan's pipelines (pipelines.rs): each sample has its own gyro.
override LOT: u32 = 0u;

struct LotGyro {
    k: vec2<f32>,        // K_x/ω_n, K_y/ω_n
    inv_wn: f32,         // 1/ω_n, s
    stable: u32,         // 1: every root of den_x·den_y·Δ in the open left half-plane
    drift: vec4<f32>,    // what multiplies σ_z, σ_q, σ_η (Δz, q, η follow m and H)
    omega: array<f32, MAX_LOT_CORNERS>,    // each varied corner's ω, rad/s
    damping: array<f32, MAX_LOT_CORNERS>,  // and ζ
}

// The value of random factor i, or `nominal` for LOT_NONE.
fn lot_value(v: ptr<function, array<f32, MAX_RANDOM_FACTORS>>, i: u32, nominal: f32) -> f32 {
    if (i == LOT_NONE || i >= MAX_RANDOM_FACTORS) {
        return nominal;
    }
    return (*v)[i];
}

fn cmul(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

// a/b, scaled so that |b|² neither overflows nor underflows.
fn cdiv(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let s = max(abs(b.x), abs(b.y));
    let c = b / s;
    return vec2<f32>(a.x * c.x + a.y * c.y, a.y * c.x - a.x * c.y) / (s * dot(c, c));
}

fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

// Sample `index`'s gyro in `matrix` (PLAIN, or a sensitivity matrix as in sample_slots).
fn lot_gyro(index_lo: u32, index_hi: u32, matrix: u32) -> LotGyro {
    var v: array<f32, MAX_RANDOM_FACTORS>;
    let draws = factor_draws(index_lo, index_hi, matrix);
    for (var i = 0u; i < model.factor_count; i++) {
        let f = model.factors[i];
        if (f.slot == SLOT_LOT) {
            v[i] = quantile(f, draws[i]);
        }
    }
    let lp = model.lot;
    let h = lot_value(&v, lp.h_factor, lp.h0);
    let a = lot_value(&v, lp.a_factor, lp.a0);
    let m = lot_value(&v, lp.m_factor, lp.m0);
    var g: LotGyro;
    let wn = h / a;
    g.inv_wn = a / h;
    g.k = vec2<f32>(lot_value(&v, lp.gain_x_factor, lp.k0_x), lot_value(&v, lp.gain_y_factor, lp.k0_y)) * g.inv_wn;
    // σ = m g Δz / H, m g q / H, m² g² η / H: relative to the nominal gyro's.
    let mr = m / lp.m0;
    let mh = mr * (lp.h0 / h);
    g.drift = vec4<f32>(select(1.0, mh, lp.physical_z == 1u), select(1.0, mh, lp.physical_q == 1u), select(1.0, mh * mr, lp.physical_eta == 1u), 0.0);
    for (var c = 0u; c < lp.corner_count; c++) {
        let corner = lp.corners[c];
        g.omega[c] = corner.omega;
        if (corner.freq_factor != LOT_NONE && corner.freq_factor < MAX_RANDOM_FACTORS) {
            g.omega[c] = 6.283185307 * v[corner.freq_factor];
        }
        g.damping[c] = lot_value(&v, corner.damping_factor, corner.damping);
    }
    g.stable = select(0u, 1u, lot_stable(g, wn * (lp.a0 / lp.h0)));
    return g;
}

// p · (1 + c1 s + c2 s²) in place; `deg` follows.
fn poly_factor(p: ptr<function, array<f32, LOT_POLY>>, deg: ptr<function, u32>, c1: f32, c2: f32, pair: bool) {
    let n = *deg;
    var extra = 1u;
    if (pair) {
        extra = 2u;
    }
    for (var k = n + extra; k > 0u; k--) {
        var x = 0.0;
        if (k <= n) {
            x = (*p)[k];
        }
        x = x + c1 * (*p)[k - 1u];
        if (pair && k >= 2u) {
            x = x + c2 * (*p)[k - 2u];
        }
        (*p)[k] = x;
    }
    *deg = n + extra;
}

// a·b, degrees da and db.
fn poly_mul(a_in: array<f32, LOT_POLY>, da: u32, b_in: array<f32, LOT_POLY>, db: u32) -> array<f32, LOT_POLY> {
    var a = a_in;
    var b = b_in;
    var out: array<f32, LOT_POLY>;
    for (var i = 0u; i <= da; i++) {
        for (var j = 0u; j <= db && i + j < LOT_POLY; j++) {
            out[i + j] = out[i + j] + a[i] * b[j];
        }
    }
    return out;
}

// Loop `li`'s numerator (part 0) or denominator (1) in s̄ of this sample: the
// fixed part at ω_n = rho·ω_n0, times the varied corners' factors.
fn lot_loop_poly(g: LotGyro, li: u32, part: u32, rho: f32, deg: ptr<function, u32>) -> array<f32, LOT_POLY> {
    var p: array<f32, LOT_POLY>;
    let which = 2u * li + part;
    let n = model.lot.degrees[which];
    var power = 1.0;
    for (var k = 0u; k <= n; k++) {
        p[k] = model.lot.fixed[which][k] * power;
        power = power * rho;
    }
    *deg = n;
    let wn = rho * model.lot.h0 / model.lot.a0;
    var gv = g;
    for (var c = 0u; c < model.lot.corner_count; c++) {
        let corner = model.lot.corners[c];
        if (corner.loop_index == li && corner.zero == 1u - part) {
            let r = wn / gv.omega[c];
            if (corner.pair == 1u) {
                poly_factor(&p, deg, 2.0 * gv.damping[c] * r, r * r, true);
            } else {
                poly_factor(&p, deg, r, 0.0, false);
            }
        }
    }
    return p;
}

// model::stability::is_stable: the Routh array of den_x den_y Δ in s̄ (rho = ω_n/ω_n0),
// divided by its leading coefficient; a first-column entry not > 0 (or not
// finite) is a root on or right of the imaginary axis.
fn lot_stable(g: LotGyro, rho: f32) -> bool {
    var dnx = 0u;
    var ddx = 0u;
    var dny = 0u;
    var ddy = 0u;
    let num_x = lot_loop_poly(g, 0u, 0u, rho, &dnx);
    let den_x = lot_loop_poly(g, 0u, 1u, rho, &ddx);
    let num_y = lot_loop_poly(g, 1u, 0u, rho, &dny);
    let den_y = lot_loop_poly(g, 1u, 1u, rho, &ddy);
    var dd = poly_mul(den_x, ddx, den_y, ddy);
    var nd = poly_mul(num_x, dnx, den_y, ddy);
    var dn = poly_mul(num_y, dny, den_x, ddx);
    var nn = poly_mul(num_x, dnx, num_y, dny);
    // s̄²(1 + s̄²) den_x den_y + s̄ (k_x num_x den_y + k_y num_y den_x) + k_x k_y num_x num_y
    var c: array<f32, LOT_POLY>;
    for (var k = 0u; k < LOT_POLY; k++) {
        var x = g.k.x * g.k.y * nn[k];
        if (k >= 1u) {
            x = x + g.k.x * nd[k - 1u] + g.k.y * dn[k - 1u];
        }
        if (k >= 2u) {
            x = x + dd[k - 2u];
        }
        if (k >= 4u) {
            x = x + dd[k - 4u];
        }
        c[k] = x;
    }
    var n = 0u;
    for (var k = 0u; k < LOT_POLY; k++) {
        if (c[k] != 0.0) {
            n = k;
        }
    }
    if (n == 0u) {
        return c[0] != 0.0;
    }
    let lead = c[n];
    var upper: array<f32, LOT_POLY>;
    var lower: array<f32, LOT_POLY>;
    var ul = n / 2u + 1u;
    var ll = (n + 1u) / 2u;
    for (var i = 0u; i < ul; i++) {
        upper[i] = c[n - 2u * i] / lead;
        if (!is_finite(upper[i])) {
            return false;
        }
    }
    for (var i = 0u; i < ll; i++) {
        lower[i] = c[n - 1u - 2u * i] / lead;
        if (!is_finite(lower[i])) {
            return false;
        }
    }
    for (var step = 0u; step < n; step++) {
        var pivot = 0.0;
        if (ll > 0u) {
            pivot = lower[0];
        }
        if (!(pivot > 0.0) || !is_finite(pivot)) {
            return false;
        }
        if (ul <= 1u) {
            return true;
        }
        var next: array<f32, LOT_POLY>;
        for (var i = 0u; i + 1u < ul; i++) {
            var b = 0.0;
            if (i + 1u < ll) {
                b = lower[i + 1u];
            }
            next[i] = (pivot * upper[i + 1u] - upper[0] * b) / pivot;
        }
        let nl = ul - 1u;
        upper = lower;
        ul = ll;
        lower = next;
        ll = nl;
    }
    return true;
}

// A corner's factor at jν: 1 + jν/ω, or 1 − ν²/ω² + j2ζν/ω with 1 − r² as (1 − r)(1 + r).
fn corner_factor(nu: f32, omega: f32, damping: f32, pair: u32) -> vec2<f32> {
    let r = nu / omega;
    if (pair == 1u) {
        return vec2<f32>((1.0 - r) * (1.0 + r), 2.0 * damping * r);
    }
    return vec2<f32>(1.0, r);
}

// The closed-loop responses of ClosedLoop::at.
struct LotResponse {
    w_xx: vec2<f32>,
    w_yx: vec2<f32>,
    w_yy: vec2<f32>,
    w_xy: vec2<f32>,
    t_yx: vec2<f32>,
    t_yy: vec2<f32>,
    t_xx: vec2<f32>,
    t_xy: vec2<f32>,
}

// ClosedLoop::at for the sample's gyro at ν = 2πf, from the nominal gyro's
// w_x(jν), w_y(jν).
fn lot_closed_loop(g_in: LotGyro, nu: f32, wx: vec2<f32>, wy: vec2<f32>) -> LotResponse {
    var g = g_in;
    var w = array<vec2<f32>, 2>(wx, wy);
    for (var c = 0u; c < model.lot.corner_count; c++) {
        let corner = model.lot.corners[c];
        let f0 = corner_factor(nu, corner.omega, corner.damping, corner.pair);
        let f1 = corner_factor(nu, g.omega[c], g.damping[c], corner.pair);
        let li = min(corner.loop_index, 1u);
        if (corner.zero == 1u) {
            w[li] = cmul(w[li], cdiv(f1, f0));
        } else {
            w[li] = cmul(w[li], cdiv(f0, f1));
        }
    }
    let lx = g.k.x * w[0];
    let ly = g.k.y * w[1];
    let q = nu * g.inv_wn;
    let sb = vec2<f32>(0.0, q);
    // s̄(1 + s̄²) = jq(1 − q)(1 + q): no cancellation at the nutation frequency.
    let one_minus = (1.0 - q) * (1.0 + q);
    let rotor = vec2<f32>(0.0, q * one_minus);
    let lxly = cmul(lx, ly);
    let delta = vec2<f32>(-q * q * one_minus, 0.0) + cmul(sb, lx + ly) + lxly;
    let inv = cdiv(vec2<f32>(1.0, 0.0), delta);
    let cross = cmul(cmul(sb, lxly), inv);
    var r: LotResponse;
    r.w_xx = cmul(cmul(lx, rotor + ly), inv);
    r.w_yx = cross;
    r.w_yy = cmul(cmul(ly, rotor + lx), inv);
    r.w_xy = -cross;
    // s̄² = −q².
    r.t_yx = q * q * cmul(ly, inv);
    r.t_yy = cmul(cmul(ly, sb + lx), inv);
    r.t_xx = cmul(cmul(lx, sb + ly), inv);
    r.t_xy = -q * q * cmul(lx, inv);
    return r;
}

// The constant reference delay's E = e^{jντ} − 1 folded into the bases (0 when τ is per sample).
fn folded_delay(nu: f32) -> vec2<f32> {
    if (model.per_sample_delay == 1u) {
        return vec2<f32>(0.0, 0.0);
    }
    let x = nu * model_constant(SLOT_TAU);
    let h = sin_cos(0.5 * x).x;
    return vec2<f32>(-2.0 * h * h, sin_cos(x).x);
}

// `plan::folded` for one output: B_1..B_8 from (w1, w2, t1, t2) (basis.rs:
// error_basis, x_basis), then per term r-free: (1 + E)·cross + E·w, (1 + E)·B_k,
// −w; with `drift_only` every term but β_3..β_6 zero (Plan::drift_only).
fn lot_fold(w1: vec2<f32>, w2: vec2<f32>, t1: vec2<f32>, t2: vec2<f32>, nu: f32, w: vec2<f32>, cross: vec2<f32>, e_tau: vec2<f32>, drift_only: bool) -> array<vec2<f32>, MAX_TERMS> {
    // jν z = ν(−z.y, z.x); z/(jν) = (z.y, −z.x)/ν.
    var b = array<vec2<f32>, BETA_TERMS>(w1, w2, nu * vec2<f32>(-t1.y, t1.x), nu * vec2<f32>(-t2.y, t2.x), vec2<f32>(t1.y, -t1.x) / nu, vec2<f32>(t2.y, -t2.x) / nu, vec2<f32>(w1.y, -w1.x) / nu, vec2<f32>(w2.y, -w2.x) / nu);
    let one_plus = vec2<f32>(1.0 + e_tau.x, e_tau.y);
    var out: array<vec2<f32>, MAX_TERMS>;
    for (var t = 0u; t < TERMS; t++) {
        let kind = model.terms[t / 4u][t % 4u];
        var x = vec2<f32>(0.0, 0.0);
        if (kind == TERM_CONSTANT) {
            x = cmul(one_plus, cross) + cmul(e_tau, w);
        } else if (kind == TERM_KAPPA) {
            x = -w;
        } else if (kind >= 1u && kind <= BETA_TERMS) {
            x = cmul(one_plus, b[kind - 1u]);
        } else {
            x = vec2<f32>(unknown_code(), unknown_code());
        }
        if (drift_only && !(kind >= FIRST_DRIFT_TERM && kind <= LAST_DRIFT_TERM)) {
            x = vec2<f32>(0.0, 0.0);
        }
        out[t] = x;
    }
    return out;
}

// A (spec, frequency)'s parameters for a lot sample: its own folded bases, W_y0,
// W_xx and the relative metrics' 1/|W_y0|² (Plan::basis_at, scale_square_for);
// the rest (windows, shifts, absolute and drift scales) as uploaded.
fn lot_frequency(f_in: FrequencyParams, g: LotGyro, metric: u32) -> FrequencyParams {
    var f = f_in;
    let r = lot_closed_loop(g, f.nu, f.w_loop_x, f.w_loop_y);
    let e_tau = folded_delay(f.nu);
    let drift = metric == METRIC_DRIFT;
    f.basis = lot_fold(r.w_yx, r.w_yy, r.t_yx, r.t_yy, f.nu, r.w_yx, cmul(f.eps, r.w_yy), e_tau, drift);
    f.w = r.w_yx;
    f.w_abs = length(r.w_yx);
    if (metric == METRIC_COMPLEX || metric == METRIC_MAGNITUDE || metric == METRIC_PHASE) {
        f.inv_w_square = 1.0 / dot(r.w_yx, r.w_yx);
    }
    if (model.calibration_count > 0u) {
        f.x_basis = lot_fold(r.w_xx, r.w_xy, r.t_xx, r.t_xy, f.nu, r.w_xx, cmul(f.eps, r.w_xy), e_tau, drift);
        f.w_x = r.w_xx;
    }
    return f;
}

// Plan::phi_hat on the sample's own gyro: its outputs at the calibration frequencies.
fn phi_hat_lot(a_in: array<f32, MAX_TERMS>, kappa: f32, tau: f32, g: LotGyro, index: vec2<u32>) -> f32 {
    var a = a_in;
    var y = 0.0;
    var x = 0.0;
    for (var c = 0u; c < model.calibration_count; c++) {
        let cal = model.calibration[c];
        let r = lot_closed_loop(g, cal.nu, cal.w_loop_x, cal.w_loop_y);
        let e_tau = folded_delay(cal.nu);
        var yb = lot_fold(r.w_yx, r.w_yy, r.t_yx, r.t_yy, cal.nu, r.w_yx, cmul(cal.eps, r.w_yy), e_tau, false);
        var xb = lot_fold(r.w_xx, r.w_xy, r.t_xx, r.t_xy, cal.nu, r.w_xx, cmul(cal.eps, r.w_xy), e_tau, false);
        var ey = vec2<f32>(0.0, 0.0);
        var ex = vec2<f32>(0.0, 0.0);
        for (var t = 0u; t < TERMS; t++) {
            ey = ey + a[t] * yb[t];
            ex = ex + a[t] * xb[t];
        }
        if (model.per_sample_delay == 1u) {
            ey = with_reference(ey, kappa, tau, cal.nu, r.w_yx);
            ex = with_reference(ex, kappa, tau, cal.nu, r.w_xx);
        }
        let n = calibration_noise(index, c);
        y = y + n.x;
        x = x + n.y;
        y = y + (r.w_yx.x + ey.x);
        x = x + (r.w_xx.x + ex.x);
    }
    return atan2_accurate(-y, x);
}
