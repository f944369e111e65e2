// Stage dumps for the tests (vello's habit): one entry point per stage, each
// writing, for the first `dump_count` samples of the dispatch, what that stage
// computes, so that the tests compare it with the CPU function of the same name
// (src/engine/gpu/dumps.rs: GpuBackend::dump_*). None of them is used by a run.

// Design::bits and Design::draw: per sample and random factor, the 32-bit draw
// and the unit draw's three forms (u, 1 − u, 2u − 1).
@compute @workgroup_size(SMALL_WORKGROUP)
fn dump_draws(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= dispatch.dump_count) {
        return;
    }
    let index = absolute_index(i);
    let k = model.factor_count;
    for (var d = 0u; d < k; d++) {
        let f = model.factors[d];
        let u = design_draw(index.x, index.y, f.dim, f.dim_key);
        draw_records[i * k + d] = DrawRecord(design_bits(index.x, index.y, f.dim, f.dim_key), u.lower, u.upper, u.centered);
    }
}

// Plan::values: per sample and random factor, the value after the inverse CDF
// (the factor's own SI unit, before the model scale).
@compute @workgroup_size(SMALL_WORKGROUP)
fn dump_values(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= dispatch.dump_count) {
        return;
    }
    let index = absolute_index(i);
    let k = model.factor_count;
    let draws = factor_draws(index.x, index.y, PLAIN);
    for (var d = 0u; d < k; d++) {
        value_records[i * k + d] = quantile(model.factors[d], draws[d]);
    }
}

// Plan::coefficients: per sample, MAX_TERMS coefficients a_t (those past the
// plan's terms zero), then κ, τ and φ̂ (0 for the direct reduction).
@compute @workgroup_size(SMALL_WORKGROUP)
fn dump_coefficients(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= dispatch.dump_count) {
        return;
    }
    let index = absolute_index(i);
    let s = sample_coefficients(index.x, index.y);
    var r: CoefficientsRecord;
    for (var t = 0u; t < MAX_TERMS; t++) {
        r.a[t] = select(0.0, s.a[t], t < model.term_count);
    }
    r.kappa = s.kappa;
    r.tau = s.tau;
    r.phi_hat = s.phi_hat;
    coefficient_records[i] = r;
}

// Plan::error and Plan::spec_value for spec `dump_spec` at frequency
// `freq_first`, through evaluate's own `sample_error`: per sample, e (re, im;
// a drift spec's e_drift; e^c with the axis-corrected reduction), then the
// spec's metric value.
@compute @workgroup_size(SMALL_WORKGROUP)
fn dump_error(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= dispatch.dump_count) {
        return;
    }
    let index = absolute_index(i);
    let spec = dispatch.dump_spec;
    let metric = model.specs[spec].metric;
    var f = freqs[spec * model.frequencies + dispatch.freq_first];
    var s: Sample;
    if (LOT == 1u) {
        let g = lot_gyro(index.x, index.y, PLAIN);
        s = coefficients_for(index.x, index.y, PLAIN, g);
        f = lot_frequency(f, g, metric);
    } else {
        s = sample_coefficients(index.x, index.y);
    }
    let e = sample_error(s.a, s.kappa, s.tau, reduction_turn(s.phi_hat), f, metric, index, dispatch.freq_first);
    let m = metric_value(e.x, e.y, f, metric);
    error_records[i] = ErrorRecord(e.x, e.y, m.x);
}

// Plan::basis_at and model::stability::is_stable for a lot sample at frequency
// `freq_first`, spec `dump_spec`'s folding: per sample, the stability (1 or 0),
// W_y0, W_xx, then the y basis and the x basis, MAX_TERMS each (re, im).
@compute @workgroup_size(SMALL_WORKGROUP)
fn dump_lot(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= dispatch.dump_count) {
        return;
    }
    let index = absolute_index(i);
    let spec = dispatch.dump_spec;
    let g = lot_gyro(index.x, index.y, PLAIN);
    var f = lot_frequency(freqs[spec * model.frequencies + dispatch.freq_first], g, model.specs[spec].metric);
    var r: LotRecord;
    r.stable = g.stable;
    r.w_y0 = array<f32, 2>(f.w.x, f.w.y);
    r.w_xx = array<f32, 2>(f.w_x.x, f.w_x.y);
    for (var t = 0u; t < MAX_TERMS; t++) {
        var y = vec2<f32>(0.0, 0.0);
        var x = vec2<f32>(0.0, 0.0);
        if (t < TERMS) {
            y = f.basis[t];
            x = f.x_basis[t];
        }
        r.y[2u * t] = y.x;
        r.y[2u * t + 1u] = y.y;
        r.x[2u * t] = x.x;
        r.x[2u * t + 1u] = x.y;
    }
    lot_records[i] = r;
}
