//! The installed unit fitted to its bench record (docs/record.md, "Fitting
//! the unit"): the loop's parameters and the case rotation φ (or any of the
//! study's keys `parameters` allows) by weighted complex least squares on
//! both outputs, with the model `simulate` records (ŷ = W_y0 + e and x̂ of
//! docs/model.md §6, §9), every other factor held at the study's nominal value.
//!
//! Each output's residual is taken along and across the measured ratio, so
//! that an amplitude's and a phase's standard uncertainties weight their own
//! parts: r = (ẑ − z(θ))·e^{−j arg ẑ}, Re r / (u_A/A_ref), Im r / (|ẑ| u_φ).
//! The covariance is (JᵀJ)⁻¹ of the weighted Jacobian at the optimum, times
//! max(1, χ²/ν) where the weights are stated uncertainties (a record whose
//! scatter exceeds them widens its intervals; one within them does not narrow
//! them), times χ²/ν where nothing states them.

pub mod identify;
pub mod lm;
pub mod parameters;

use crate::error::{Error, Result};
use crate::model::estimate::{estimate_error, x_output};
use crate::model::factors::{Factor, Factors};
use crate::model::gyro::Gyro;
use crate::model::transfer::ClosedLoop;
use crate::model::validity;
use crate::model::C64;
use crate::record::{BenchRecord, RecordRow};
use crate::study::Study;
pub use parameters::FitParameter;

/// Iterations of Levenberg–Marquardt unless told (a fit from the study's
/// nominal unit converges in about ten).
pub const DEFAULT_MAX_ITERATIONS: usize = 200;

/// What to fit and how long to search.
#[derive(Debug, Clone, PartialEq)]
pub struct FitRequest {
    pub parameters: Vec<FitParameter>,
    /// Levenberg–Marquardt iterations before the fit is refused.
    pub max_iterations: usize,
}

/// What weights the residuals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Weights {
    /// The record's own u_* columns.
    Record,
    /// The study's [noise] over each dwell (docs/model.md §14).
    StudyNoise,
    /// None stated: unit weights, the covariance scaled by χ²/ν.
    Unit,
}

impl Weights {
    pub fn describe(self) -> &'static str {
        match self {
            Weights::Record => "the record's standard uncertainties",
            Weights::StudyNoise => "the study's noise over each dwell",
            Weights::Unit => {
                "none stated (unit weights; the uncertainties are the residuals' scatter)"
            }
        }
    }
}

/// One fitted parameter, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    pub parameter: FitParameter,
    pub value: f64,
    pub u: f64,
    /// Where the fit started: the study's nominal value.
    pub start: f64,
}

/// The standard uncertainties of one row's four residual parts, units of W:
/// ŷ along and across itself, then x̂.
pub type RowSigma = [f64; 4];

/// One frequency of the fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitRow {
    pub freq_hz: f64,
    pub y: C64,
    pub x: C64,
    pub y_fit: C64,
    pub x_fit: C64,
    pub sigma: RowSigma,
    /// The weighted residuals, in the order of `sigma`.
    pub normalized: [f64; 4],
}

#[derive(Debug, Clone)]
pub struct Fit {
    pub parameters: Vec<Fitted>,
    /// Correlation matrix, row-major, in `parameters`' order.
    pub correlation: Vec<f64>,
    pub chi2: f64,
    pub dof: usize,
    /// What (JᵀJ)⁻¹ was multiplied by.
    pub covariance_scale: f64,
    pub weights: Weights,
    pub condition_number: f64,
    pub iterations: usize,
    pub rows: Vec<FitRow>,
    /// The study's random factors not fitted, held at their nominal values.
    pub held: Vec<(&'static str, f64, &'static str)>,
    /// The fitted unit.
    pub gyro: Gyro,
    /// What to read with care: a χ²/ν the weights cannot explain.
    pub warnings: Vec<String>,
}

impl Fit {
    pub fn chi2_per_dof(&self) -> f64 {
        self.chi2 / self.dof as f64
    }
}

/// The model the fit adjusts: the study with `parameters` set to θ.
struct Model<'a> {
    study: &'a Study,
    parameters: &'a [FitParameter],
    rows: &'a [RecordRow],
    sigma: Vec<RowSigma>,
}

