// The per-(sample, frequency) work of src/engine/stages/evaluate/ (`evaluate`, `kernel`): the basis sum
// e = Σ a_t b_t, the metric, the band-worst, and the histogram with the bin edges
// of src/stats/histogram.rs, privatized per workgroup for a window of bins.
//
// A workgroup takes a tile of WORKGROUP × SAMPLES samples of the chunk; each thread
// keeps SAMPLES samples' coefficients in registers and walks the group's frequencies.
// The shared helpers (workgroup_sum, local_sample, bin_of_square, ...) are in common.wgsl.

var<workgroup> window_counts: array<atomic<u32>, WINDOW>;

// (value, m²) of a spec's metric from e (stages/evaluate/metric.rs: ComplexMetric, MagnitudeMetric,
// PhaseMetric). Absolute and drift are the complex form: |e|² times the
// frequency's inv_w_square, which the upload sets to 1 or the drift scale².
fn metric_value(re: f32, im: f32, f: FrequencyParams, metric: u32) -> vec2<f32> {
    switch metric {
        case METRIC_MAGNITUDE: {
            let wr = f.w.x;
            let wi = f.w.y;
            let sum = sqrt((wr + re) * (wr + re) + (wi + im) * (wi + im));
            let v = (2.0 * (re * wr + im * wi) + re * re + im * im) / (f.w_abs * (sum + f.w_abs));
            return vec2<f32>(v, v * v);
        }
        case METRIC_PHASE: {
            let zr = (re * f.w.x + im * f.w.y) * f.inv_w_square;
            let zi = (im * f.w.x - re * f.w.y) * f.inv_w_square;
            let v = atan2_accurate(zi, 1.0 + zr) * 57.29577951;
            return vec2<f32>(v, v * v);
        }
        case METRIC_COMPLEX, METRIC_ABSOLUTE, METRIC_DRIFT: {
            let m2 = (re * re + im * im) * f.inv_w_square;
            return vec2<f32>(sqrt(m2), m2);
        }
        default: {
            return vec2<f32>(unknown_code(), unknown_code());
        }
    }
}

// ((1 + E) e₀ + (E − κ) W) / (1 + κ), E = e^{jντ} − 1 (stages/evaluate/error.rs: with_reference),
// for the output whose true response is `w`.
fn with_reference(e0: vec2<f32>, kappa: f32, tau: f32, nu: f32, w: vec2<f32>) -> vec2<f32> {
    let x = nu * tau;
    let h = sin_cos(0.5 * x).x;
    let er = -2.0 * h * h;
    let ei = sin_cos(x).x;
    let nr = (1.0 + er) * e0.x - ei * e0.y + (er - kappa) * w.x - ei * w.y;
    let ni = (1.0 + er) * e0.y + ei * e0.x + (er - kappa) * w.y + ei * w.x;
    return vec2<f32>(nr, ni) / (1.0 + kappa);
}

// Plan::error: e = Σ a_t b_t(ν) with the spec's basis (f), then the reference
// ratio where it is per sample, except for a drift spec, whose drift terms are
// read before it (stages/evaluate/mod.rs: evaluate). With the axis-corrected reduction
// (docs/model.md §9) e_x = Σ a_t b^x_t the same way (W_xx in the reference), then
// e^c = e cos φ̂ − vers φ̂ W_y0 + (W_xx + e_x) sin φ̂, `turn` = (cos φ̂, sin φ̂,
// vers φ̂) (reduction_turn); a drift spec turns its drift parts alone, without
// W_y0 and W_xx (stages/evaluate/error.rs: errors, turn). Each output's noise
// (sample `index`, grid frequency `fi`: noise.wgsl) is added after its reference
// ratio, as FrequencyNoise::add_y and add_x. The one copy of this arithmetic:
// evaluate, sensitivity and dump_error.
fn sample_error(a_in: array<f32, MAX_TERMS>, kappa: f32, tau: f32, turn: vec3<f32>, f_in: FrequencyParams, metric: u32, index: vec2<u32>, fi: u32) -> vec2<f32> {
    // Function-local copies: WGSL indexes arrays by a runtime index through a variable.
    var a = a_in;
    var f = f_in;
    let delay = model.per_sample_delay == 1u && metric != METRIC_DRIFT;
    var e = vec2<f32>(0.0, 0.0);
    for (var t = 0u; t < TERMS; t++) {
        e = e + a[t] * f.basis[t];
    }
    if (delay) {
        e = with_reference(e, kappa, tau, f.nu, f.w);
    }
    let noisy = any(f.noise != vec2<f32>(0.0, 0.0));
    var z = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    if (noisy) {
        z = standard_normals(index, fi, STREAM_NOISE);
        e = e + f.noise.x * z.xy;
    }
    if (model.calibration_count > 0u) {
        var x = vec2<f32>(0.0, 0.0);
        for (var t = 0u; t < TERMS; t++) {
            x = x + a[t] * f.x_basis[t];
        }
        if (delay) {
            x = with_reference(x, kappa, tau, f.nu, f.w_x);
        }
        if (noisy) {
            x = x + f.noise.y * z.zw;
        }
        var wy = f.w;
        var wx = f.w_x;
        if (metric == METRIC_DRIFT) {
            wy = vec2<f32>(0.0, 0.0);
            wx = vec2<f32>(0.0, 0.0);
        }
        e = e * turn.x - wy * turn.z + (wx + x) * turn.y;
    }
    return e;
}

