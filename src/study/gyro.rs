//! `[gyro]`, `[gyro.loop]`, `[gyro.loop_x]`, `[gyro.loop_y]`.

use super::raw::{CoefficientOrder, RawCorner, RawGyro, RawLoop, RawQuantity};
use super::source::Source;
use crate::error::{Error, Result};
use crate::model::gyro::Gyro;
use crate::model::loops::{Corner, Loop};
use crate::model::polynomial::Polynomial;
use crate::model::stability::{describe, ClosedLoopPoles};
use crate::model::validity::{self, Validity};
use crate::units::Kind;

/// The gyro with its closed-loop poles, solved once here for every later use.
pub fn gyro(raw: Option<&RawGyro>, source: &Source) -> Result<(Gyro, ClosedLoopPoles)> {
    // The only preset so far; `preset` may be left out.
    let mut gyro = Gyro::mg4();
    let Some(raw) = raw else {
        let poles = check_stability(&gyro, source)?;
        return Ok((gyro, poles));
    };
    let within = |key: &str, q: &super::raw::Q, kind: Kind, range: &Validity| {
        source.si_within(key, q, kind, range)
    };
    if let Some(q) = &raw.angular_momentum {
        gyro.angular_momentum = within(
            "gyro.angular_momentum",
            q,
            Kind::AngularMomentum,
            &validity::ANGULAR_MOMENTUM,
        )?;
    }
    if let Some(q) = &raw.inertia {
        gyro.inertia = within("gyro.inertia", q, Kind::MomentOfInertia, &validity::INERTIA)?;
    }
    if let Some(q) = &raw.rotor_mass {
        gyro.rotor_mass = within("gyro.rotor_mass", q, Kind::Mass, &validity::ROTOR_MASS)?;
    }
    if let Some(q) = &raw.range {
        gyro.range = within("gyro.range", q, Kind::AngularRate, &validity::RATE_RANGE)?;
    }
    let nutation_hz = gyro.nutation_rate() / std::f64::consts::TAU;
    if !validity::NUTATION_FREQUENCY.contains(nutation_hz) {
        let span = raw.inertia.as_ref().or(raw.angular_momentum.as_ref());
        return Err(source.invalid(
            span.map(|q| q.span()),
            "gyro.angular_momentum / gyro.inertia",
            format!("H/(2πA) = {nutation_hz:.4e} Hz"),
            validity::NUTATION_FREQUENCY.refusal(),
        ));
    }
    let base = match &raw.loop_both {
        Some(l) => loop_from(l, &gyro.loop_x, "gyro.loop", source)?,
        None => gyro.loop_x.clone(),
    };
    gyro.loop_x = match &raw.loop_x {
        Some(l) => loop_from(l, &base, "gyro.loop_x", source)?,
        None => base.clone(),
    };
    gyro.loop_y = match &raw.loop_y {
        Some(l) => loop_from(l, &base, "gyro.loop_y", source)?,
        None => base,
    };
    let poles = check_stability(&gyro, source)?;
    Ok((gyro, poles))
}

/// Refuse a loop whose closed-loop poles are not all in the left half-plane, or
/// cannot be computed.
pub fn check_stability(gyro: &Gyro, source: &Source) -> Result<ClosedLoopPoles> {
    let poles = ClosedLoopPoles::of(gyro).map_err(|e| {
        Error::invalid(
            source.name(),
            "gyro.loop",
            "(the loops as given)",
            format!(
                "the closed-loop poles could not be computed ({e}); \
                 the loop's corners and gain are too far apart to be solved reliably"
            ),
        )
    })?;
    let unstable = poles.unstable();
    if unstable.is_empty() {
        return Ok(poles);
    }
    let channel = if gyro.loop_x == gyro.loop_y {
        "x and y (equal loops)"
    } else {
        "x/y"
    };
    Err(Error::UnstableLoop {
        location: source.name().to_string(),
        channel: channel.to_string(),
        roots: describe(&unstable),
        keys: loop_keys(gyro),
    })
}

