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
    let s = sample_coefficients(index.x, index.y);
    let spec = dispatch.dump_spec;
    let metric = model.specs[spec].metric;
    let f = freqs[spec * model.frequencies + dispatch.freq_first];
    let e = sample_error(s.a, s.kappa, s.tau, reduction_turn(s.phi_hat), f, metric);
    let m = metric_value(e.x, e.y, f, metric);
    dump[i * 3u] = bitcast<u32>(e.x);
    dump[i * 3u + 1u] = bitcast<u32>(e.y);
    dump[i * 3u + 2u] = bitcast<u32>(m.x);
}
