//! Error metrics relative to the true |W_y0| (MODEL.md §6).

use super::C64;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// |e| / |W_y0|.
    #[default]
    Complex,
    /// (|W_y0 + e| − |W_y0|) / |W_y0|, signed.
    Magnitude,
    /// arg(1 + e/W_y0) in degrees, signed.
    Phase,
}

impl Metric {
    pub fn name(self) -> &'static str {
        match self {
            Metric::Complex => "complex",
            Metric::Magnitude => "magnitude",
            Metric::Phase => "phase",
        }
    }

    pub fn unit(self) -> &'static str {
        match self {
            Metric::Phase => "deg",
            _ => "1",
        }
    }

    pub fn value(self, e: C64, w_y0: C64) -> f64 {
        match self {
            Metric::Complex => complex_error(e, w_y0),
            Metric::Magnitude => magnitude_error(e, w_y0),
            Metric::Phase => phase_error_deg(e, w_y0),
        }
    }
}

pub fn complex_error(e: C64, w_y0: C64) -> f64 {
    e.norm() / w_y0.norm()
}

/// (2 Re(e W̄) + |e|²) / (|W| (|W + e| + |W|)): no cancellation for small e.
pub fn magnitude_error(e: C64, w_y0: C64) -> f64 {
    let w = w_y0.norm();
    (2.0 * (e * w_y0.conj()).re + e.norm_sqr()) / (w * ((w_y0 + e).norm() + w))
}

pub fn phase_error_deg(e: C64, w_y0: C64) -> f64 {
    let z = e / w_y0;
    z.im.atan2(1.0 + z.re).to_degrees()
}
