// Elementary functions with the accuracy the parity needs. WGSL's sin, cos and
// atan2 may be as loose as 2^-11 absolute or 4096 ULP; these are within a few
// ULP for the arguments the model meets (|x| up to a few turns).

// (sin x, cos x): reduction by π/2 in three parts (Cody–Waite), then the Taylor
// polynomials on |r| ≤ π/4.
fn sin_cos(x: f32) -> vec2<f32> {
    let k = round(x * 0.636619772);
    var r = x - k * 1.5703125;
    r = r - k * 4.837512969970703125e-4;
    r = r - k * 7.549789954891882e-8;
    let r2 = r * r;
    let s = r + r * r2 * (-1.66666672e-1 + r2 * (8.33333377e-3 + r2 * (-1.98412701e-4 + r2 * 2.75573143e-6)));
    let c = 1.0 - 0.5 * r2 + r2 * r2 * (4.16666679e-2 + r2 * (-1.38888892e-3 + r2 * 2.48015876e-5));
    let q = i32(k) & 3;
    if (q == 0) {
        return vec2<f32>(s, c);
    }
    if (q == 1) {
        return vec2<f32>(c, -s);
    }
    if (q == 2) {
        return vec2<f32>(-s, -c);
    }
    return vec2<f32>(-c, s);
}

// atan on [0, 1]: above tan(π/12) shift by π/6, then the Taylor series to a^13.
fn atan_unit(a: f32) -> f32 {
    var t = a;
    var offset = 0.0;
    if (a > 0.267949192) {
        t = (a * 1.732050808 - 1.0) / (a + 1.732050808);
        offset = 0.523598776;
    }
    let t2 = t * t;
    let p = t * (1.0 + t2 * (-0.333333343 + t2 * (0.2 + t2 * (-0.142857149 + t2 * (0.111111112 + t2 * (-0.0909090936 + t2 * 0.0769230798))))));
    return offset + p;
}

fn atan2_accurate(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    if (ax == 0.0 && ay == 0.0) {
        return 0.0;
    }
    var angle: f32;
    if (ay <= ax) {
        angle = atan_unit(ay / ax);
    } else {
        angle = 1.570796327 - atan_unit(ax / ay);
    }
    if (x < 0.0) {
        angle = 3.141592654 - angle;
    }
    if (y < 0.0) {
        angle = -angle;
    }
    return angle;
}
