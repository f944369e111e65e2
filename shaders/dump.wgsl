// Parity dumps for the tests: for each of the first samples and each random
// factor, the 32-bit draw (Design::bits) and the factor's value (Plan::values).

@compute @workgroup_size(SMALL_WORKGROUP)
fn dump_samples(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= dispatch.dump_count) {
        return;
    }
    let index = absolute_index(i);
    let k = model.factor_count;
    for (var d = 0u; d < k; d++) {
        let f = model.factors[d];
        dump[i * 2u * k + d] = design_bits(index.x, index.y, f.dim, f.dim_key);
        let u = design_draw(index.x, index.y, f.dim, f.dim_key);
        dump[i * 2u * k + k + d] = bitcast<u32>(quantile(f, u));
    }
}
