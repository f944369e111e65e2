//! `[gyro]`, `[gyro.loop]`, `[gyro.loop_x]`, `[gyro.loop_y]`.

use super::raw::{CoefficientOrder, RawCorner, RawGyro, RawLoop, RawQuantity};
use super::source::Source;
use crate::error::{Error, Result};
use crate::model::gyro::Gyro;
use crate::model::loops::{Corner, Loop};
use crate::model::polynomial::Polynomial;
use crate::model::stability::{describe, ClosedLoopPoles};
use crate::units::Kind;

pub fn gyro(raw: Option<&RawGyro>, source: &Source) -> Result<Gyro> {
    // The only preset so far; `preset` may be left out.
    let mut gyro = Gyro::mg4();
    let Some(raw) = raw else {
        return Ok(gyro);
    };
    let positive = |key: &str, q: &super::raw::Q, kind: Kind| -> Result<f64> {
        let v = source.si(key, q, kind)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(source.invalid(Some(q.span()), key, q.get_ref(), "must be positive"))
        }
    };
    if let Some(q) = &raw.angular_momentum {
        gyro.angular_momentum = positive("gyro.angular_momentum", q, Kind::AngularMomentum)?;
    }
    if let Some(q) = &raw.inertia {
        gyro.inertia = positive("gyro.inertia", q, Kind::MomentOfInertia)?;
    }
    if let Some(q) = &raw.rotor_mass {
        gyro.rotor_mass = positive("gyro.rotor_mass", q, Kind::Mass)?;
    }
    if let Some(q) = &raw.range {
        gyro.range = positive("gyro.range", q, Kind::AngularRate)?;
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
    check_stability(&gyro, source)?;
    Ok(gyro)
}

/// Refuse a loop whose closed-loop poles are not all in the left half-plane.
pub fn check_stability(gyro: &Gyro, source: &Source) -> Result<()> {
    let poles = ClosedLoopPoles::of(gyro);
    let unstable = poles.unstable();
    if unstable.is_empty() {
        return Ok(());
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
    })
}

/// A loop section on top of `base`: `gain` alone changes the gain; the lag/filter
/// keys edit the MG-4 form; `numerator`/`denominator` or `zeros`/`poles` replace w(s).
fn loop_from(raw: &RawLoop, base: &Loop, section: &str, source: &Source) -> Result<Loop> {
    let key = |k: &str| format!("{section}.{k}");
    let gain = match &raw.gain {
        Some(q) => {
            let g = source.si(&key("gain"), q, Kind::LoopGain)?;
            if g <= 0.0 || !g.is_finite() {
                return Err(source.invalid(
                    Some(q.span()),
                    &key("gain"),
                    q.get_ref(),
                    "must be positive",
                ));
            }
            g
        }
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
    if corners {
        let parse =
            |list: &Option<toml::Spanned<Vec<RawCorner>>>, name: &str| -> Result<Vec<Corner>> {
                list.as_ref()
                    .map(|l| {
                        l.get_ref()
                            .iter()
                            .map(|c| corner(c, &key(name), source))
                            .collect()
                    })
                    .unwrap_or_else(|| Ok(Vec::new()))
            };
        return Ok(Loop::from_corners(
            gain,
            &parse(&raw.zeros, "zeros")?,
            &parse(&raw.poles, "poles")?,
        ));
    }
    if lag_filter {
        // Start from the MG-4 corners; each key edits one of them.
        let mut lag = 56.0;
        let mut filter = 190.0;
        let mut damping = 0.47;
        if let Some(q) = &raw.lag {
            lag = positive_hz(q, &key("lag"), source)?;
        }
        if let Some(q) = &raw.filter {
            filter = positive_hz(q, &key("filter"), source)?;
        }
        if let Some(d) = &raw.filter_damping {
            damping = *d.get_ref();
            if damping <= 0.0 || !damping.is_finite() {
                return Err(source.invalid(
                    Some(d.span()),
                    &key("filter_damping"),
                    damping,
                    "must be positive",
                ));
            }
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

fn positive_hz(q: &super::raw::Q, key: &str, source: &Source) -> Result<f64> {
    let hz = match q.get_ref() {
        RawQuantity::Number(x) => *x,
        RawQuantity::Text(_) => source.si(key, q, Kind::Frequency)?,
    };
    if hz > 0.0 && hz.is_finite() {
        Ok(hz)
    } else {
        Err(source.invalid(
            Some(q.span()),
            key,
            q.get_ref(),
            "must be a positive frequency",
        ))
    }
}

fn corner(c: &RawCorner, key: &str, source: &Source) -> Result<Corner> {
    match c {
        RawCorner::Real(RawQuantity::Number(hz)) if *hz > 0.0 => Ok(Corner::Real { hz: *hz }),
        RawCorner::Real(q) => {
            let hz = match q {
                RawQuantity::Text(t) => {
                    crate::units::parse(t, Kind::Frequency)
                        .map_err(|e| {
                            Error::invalid(source.name(), key, q.to_string(), e.to_string())
                        })?
                        .si
                }
                RawQuantity::Number(x) => *x,
            };
            if hz > 0.0 {
                Ok(Corner::Real { hz })
            } else {
                Err(Error::invalid(
                    source.name(),
                    key,
                    q.to_string(),
                    "corner frequencies must be positive",
                ))
            }
        }
        RawCorner::Pair { freq, damping } => {
            let hz = positive_hz(freq, key, source)?;
            let d = *damping.get_ref();
            if d <= 0.0 || !d.is_finite() {
                return Err(source.invalid(
                    Some(damping.span()),
                    key,
                    d,
                    "damping must be positive",
                ));
            }
            Ok(Corner::Pair { hz, damping: d })
        }
    }
}