impl Model<'_> {
    /// The gyro and installation at θ; None outside the study's ranges.
    fn at(&self, theta: &[f64]) -> Option<(Gyro, Factors)> {
        let mut gyro = self.study.gyro.clone();
        for (p, &v) in self.parameters.iter().zip(theta) {
            if let Factor::Lot(l) = p.0 {
                if !l.validity().contains(v) {
                    return None;
                }
                l.apply(&mut gyro, v);
            }
        }
        let nutation_hz = gyro.nutation_rate() / std::f64::consts::TAU;
        if !validity::NUTATION_FREQUENCY.contains(nutation_hz) {
            return None;
        }
        let mut factors = self.study.defects.nominal(&gyro);
        for (p, &v) in self.parameters.iter().zip(theta) {
            if !matches!(p.0, Factor::Lot(_)) {
                if !p.0.validity().contains(v) {
                    return None;
                }
                p.0.apply(&mut factors, v, &gyro);
            }
        }
        Some((gyro, factors))
    }

    /// ŷ and x̂ of the model at each row's frequency.
    fn outputs(&self, gyro: &Gyro, factors: &Factors) -> Vec<(C64, C64)> {
        let bench = &self.study.bench;
        self.rows
            .iter()
            .map(|r| {
                let cl = ClosedLoop::at(gyro, r.freq_hz);
                let y = cl.dynamic_error() + estimate_error(bench, factors, &cl, r.freq_hz).total;
                let x = x_output(bench, factors, &cl, r.freq_hz).0;
                (y, x)
            })
            .collect()
    }

    fn residuals(&self, theta: &[f64]) -> Option<Vec<f64>> {
        let (gyro, factors) = self.at(theta)?;
        let out = self.outputs(&gyro, &factors);
        let mut r = Vec::with_capacity(4 * self.rows.len());
        for ((row, (y, x)), s) in self.rows.iter().zip(out).zip(&self.sigma) {
            let [a, b] = along_and_across(row.y_ratio(), y);
            let [c, d] = along_and_across(row.x_ratio(), x);
            r.extend([a / s[0], b / s[1], c / s[2], d / s[3]]);
        }
        r.iter().all(|v| v.is_finite()).then_some(r)
    }
}

/// (ẑ − z)·e^{−j arg ẑ}: the misfit along and across the measured ratio.
fn along_and_across(measured: C64, model: C64) -> [f64; 2] {
    let d = measured - model;
    let n = measured.norm();
    if n == 0.0 {
        return [d.re, d.im];
    }
    let u = measured.conj() / n;
    let r = d * u;
    [r.re, r.im]
}

/// The smallest stated u read, relative to what it is of (an amplitude, or
/// a turn for a phase).
pub const MIN_RELATIVE_U: f64 = 1e-12;

/// What a stated u of `k` (y amplitude, y phase, x amplitude, x phase) is
/// relative to.
fn scale(r: &RecordRow, k: usize) -> f64 {
    match k {
        0 => r.y_amplitude_deg_s,
        2 => r.x_amplitude_deg_s,
        _ => 360.0,
    }
}

