// The pick-and-freeze sums of src/engine/stages/sensitivity.rs (`sensitivity`):
// one base sample per thread, the g + 2 matrices A, B, AB_g (g inputs: the
// factors' groups, one per factor where none is correlated), and the outputs of
// `SensitivityPlan::outputs`: per spec and frequency |m| (output s·F + k), per
// spec its band-worst (S·F + s), then the joint failure (S·F + S: 1 when some
// spec's band-worst |m| is not ≤ its max_error, else 0), each output's sums of
// stats/sobol_indices.rs (`accumulate`) reduced per workgroup tile.

// Quantity q of one sample: f_A, f_A², f_B, f_B², then f_B (f_ABi − f_A), (f_A − f_ABi)².
fn sobol_quantity(q: u32, values: array<f32, MAX_MATRICES>, k: u32) -> f32 {
    var v = values;
    if (q >= SOBOL_FIRST_FACTOR + 2u * k) {
        return 0.0;
    }
    let a = v[MATRIX_A];
    let b = v[MATRIX_B];
    switch q {
        case SOBOL_F_A: {
            return a;
        }
        case SOBOL_F_A_SQUARE: {
            return a * a;
        }
        case SOBOL_F_B: {
            return b;
        }
        case SOBOL_F_B_SQUARE: {
            return b * b;
        }
        default: {
            // A factor's pair, from SOBOL_FIRST_FACTOR on (bounded above).
            let i = (q - SOBOL_FIRST_FACTOR) / 2u;
            let ab = v[MATRIX_FIRST_AB + i];
            if (((q - SOBOL_FIRST_FACTOR) & 1u) == 0u) {
                return b * (ab - a);
            }
            return (a - ab) * (a - ab);
        }
    }
}

// Reduce the workgroup's quantities of one output into partials[(tile · outputs + output) · q/2 ..].
fn reduce_output(values: array<f32, MAX_MATRICES>, valid: bool, lid: u32, tile: u32, output: u32) {
    let k = model.input_count;
    let pairs = 2u + k;
    let outputs = model.spec_count * (model.frequencies + 1u) + 1u;
    for (var c = 0u; c < pairs; c += 2u) {
        var mine = vec4<f32>(0.0);
        if (valid) {
            mine = vec4<f32>(sobol_quantity(2u * c, values, k), sobol_quantity(2u * c + 1u, values, k), sobol_quantity(2u * c + 2u, values, k), sobol_quantity(2u * c + 3u, values, k));
        }
        let total = workgroup_sum(mine, lid);
        if (lid == 0u) {
            let base = (tile * outputs + output) * pairs;
            partials[base + c] = total.xy;
            if (c + 1u < pairs) {
                partials[base + c + 1u] = total.zw;
            }
        }
    }
}

@compute @workgroup_size(WORKGROUP)
fn sensitivity(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let tile = tile_index(wg);
    if (tile >= dispatch.tiles) {
        return;
    }
    let local = tile * WORKGROUP + lid;
    let valid = local < dispatch.count;
    let m = MATRIX_FIRST_AB + model.input_count;
    var coef: array<array<f32, MAX_TERMS>, MAX_MATRICES>;
    var kappa: array<f32, MAX_MATRICES>;
    var tau: array<f32, MAX_MATRICES>;
    // (cos φ̂, sin φ̂, vers φ̂) per matrix row (reduction_turn).
    var turn: array<vec3<f32>, MAX_MATRICES>;
    var worst: array<f32, MAX_MATRICES>;
    // Lot plans: each matrix row's own gyro (sensitivity.rs: sensitivity); an
    // unstable one's outputs are its frequency response, and it fails jointly.
    var gyro: array<LotGyro, MAX_MATRICES>;
    var joint: array<f32, MAX_MATRICES>;
    // Every matrix row of a base sample draws its noise at the base sample's
    // index: the noise is common to A, B and the AB_i (docs/model.md §14).
    let index = absolute_index(local);
    if (valid) {
        for (var x = 0u; x < m; x++) {
            var sample: Sample;
            if (LOT == 1u) {
                gyro[x] = lot_gyro(index.x, index.y, x);
                sample = coefficients_for(index.x, index.y, x, gyro[x]);
                if (gyro[x].stable == 0u) {
                    joint[x] = 1.0;
                }
            } else {
                sample = matrix_coefficients(index.x, index.y, x);
            }
            for (var t = 0u; t < TERMS; t++) {
                coef[x][t] = sample.a[t];
            }
            kappa[x] = sample.kappa;
            tau[x] = sample.tau;
            turn[x] = reduction_turn(sample.phi_hat);
        }
    }
    let specs = model.spec_count;
    let grid = model.frequencies;
    for (var sp = 0u; sp < specs; sp++) {
        let spec = model.specs[sp];
        for (var x = 0u; x < MAX_MATRICES; x++) {
            worst[x] = 0.0;
        }
        for (var j = 0u; j < dispatch.freq_count; j++) {
            let fi = dispatch.freq_first + j;
            let f = freqs[sp * grid + fi];
            let in_band = fi >= spec.band_first && fi <= spec.band_last;
            var values: array<f32, MAX_MATRICES>;
            if (valid) {
                for (var x = 0u; x < m; x++) {
                    var fs = f;
                    if (LOT == 1u) {
                        fs = lot_frequency(f, gyro[x], spec.metric);
                    }
                    let e = sample_error(coef[x], kappa[x], tau[x], turn[x], fs, spec.metric, index, fi);
                    values[x] = abs(metric_value(e.x, e.y, fs, spec.metric).x);
                    if (in_band) {
                        worst[x] = max(worst[x], values[x]);
                    }
                }
            }
            reduce_output(values, valid, lid, tile, sp * grid + fi);
        }
        for (var x = 0u; x < m; x++) {
            if (!(worst[x] <= spec.max_error)) {
                joint[x] = 1.0;
            }
        }
        reduce_output(worst, valid, lid, tile, specs * grid + sp);
    }
    reduce_output(joint, valid, lid, tile, specs * grid + specs);
}