// The histogram row of spec `spec`'s frequency j of the group (j = freq_count: its band-worst).
fn spec_row(spec: u32, j: u32) -> u32 {
    return spec * (dispatch.freq_count + 1u) + j;
}

@compute @workgroup_size(WORKGROUP)
fn evaluate(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let tile = tile_index(wg);
    if (tile >= dispatch.tiles) {
        return;
    }
    var coef: array<array<f32, MAX_TERMS>, MAX_SAMPLES>;
    var kappa: array<f32, MAX_SAMPLES>;
    var tau: array<f32, MAX_SAMPLES>;
    // (cos φ̂, sin φ̂, vers φ̂) per sample, φ̂ from its coefficients before any frequency.
    var turn: array<vec3<f32>, MAX_SAMPLES>;
    var band_max: array<f32, MAX_SAMPLES>;
    // Lot plans: each sample's gyro; an unstable one is left out of every row
    // and flagged in its failure mask for band_worst (UNSTABLE_BIT).
    var gyro: array<LotGyro, MAX_SAMPLES>;
    var live: array<bool, MAX_SAMPLES>;
    for (var s = 0u; s < SAMPLES; s++) {
        let local = local_sample(tile, s, lid);
        live[s] = local < dispatch.count;
        if (local < dispatch.count) {
            let index = absolute_index(local);
            var sample: Sample;
            if (LOT == 1u) {
                gyro[s] = lot_gyro(index.x, index.y, PLAIN);
                sample = coefficients_for(index.x, index.y, PLAIN, gyro[s]);
                live[s] = gyro[s].stable == 1u;
                atomicStore(&band[model.spec_count * dispatch.count + local], select(UNSTABLE_BIT, 0u, live[s]));
            } else {
                sample = sample_coefficients(index.x, index.y);
            }
            for (var t = 0u; t < TERMS; t++) {
                coef[s][t] = sample.a[t];
            }
            kappa[s] = sample.kappa;
            tau[s] = sample.tau;
            turn[s] = reduction_turn(sample.phi_hat);
        }
    }
    for (var b = lid; b < WINDOW; b += WORKGROUP) {
        atomicStore(&window_counts[b], 0u);
    }
    if (lid == 0u) {
        atomicStore(&wg_pass, 0u);
        atomicStore(&wg_max, 0u);
    }
    workgroupBarrier();
    let rows = model.spec_count * (dispatch.freq_count + 1u);
    // Specs outermost: the coefficients stay in registers for all of them.
    for (var sp = 0u; sp < model.spec_count; sp++) {
        let spec = model.specs[sp];
        for (var s = 0u; s < SAMPLES; s++) {
            band_max[s] = 0.0;
        }
        for (var j = 0u; j < dispatch.freq_count; j++) {
            let fi = dispatch.freq_first + j;
            let f = freqs[sp * model.frequencies + fi];
            let row = spec_row(sp, j);
            let in_band = fi >= spec.band_first && fi <= spec.band_last;
            var passed = 0u;
            var max_square = 0.0;
            var sum = vec2<f32>(0.0, 0.0);
            for (var s = 0u; s < SAMPLES; s++) {
                if (live[s]) {
                    var fs = f;
                    if (LOT == 1u) {
                        fs = lot_frequency(f, gyro[s], spec.metric);
                    }
                    // The noise's counter: recomputed, not held per sample in registers.
                    let index = absolute_index(local_sample(tile, s, lid));
                    let e = sample_error(coef[s], kappa[s], tau[s], turn[s], fs, spec.metric, index, fi);
                    let m = metric_value(e.x, e.y, fs, spec.metric);
                    let m2 = m.y;
                    let d = m.x - f.shift;
                    sum = sum + vec2<f32>(d, d * d);
                    max_square = max(max_square, m2);
                    passed = passed + select(0u, 1u, m2 <= spec.threshold_square);
                    if (in_band) {
                        band_max[s] = max(band_max[s], m2);
                    }
                    let bin = bin_of_square(m2);
                    let w = bin - f.window_lo;
                    if (bin >= f.window_lo && w < WINDOW) {
                        atomicAdd(&window_counts[w], 1u);
                    } else {
                        atomicAdd(&hist[row * BINS + bin], 1u);
                    }
                }
            }
            if (passed > 0u) {
                atomicAdd(&wg_pass, passed);
            }
            atomicMax(&wg_max, bitcast<u32>(max_square));
            let total = workgroup_sum(vec4<f32>(sum, 0.0, 0.0), lid);
            for (var b = lid; b < WINDOW; b += WORKGROUP) {
                let c = atomicExchange(&window_counts[b], 0u);
                if (c > 0u) {
                    atomicAdd(&hist[row * BINS + f.window_lo + b], c);
                }
            }
            if (lid == 0u) {
                partials[tile * rows + row] = total.xy;
                atomicAdd(&counters[2u * row], atomicExchange(&wg_pass, 0u));
                atomicMax(&counters[2u * row + 1u], atomicExchange(&wg_max, 0u));
            }
            workgroupBarrier();
        }
        for (var s = 0u; s < SAMPLES; s++) {
            let local = local_sample(tile, s, lid);
            if (local < dispatch.count && band_max[s] > 0.0) {
                atomicMax(&band[sp * dispatch.count + local], bitcast<u32>(band_max[s]));
            }
        }
    }
}
