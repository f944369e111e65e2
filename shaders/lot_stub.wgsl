// What the stages name of lot.wgsl, for the pipelines of plans without a lot
// (pipelines.rs `source_for`): every use sits behind LOT == 1, so these are
// never run; they keep the nominal pipelines' module as small as it was
// before lots, and its compile as quick.

override LOT: u32 = 0u;

struct LotGyro {
    k: vec2<f32>,
    inv_wn: f32,
    stable: u32,
    drift: vec4<f32>,
}

fn lot_gyro(index_lo: u32, index_hi: u32, matrix: u32) -> LotGyro {
    var g: LotGyro;
    g.stable = 1u;
    g.drift = vec4<f32>(1.0, 1.0, 1.0, 1.0);
    return g;
}

fn lot_frequency(f: FrequencyParams, g: LotGyro, metric: u32) -> FrequencyParams {
    return f;
}

fn phi_hat_lot(a: array<f32, MAX_TERMS>, kappa: f32, tau: f32, g: LotGyro, index: vec2<u32>) -> f32 {
    return 0.0;
}
