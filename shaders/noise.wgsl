// Measurement noise, as src/sampling/noise.rs (`standard_normals`): two pairs of
// standard normals per (sample, frequency) from one Philox block (counter: the
// sample's index, the frequency's slot, the stream) by Box–Muller. The uniforms
// are the CPU's bit for bit; the normals are its f64 values to f32 rounding.

// −2 ln u for u = (a + ½)·2⁻³², the CPU's uniform, without the cancellation of
// ln u near 1: below ½ WGSL's log (within 3 ULP outside [0.5, 2]); above it
// u = 1 − v with v = (!a + ½)·2⁻³² exact, and −2 ln(1 − v) = 4 atanh(v/(2 − v)),
// whose series in s ≤ 1/3 is summed to s¹⁵ (the next term is below 2⁻²⁷ of it).
fn neg_two_ln_unit(a: u32) -> f32 {
    let unit = 2.3283064365386963e-10; // 2⁻³²
    if (a < 0x80000000u) {
        return -2.0 * log((f32(a) + 0.5) * unit);
    }
    let v = (f32(~a) + 0.5) * unit;
    let s = v / (2.0 - v);
    let s2 = s * s;
    let series = 1.0 + s2 * (1.0 / 3.0 + s2 * (0.2 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0
        + s2 * (1.0 / 11.0 + s2 * (1.0 / 13.0 + s2 * (1.0 / 15.0)))))));
    return 4.0 * s * series;
}

// (y re, y im, x re, x im): the y and x outputs' noise at counter slot `slot`
// (a grid frequency's index, or a calibration frequency's) of sample `index`.
fn standard_normals(index: vec2<u32>, slot: u32, stream: u32) -> vec4<f32> {
    let w = philox_block(vec4<u32>(index.x, index.y, slot, stream), model.key);
    let unit = 2.3283064365386963e-10;
    let r0 = sqrt(neg_two_ln_unit(w.x));
    let r1 = sqrt(neg_two_ln_unit(w.z));
    let a0 = sin_cos(6.283185307179586 * (f32(w.y) * unit));
    let a1 = sin_cos(6.283185307179586 * (f32(w.w) * unit));
    return vec4<f32>(r0 * a0.y, r0 * a0.x, r1 * a1.y, r1 * a1.x);
}

// What calibration frequency c's noise adds to the real parts of ŷ and x̂ that
// φ̂ sums (Plan::phi_hat): σ_y z₀ and σ_x z₂ of its own draws, over its own dwell.
fn calibration_noise(index: vec2<u32>, c: u32) -> vec2<f32> {
    let sigma = model.calibration[c].noise;
    if (all(sigma == vec2<f32>(0.0, 0.0))) {
        return vec2<f32>(0.0, 0.0);
    }
    let z = standard_normals(index, c, STREAM_CALIBRATION_NOISE);
    return vec2<f32>(sigma.x * z.x, sigma.y * z.z);
}
