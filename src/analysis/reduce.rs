//! A bench record reduced under a study (docs/record.md): the measured dynamic
//! error per frequency by the study's reduction (docs/model.md §6, §9), its
//! correction −E[e] and the uncertainty of the uncertainty study (§12) that
//! the study's installation factors and noise give at the record's
//! frequencies, and the measured value's magnitude and phase intervals.
//!
//! The true response is W = Ŵ − e; the uncertainty pass gives e's
//! distribution about the nominal gyro, so the corrected value is Ŵ − E[e]
//! with the covariance of e, and since |Ŵ| = |W|(1 + m) and arg Ŵ = arg W + p
//! for the magnitude error m and the phase error p, W's magnitude and phase
//! intervals are those of m and p mapped through these (both monotone).

use crate::analysis::uncertainty::UncertaintyResult;
use crate::error::{Error, Result};
use crate::model::metrics::Metric;
use crate::model::C64;
use crate::record::{BenchRecord, RecordRow};
use crate::study::{Study, StudyKind};

/// How far a row's reference may read from the study's bench amplitude: a
/// reference gain error is a fraction of a percent; 5 % is another bench.
pub const REFERENCE_TOLERANCE: f64 = 0.05;

/// One frequency of the reduced record.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedFrequency {
    pub freq_hz: f64,
    /// Ŵ, the study's estimate from the record.
    pub measured: C64,
    /// −E[e]: what the installation and the noise shift Ŵ by on average.
    pub correction: C64,
    /// Ŵ − E[e], the certificate's value.
    pub value: C64,
    pub u_re: f64,
    pub u_im: f64,
    pub r_re_im: f64,
    /// |W| and its probabilistically symmetric interval.
    pub magnitude: f64,
    pub magnitude_interval: (f64, f64),
    /// arg W, degrees, and its interval.
    pub phase_deg: f64,
    pub phase_interval_deg: (f64, f64),
    /// The complex region's coverage factor (the Monte Carlo one).
    pub region_k: f64,
}

/// What a conformance probability is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorOf {
    /// The certificate's value Ŵ − Ē: the residual e − Ē across the band.
    CorrectedValue,
    /// A drift spec: the drift the installation adds to the outputs during
    /// the test, which no correction of the stated value undoes.
    InstallationDrift,
}

/// The probability that this test's error meets one of the study's specs
/// over its band (JCGM 106 §7.3: a conformance probability, here of the
/// measurement to its accuracy requirement), from the study's installation
/// and noise at the record's frequencies: for the value the certificate
/// states, Ŵ − Ē, the residual e − Ē of each of the uncertainty pass's
/// samples at every frequency of the band (`uncertainty::corrected`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Conformity {
    pub spec: String,
    pub metric: String,
    pub unit: String,
    pub max_error: f64,
    pub band_hz: [f64; 2],
    /// The record's frequencies in the band.
    pub frequencies: usize,
    pub error_of: ErrorOf,
    /// The probability the spec asks for.
    pub required: f64,
    /// P(the band-worst metric ≤ max_error), with its 95 % interval.
    pub probability: f64,
    pub probability_lo: f64,
    pub probability_hi: f64,
    /// The interval's lower end reaches `required` (a guarded acceptance:
    /// the sampling's own uncertainty does not pass a marginal test).
    pub conforms: bool,
    /// Samples (measurements: a lot's unstable units are none) of the pass.
    pub samples: u64,
}

#[derive(Debug, Clone)]
pub struct Reduced {
    pub frequencies: Vec<ReducedFrequency>,
    /// φ̂ of the axis-corrected reduction (None: direct).
    pub phi_hat: Option<f64>,
    pub probability: f64,
    /// The uncertainty pass at the record's frequencies (None: nothing in the
    /// study is random, so the uncertainty is zero).
    pub uncertainty: Option<crate::analysis::uncertainty::UncertaintyResult>,
    /// Each of the study's specs with a record frequency in its band (none
    /// where the study states no spec or nothing is random).
    pub conformity: Vec<Conformity>,
    /// The specs whose band holds no frequency of the record.
    pub unassessed: Vec<String>,
    /// What the record says that the study's model does not (`check_measurement`).
    pub warnings: Vec<String>,
}

