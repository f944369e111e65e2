//! The closed-loop transfer functions (MODEL.md §2, and the x channel's drift
//! responses of §9) at one frequency.

use super::gyro::Gyro;
use super::{angular_frequency, C64};

/// Closed-loop responses at s = j2πf, dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoop {
    /// ω_x^meas ← ω_x.
    pub w_xx: C64,
    /// ω_y^meas ← ω_x: the dynamic error W_y0.
    pub w_yx: C64,
    /// ω_y^meas ← ω_y.
    pub w_yy: C64,
    /// ω_x^meas ← ω_y.
    pub w_xy: C64,
    /// ω_y^meas ← Ω_x^dr.
    pub t_yx: C64,
    /// ω_y^meas ← Ω_y^dr.
    pub t_yy: C64,
    /// ω_x^meas ← Ω_x^dr (MODEL.md §9).
    pub t_xx: C64,
    /// ω_x^meas ← Ω_y^dr (MODEL.md §9).
    pub t_xy: C64,
}

impl ClosedLoop {
    pub fn at(gyro: &Gyro, freq_hz: f64) -> Self {
        let wn = gyro.nutation_rate();
        let s = C64::new(0.0, angular_frequency(freq_hz));
        let sb = s / wn;
        let lx = gyro.loop_x.normalized(s, wn);
        // Equal loops (the default, and a lot's shared [gyro.loop]) are evaluated once.
        let (x, y) = (&gyro.loop_x, &gyro.loop_y);
        let ly = if x.gain == y.gain && x.numerator == y.numerator && x.denominator == y.denominator
        {
            lx
        } else {
            y.normalized(s, wn)
        };
        let rotor = sb * (sb * sb + 1.0);
        let delta = sb * rotor + sb * (lx + ly) + lx * ly;
        // One division: a lot evaluates this per sample and frequency.
        let inv = delta.inv();
        let cross = sb * lx * ly * inv;
        ClosedLoop {
            w_xx: lx * (rotor + ly) * inv,
            w_yx: cross,
            w_yy: ly * (rotor + lx) * inv,
            w_xy: -cross,
            t_yx: -ly * sb * sb * inv,
            t_yy: ly * (sb + lx) * inv,
            t_xx: lx * (sb + ly) * inv,
            t_xy: lx * sb * sb * inv,
        }
    }

    /// W_y0, the dynamic error: the y output per unit rate about x.
    pub fn dynamic_error(&self) -> C64 {
        self.w_yx
    }
}