/// The keys that set the closed loop, with their SI values; those outside where
/// real DTGs lie are said to be, with the likely unit slip for H.
fn loop_keys(gyro: &Gyro) -> String {
    let nutation_hz = gyro.nutation_rate() / std::f64::consts::TAU;
    let mut keys = vec![
        format!("gyro.angular_momentum = {:e} N*m*s", gyro.angular_momentum),
        format!(
            "gyro.inertia = {:e} kg*m^2 (nutation H/(2πA) = {nutation_hz:.4} Hz)",
            gyro.inertia
        ),
    ];
    let loops: Vec<(&str, &Loop)> = if gyro.loop_x == gyro.loop_y {
        vec![("gyro.loop", &gyro.loop_x)]
    } else {
        vec![("gyro.loop_x", &gyro.loop_x), ("gyro.loop_y", &gyro.loop_y)]
    };
    for (section, l) in &loops {
        keys.push(format!("{section}.gain = {} 1/s", l.gain));
        keys.push(format!(
            "{section} w(s) poles at {}",
            corners_hz(&l.denominator)
        ));
        if l.numerator.degree() > 0 {
            keys.push(format!(
                "{section} w(s) zeros at {}",
                corners_hz(&l.numerator)
            ));
        }
    }
    let mut far = Vec::new();
    let mut suspect = |key: &str, v: f64, typical: &Validity, hint: &str| {
        if !typical.contains(v) {
            far.push(format!(
                "{key} = {v:.4e} {} is far from any DTG's (typically {} to {} {}: {}){hint}",
                typical.unit, typical.lo, typical.hi, typical.unit, typical.why
            ));
        }
    };
    suspect(
        "gyro.angular_momentum",
        gyro.angular_momentum,
        &validity::TYPICAL_ANGULAR_MOMENTUM,
        "; a unit slip such as \"g*cm^2/s\" for \"cN*cm*s\" makes H 1000 times too small",
    );
    suspect("gyro.inertia", gyro.inertia, &validity::TYPICAL_INERTIA, "");
    suspect(
        "H/(2πA)",
        nutation_hz,
        &validity::TYPICAL_NUTATION_FREQUENCY,
        "",
    );
    for (section, l) in &loops {
        suspect(
            &format!("{section}.gain"),
            l.gain,
            &validity::TYPICAL_LOOP_GAIN,
            "",
        );
    }
    let mut text = keys.join(", ");
    if !far.is_empty() {
        text.push_str("; ");
        text.push_str(&far.join("; "));
    }
    text
}

/// The roots of a w(s) polynomial as |s|/2π in Hz (with ζ for a complex pair).
fn corners_hz(p: &Polynomial) -> String {
    if p.degree() == 0 {
        return "(none)".into();
    }
    match p.roots() {
        Ok(roots) => {
            let mut out = Vec::new();
            for r in roots.iter().filter(|r| r.im >= 0.0) {
                let hz = r.norm() / std::f64::consts::TAU;
                if r.im.abs() > 1e-9 * r.norm() {
                    out.push(format!("{hz:.4} Hz (ζ = {:.3})", -r.re / r.norm()));
                } else {
                    out.push(format!("{hz:.4} Hz"));
                }
            }
            out.join(" and ")
        }
        Err(_) => "(not computed)".into(),
    }
}

/// A closed-loop pole with damping below this rings: the study is warned.
pub const LIGHT_DAMPING: f64 = 0.05;

/// How much of a resonance peak a grid may miss: 5 % of its height.
pub const PEAK_LOSS: f64 = 0.05;

/// Warnings about the closed loop's resonances: a lightly damped pole, and a
/// grid too coarse to resolve a peak inside it.
///
/// Near a pole at f_p with damping ζ ≪ 1 the response is
/// |H(f)| / |H(f_p)| ≈ 1 / sqrt(1 + (δ/ζ)²) with δ = (f − f_p)/f_p, so its −3 dB
/// width is 2ζ f_p. A grid of spacing S puts a point within S/2 of the peak,
/// δ ≤ S/(2 f_p); losing at most a fraction ε of the peak needs
/// (δ/ζ)² ≤ 1/(1 − ε)² − 1, that is S ≤ S' = 2 ζ f_p sqrt(1/(1 − ε)² − 1),
/// 0.66 ζ f_p for ε = 5 %. Poles with ζ ≥ 0.3 have peaks too broad to miss
/// on any grid that samples their neighbourhood, and are left alone.
pub fn resonance_warnings(
    poles: &ClosedLoopPoles,
    grid: &[f64],
    location: &str,
    warnings: &mut Vec<String>,
) {
    let mut seen: Vec<(f64, f64)> = Vec::new();
    for r in poles.roots.iter().filter(|r| r.im > 1e-9 * r.norm()) {
        let f_p = r.norm() / std::f64::consts::TAU;
        let zeta = -r.re / r.norm();
        if seen
            .iter()
            .any(|&(f, z)| (f - f_p).abs() <= 1e-6 * f_p && (z - zeta).abs() <= 1e-6)
        {
            continue;
        }
        seen.push((f_p, zeta));
        if zeta < LIGHT_DAMPING {
            warnings.push(format!(
                "{}: the closed loop has a lightly damped pole at {f_p:.2} Hz with damping \
                 ζ = {zeta:.4} (below {LIGHT_DAMPING}): the bench excites a sharp resonance there",
                location
            ));
        }
        if zeta >= 0.3 || grid.len() < 2 || f_p < grid[0] || f_p > grid[grid.len() - 1] {
            continue;
        }
        let i = grid.partition_point(|&f| f <= f_p).clamp(1, grid.len() - 1);
        let spacing = grid[i] - grid[i - 1];
        let needed = 2.0 * zeta * f_p * (1.0 / (1.0 - PEAK_LOSS).powi(2) - 1.0).sqrt();
        if spacing > needed {
            warnings.push(format!(
                "{}: grid spacing near {f_p:.2} Hz is {spacing:.4} Hz; resolving the peak \
                 needs ≤ {needed:.4} Hz (a closed-loop pole with ζ = {zeta:.4}: a coarser \
                 grid can miss more than {} % of the peak)",
                location,
                PEAK_LOSS * 100.0
            ));
        }
    }
}

