// Stage dumps for the tests (vello's habit): one entry point per stage, each
// writing, for the first `dump_count` samples of the dispatch, what that stage
// computes, so that the tests compare it with the CPU function of the same name
// (src/engine/gpu/mod.rs: GpuBackend::dump_*). None of them is used by a run.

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
        let at = (i * k + d) * 4u;
        dump[at] = design_bits(index.x, index.y, f.dim, f.dim_key);
        let u = design_draw(index.x, index.y, f.dim, f.dim_key);
        dump[at + 1u] = bitcast<u32>(u.lower);
        dump[at + 2u] = bitcast<u32>(u.upper);
        dump[at + 3u] = bitcast<u32>(u.centered);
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
    for (var d = 0u; d < k; d++) {
        let f = model.factors[d];
        let u = design_draw(index.x, index.y, f.dim, f.dim_key);
        dump[i * k + d] = bitcast<u32>(quantile(f, u));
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
    let stride = MAX_TERMS + 3u;
    for (var t = 0u; t < MAX_TERMS; t++) {
        var a = 0.0;
        if (t < model.term_count) {
            a = s.a[t];
        }
        dump[i * stride + t] = bitcast<u32>(a);
    }
    dump[i * stride + MAX_TERMS] = bitcast<u32>(s.kappa);
    dump[i * stride + MAX_TERMS + 1u] = bitcast<u32>(s.tau);
    dump[i * stride + MAX_TERMS + 2u] = bitcast<u32>(s.phi_hat);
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
    let e = sample_error(s.a, s.kappa, s.tau, reduction_turn(s.phi_hat), f, metric);
    let m = metric_value(e.x, e.y, f, metric);
    dump[i * 3u] = bitcast<u32>(e.x);
    dump[i * 3u + 1u] = bitcast<u32>(e.y);
    dump[i * 3u + 2u] = bitcast<u32>(m.x);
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
    let stride = 5u + 4u * MAX_TERMS;
    let at = i * stride;
    dump[at] = g.stable;
    dump[at + 1u] = bitcast<u32>(f.w.x);
    dump[at + 2u] = bitcast<u32>(f.w.y);
    dump[at + 3u] = bitcast<u32>(f.w_x.x);
    dump[at + 4u] = bitcast<u32>(f.w_x.y);
    for (var t = 0u; t < MAX_TERMS; t++) {
        var y = vec2<f32>(0.0, 0.0);
        var x = vec2<f32>(0.0, 0.0);
        if (t < TERMS) {
            y = f.basis[t];
            x = f.x_basis[t];
        }
        dump[at + 5u + 2u * t] = bitcast<u32>(y.x);
        dump[at + 6u + 2u * t] = bitcast<u32>(y.y);
        dump[at + 5u + 2u * MAX_TERMS + 2u * t] = bitcast<u32>(x.x);
        dump[at + 6u + 2u * MAX_TERMS + 2u * t] = bitcast<u32>(x.y);
    }
}