/// The record's weights, or the study's noise's, or none (`Weights`).
fn weights(record: &BenchRecord, study: &Study, file: &str) -> Result<(Vec<RowSigma>, Weights)> {
    let stated = |r: &RecordRow| {
        [
            r.u_y_amplitude_deg_s,
            r.u_y_phase_deg,
            r.u_x_amplitude_deg_s,
            r.u_x_phase_deg,
        ]
    };
    let any = record
        .rows
        .iter()
        .any(|r| stated(r).iter().any(Option::is_some));
    if any {
        let names = [
            "u_y_amplitude_deg_s",
            "u_y_phase_deg",
            "u_x_amplitude_deg_s",
            "u_x_phase_deg",
        ];
        for (k, name) in names.iter().enumerate() {
            if record.rows.iter().all(|r| stated(r)[k].is_none()) {
                return Err(Error::invalid(
                    file,
                    *name,
                    "(missing)",
                    "the record states the other uncertainties but not this one: a fit \
                     weights both outputs' amplitude and phase by them, so give all four \
                     columns or none",
                ));
            }
        }
        let mut out = Vec::with_capacity(record.rows.len());
        for r in &record.rows {
            let u = stated(r);
            for (k, v) in u.iter().enumerate() {
                let at = format!("{} at {} Hz", names[k], crate::units::plain(r.freq_hz));
                match v {
                    None => {
                        return Err(Error::invalid(
                            file,
                            at,
                            "(empty)",
                            "the record states uncertainties on other rows: a fit weights \
                             every row by them, so give every row's or none",
                        ))
                    }
                    Some(v) if *v <= 0.0 => {
                        return Err(Error::invalid(
                            file,
                            at,
                            crate::units::plain(*v),
                            "is zero: a fit weights each row by 1/u², so a stated \
                             uncertainty must be positive",
                        ))
                    }
                    // f64 holds a residual to 1e-16 of its value: a u far below
                    // that is no measurement's and overflows the weights.
                    Some(v) if *v < MIN_RELATIVE_U * scale(r, k) => {
                        return Err(Error::invalid(
                            file,
                            at,
                            crate::units::plain(*v),
                            format!(
                                "is below {MIN_RELATIVE_U:e} of the {} it is the \
                                 uncertainty of: no bench measures to that, and 1/u² \
                                 overflows the fit's weights",
                                if k % 2 == 0 {
                                    "amplitude"
                                } else {
                                    "turn (360°)"
                                }
                            ),
                        ))
                    }
                    _ => {}
                }
            }
            let u = u.map(|v| v.expect("checked above"));
            let (y, x) = (r.y_ratio().norm(), r.x_ratio().norm());
            let across = |ratio: f64, along: f64, phase_deg: f64| {
                if ratio > 0.0 {
                    ratio * phase_deg.to_radians()
                } else {
                    along
                }
            };
            let ya = u[0] / r.ref_amplitude_deg_s;
            let xa = u[2] / r.ref_amplitude_deg_s;
            out.push([ya, across(y, ya, u[1]), xa, across(x, xa, u[3])]);
        }
        return Ok((out, Weights::Record));
    }
    let m = &study.measurement;
    if m.is_noisy() {
        let calibration = study.reduction.calibration();
        let mut out = Vec::with_capacity(record.rows.len());
        for r in &record.rows {
            let f = r.freq_hz;
            let dwell = r.dwell_s.unwrap_or_else(|| {
                if calibration.contains(&f) && !study.grid.contains(&f) {
                    m.calibration_dwell_at(f)
                } else {
                    m.dwell_at(f)
                }
            });
            let a = study.bench.amplitude;
            let sy = m.sigma(f, dwell, a, r.y_ratio().norm());
            let sx = m.sigma(f, dwell, a, r.x_ratio().norm());
            if !(sy > 0.0 && sx > 0.0) {
                return Err(Error::invalid(
                    file,
                    format!("dwell at {} Hz", crate::units::plain(f)),
                    crate::units::plain(dwell),
                    "gives no noise to weight the row by: state the dwell ([bench] dwell, or \
                     the record's dwell_s) or the record's uncertainties",
                ));
            }
            out.push([sy, sy, sx, sx]);
        }
        return Ok((out, Weights::StudyNoise));
    }
    Ok((vec![[1.0; 4]; record.rows.len()], Weights::Unit))
}

/// Each parameter's typical size, for the steps: its value, or where that
/// is zero its study spread, or a size natural to its kind.
fn scale_of(p: FitParameter, start: f64, study: &Study) -> f64 {
    if start != 0.0 {
        return start.abs();
    }
    let spread = study
        .defects
        .list
        .iter()
        .find(|d| d.factor == p.0)
        .map(|d| d.distribution.variance().sqrt())
        .filter(|s| *s > 0.0 && s.is_finite());
    spread.unwrap_or_else(|| {
        // A thousandth of the largest value the study accepts.
        let v = p.0.validity();
        1e-3 * v.hi.abs().max(v.lo.abs()) * v.scale
    })
}

