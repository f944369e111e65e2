//! The resolved study: every input as gyrotol uses it, in SI, as JSON. It goes
//! into the provenance of every result (summary.json, allocation.json and the
//! parquet metadata) so that a result can be traced and rerun. It holds nothing
//! that differs between two runs of the same study (no time, threads or paths
//! of outputs).

use super::validate::design_name;
use super::{Samples, Study};
use crate::model::bench::{Axis, CrossAxis, Up};
use crate::model::loops::Loop;
use crate::sampling::distributions::Distribution;
use serde_json::{json, Value};

impl Study {
    /// Every input in SI, in one JSON object.
    pub fn resolved(&self) -> Value {
        let g = &self.gyro;
        let loops = if g.loop_x == g.loop_y {
            json!({ "both": loop_json(&g.loop_x) })
        } else {
            json!({ "x": loop_json(&g.loop_x), "y": loop_json(&g.loop_y) })
        };
        let b = &self.bench;
        let axis = match b.axis {
            Axis::Vertical => json!("vertical"),
            Axis::Horizontal { up: Up::SpinAxis } => json!({ "horizontal": { "up": "spin" } }),
            Axis::Horizontal { up: Up::Y } => json!({ "horizontal": { "up": "y" } }),
        };
        let cross_axis = match &b.cross_axis {
            CrossAxis::None => Value::Null,
            CrossAxis::Constant(c) => json!({ "re": c.re, "im": c.im }),
            CrossAxis::Table { freq_hz, value } => json!({
                "table_hz": freq_hz,
                "re": value.iter().map(|c| c.re).collect::<Vec<_>>(),
                "im": value.iter().map(|c| c.im).collect::<Vec<_>>(),
            }),
        };
        let earth = b
            .earth
            .map(|e| json!({ "latitude_rad": e.latitude, "azimuth_rad": e.azimuth }));
        let defects: serde_json::Map<String, Value> = self
            .defects
            .list
            .iter()
            .map(|d| {
                let mut v = distribution_json(&d.distribution);
                v["unit"] = json!(d.factor.kind().si_unit());
                v["written"] = json!(d.written);
                (d.factor.key().to_string(), v)
            })
            .collect();
        let s = &self.sampling;
        let samples = match s.samples {
            Samples::Fixed(n) => json!(n),
            Samples::Auto { half_width, max } => {
                json!({ "auto": { "half_width": half_width, "max_samples": max } })
            }
        };
        let mut out = json!({
            "name": self.name,
            "kind": self.kind.name(),
            "gyro": {
                "angular_momentum_n_m_s": g.angular_momentum,
                "inertia_kg_m2": g.inertia,
                "rotor_mass_kg": g.rotor_mass,
                "range_rad_s": g.range,
                "nutation_hz": g.nutation_rate() / std::f64::consts::TAU,
                "loop": loops,
            },
            "bench": {
                "axis": axis,
                "amplitude_rad_s": b.amplitude,
                "cross_axis": cross_axis,
                "earth": earth,
            },
            "grid": grid_json(&self.grid),
            // The grid's floats themselves: grid_json's form holds to 1e-9, and
            // runs of grids that differ below it must not merge or resume.
            "grid_bits_sha256": grid_digest(&self.grid),
            "defects": defects,
            "reduction": {
                "method": self.reduction.name(),
                "calibration_hz": self.reduction.calibration(),
            },
        });
        if !self.correlations.is_empty() {
            out["correlation"] = self
                .correlations
                .pairs
                .iter()
                .map(|(a, b, rho)| json!({ "pair": [a.key(), b.key()], "coefficient": rho }))
                .collect();
        }
        if self.kind == super::StudyKind::Uncertainty {
            out["uncertainty"] = json!({
                "probability": self.uncertainty.probability,
                "digits": self.uncertainty.digits,
            });
        }
        if self.kind.has_specs() {
            out["specs"] = self
                .specs
                .iter()
                .map(|s| {
                    json!({
                        "name": s.name,
                        "metric": s.metric.name(),
                        "max_error": s.max_error,
                        "max_error_unit": s.metric.unit(),
                        "band_hz": [s.band_hz.0, s.band_hz.1],
                    })
                })
                .collect();
            out["probability"] = json!(self.probability());
        }
        if self.kind.is_sampled() {
            out["sampling"] = json!({
                "samples": samples,
                "seed": s.seed,
                "design": design_name(s.design),
            });
        }
        if self.kind == super::StudyKind::Allocate {
            let a = &self.allocation;
            out["allocation"] = json!({
                "weights": a.weights.iter().map(|(f, w)| (f.key().to_string(), json!(w)))
                    .collect::<serde_json::Map<_, _>>(),
                "factors": a.factors.as_ref().map(|f| f.iter().map(|f| f.key()).collect::<Vec<_>>()),
                "max_relax": a.max_relax,
                "samples": a.samples,
                "verify_samples": a.verify_samples,
                "rel_tol": a.rel_tol,
                "bench_time_weight": a.bench_time_weight,
            });
            out["sensitivity"] = json!({
                "samples": self.sensitivity.samples,
                "bootstrap": self.sensitivity.bootstrap,
            });
        }
        if self.kind == super::StudyKind::Sweep {
            out["sweeps"] = Value::Array(
                self.sweeps
                    .iter()
                    .map(|c| {
                        json!({
                            "name": c.name,
                            "factor": c.factor.key(),
                            "values_si": c.values.iter().map(|v| v.si).collect::<Vec<_>>(),
                            "set_si": c.set.iter().map(|(f, v)| (f.key().to_string(), json!(v)))
                                .collect::<serde_json::Map<_, _>>(),
                        })
                    })
                    .collect(),
            );
        }
        out
    }
}

