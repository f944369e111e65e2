//! What a study will compute, for people (`gyrotol check`).

use crate::model::loops::Loop;
use crate::model::stability::format_pole_hz;
use crate::study::{Samples, Study, StudyKind};
use std::fmt::Write;

fn describe_loop(l: &Loop) -> String {
    format!(
        "K = {} 1/s, w(s) numerator [{}], denominator [{}] (ascending powers of s)",
        crate::units::sig(l.gain, 6),
        list(l.numerator.coefficients()),
        list(l.denominator.coefficients())
    )
}

/// Coefficients as a person reads them: six significant figures.
fn list(c: &[f64]) -> String {
    c.iter()
        .map(|&x| crate::units::sig(x, 6))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What `gyrotol check` prints.
pub fn describe(study: &Study) -> String {
    let mut s = String::new();
    let g = &study.gyro;
    let _ = writeln!(
        s,
        "study      {} ({}), from {}",
        study.name,
        study.kind.name(),
        study.source
    );
    let _ = writeln!(
        s,
        "gyro       H = {} N*m*s, A = {} kg*m^2, m = {} kg, nutation {:.2} Hz",
        crate::units::sig(g.angular_momentum, 5),
        crate::units::sig(g.inertia, 5),
        crate::units::sig(g.rotor_mass, 5),
        g.nutation_rate() / std::f64::consts::TAU
    );
    if g.loop_x == g.loop_y {
        let _ = writeln!(s, "loop       {}", describe_loop(&g.loop_x));
    } else {
        let _ = writeln!(s, "loop x     {}", describe_loop(&g.loop_x));
        let _ = writeln!(s, "loop y     {}", describe_loop(&g.loop_y));
    }
    let poles = &study.poles;
    let listed: Vec<String> = poles
        .roots
        .iter()
        .filter(|r| r.im >= 0.0)
        .map(|r| format_pole_hz(*r))
        .collect();
    let _ = writeln!(
        s,
        "stability  stable: slowest decay {:.1} 1/s, least damping ratio {:.3}; poles {}",
        poles.slowest_decay(),
        poles.least_damping(),
        listed.join(", ")
    );
    let b = &study.bench;
    let _ = writeln!(
        s,
        "bench      {:?} axis, amplitude {:.2} deg/s{}{}",
        b.axis,
        b.amplitude.to_degrees(),
        if b.cross_axis.is_none() {
            ""
        } else {
            ", cross-axis motion on"
        },
        if b.earth.is_some() {
            ", Earth rate on"
        } else {
            ""
        }
    );
    let grid = &study.grid;
    let _ = writeln!(
        s,
        "grid       {} frequencies, {} to {} Hz",
        grid.len(),
        grid[0],
        grid[grid.len() - 1]
    );
    if let crate::study::reduction::Reduction::AxisCorrected { calibration_hz } = &study.reduction {
        let at: Vec<String> = calibration_hz
            .iter()
            .map(|f| format!("{} Hz", crate::units::Compact(*f)))
            .collect();
        let _ = writeln!(
            s,
            "reduction  axis-corrected: φ̂ per sample from the outputs at {}",
            at.join(", ")
        );
    }
    if study.defects.list.iter().all(|d| d.factor.lot().is_some()) {
        let _ = writeln!(s, "defects    none (a perfect installation)");
    }
    let width = study
        .defects
        .list
        .iter()
        .map(|d| d.factor.key().len())
        .max()
        .unwrap_or(0)
        .max(10);
    for d in &study.defects.list {
        let random = if d.distribution.is_random() {
            "random  "
        } else {
            "constant"
        };
        let _ = writeln!(
            s,
            "{:<10} {:<width$} {random} {} [SI: {} {}]",
            if d.factor.lot().is_some() {
                "lot"
            } else {
                "defect"
            },
            d.factor.key(),
            d.written,
            d.distribution.describe(),
            d.factor.kind().si_unit()
        );
    }
    if study.defects.list.iter().any(|d| d.factor.lot().is_some()) {
        let _ = writeln!(
            s,
            "lot        each sample's gyro from these draws; its closed loop checked by Routh–Hurwitz \
             ({})",
            if study.kind.has_specs() {
                "unstable samples fail every spec"
            } else {
                "unstable samples are no measurement and are left out"
            }
        );
    }
    for &(a, b, rho) in &study.correlations.pairs {
        let _ = writeln!(
            s,
            "correlate  {}, {}: {} (their normal scores; a Gaussian copula)",
            a.key(),
            b.key(),
            crate::units::plain(rho)
        );
    }
    let m = &study.measurement;
    if let Some(dwell) = m.dwell {
        let calibration = study.reduction.calibration();
        let _ = writeln!(
            s,
            "dwell      {}{}; the test takes {} (dwell and {} s settling per frequency)",
            match dwell {
                crate::study::noise::Dwell::Seconds(t) => {
                    format!("{} s per frequency, whole periods", crate::units::plain(t))
                }
                crate::study::noise::Dwell::Cycles(n) => format!("{n} periods per frequency"),
            },
            match m.calibration_dwell {
                Some(t) => format!(", {} s at the calibration", crate::units::plain(t)),
                None => String::new(),
            },
            crate::units::duration(m.duration(&study.grid, calibration)),
            crate::units::plain(m.settle)
        );
    }
    if m.is_noisy() {
        let _ = writeln!(
            s,
            "noise      drawn per sample and frequency on each output (docs/model.md §14)"
        );
    }
    match study.kind {
        StudyKind::Point => {
            let _ = writeln!(
                s,
                "computes   the estimate error at every grid frequency for the nominal values"
            );
        }
        StudyKind::Sweep => {
            for c in &study.sweeps {
                let _ = writeln!(
                    s,
                    "sweep      {}: {} over {}",
                    c.name,
                    c.factor.key(),
                    crate::units::count(c.values.len(), "value", "values")
                );
            }
            let _ = writeln!(
                s,
                "writes     {}/sweep.parquet and {} plots",
                study.outputs.dir.display(),
                study.plots.len()
            );
        }
        StudyKind::Dwell => {
            let a = &study.allocation;
            let _ = writeln!(
                s,
                "plans      the shortest dwell per frequency meeting {} with probability {} \
                 jointly with {} random factors: {} samples per yield (seed {}, common \
                 random numbers), verified with {} new samples",
                crate::units::count(study.specs.len(), "spec", "specs"),
                study.probability(),
                study.defects.random().len(),
                a.samples,
                study.sampling.seed,
                a.verify_samples
            );
        }
        StudyKind::MonteCarlo | StudyKind::Allocate => {
            let samples = match study.sampling.samples {
                Samples::Fixed(n) => format!("{n} samples"),
                Samples::Auto { half_width, max } => {
                    format!("auto (until the yield's half-width ≤ {half_width}, at most {max})")
                }
            };
            let _ = writeln!(
                s,
                "sampling   {samples}, design {:?}, seed {}, {} random factors",
                study.sampling.design,
                study.sampling.seed,
                study.defects.random().len()
            );
            for spec in &study.specs {
                let _ = writeln!(
                    s,
                    "spec       {}: {} ≤ {} over {}–{} Hz",
                    spec.name,
                    spec.metric.name(),
                    super::limit_text(
                        spec.max_error,
                        spec.metric.unit(),
                        spec.max_rate(study.bench.amplitude).map(f64::to_degrees),
                    ),
                    crate::units::Compact(spec.band_hz.0),
                    crate::units::Compact(spec.band_hz.1),
                );
            }
            let _ = writeln!(
                s,
                "           {} with probability {}",
                if study.specs.len() == 1 {
                    "met"
                } else {
                    "all met at once"
                },
                study.probability()
            );
            if let Samples::Fixed(n) = study.sampling.samples {
                let _ = writeln!(
                    s,
                    "evaluates  {:.3e} (sample, frequency) pairs{}",
                    n as f64 * grid.len() as f64,
                    if study.kind == StudyKind::Allocate {
                        // The searches' count depends on how far each bisection goes.
                        " at the study's tolerances, then the searches' (below)"
                    } else {
                        ""
                    }
                );
            }
            if study.kind == StudyKind::Allocate {
                let a = &study.allocation;
                let _ = writeln!(
                    s,
                    "allocates  {} by bisection to {} relative, {} samples per yield (common random numbers), verified with {} new samples",
                    match &a.factors {
                        Some(list) => list.iter().map(|f| f.key()).collect::<Vec<_>>().join(", "),
                        None => "every random factor".into(),
                    },
                    a.rel_tol,
                    a.samples,
                    a.verify_samples
                );
                let _ = writeln!(
                    s,
                    "indices    Sobol' S1 and ST from {} base samples ({} evaluations per frequency), {} bootstrap resamples",
                    study.sensitivity.samples,
                    study.sensitivity.samples * (study.defects.random().len() as u64 + 2),
                    study.sensitivity.bootstrap
                );
            }
            let _ = writeln!(s, "writes     into {}", study.outputs.dir.display());
        }
        StudyKind::Uncertainty => {
            let u = &study.uncertainty;
            let samples = match study.sampling.samples {
                Samples::Fixed(n) => format!("{n} samples"),
                Samples::Auto { max, .. } => format!(
                    "auto (JCGM 101 §7.9: batches of {} until every result is stable to \
                     {} significant digits, at most {max})",
                    crate::analysis::uncertainty::adaptive_batch(u.probability),
                    u.digits
                ),
            };
            let _ = writeln!(
                s,
                "sampling   {samples}, design {}, seed {}, {} random factors",
                format!("{:?}", study.sampling.design).to_lowercase(),
                study.sampling.seed,
                study.defects.random().len()
            );
            let _ = writeln!(
                s,
                "states     the uncertainty of the measured dynamic error per frequency: bias, \
                 covariance, magnitude and phase intervals and the complex region at coverage \
                 probability {}, the GUM's budget beside the Monte Carlo method, validated \
                 to {} significant {} (JCGM 101 §8)",
                u.probability,
                u.digits,
                if u.digits == 1 { "digit" } else { "digits" }
            );
            let _ = writeln!(s, "writes     into {}", study.outputs.dir.display());
        }
    }
    s
}