/// The study's specs over the record's frequencies (`at_record`'s grid, the
/// grid of the uncertainty pass `u`).
fn conformity(at_record: &Study, u: &UncertaintyResult) -> Result<(Vec<Conformity>, Vec<String>)> {
    let grid = &at_record.grid;
    let in_band =
        |s: &crate::study::Spec| grid.iter().any(|&f| f >= s.band_hz.0 && f <= s.band_hz.1);
    let unassessed = at_record
        .specs
        .iter()
        .filter(|s| !in_band(s))
        .map(|s| s.name.clone())
        .collect();
    let assessed: Vec<usize> = (0..at_record.specs.len())
        .filter(|&k| in_band(&at_record.specs[k]))
        .collect();
    let (drift, corrected): (Vec<usize>, Vec<usize>) = assessed
        .iter()
        .partition(|&&k| at_record.specs[k].metric == Metric::Drift);
    let passes = crate::analysis::uncertainty::corrected::corrected_passes(u, &corrected);
    // A drift spec as `run` evaluates it: the drift is no measured value.
    let drifts = if drift.is_empty() {
        None
    } else {
        let mut mc = at_record.clone();
        mc.kind = StudyKind::MonteCarlo;
        mc.specs = drift.iter().map(|&k| at_record.specs[k].clone()).collect();
        let backend = crate::engine::cpu::CpuBackend::new(None, None)?;
        let r = crate::analysis::monte_carlo::run(&mc, &backend, Default::default(), &|_| {})?;
        Some(r)
    };
    let out = assessed
        .iter()
        .map(|&k| {
            let spec = &at_record.specs[k];
            let (probability, lo, hi, samples, error_of) = match spec.metric {
                Metric::Drift => {
                    let r = drifts.as_ref().expect("the drift specs were run");
                    let j = drift.iter().position(|&d| d == k).expect("a drift spec");
                    let s = crate::analysis::monte_carlo::SpecSummary::of(
                        &r.plan,
                        &r.acc,
                        j,
                        spec.probability,
                    );
                    let w = &s.band_worst;
                    (
                        w.yield_,
                        w.yield_lo,
                        w.yield_hi,
                        r.samples,
                        ErrorOf::InstallationDrift,
                    )
                }
                _ => {
                    let j = corrected
                        .iter()
                        .position(|&c| c == k)
                        .expect("a corrected spec");
                    let (p, lo, hi) = crate::stats::interval::wilson(
                        passes.passed[j],
                        passes.measured,
                        crate::stats::interval::Z95,
                    );
                    (p, lo, hi, passes.measured, ErrorOf::CorrectedValue)
                }
            };
            Conformity {
                spec: spec.name.clone(),
                metric: spec.metric.name().to_string(),
                unit: spec.metric.unit().to_string(),
                max_error: spec.max_error,
                band_hz: [spec.band_hz.0, spec.band_hz.1],
                frequencies: grid
                    .iter()
                    .filter(|&&f| f >= spec.band_hz.0 && f <= spec.band_hz.1)
                    .count(),
                error_of,
                required: spec.probability,
                probability,
                probability_lo: lo,
                probability_hi: hi,
                conforms: lo >= spec.probability,
                samples,
            }
        })
        .collect();
    Ok((out, unassessed))
}

/// e of the study's estimate at `freq_hz` with every factor at its nominal
/// value (docs/model.md §6, §9).
fn nominal_error(study: &Study, freq_hz: f64) -> C64 {
    let factors = study.defects.nominal(&study.gyro);
    let calibration = study.reduction.calibration();
    let phi_hat = (!calibration.is_empty()).then(|| {
        crate::model::reduction::phi_hat_of(&study.gyro, &study.bench, &factors, calibration)
    });
    let cl = crate::model::transfer::ClosedLoop::at(&study.gyro, freq_hz);
    crate::model::reduction::reduced_error(&study.bench, &factors, &cl, freq_hz, phi_hat).total
}