/// A loop section on top of `base`: `gain` alone changes the gain; the lag/filter
/// keys edit the MG-4 form; `numerator`/`denominator` or `zeros`/`poles` replace w(s).
fn loop_from(raw: &RawLoop, base: &Loop, section: &str, source: &Source) -> Result<Loop> {
    let key = |k: &str| format!("{section}.{k}");
    let gain = match &raw.gain {
        Some(q) => source.si_within(&key("gain"), q, Kind::LoopGain, &validity::LOOP_GAIN)?,
        None => base.gain,
    };
    let rational = raw.numerator.is_some() || raw.denominator.is_some();
    let corners = raw.zeros.is_some() || raw.poles.is_some();
    let lag_filter = raw.lag.is_some() || raw.filter.is_some() || raw.filter_damping.is_some();
    if [rational, corners, lag_filter]
        .iter()
        .filter(|&&b| b)
        .count()
        > 1
    {
        return Err(Error::invalid(
            source.name(),
            section,
            "(several forms)",
            "give w(s) one way: lag/filter/filter_damping, numerator/denominator, or zeros/poles",
        ));
    }
    if rational {
        return rational_loop(raw, gain, section, source);
    }
    if let Some(order) = raw.coefficients {
        return Err(Error::invalid(
            source.at(source.header(section)),
            key("coefficients"),
            format!("{order:?}").to_lowercase(),
            "applies to numerator/denominator only, and this loop has neither",
        ));
    }
    if corners {
        let parse =
            |list: &Option<toml::Spanned<Vec<RawCorner>>>, name: &str| -> Result<Vec<Corner>> {
                list.as_ref()
                    .map(|l| {
                        l.get_ref()
                            .iter()
                            .map(|c| corner(c, &key(name), l.span(), source))
                            .collect()
                    })
                    .unwrap_or_else(|| Ok(Vec::new()))
            };
        let zeros = parse(&raw.zeros, "zeros")?;
        let poles = parse(&raw.poles, "poles")?;
        for (name, list, corners) in [("zeros", &raw.zeros, &zeros), ("poles", &raw.poles, &poles)]
        {
            let degree: usize = corners
                .iter()
                .map(|c| match c {
                    Corner::Real { .. } => 1,
                    Corner::Pair { .. } => 2,
                })
                .sum();
            check_degree(degree, list.as_ref().map(|l| l.span()), &key(name), source)?;
        }
        return Ok(Loop::from_corners(gain, &zeros, &poles));
    }
    if lag_filter {
        // Start from the MG-4 corners; each key edits one of them.
        let mut lag = 56.0;
        let mut filter = 190.0;
        let mut damping = 0.47;
        if let Some(q) = &raw.lag {
            lag = corner_hz(q, &key("lag"), source)?;
        }
        if let Some(q) = &raw.filter {
            filter = corner_hz(q, &key("filter"), source)?;
        }
        if let Some(d) = &raw.filter_damping {
            damping = source.within(
                Some(d.span()),
                &key("filter_damping"),
                d.get_ref(),
                *d.get_ref(),
                &validity::LOOP_DAMPING,
            )?;
        }
        return Ok(Loop::lag_filter(gain, lag, filter, damping));
    }
    Ok(Loop {
        gain,
        ..base.clone()
    })
}

