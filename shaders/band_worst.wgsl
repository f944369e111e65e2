// The band-worst of src/engine/stages/band_worst.rs (`band_worst`): per spec, each sample's
// largest m² over the spec's band, binned into the last row of the spec's block,
// and the sample's mask of failed specs (bit s when !(m² <= threshold²): a NaN
// fails), for the joint count; then the per-block sums of every row.

@compute @workgroup_size(WORKGROUP)
fn band_worst(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let tile = tile_index(wg);
    if (tile >= dispatch.tiles) {
        return;
    }
    let rows = model.spec_count * (dispatch.freq_count + 1u);
    var failed: array<u32, MAX_SAMPLES>;
    let masks = model.spec_count * dispatch.count;
    // Lot plans: evaluate flagged each unstable sample; it fails every spec and
    // is left out of the band-worst rows (stages/band_worst.rs: band_worst).
    var live: array<bool, MAX_SAMPLES>;
    for (var s = 0u; s < SAMPLES; s++) {
        let local = local_sample(tile, s, lid);
        live[s] = local < dispatch.count;
        if (LOT == 1u && local < dispatch.count) {
            if ((atomicLoad(&band[masks + local]) & UNSTABLE_BIT) != 0u) {
                live[s] = false;
                failed[s] = UNSTABLE_BIT | ((1u << model.spec_count) - 1u);
            }
        }
    }
    for (var sp = 0u; sp < model.spec_count; sp++) {
        let spec = model.specs[sp];
        let row = spec_row(sp, dispatch.freq_count);
        if (lid == 0u) {
            atomicStore(&wg_pass, 0u);
            atomicStore(&wg_max, 0u);
        }
        workgroupBarrier();
        var sum = vec2<f32>(0.0, 0.0);
        var passed = 0u;
        var max_square = 0.0;
        for (var s = 0u; s < SAMPLES; s++) {
            let local = local_sample(tile, s, lid);
            if (live[s]) {
                let m2 = bitcast<f32>(atomicExchange(&band[sp * dispatch.count + local], 0u));
                let ok = m2 <= spec.threshold_square;
                let d = sqrt(m2) - spec.band_shift;
                sum = sum + vec2<f32>(d, d * d);
                passed = passed + select(0u, 1u, ok);
                failed[s] = failed[s] | select(1u << sp, 0u, ok);
                max_square = max(max_square, m2);
                atomicAdd(&hist[row * BINS + bin_of_square(m2)], 1u);
            }
        }
        atomicAdd(&wg_pass, passed);
        atomicMax(&wg_max, bitcast<u32>(max_square));
        let total = workgroup_sum(vec4<f32>(sum, 0.0, 0.0), lid);
        if (lid == 0u) {
            partials[tile * rows + row] = total.xy;
            atomicAdd(&counters[2u * row], atomicLoad(&wg_pass));
            atomicMax(&counters[2u * row + 1u], atomicLoad(&wg_max));
        }
        workgroupBarrier();
    }
    for (var s = 0u; s < SAMPLES; s++) {
        let local = local_sample(tile, s, lid);
        if (local < dispatch.count) {
            atomicStore(&band[masks + local], failed[s]);
        }
    }
}

// Σ of each row's partial sums over the chunk's tiles in block id.y of SPAN
// absolute samples (a tile belongs to the block its first sample is in),
// compensated (Kahan). Blocks, not chunks, so that any cut at multiples of
// SPAN sums the same tiles together (src/engine/gpu/mod.rs: `blocks`).
@compute @workgroup_size(SMALL_WORKGROUP)
fn reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    let rows = model.spec_count * (dispatch.freq_count + 1u);
    let row = id.x;
    if (row >= rows) {
        return;
    }
    let per_tile = WORKGROUP * SAMPLES;
    let offset = dispatch.start_lo & (SPAN - 1u);
    let block = id.y;
    // Chunk-local samples [lo, hi) of the block; its tiles those starting there.
    let lo = max(block * SPAN, offset) - offset;
    let hi = (block + 1u) * SPAN - offset;
    let first = (lo + per_tile - 1u) / per_tile;
    let end = min((hi + per_tile - 1u) / per_tile, dispatch.tiles);
    var total = vec2<f32>(0.0, 0.0);
    var carry = vec2<f32>(0.0, 0.0);
    for (var t = first; t < end; t++) {
        let y = partials[t * rows + row] - carry;
        let next = total + y;
        carry = (next - total) - y;
        total = next;
    }
    sums[block * rows + row] = total;
}