fn loop_json(l: &Loop) -> Value {
    json!({
        "gain_per_s": l.gain,
        "numerator_ascending": l.numerator.coefficients(),
        "denominator_ascending": l.denominator.coefficients(),
    })
}

/// SHA-256 of the grid's f64 bits, little-endian, in order.
pub fn grid_digest(grid: &[f64]) -> String {
    let bytes: Vec<u8> = grid
        .iter()
        .flat_map(|f| f.to_bits().to_le_bytes())
        .collect();
    super::sha256_hex(&bytes)
}

/// A grid as start, stop, points and spacing where it is linear or log
/// spaced, else its list.
pub fn grid_json(grid: &[f64]) -> Value {
    let n = grid.len();
    let (a, b) = (grid[0], grid[n - 1]);
    if n >= 3 {
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1e-300);
        let linear = (0..n).all(|i| close(grid[i], a + (b - a) * i as f64 / (n - 1) as f64));
        if linear {
            return json!({ "start_hz": a, "stop_hz": b, "points": n, "spacing": "linear",
                           "step_hz": (b - a) / (n - 1) as f64 });
        }
        let log =
            a > 0.0 && (0..n).all(|i| close(grid[i], a * (b / a).powf(i as f64 / (n - 1) as f64)));
        if log {
            return json!({ "start_hz": a, "stop_hz": b, "points": n, "spacing": "log" });
        }
    }
    json!({ "start_hz": a, "stop_hz": b, "points": n, "hz": grid })
}

fn distribution_json(d: &Distribution) -> Value {
    match d {
        Distribution::Constant(c) => json!({ "dist": "constant", "value": c.value() }),
        Distribution::Uniform(u) => json!({ "dist": "uniform", "min": u.min(), "max": u.max() }),
        Distribution::Normal(n) => json!({ "dist": "normal", "mean": n.mean(), "sd": n.sd() }),
        Distribution::TruncatedNormal(t) => json!({
            "dist": "truncated_normal", "mean": t.mean(), "sd": t.sd(), "min": t.min(), "max": t.max()
        }),
        Distribution::Triangular(t) => json!({
            "dist": "triangular", "min": t.min(), "mode": t.mode(), "max": t.max()
        }),
        Distribution::LogNormal(l) => json!({
            "dist": "lognormal", "median": l.median(), "sigma": l.sigma()
        }),
    }
}