fn rational_loop(raw: &RawLoop, gain: f64, section: &str, source: &Source) -> Result<Loop> {
    let (Some(num), Some(den)) = (&raw.numerator, &raw.denominator) else {
        return Err(Error::invalid(
            source.name(),
            section,
            "(incomplete)",
            "a rational w(s) needs both numerator and denominator",
        ));
    };
    let Some(order) = raw.coefficients else {
        return Err(source.invalid(
            Some(num.span()),
            &format!("{section}.coefficients"),
            "(missing)",
            "say whether the coefficients are in \"ascending\" or \"descending\" powers of s",
        ));
    };
    if raw.gain.is_none() {
        return Err(source.invalid(
            Some(num.span()),
            &format!("{section}.gain"),
            "(missing)",
            "a rational loop needs its gain K, for example gain = \"219 1/s\"",
        ));
    }
    let ascending = |v: &Vec<f64>| -> Vec<f64> {
        match order {
            CoefficientOrder::Ascending => v.clone(),
            CoefficientOrder::Descending => v.iter().rev().copied().collect(),
        }
    };
    for (name, list) in [("numerator", num), ("denominator", den)] {
        let v = list.get_ref();
        if v.is_empty() || v.iter().any(|c| !c.is_finite()) || v.iter().all(|&c| c == 0.0) {
            return Err(source.invalid(
                Some(list.span()),
                &format!("{section}.{name}"),
                format!("{v:?}"),
                "needs finite coefficients, not all zero",
            ));
        }
    }
    let numerator = Polynomial::new(ascending(num.get_ref()));
    let denominator = Polynomial::new(ascending(den.get_ref()));
    for (name, list, p) in [
        ("numerator", num, &numerator),
        ("denominator", den, &denominator),
    ] {
        let key = format!("{section}.{name}");
        check_degree(p.degree(), Some(list.span()), &key, source)?;
        check_roots(p, list, &key, source)?;
    }
    if denominator.coefficients()[0] == 0.0 || numerator.degree() > denominator.degree() {
        return Err(source.invalid(
            Some(den.span()),
            &format!("{section}.denominator"),
            format!("{:?}", den.get_ref()),
            "w(s) must be proper with a non-zero DC term in the denominator",
        ));
    }
    Ok(Loop {
        gain,
        numerator,
        denominator,
    })
}

/// A real loop has few poles; the cap keeps the closed-loop eigenvalue solve small.
fn check_degree(
    degree: usize,
    span: Option<std::ops::Range<usize>>,
    key: &str,
    source: &Source,
) -> Result<()> {
    if degree <= validity::MAX_LOOP_DEGREE {
        return Ok(());
    }
    Err(source.invalid(
        span,
        key,
        format!("(degree {degree})"),
        format!(
            "a loop's w(s) may have degree at most {} in s (a real rebalance loop has a few poles)",
            validity::MAX_LOOP_DEGREE
        ),
    ))
}

/// The zeros and poles of a rational w(s) are loop corners: their |s|/2π must lie
/// in the corner range (a zero at s = 0 is allowed).
fn check_roots(
    p: &Polynomial,
    list: &toml::Spanned<Vec<f64>>,
    key: &str,
    source: &Source,
) -> Result<()> {
    let written = format!("{:?}", list.get_ref());
    let roots = p.roots().map_err(|e| {
        source.invalid(
            Some(list.span()),
            key,
            &written,
            format!("its roots could not be computed: {e}"),
        )
    })?;
    for r in roots.iter().filter(|r| r.norm() != 0.0) {
        let hz = r.norm() / std::f64::consts::TAU;
        if !validity::LOOP_CORNER.contains(hz) {
            return Err(source.invalid(
                Some(list.span()),
                key,
                &written,
                format!(
                    "has a root at |s|/2π = {hz:.4e} Hz, which {}",
                    validity::LOOP_CORNER.refusal()
                ),
            ));
        }
    }
    Ok(())
}

/// A loop corner in Hz (a bare number is taken as Hz).
fn corner_hz(q: &super::raw::Q, key: &str, source: &Source) -> Result<f64> {
    let hz = match q.get_ref() {
        RawQuantity::Number(x) => *x,
        RawQuantity::Text(_) => source.si(key, q, Kind::Frequency)?,
    };
    source.within(Some(q.span()), key, q.get_ref(), hz, &validity::LOOP_CORNER)
}

fn corner(
    c: &RawCorner,
    key: &str,
    list: std::ops::Range<usize>,
    source: &Source,
) -> Result<Corner> {
    match c {
        RawCorner::Real(q) => {
            let hz = match q {
                RawQuantity::Text(t) => {
                    crate::units::parse(t, Kind::Frequency)
                        .map_err(|e| source.invalid(Some(list.clone()), key, q, e.to_string()))?
                        .si
                }
                RawQuantity::Number(x) => *x,
            };
            let hz = source.within(Some(list), key, q, hz, &validity::LOOP_CORNER)?;
            Ok(Corner::Real { hz })
        }
        RawCorner::Pair { freq, damping } => {
            let hz = corner_hz(freq, key, source)?;
            let d = source.within(
                Some(damping.span()),
                key,
                damping.get_ref(),
                *damping.get_ref(),
                &validity::LOOP_DAMPING,
            )?;
            Ok(Corner::Pair { hz, damping: d })
        }
    }
}
