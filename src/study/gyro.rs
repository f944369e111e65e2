//! `[gyro]`, `[gyro.loop]`, `[gyro.loop_x]`, `[gyro.loop_y]`.

use super::defects::Defect;
use super::lot::lot_value;
use super::raw::{CoefficientOrder, RawCorner, RawFactor, RawGyro, RawLoop, RawQuantity};
use super::source::Source;
use crate::error::{Error, Result};
use crate::model::gyro::Gyro;
use crate::model::loops::{Corner, Loop};
use crate::model::lot::{Channel, CornerPart, LotParameter};
use crate::model::polynomial::Polynomial;
use crate::model::stability::{describe, ClosedLoopPoles};
use crate::model::validity::{self, Validity};
use crate::units::Kind;

/// The gyro with its closed-loop poles, solved once here for every later use,
/// and the gyro parameters that vary across a lot (nominal values in the gyro).
pub fn gyro(
    raw: Option<&RawGyro>,
    source: &Source,
) -> Result<(Gyro, ClosedLoopPoles, Vec<Defect>)> {
    // The only preset so far; `preset` may be left out.
    let mut gyro = Gyro::mg4();
    let mut lot = Vec::new();
    let Some(raw) = raw else {
        let poles = check_stability(&gyro, source)?;
        return Ok((gyro, poles, lot));
    };
    let rotor = [
        (
            &raw.angular_momentum,
            LotParameter::AngularMomentum,
            Kind::AngularMomentum,
            &validity::ANGULAR_MOMENTUM,
        ),
        (
            &raw.inertia,
            LotParameter::Inertia,
            Kind::MomentOfInertia,
            &validity::INERTIA,
        ),
        (
            &raw.rotor_mass,
            LotParameter::RotorMass,
            Kind::Mass,
            &validity::ROTOR_MASS,
        ),
    ];
    for (written, parameter, kind, range) in rotor {
        let Some(w) = written else { continue };
        let key = parameter.study_key();
        let base = parameter
            .value(&gyro)
            .expect("H, A and m always have a value");
        let v = lot_value(
            w,
            parameter,
            &key,
            base,
            source,
            |q| source.si_within(&key, q, kind, range),
            &mut lot,
        )?;
        parameter.apply(&mut gyro, v);
    }
    if let Some(q) = &raw.range {
        gyro.range = source.si_within("gyro.range", q, Kind::AngularRate, &validity::RATE_RANGE)?;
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
        Some(l) => loop_from(l, &gyro.loop_x, Channel::Both, source, &mut lot)?,
        None => gyro.loop_x.clone(),
    };
    gyro.loop_x = match &raw.loop_x {
        Some(l) => loop_from(l, &base, Channel::X, source, &mut lot)?,
        None => base.clone(),
    };
    gyro.loop_y = match &raw.loop_y {
        Some(l) => loop_from(l, &base, Channel::Y, source, &mut lot)?,
        None => base,
    };
    check_lot_loops(&gyro, &lot, source)?;
    let poles = check_stability(&gyro, source)?;
    Ok((gyro, poles, lot))
}

/// A parameter spread in `[gyro.loop]` is one draw for both channels: both
/// loops must have it, with the same nominal value, and neither channel may
/// spread it again.
fn check_lot_loops(gyro: &Gyro, lot: &[Defect], source: &Source) -> Result<()> {
    for d in lot {
        let Some(p) = d.factor.lot() else { continue };
        let key = p.study_key();
        if p.value(gyro).is_none() {
            return Err(Error::invalid(
                source.name(),
                &key,
                &d.written,
                "is spread across the lot for both channels, but the x and y loops differ \
                 in it (one of [gyro.loop_x], [gyro.loop_y] sets it or replaces w(s)): \
                 spread it in [gyro.loop_x] and [gyro.loop_y] instead",
            ));
        }
        for other in lot {
            let Some(q) = other.factor.lot() else {
                continue;
            };
            if q != p && q.key().strip_suffix("_x").or(q.key().strip_suffix("_y")) == Some(p.key())
            {
                return Err(Error::invalid(
                    source.name(),
                    q.study_key(),
                    &other.written,
                    format!("is spread, and so is {key} for both channels: spread it in one place"),
                ));
            }
        }
    }
    Ok(())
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
/// Gain and corners given as distributions are added to `lot`.
fn loop_from(
    raw: &RawLoop,
    base: &Loop,
    channel: Channel,
    source: &Source,
    lot: &mut Vec<Defect>,
) -> Result<Loop> {
    let section = channel.section();
    let key = |k: &str| format!("{section}.{k}");
    let gain = match &raw.gain {
        Some(w) => lot_value(
            w,
            LotParameter::Gain(channel),
            &key("gain"),
            base.gain,
            source,
            |q| source.si_within(&key("gain"), q, Kind::LoopGain, &validity::LOOP_GAIN),
            lot,
        )?,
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
        let parse = |list: &Option<toml::Spanned<Vec<RawCorner>>>,
                     name: &str,
                     lot: &mut Vec<Defect>|
         -> Result<Vec<Corner>> {
            let Some(l) = list else {
                return Ok(Vec::new());
            };
            l.get_ref()
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let at = CornerAt {
                        key: format!("{}[{i}]", key(name)),
                        list: l.span(),
                        channel,
                        zero: name == "zeros",
                        index: i as u8 + 1,
                    };
                    corner(c, &at, source, lot)
                })
                .collect()
        };
        let zeros = parse(&raw.zeros, "zeros", lot)?;
        let poles = parse(&raw.poles, "poles", lot)?;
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
        // Start from the MG-4 corners, or the base loop's where it has that form;
        // each key edits one of them.
        let base_value = |p: LotParameter, mg4: f64| {
            let mut g = Gyro::mg4();
            g.loop_x = base.clone();
            g.loop_y = base.clone();
            if base.corners.as_ref().is_some_and(|(z, p)| {
                z.is_empty() && matches!(p.as_slice(), [Corner::Real { .. }, Corner::Pair { .. }])
            }) {
                p.value(&g).unwrap_or(mg4)
            } else {
                mg4
            }
        };
        // (key, parameter, MG-4 value, how a plain value reads) for each corner.
        type Read = fn(&super::raw::Q, &str, &Source) -> Result<f64>;
        let corners: [(&str, LotParameter, f64, Read); 3] = [
            ("lag", LotParameter::Lag(channel), 56.0, corner_hz),
            ("filter", LotParameter::Filter(channel), 190.0, corner_hz),
            (
                "filter_damping",
                LotParameter::FilterDamping(channel),
                0.47,
                damping_value,
            ),
        ];
        let written = [&raw.lag, &raw.filter, &raw.filter_damping];
        let mut values = [0.0; 3];
        for ((v, (name, p, mg4, read)), w) in values.iter_mut().zip(corners).zip(written) {
            *v = base_value(p, mg4);
            if let Some(w) = w {
                let k = key(name);
                *v = lot_value(w, p, &k, *v, source, |q| read(q, &k, source), lot)?;
            }
        }
        let [lag, filter, damping] = values;
        return Ok(Loop::lag_filter(gain, lag, filter, damping));
    }
    Ok(Loop {
        gain,
        ..base.clone()
    })
}