/// Fit the requested keys of `study`'s unit to `record` (named `file` in messages).
pub fn fit(record: &BenchRecord, study: &Study, file: &str, request: &FitRequest) -> Result<Fit> {
    let (parameters, max_iterations) = (&request.parameters[..], request.max_iterations);
    crate::analysis::reduce::check_against(record, study, file)?;
    if study.kind == crate::study::StudyKind::Sweep {
        return Err(Error::invalid(
            &study.source,
            "study.kind",
            "sweep",
            "a sweep varies its factors one at a time and states no unit to fit: fit with \
             the study the test was planned with (point, monte_carlo, allocate, \
             uncertainty or dwell)",
        ));
    }
    let names = || {
        parameters
            .iter()
            .map(|p| p.key())
            .collect::<Vec<_>>()
            .join(",")
    };
    let n = 4 * record.rows.len();
    let p = parameters.len();
    if n <= p {
        return Err(Error::invalid(
            file,
            "freq_hz",
            crate::units::count(record.rows.len(), "frequency", "frequencies"),
            format!(
                "give {p} parameters fewer than the record's {n} residuals (four per frequency)"
            ),
        ));
    }
    let (sigma, weights) = weights(record, study, file)?;
    let model = Model {
        study,
        parameters,
        rows: &record.rows,
        sigma,
    };
    let start: Vec<f64> = parameters.iter().map(|q| q.start(study)).collect();
    let scale: Vec<f64> = parameters
        .iter()
        .zip(&start)
        .map(|(&q, &s)| scale_of(q, s, study))
        .collect();
    let f = |theta: &[f64]| model.residuals(theta);
    let refuse = |reason: String| Error::invalid(file, "fit", names(), reason);
    // Identified at the start, before the search can wander.
    let r0 = f(&start)
        .ok_or_else(|| refuse("the study's nominal unit is outside the model's ranges".into()))?;
    let j0 = lm::jacobian(&f, &start, &scale, &r0)
        .ok_or_else(|| refuse("the model has no neighbourhood about the study's unit".into()))?;
    identify::condition(&j0, parameters, &start)
        .map_err(|why| Error::invalid("command line", parameters::FLAG, names(), why))?;
    let solution = lm::minimize(&f, &start, &scale, max_iterations).map_err(|e| match e {
        lm::Failure::Start => {
            refuse("the study's nominal unit is outside the model's ranges".into())
        }
        lm::Failure::NotConverged {
            iterations,
            chi2,
            gradient,
        } => refuse(format!(
            "did not converge in {} (χ² = {chi2:.6e}, gradient cosine {gradient:.1e}): the \
             record may not be of this study's gyro, or allow more with --max-iterations",
            crate::units::count(iterations, "iteration", "iterations")
        )),
        lm::Failure::Stuck {
            iterations,
            chi2,
            gradient,
        } => refuse(format!(
            "stopped after {}: no step lowers χ² = {chi2:.6e}, though its gradient is not \
             zero (cosine {gradient:.1e}): some parameter moves the outputs by no more than \
             the arithmetic's rounding here, or the record is not of this study's gyro; fit \
             fewer parameters",
            crate::units::count(iterations, "iteration", "iterations")
        )),
    })?;
    let j = &solution.jacobian;
    let condition = identify::condition(j, parameters, &solution.x)
        .map_err(|why| refuse(format!("at the optimum, {why}")))?;
    let dof = n - p;
    let reduced = solution.chi2 / dof as f64;
    let covariance_scale = match weights {
        Weights::Unit => reduced,
        _ => reduced.max(1.0),
    };
    // (JᵀJ)⁻¹ in scaled variables, where it is well conditioned.
    let s = nalgebra::DVector::from_column_slice(&scale);
    let jz = j * nalgebra::DMatrix::from_diagonal(&s);
    let inverse = (jz.transpose() * &jz)
        .try_inverse()
        .ok_or_else(|| refuse("JᵀJ is singular at the optimum".into()))?;
    let cov = |a: usize, b: usize| inverse[(a, b)] * scale[a] * scale[b] * covariance_scale;
    let u: Vec<f64> = (0..p).map(|k| cov(k, k).sqrt()).collect();
    if let Some(k) = (0..p).find(|&k| !(u[k].is_finite() && u[k] > 0.0)) {
        return Err(refuse(format!(
            "the uncertainty of {} is {}: the record's values or uncertainties are beyond \
             what the model can weigh (an output or a u far off its scale)",
            parameters[k].key(),
            u[k]
        )));
    }
    let mut correlation = vec![0.0; p * p];
    for a in 0..p {
        for b in 0..p {
            correlation[a * p + b] = if a == b {
                1.0
            } else {
                cov(a, b) / (u[a] * u[b])
            };
        }
    }
    let (gyro, factors) = model
        .at(&solution.x)
        .expect("the optimum is a point the residuals were evaluated at");
    let outputs = model.outputs(&gyro, &factors);
    let rows = record
        .rows
        .iter()
        .zip(&outputs)
        .zip(&model.sigma)
        .enumerate()
        .map(|(i, ((r, &(y_fit, x_fit)), s))| FitRow {
            freq_hz: r.freq_hz,
            y: r.y_ratio(),
            x: r.x_ratio(),
            y_fit,
            x_fit,
            sigma: *s,
            normalized: std::array::from_fn(|k| solution.residuals[4 * i + k]),
        })
        .collect();
    let held = study
        .defects
        .random()
        .iter()
        .filter(|d| !parameters.iter().any(|q| q.0 == d.factor))
        .map(|d| {
            (
                d.factor.key(),
                d.distribution.center(),
                d.factor.kind().si_unit(),
            )
        })
        .collect();
    let mut warnings = Vec::new();
    // χ²/ν of ν degrees of freedom has σ = √(2/ν): five of them above 1 is a
    // misfit that the stated uncertainties do not explain.
    let limit = 1.0 + 5.0 * (2.0 / dof as f64).sqrt();
    if weights != Weights::Unit && reduced > limit {
        warnings.push(format!(
            "χ²/ν = {} is more than five standard deviations above 1 (above {}): the \
             model does not explain the record within its uncertainties (another gyro or \
             bench, or a factor held that should be fitted); the uncertainties are scaled \
             by √(χ²/ν) = {}",
            crate::units::sig(reduced, 4),
            crate::units::sig(limit, 3),
            crate::units::sig(reduced.sqrt(), 3)
        ));
    }
    Ok(Fit {
        warnings,
        parameters: parameters
            .iter()
            .enumerate()
            .map(|(k, &q)| Fitted {
                parameter: q,
                value: solution.x[k],
                u: u[k],
                start: start[k],
            })
            .collect(),
        correlation,
        chi2: solution.chi2,
        dof,
        covariance_scale,
        weights,
        condition_number: condition,
        iterations: solution.iterations,
        rows,
        held,
        gyro,
    })
}