/// The record's header against the study: the bench's axis and amplitude,
/// where the header states them.
fn check_header(record: &BenchRecord, study: &Study, file: &str) -> Result<()> {
    let amplitude = study.bench.amplitude.to_degrees();
    if let Some(text) = record.header.get("amplitude") {
        let stated = crate::units::parse(text, crate::units::Kind::AngularRate).map_err(|e| {
            Error::invalid(
                file,
                "header.amplitude",
                text,
                format!("is not a rate ({e})"),
            )
        })?;
        let stated = stated.si.to_degrees();
        if (stated - amplitude).abs() > 1e-6 * amplitude {
            return Err(Error::invalid(
                file,
                "header.amplitude",
                text,
                format!(
                    "is not the study's bench amplitude, {} deg/s ({}): the record is of \
                     another bench setting",
                    crate::units::plain(amplitude),
                    study.source.as_str()
                ),
            ));
        }
    }
    if let Some(text) = record.header.get("latitude") {
        let stated = crate::units::parse(text, crate::units::Kind::Angle)
            .ok()
            .map(|q| q.si)
            .filter(|l| l.abs() <= std::f64::consts::FRAC_PI_2)
            .ok_or_else(|| {
                Error::invalid(
                    file,
                    "header.latitude",
                    text,
                    "is not a latitude (an angle from −90 to 90 deg)",
                )
            })?;
        if let Some(e) = &study.bench.earth {
            if (stated - e.latitude).abs() > 1e-9 {
                return Err(Error::invalid(
                    file,
                    "header.latitude",
                    text,
                    format!(
                        "is not the study's bench latitude, {} deg ({}): the record is of \
                         another bench",
                        crate::units::plain(e.latitude.to_degrees()),
                        study.source.as_str()
                    ),
                ));
            }
        }
    }
    if let Some(axis) = record.header.get("axis") {
        let planned = match study.bench.axis {
            crate::model::bench::Axis::Vertical => "vertical",
            crate::model::bench::Axis::Horizontal { .. } => "horizontal",
        };
        if axis.trim().to_ascii_lowercase() != planned {
            return Err(Error::invalid(
                file,
                "header.axis",
                axis,
                format!(
                    "is not the study's bench axis, {planned} ({}): the record is of another bench",
                    study.source.as_str()
                ),
            ));
        }
    }
    Ok(())
}

/// Whether `record` is of `study`'s bench: its header's axis and amplitude,
/// each row's reference amplitude within `REFERENCE_TOLERANCE`.
pub fn check_against(record: &BenchRecord, study: &Study, file: &str) -> Result<()> {
    check_header(record, study, file)?;
    let amplitude = study.bench.amplitude.to_degrees();
    for row in &record.rows {
        let off = (row.ref_amplitude_deg_s - amplitude).abs() / amplitude;
        if off > REFERENCE_TOLERANCE {
            return Err(Error::invalid(
                file,
                format!(
                    "ref_amplitude_deg_s at {} Hz",
                    crate::units::plain(row.freq_hz)
                ),
                crate::units::plain(row.ref_amplitude_deg_s),
                format!(
                    "differs from the study's bench amplitude, {} deg/s, by {:.1} %: the record \
                     is of another bench setting than {} plans",
                    crate::units::plain(amplitude),
                    100.0 * off,
                    study.source.as_str()
                ),
            ));
        }
    }
    Ok(())
}

/// How far a stated u may lie from the study's noise model before reduce
/// warns: a bench's own estimate of u from one dwell scatters by a few
/// percent, not by half.
pub const U_RATIO_WARN: f64 = 1.5;

/// How far x̂ may lie from the study's W_xx before reduce warns that the
/// record is not of the study's gyro (or not in its units): units of one
/// type differ by percents and a few degrees; rad/s read as deg/s by 57×,
/// radians read as degrees by tens of degrees.
pub const X_RATIO_WARN: f64 = 2.0;
pub const X_PHASE_WARN_DEG: f64 = 30.0;

/// The dwell the study plans at `freq_hz`: a calibration frequency off the
/// grid has the calibration's (as `simulate` records it).
fn planned_dwell(study: &Study, freq_hz: f64) -> f64 {
    let m = &study.measurement;
    if !study.grid.contains(&freq_hz) && study.reduction.calibration().contains(&freq_hz) {
        m.calibration_dwell_at(freq_hz)
    } else {
        m.dwell_at(freq_hz)
    }
}

