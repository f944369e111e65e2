//! What a bench would record for a study (docs/record.md): its gyro and
//! installation drawn once from their distributions (or at their nominal
//! values), both outputs over the reference at every frequency of the grid
//! and the calibration frequencies, with the measurement noise of each dwell
//! (docs/model.md §14); and the truth beside it, so that what is recovered
//! from the record can be checked.
//!
//! The outputs are the model's (`estimate_error`, `x_output`, f64): ŷ =
//! W_y0 + e and x̂ as the bench reads them over its reference ρ, then noise
//! of σ per part from the counter-based draws of sample 0 (a grid frequency
//! its index on the noise stream, a calibration frequency off the grid its
//! index on the calibration's, all four normals).

use crate::engine::plan::Plan;
use crate::error::Result;
use crate::model::estimate::{estimate_error, x_output};
use crate::model::transfer::ClosedLoop;
use crate::model::C64;
use crate::record::{BenchRecord, RecordRow, FORMAT};
use crate::sampling::philox::{key, stream};
use crate::study::{DesignName, Study};

/// One factor's value in the simulated installation.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TruthFactor {
    pub key: String,
    /// In the factor's SI unit.
    pub value: f64,
    pub unit: &'static str,
    /// Drawn from its distribution (false: the study's constant or nominal).
    pub drawn: bool,
}

/// The truth at one frequency of the record.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TruthFrequency {
    pub freq_hz: f64,
    /// The unit's true responses (what the test measures, W_y0, and W_xx).
    pub w_y0: [f64; 2],
    pub w_xx: [f64; 2],
    /// ŷ and x̂ as the installed unit gives them, before the noise.
    pub y_noiseless: [f64; 2],
    pub x_noiseless: [f64; 2],
    /// σ of each part of each output's noise, units of W (0: noiseless).
    pub noise_sigma_y: f64,
    pub noise_sigma_x: f64,
    pub dwell_s: f64,
}

/// What `simulate` drew: `RECORD.truth.json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Truth {
    pub study: String,
    pub study_sha256: String,
    pub seed: u64,
    /// Whether the random factors were drawn (false: at their nominal values).
    pub drawn: bool,
    pub factors: Vec<TruthFactor>,
    pub frequencies: Vec<TruthFrequency>,
}

#[derive(Debug, Clone)]
pub struct Simulation {
    pub record: BenchRecord,
    pub truth: Truth,
}

fn parts(z: C64) -> [f64; 2] {
    [z.re, z.im]
}