/// A damping ratio: a bare number within the loop's damping range.
fn damping_value(q: &super::raw::Q, key: &str, source: &Source) -> Result<f64> {
    let v = match q.get_ref() {
        RawQuantity::Number(x) => *x,
        RawQuantity::Text(_) => source.si(key, q, Kind::Dimensionless)?,
    };
    source.within(Some(q.span()), key, q.get_ref(), v, &validity::LOOP_DAMPING)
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
    // w(s) is the same for num and den scaled alike: coefficients written at
    // an extreme scale (1e-300) are brought by a power of two to a DC term in
    // [1, 2), so that the closed loop's products neither under- nor overflow;
    // others are kept as written (and printed so by check).
    let dc_exponent = denominator.coefficients()[0].abs().log2().floor() as i32;
    let exponent = if dc_exponent.abs() > 300 {
        -dc_exponent
    } else {
        0
    };
    let scaled = |p: Polynomial| {
        let first = exponent.clamp(-1000, 1000);
        p.scale(2f64.powi(first)).scale(2f64.powi(exponent - first))
    };
    Ok(Loop {
        gain,
        numerator: scaled(numerator),
        denominator: scaled(denominator),
        corners: None,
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

/// Where a corner of the zeros/poles form stands: its key, the list's span,
/// and the lot parameters its frequency and damping would be.
struct CornerAt {
    key: String,
    list: std::ops::Range<usize>,
    channel: Channel,
    zero: bool,
    index: u8,
}

impl CornerAt {
    fn parameter(&self, part: CornerPart) -> LotParameter {
        if self.zero {
            LotParameter::Zero(self.channel, self.index, part)
        } else {
            LotParameter::Pole(self.channel, self.index, part)
        }
    }
}

fn corner(c: &RawCorner, at: &CornerAt, source: &Source, lot: &mut Vec<Defect>) -> Result<Corner> {
    let key = &at.key;
    match c {
        RawCorner::Real(q) => {
            let hz = match q {
                RawQuantity::Text(t) => {
                    crate::units::parse(t, Kind::Frequency)
                        .map_err(|e| source.invalid(Some(at.list.clone()), key, q, e.to_string()))?
                        .si
                }
                RawQuantity::Number(x) => *x,
            };
            let hz = source.within(Some(at.list.clone()), key, q, hz, &validity::LOOP_CORNER)?;
            Ok(Corner::Real { hz })
        }
        RawCorner::Table { freq, damping } => {
            let fk = format!("{key}.freq");
            let written_nominal = match freq.get_ref() {
                RawFactor::Distribution(d) => {
                    d.nominal.is_some() || d.mean.is_some() || d.median.is_some()
                }
                RawFactor::Value(_) => true,
            };
            if !written_nominal
                && matches!(freq.get_ref(), RawFactor::Distribution(d) if d.tol.is_some())
            {
                return Err(source.invalid(
                    Some(freq.span()),
                    &format!("{fk}.nominal"),
                    "(missing)",
                    "a corner's tolerance needs the corner it is about: add nominal = \"56 Hz\"",
                ));
            }
            let hz = lot_value(
                freq,
                at.parameter(CornerPart::Frequency),
                &fk,
                0.0,
                source,
                |q| corner_hz(q, &fk, source),
                lot,
            )?;
            let Some(damping) = damping else {
                return Ok(Corner::Real { hz });
            };
            let dk = format!("{key}.damping");
            if let RawFactor::Distribution(d) = damping.get_ref() {
                if d.tol.is_some() && d.nominal.is_none() {
                    return Err(source.invalid(
                        Some(damping.span()),
                        &format!("{dk}.nominal"),
                        "(missing)",
                        "a damping's tolerance needs the damping it is about: add nominal = 0.47",
                    ));
                }
            }
            let d = lot_value(
                damping,
                at.parameter(CornerPart::Damping),
                &dk,
                0.0,
                source,
                |q| damping_value(q, &dk, source),
                lot,
            )?;
            Ok(Corner::Pair { hz, damping: d })
        }
    }
}