/// The record's measurement against the study's model of it: a dwell that is
/// not the study's is refused (the uncertainty takes the noise over the
/// study's dwell, so it would state another test's); a stated u far from the
/// study's noise, and an x output far from the study's gyro, are warned of.
pub fn check_measurement(record: &BenchRecord, study: &Study, file: &str) -> Result<Vec<String>> {
    let mut warnings = Vec::new();
    if !study.measurement.is_noisy() {
        if let Some(row) = record
            .rows
            .iter()
            .find(|r| r.u_y_amplitude_deg_s.is_some() || r.u_y_phase_deg.is_some())
        {
            return Err(Error::invalid(
                file,
                format!("u_y_* at {} Hz", crate::units::plain(row.freq_hz)),
                crate::units::plain(row.u_y_amplitude_deg_s.or(row.u_y_phase_deg).unwrap_or(0.0)),
                format!(
                    "the record states its outputs' standard uncertainties, and {} models no \
                     noise ([noise]): the certificate's uncertainty would leave the \
                     measurement's out; give the study the sensor's noise ([noise] arw = … or \
                     density = …, with [bench] dwell), or reduce under the study the record \
                     was planned with",
                    study.source.as_str()
                ),
            ));
        }
    }
    for row in &record.rows {
        let planned = planned_dwell(study, row.freq_hz);
        if let Some(t) = row.dwell_s {
            if planned > 0.0 && (t - planned).abs() > 1e-6 * planned {
                return Err(Error::invalid(
                    file,
                    format!("dwell_s at {} Hz", crate::units::plain(row.freq_hz)),
                    crate::units::plain(t),
                    format!(
                        "is not the study's dwell there, {} s ({}, whole periods): the \
                         uncertainty takes the noise over the study's dwell, and would state \
                         another test's; set [bench] dwell (or calibration_dwell) to the \
                         bench's",
                        crate::units::plain(planned),
                        study.source.as_str()
                    ),
                ));
            }
        }
    }
    let m = &study.measurement;
    // (ratio, frequency) of the stated u farthest from the model's.
    let mut worst_u: Option<(f64, f64, f64, f64)> = None;
    let mut far_x: Vec<(f64, f64, f64)> = Vec::new();
    let mut far_y: Vec<(f64, f64)> = Vec::new();
    // A quarter of the record: a unit's own spread moves a few frequencies
    // near its resonance; a unit or a column of another kind moves most.
    let many = |n: usize| 4 * n >= record.rows.len() && n > 0;
    for row in &record.rows {
        let f = row.freq_hz;
        let cl = crate::model::transfer::ClosedLoop::at(&study.gyro, f);
        if let Some(u) = row.u_y_amplitude_deg_s.filter(|_| m.is_noisy()) {
            let model = m.sigma(
                f,
                planned_dwell(study, f),
                study.bench.amplitude,
                cl.dynamic_error().norm(),
            );
            let stated = u / row.ref_amplitude_deg_s;
            if model > 0.0 && stated > 0.0 {
                let ratio = stated / model;
                let off = ratio.max(1.0 / ratio);
                if off > U_RATIO_WARN && worst_u.is_none_or(|w| off > w.0.max(1.0 / w.0)) {
                    worst_u = Some((ratio, f, stated, model));
                }
            }
        }
        let x = row.x_ratio();
        let ratio = x.norm() / cl.w_xx.norm();
        let phase = (x / cl.w_xx).arg().to_degrees().abs();
        if !((1.0 / X_RATIO_WARN..=X_RATIO_WARN).contains(&ratio) && phase <= X_PHASE_WARN_DEG) {
            far_x.push((f, ratio, phase));
        }
        // ŷ ≈ W_y0 + φ W_xx + …: a case rotation of a few degrees can make
        // |ŷ| many |W_y0| where W_y0 is small, never a third of it.
        let (y, w) = (row.y_ratio().norm(), cl.dynamic_error().norm());
        if !(w / 3.0..=3.0 * w + 0.2 * cl.w_xx.norm()).contains(&y) {
            far_y.push((f, y / w));
        }
    }
    if let Some((ratio, f, stated, model)) = worst_u {
        warnings.push(format!(
            "{file}: the y output's stated u at {} Hz is {}× what {}'s noise gives over its \
             dwell ({} against {} of W): the uncertainty takes the study's noise; check \
             [noise] against the sensor's",
            crate::units::plain(f),
            crate::units::sig(ratio, 3),
            study.source.as_str(),
            crate::units::sig(stated, 3),
            crate::units::sig(model, 3),
        ));
    }
    if let Some(&(f, ratio)) = far_y.first().filter(|_| many(far_y.len())) {
        warnings.push(format!(
            "{file}: the y output is far from {}'s gyro at {} of the record's {} frequencies \
             (at {} Hz: {}× its |W_y0|): a unit of another type, or amplitudes not in deg/s?",
            study.source.as_str(),
            far_y.len(),
            record.rows.len(),
            crate::units::plain(f),
            crate::units::sig(ratio, 3),
        ));
    }
    if let Some(&(f, ratio, phase)) = far_x.first().filter(|_| many(far_x.len())) {
        warnings.push(format!(
            "{file}: the x output is far from {}'s gyro at {} of the record's {} frequencies \
             (at {} Hz: {}× its |W_xx| and {}° from its phase): a unit of another type, or \
             amplitudes not in deg/s or phases not in degrees?",
            study.source.as_str(),
            far_x.len(),
            record.rows.len(),
            crate::units::plain(f),
            crate::units::sig(ratio, 3),
            crate::units::sig(phase, 3),
        ));
    }
    Ok(warnings)
}