/// The record a bench would give for `study`: its random factors drawn once
/// with `seed` (`nominal`: each at its distribution's centre instead).
pub fn simulate(study: &Study, seed: u64, nominal: bool) -> Result<Simulation> {
    let plan = Plan::new(study, 1, seed, DesignName::Mc)?;
    let values: Vec<f64> = if nominal {
        plan.random
            .iter()
            .map(|r| r.distribution.center())
            .collect()
    } else {
        plan.values(0)
    };
    let gyro = if plan.per_sample_gyro {
        plan.gyro_of(&values)
    } else {
        plan.gyro.clone()
    };
    let factors = plan.factors_of(&values, &gyro);
    let mut truth_factors: Vec<TruthFactor> = study
        .defects
        .list
        .iter()
        .filter(|d| !d.distribution.is_random())
        .map(|d| TruthFactor {
            key: d.factor.key().to_string(),
            value: d.distribution.center(),
            unit: d.factor.kind().si_unit(),
            drawn: false,
        })
        .collect();
    truth_factors.extend(plan.random.iter().zip(&values).map(|(r, &v)| TruthFactor {
        key: r.factor.key().to_string(),
        value: v,
        unit: r.factor.kind().si_unit(),
        drawn: !nominal,
    }));
    let m = &study.measurement;
    let calibration = study.reduction.calibration();
    // The grid's frequencies, then the calibration's not on it.
    let mut measured: Vec<(f64, f64, u32, u32)> = study
        .grid
        .iter()
        .enumerate()
        .map(|(i, &f)| (f, m.dwell_at(f), i as u32, stream::NOISE))
        .collect();
    for (c, &f) in calibration.iter().enumerate() {
        if !study.grid.contains(&f) {
            measured.push((
                f,
                m.calibration_dwell_at(f),
                c as u32,
                stream::CALIBRATION_NOISE,
            ));
        }
    }
    measured.sort_by(|a, b| a.0.total_cmp(&b.0));
    let amplitude_deg_s = study.bench.amplitude.to_degrees();
    let reference = amplitude_deg_s * (1.0 + factors.reference_gain_error);
    let noisy = m.is_noisy();
    let mut rows = Vec::with_capacity(measured.len());
    let mut frequencies = Vec::with_capacity(measured.len());
    for &(f, dwell, slot, stream) in &measured {
        let cl = ClosedLoop::at(&gyro, f);
        let w_y0 = cl.dynamic_error();
        let y0 = w_y0 + estimate_error(&study.bench, &factors, &cl, f).total;
        let x0 = x_output(&study.bench, &factors, &cl, f).0;
        let (sigma_y, sigma_x) = if noisy {
            (
                m.sigma(f, dwell, study.bench.amplitude, w_y0.norm()),
                m.sigma(f, dwell, study.bench.amplitude, cl.w_xx.norm()),
            )
        } else {
            (0.0, 0.0)
        };
        let (y, x) = if noisy {
            let z = crate::sampling::noise::standard_normals(key(seed), 0, slot, stream);
            (
                y0 + C64::new(sigma_y * z[0], sigma_y * z[1]),
                x0 + C64::new(sigma_x * z[2], sigma_x * z[3]),
            )
        } else {
            (y0, x0)
        };
        let mut row = RecordRow::of_ratios(f, reference, y, x);
        if dwell > 0.0 {
            row.dwell_s = Some(dwell);
        }
        if noisy {
            // First order: an amplitude moves by σ·|ref|, a phase by σ/|ratio|.
            row.u_y_amplitude_deg_s = Some(sigma_y * reference);
            row.u_y_phase_deg = Some((sigma_y / y.norm()).to_degrees());
            row.u_x_amplitude_deg_s = Some(sigma_x * reference);
            row.u_x_phase_deg = Some((sigma_x / x.norm()).to_degrees());
        }
        rows.push(row);
        frequencies.push(TruthFrequency {
            freq_hz: f,
            w_y0: parts(w_y0),
            w_xx: parts(cl.w_xx),
            y_noiseless: parts(y0),
            x_noiseless: parts(x0),
            noise_sigma_y: sigma_y,
            noise_sigma_x: sigma_x,
            dwell_s: dwell,
        });
    }
    let mut header = std::collections::BTreeMap::new();
    let plain = crate::units::plain;
    header.insert("format".into(), FORMAT.into());
    header.insert(
        "sensor".into(),
        format!("simulated from the gyro of study {}", study.name),
    );
    header.insert(
        "axis".into(),
        match study.bench.axis {
            crate::model::bench::Axis::Vertical => "vertical".into(),
            crate::model::bench::Axis::Horizontal { .. } => "horizontal".into(),
        },
    );
    header.insert(
        "amplitude".into(),
        format!("{} deg/s", plain(amplitude_deg_s)),
    );
    if let Some(e) = &study.bench.earth {
        header.insert(
            "latitude".into(),
            format!("{} deg", plain(e.latitude.to_degrees())),
        );
    }
    header.insert("study".into(), study.name.clone());
    Ok(Simulation {
        record: BenchRecord { header, rows },
        truth: Truth {
            study: study.name.clone(),
            study_sha256: study.sha256.clone(),
            seed,
            drawn: !nominal,
            factors: truth_factors,
            frequencies,
        },
    })
}
