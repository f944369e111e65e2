// The designs and unit draws of src/sampling/{design,lhs,sobol,unit_draw}.rs.

struct UnitDraw {
    lower: f32,     // u
    upper: f32,     // 1 − u
    centered: f32,  // 2u − 1
}

const TWO_POW_M32: f32 = 2.3283064365386963e-10;

// UnitDraw::from_bits: u = (x + ½)·2⁻³², each form from the integer.
fn unit_from_bits(x: u32) -> UnitDraw {
    var u: UnitDraw;
    u.lower = (f32(x) + 0.5) * TWO_POW_M32;
    u.upper = (f32(~x) + 0.5) * TWO_POW_M32;
    u.centered = (f32(bitcast<i32>(x ^ 0x80000000u)) + 0.5) * (2.0 * TWO_POW_M32);
    return u;
}

// UnitDraw::from_stratum: u = (stratum + v)/n.
fn unit_from_stratum(stratum: u32, n: u32, jitter: u32) -> UnitDraw {
    let v = unit_from_bits(jitter);
    let nf = f32(n);
    var u: UnitDraw;
    u.lower = (f32(stratum) + v.lower) / nf;
    u.upper = (f32(n - 1u - stratum) + v.upper) / nf;
    // 2·stratum + 1 − n, exact as a wrapping u32 then signed.
    u.centered = (f32(bitcast<i32>(2u * stratum + 1u - n)) + v.centered) / nf;
    return u;
}

// lhs::permute (Kensler's hash, cycle-walking).
fn lhs_permute(index: u32, n: u32, key: u32) -> u32 {
    var w = n - 1u;
    w = w | (w >> 1u);
    w = w | (w >> 2u);
    w = w | (w >> 4u);
    w = w | (w >> 8u);
    w = w | (w >> 16u);
    let p = key;
    var i = index;
    loop {
        i = i ^ p;
        i = i * 0xe170893du;
        i = i ^ (p >> 16u);
        i = i ^ ((i & w) >> 4u);
        i = i ^ (p >> 8u);
        i = i * 0x0929eb3fu;
        i = i ^ (p >> 23u);
        i = i ^ ((i & w) >> 1u);
        i = i * (1u | (p >> 27u));
        i = i * 0x6935fa69u;
        i = i ^ ((i & w) >> 11u);
        i = i * 0x74dcb303u;
        i = i ^ ((i & w) >> 2u);
        i = i * 0x9e501cc3u;
        i = i ^ ((i & w) >> 2u);
        i = i * 0xc860a3dfu;
        i = i & w;
        i = i ^ (i >> 5u);
        if (i < n) {
            break;
        }
    }
    // (i + p) mod n without 64 bits: p mod n first, then one conditional subtraction.
    let pm = p % n;
    let s = i + pm;
    if (s >= n || s < i) {
        return s - n;
    }
    return s;
}

// sobol::point, Gray-code order.
fn sobol_point(index: u32, dim: u32) -> u32 {
    var gray = index ^ (index >> 1u);
    var x = 0u;
    var k = 0u;
    while (gray != 0u) {
        if ((gray & 1u) == 1u) {
            x = x ^ model.directions[dim * 32u + k];
        }
        gray = gray >> 1u;
        k = k + 1u;
    }
    return x;
}

// sobol::scramble: nested uniform scramble by a hash (Burley 2020).
fn sobol_scramble(x: u32, seed: u32) -> u32 {
    var v = reverseBits(x);
    v = v ^ (v * 0x3d20adeau);
    v = v + seed;
    v = v * ((seed >> 16u) | 1u);
    v = v ^ (v * 0x05526c56u);
    v = v ^ (v * 0x53a22864u);
    return reverseBits(v);
}

// Design::bits.
fn design_bits(index_lo: u32, index_hi: u32, dim: u32, dim_key: u32) -> u32 {
    switch model.design {
        case DESIGN_SOBOL: {
            return sobol_scramble(sobol_point(index_lo, dim), dim_key);
        }
        case DESIGN_MC, DESIGN_LHS: {
            return philox_draw(model.key, index_lo, index_hi, dim, 0u);
        }
        default: {
            // design_draw makes the draw of an unknown design a NaN.
            return 0u;
        }
    }
}

// Design::draw.
fn design_draw(index_lo: u32, index_hi: u32, dim: u32, dim_key: u32) -> UnitDraw {
    let bits = design_bits(index_lo, index_hi, dim, dim_key);
    switch model.design {
        case DESIGN_LHS: {
            let stratum = lhs_permute(index_lo, model.design_samples, dim_key);
            return unit_from_stratum(stratum, model.design_samples, bits);
        }
        case DESIGN_MC, DESIGN_SOBOL: {
            return unit_from_bits(bits);
        }
        default: {
            let nan = unknown_code();
            return UnitDraw(nan, nan, nan);
        }
    }
}

// Plan::values_of_draws and SensitivityPlan::values_for: the unit draws of one
// sample's random factors in `matrix` (PLAIN, or a sensitivity matrix, where a
// factor of input g draws from B's dimensions in B and in AB_g), through the
// Gaussian copula where factors are correlated.
fn factor_draws(index_lo: u32, index_hi: u32, matrix: u32) -> array<UnitDraw, MAX_RANDOM_FACTORS> {
    var u: array<UnitDraw, MAX_RANDOM_FACTORS>;
    for (var i = 0u; i < model.factor_count; i++) {
        let f = model.factors[i];
        if (matrix == MATRIX_B || matrix == MATRIX_FIRST_AB + f.group) {
            u[i] = design_draw(index_lo, index_hi, model.factor_count + f.dim, f.dim_key_b);
        } else {
            u[i] = design_draw(index_lo, index_hi, f.dim, f.dim_key);
        }
    }
    if (model.input_count < model.factor_count) {
        return correlate(u);
    }
    return u;
}

// GaussianCopula::correlate (src/sampling/copula.rs): the normal scores
// z = Φ⁻¹(u), z' = L z for the correlated factors, and back to unit draws.
fn correlate(u: array<UnitDraw, MAX_RANDOM_FACTORS>) -> array<UnitDraw, MAX_RANDOM_FACTORS> {
    var draws = u;
    var z: array<f32, MAX_RANDOM_FACTORS>;
    for (var i = 0u; i < model.factor_count; i++) {
        z[i] = standard_quantile(0.5 * draws[i].centered, draws[i].lower, draws[i].upper);
    }
    for (var i = 0u; i < model.factor_count; i++) {
        if (model.factors[i].correlated != 1u) {
            continue;
        }
        var s = 0.0;
        for (var j = 0u; j <= i; j++) {
            let k = i * MAX_RANDOM_FACTORS + j;
            s += model.copula[k / 4u][k % 4u] * z[j];
        }
        draws[i] = from_normal_score(s);
    }
    return draws;
}