/// The study a fit assumes without one: the MG-4 on the bench the record's
/// header states (its axis, amplitude and latitude), at the record's
/// frequencies, the installation nominal (a point study: fitted.toml makes
/// it an uncertainty study of the fitted unit).
pub fn study_of_header(record: &BenchRecord, file: &str) -> Result<Study> {
    let header = |key: &str| record.header.get(key).map(|v| v.trim().to_string());
    let Some(amplitude) = header("amplitude") else {
        return Err(Error::invalid(
            file,
            "header.amplitude",
            "(not stated)",
            "without --study the fit takes the bench from the record's header, and this \
             one states no amplitude: give --study, or the header's amplitude",
        ));
    };
    let quote = |v: &str| toml::Value::String(v.into()).to_string();
    let mut text = format!(
        "[study]\nname = {}\nkind = \"point\"\n\n[gyro]\npreset = \"MG-4\"\n\n\
         [bench]\naxis = {}\namplitude = {}\n",
        quote(&format!("MG-4 on the bench of {file}")),
        quote(
            &header("axis")
                .unwrap_or_else(|| "vertical".into())
                .to_ascii_lowercase()
        ),
        quote(&amplitude),
    );
    if let Some(l) = header("latitude") {
        text += &format!("latitude = {}\n", quote(&l));
    }
    let freqs: Vec<String> = record
        .frequencies()
        .iter()
        .map(|f| format!("{f:?}"))
        .collect();
    text += &format!("\n[grid]\nhz = [{}]\n", freqs.join(", "));
    let stem = std::path::Path::new(file)
        .file_stem()
        .map_or_else(|| "record".into(), |s| s.to_string_lossy().into_owned());
    Study::parse(&text, &format!("{file} (its header)"), &stem).map_err(|e| {
        Error::invalid(
            file,
            "header",
            "…",
            format!(
                "without --study the fit takes the MG-4 on the bench its header states, and \
                 that is not a study ({e}): give --study"
            ),
        )
    })
}