/// `record` reduced under `study`.
pub fn reduce(record: &BenchRecord, study: &Study, file: &str) -> Result<Reduced> {
    check_against(record, study, file)?;
    let warnings = check_measurement(record, study, file)?;
    let calibration = study.reduction.calibration();
    let at = |f: f64| record.rows.iter().find(|r| r.freq_hz == f);
    let mut cal = Vec::with_capacity(calibration.len());
    for &f in calibration {
        cal.push(at(f).ok_or_else(|| {
            Error::invalid(
                file,
                "freq_hz",
                crate::units::plain(f),
                format!(
                    "the study's axis-corrected reduction calibrates at {} Hz, and the record \
                     has no row there",
                    crate::units::plain(f)
                ),
            )
        })?);
    }
    let phi_hat = (!cal.is_empty()).then(|| {
        let y: Vec<C64> = cal.iter().map(|r| r.y_ratio()).collect();
        let x: Vec<C64> = cal.iter().map(|r| r.x_ratio()).collect();
        crate::model::reduction::phi_hat(&y, &x)
    });
    // The record's frequencies but a calibration frequency the study's grid leaves out.
    let rows: Vec<&RecordRow> = record
        .rows
        .iter()
        .filter(|r| !calibration.contains(&r.freq_hz) || study.grid.contains(&r.freq_hz))
        .collect();
    if rows.is_empty() {
        return Err(Error::invalid(
            file,
            "freq_hz",
            "(calibration only)",
            "has no frequency to reduce beside the calibration's",
        ));
    }
    let measured = |r: &RecordRow| match phi_hat {
        None => r.y_ratio(),
        // Ŵ^c = ŷ cos φ̂ + x̂ sin φ̂ (docs/model.md §9).
        Some(phi) => r.y_ratio() * phi.cos() + r.x_ratio() * phi.sin(),
    };
    let mut at_record = study.clone();
    at_record.kind = StudyKind::Uncertainty;
    at_record.grid = rows.iter().map(|r| r.freq_hz).collect();
    let random = !study.defects.random().is_empty() || study.measurement.is_noisy();
    let uncertainty = if random {
        Some(crate::analysis::uncertainty::run(
            &at_record,
            Default::default(),
            &|_| {},
        )?)
    } else {
        None
    };
    let frequencies = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let w_hat = measured(r);
            match &uncertainty {
                None => {
                    // No spread, but the installation's constants and the
                    // reduction's own residual still shift Ŵ: e at the nominal values.
                    let value = w_hat - nominal_error(study, r.freq_hz);
                    let (m, p) = (value.norm(), value.arg().to_degrees());
                    ReducedFrequency {
                        freq_hz: r.freq_hz,
                        measured: w_hat,
                        correction: value - w_hat,
                        value,
                        u_re: 0.0,
                        u_im: 0.0,
                        r_re_im: 0.0,
                        magnitude: m,
                        magnitude_interval: (m, m),
                        phase_deg: p,
                        phase_interval_deg: (p, p),
                        region_k: 0.0,
                    }
                }
                Some(u) => {
                    let f = &u.frequencies[i];
                    let value = w_hat - f.bias;
                    // The magnitude and phase errors' intervals about their
                    // means, moved onto the value: |W| = |Ŵ|/(1 + m) and
                    // arg W = arg Ŵ − p, taken about the mean (first order in
                    // how far the unit is from the nominal gyro the pass draws
                    // e for), so the value lies inside its own intervals and a
                    // phase near ±180° does not wrap between them.
                    let (m_lo, m_hi) = f.magnitude.symmetric;
                    let m_mean = f.magnitude.mean;
                    let (p_lo, p_hi) = f.phase.symmetric;
                    let p_mean = f.phase.mean;
                    let (m, p) = (value.norm(), value.arg().to_degrees());
                    ReducedFrequency {
                        freq_hz: r.freq_hz,
                        measured: w_hat,
                        correction: -f.bias,
                        value,
                        u_re: f.u_re,
                        u_im: f.u_im,
                        r_re_im: f.r_re_im,
                        magnitude: m,
                        magnitude_interval: (
                            m * (1.0 + m_mean) / (1.0 + m_hi),
                            m * (1.0 + m_mean) / (1.0 + m_lo),
                        ),
                        phase_deg: p,
                        phase_interval_deg: (p + p_mean - p_hi, p + p_mean - p_lo),
                        region_k: f.region_k,
                    }
                }
            }
        })
        .collect();
    let (conformity, unassessed) = if random && study.spec_given {
        let u = uncertainty
            .as_ref()
            .expect("a study with a random input has an uncertainty pass");
        conformity(&at_record, u)?
    } else {
        (Vec::new(), Vec::new())
    };
    Ok(Reduced {
        frequencies,
        phi_hat,
        probability: study.uncertainty.probability,
        uncertainty,
        conformity,
        unassessed,
        warnings,
    })
}
