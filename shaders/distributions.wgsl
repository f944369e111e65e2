// Inverse CDFs of src/sampling/distributions, in f32, fed the same unit draws.

// AS 241 (PPND16) coefficients of src/sampling/distributions/normal.rs, rounded to f32.
const CENTRAL_NUM: array<f32, 8> = array<f32, 8>(3.3871328727963665, 133.14166789178438, 1971.5909503065513, 13731.69376550946, 45921.95393154987, 67265.7709270087, 33430.57558358813, 2509.0809287301227);
const CENTRAL_DEN: array<f32, 8> = array<f32, 8>(1.0, 42.31333070160091, 687.1870074920579, 5394.196021424751, 21213.794301586597, 39307.89580009271, 28729.085735721943, 5226.495278852854);
const NEAR_NUM: array<f32, 8> = array<f32, 8>(1.4234371107496835, 4.630337846156546, 5.769497221460691, 3.6478483247632045, 1.2704582524523684, 0.2417807251774506, 0.022723844989269184, 0.0007745450142783414);
const NEAR_DEN: array<f32, 8> = array<f32, 8>(1.0, 2.053191626637759, 1.6763848301838038, 0.6897673349851, 0.14810397642748008, 0.015198666563616457, 0.0005475938084995345, 1.0507500716444169e-09);
const FAR_NUM: array<f32, 8> = array<f32, 8>(6.657904643501103, 5.463784911164114, 1.7848265399172913, 0.29656057182850487, 0.026532189526576124, 0.0012426609473880784, 2.7115555687434876e-05, 2.0103343992922881e-07);
const FAR_DEN: array<f32, 8> = array<f32, 8>(1.0, 0.599832206555888, 0.1369298809227358, 0.014875361290850615, 0.0007868691311456133, 1.8463183175100548e-05, 1.421511758316446e-07, 2.0442631033899397e-15);

fn rational8(num: array<f32, 8>, den: array<f32, 8>, x: f32) -> f32 {
    // Horner with constant indices (value arrays are indexed by constants only).
    let n = ((((((num[7] * x + num[6]) * x + num[5]) * x + num[4]) * x + num[3]) * x + num[2]) * x + num[1]) * x + num[0];
    let d = ((((((den[7] * x + den[6]) * x + den[5]) * x + den[4]) * x + den[3]) * x + den[2]) * x + den[1]) * x + den[0];
    return n / d;
}

// normal::standard_quantile: q = p − ½, with p and 1 − p for the tails.
fn standard_quantile(q: f32, lower: f32, upper: f32) -> f32 {
    if (abs(q) <= 0.425) {
        let r = 0.180625 - q * q;
        return q * rational8(CENTRAL_NUM, CENTRAL_DEN, r);
    }
    var tail = upper;
    if (q < 0.0) {
        tail = lower;
    }
    let r = sqrt(-log(tail));
    var z: f32;
    if (r <= 5.0) {
        z = rational8(NEAR_NUM, NEAR_DEN, r - 1.6);
    } else {
        z = rational8(FAR_NUM, FAR_DEN, r - 5.0);
    }
    if (q < 0.0) {
        return -z;
    }
    return z;
}

// Distribution::quantile. Parameters (p[0], p[1]), as upload.rs `distribution` fills them:
// uniform (centre, half-width, anchor; min, max); normal (mean, sd); truncated normal
// (mean, sd, Φ(a), 1 − Φ(b) | Φ(b) − Φ(a), min, max); triangular (min, mode, max);
// lognormal (median, sigma); constant (value).
fn quantile(f: FactorParams, u: UnitDraw) -> f32 {
    let a = f.p[0];
    let b = f.p[1];
    switch f.dist {
        case DIST_UNIFORM: {
            // From the anchor nearest zero: centre, min or max (uniform.rs).
            if (a.z == ANCHOR_MIN) {
                return b.x + 2.0 * a.y * u.lower;
            }
            if (a.z == ANCHOR_MAX) {
                return b.y - 2.0 * a.y * u.upper;
            }
            return a.x + a.y * u.centered;
        }
        case DIST_NORMAL: {
            return a.x + a.y * standard_quantile(0.5 * u.centered, u.lower, u.upper);
        }
        case DIST_TRUNCATED_NORMAL: {
            let lower_tail = a.z;
            let upper_tail = a.w;
            let width = b.x;
            let lower = lower_tail + u.lower * width;
            let upper = upper_tail + u.upper * width;
            let q = 0.5 * (lower_tail - upper_tail) + 0.5 * width * u.centered;
            let z = standard_quantile(q, lower, upper);
            return clamp(a.x + a.y * z, b.y, b.z);
        }
        case DIST_TRIANGULAR: {
            let lo = a.x;
            let mode = a.y;
            let hi = a.z;
            let span = hi - lo;
            if (span == 0.0) {
                return mode;
            }
            if (u.lower * span < mode - lo) {
                return lo + sqrt(u.lower * span * (mode - lo));
            }
            return hi - sqrt(u.upper * span * (hi - mode));
        }
        case DIST_LOGNORMAL: {
            return a.x * exp(a.y * standard_quantile(0.5 * u.centered, u.lower, u.upper));
        }
        case DIST_CONSTANT: {
            return a.x;
        }
        default: {
            return unknown_code();
        }
    }
}

// erfc in f32 (Numerical Recipes' erfcc, fractional error below 1.2e-7): the
// f32 twin of normal::erfc for the copula's Φ.
fn erfc_f32(x: f32) -> f32 {
    let z = abs(x);
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t * exp(-z * z - 1.26551223 + t * (1.00002368 + t * (0.37409196 + t * (0.09678418
        + t * (-0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587
        + t * (-0.82215223 + t * 0.17087277)))))))));
    if (x >= 0.0) {
        return r;
    }
    return 2.0 - r;
}

// copula::from_normal_score: the smaller of Φ(z) and Φ(−z) from erfc (accurate
// in its tail), the larger as 1 less it, 2u − 1 from the smaller.
fn from_normal_score(z: f32) -> UnitDraw {
    let tail = 0.5 * erfc_f32(abs(z) * 0.70710678118654752);
    let centered = sign(z) * (1.0 - 2.0 * tail);
    if (z < 0.0) {
        return UnitDraw(tail, 1.0 - tail, centered);
    }
    return UnitDraw(1.0 - tail, tail, centered);
}
