//! The gyro's own parameters as factors that vary across a production lot
//! (docs/model.md §10): H, A, m, and each loop's gain and corners.
//!
//! A parameter of `[gyro.loop]` is one draw shared by both channels; one of
//! `[gyro.loop_x]` or `[gyro.loop_y]` is drawn for that channel alone.

use super::gyro::Gyro;
use super::loops::{Corner, Loop};
use super::validity::{self, Validity};
use crate::units::Kind;
use std::sync::OnceLock;

/// Which loop a loop parameter belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// `[gyro.loop]`: both channels, one draw.
    Both,
    X,
    Y,
}

impl Channel {
    pub const ALL: [Channel; 3] = [Channel::Both, Channel::X, Channel::Y];

    /// The study section, and the suffix of the factor's key.
    pub fn section(self) -> &'static str {
        match self {
            Channel::Both => "gyro.loop",
            Channel::X => "gyro.loop_x",
            Channel::Y => "gyro.loop_y",
        }
    }

    fn suffix(self) -> &'static str {
        match self {
            Channel::Both => "",
            Channel::X => "_x",
            Channel::Y => "_y",
        }
    }
}

/// One quantity of a corner of w(s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CornerPart {
    /// The corner frequency, Hz.
    Frequency,
    /// The damping ζ of a complex pair.
    Damping,
}

/// A gyro parameter that a lot may spread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LotParameter {
    /// H, N·m·s.
    AngularMomentum,
    /// A, kg·m².
    Inertia,
    /// m, kg.
    RotorMass,
    /// K of a loop, s⁻¹.
    Gain(Channel),
    /// The MG-4 form's lag (pole 1), filter frequency and filter damping (pole 2).
    Lag(Channel),
    Filter(Channel),
    FilterDamping(Channel),
    /// A zero or pole of the zeros/poles form, counted from 1 in the order written.
    Zero(Channel, u8, CornerPart),
    Pole(Channel, u8, CornerPart),
}

impl LotParameter {
    /// Every parameter a study can spread, for key lookups.
    pub fn all() -> &'static [(LotParameter, String)] {
        static ALL: OnceLock<Vec<(LotParameter, String)>> = OnceLock::new();
        ALL.get_or_init(|| {
            let mut out = Vec::new();
            for p in [
                LotParameter::AngularMomentum,
                LotParameter::Inertia,
                LotParameter::RotorMass,
            ] {
                out.push(p);
            }
            for c in Channel::ALL {
                out.extend([
                    LotParameter::Gain(c),
                    LotParameter::Lag(c),
                    LotParameter::Filter(c),
                    LotParameter::FilterDamping(c),
                ]);
                for i in 1..=validity::MAX_LOOP_DEGREE as u8 {
                    for part in [CornerPart::Frequency, CornerPart::Damping] {
                        out.push(LotParameter::Zero(c, i, part));
                        out.push(LotParameter::Pole(c, i, part));
                    }
                }
            }
            out.into_iter().map(|p| (p, p.make_key())).collect()
        })
    }

    fn make_key(self) -> String {
        let corner = |kind: &str, c: Channel, i: u8, part: CornerPart| {
            let part = match part {
                CornerPart::Frequency => "",
                CornerPart::Damping => "_damping",
            };
            format!("{kind}{i}{part}{}", c.suffix())
        };
        match self {
            LotParameter::AngularMomentum => "angular_momentum".into(),
            LotParameter::Inertia => "inertia".into(),
            LotParameter::RotorMass => "rotor_mass".into(),
            LotParameter::Gain(c) => format!("gain{}", c.suffix()),
            LotParameter::Lag(c) => format!("lag{}", c.suffix()),
            LotParameter::Filter(c) => format!("filter{}", c.suffix()),
            LotParameter::FilterDamping(c) => format!("filter_damping{}", c.suffix()),
            LotParameter::Zero(c, i, p) => corner("zero", c, i, p),
            LotParameter::Pole(c, i, p) => corner("pole", c, i, p),
        }
    }

    /// The factor's name in outputs and in `[allocation] factors`: `gain`,
    /// `lag_x`, `pole2_damping_y`, `angular_momentum`, ….
    pub fn key(self) -> &'static str {
        Self::all()
            .iter()
            .find(|(p, _)| *p == self)
            .map(|(_, k)| k.as_str())
            .expect("every lot parameter is in the table of keys")
    }

    pub fn from_key(key: &str) -> Option<LotParameter> {
        Self::all().iter().find(|(_, k)| k == key).map(|(p, _)| *p)
    }

    /// The study key that gives it: `gyro.angular_momentum`, `gyro.loop_x.lag`,
    /// `gyro.loop.poles[2].damping`.
    pub fn study_key(self) -> String {
        let corner = |list: &str, c: Channel, i: u8, p: CornerPart| {
            let part = match p {
                CornerPart::Frequency => "freq",
                CornerPart::Damping => "damping",
            };
            format!("{}.{list}[{}].{part}", c.section(), i - 1)
        };
        match self {
            LotParameter::AngularMomentum => "gyro.angular_momentum".into(),
            LotParameter::Inertia => "gyro.inertia".into(),
            LotParameter::RotorMass => "gyro.rotor_mass".into(),
            LotParameter::Gain(c) => format!("{}.gain", c.section()),
            LotParameter::Lag(c) => format!("{}.lag", c.section()),
            LotParameter::Filter(c) => format!("{}.filter", c.section()),
            LotParameter::FilterDamping(c) => format!("{}.filter_damping", c.section()),
            LotParameter::Zero(c, i, p) => corner("zeros", c, i, p),
            LotParameter::Pole(c, i, p) => corner("poles", c, i, p),
        }
    }

    pub fn kind(self) -> Kind {
        match self {
            LotParameter::AngularMomentum => Kind::AngularMomentum,
            LotParameter::Inertia => Kind::MomentOfInertia,
            LotParameter::RotorMass => Kind::Mass,
            LotParameter::Gain(_) => Kind::LoopGain,
            LotParameter::Lag(_) | LotParameter::Filter(_) => Kind::Frequency,
            LotParameter::FilterDamping(_) => Kind::Dimensionless,
            LotParameter::Zero(.., p) | LotParameter::Pole(.., p) => match p {
                CornerPart::Frequency => Kind::Frequency,
                CornerPart::Damping => Kind::Dimensionless,
            },
        }
    }

    /// Where every drawn value must lie (the gyro's own ranges of validity).
    pub fn validity(self) -> &'static Validity {
        match self {
            LotParameter::AngularMomentum => &validity::ANGULAR_MOMENTUM,
            LotParameter::Inertia => &validity::INERTIA,
            LotParameter::RotorMass => &validity::ROTOR_MASS,
            LotParameter::Gain(_) => &validity::LOOP_GAIN,
            LotParameter::FilterDamping(_) => &validity::LOOP_DAMPING,
            LotParameter::Lag(_) | LotParameter::Filter(_) => &validity::LOOP_CORNER,
            LotParameter::Zero(.., p) | LotParameter::Pole(.., p) => match p {
                CornerPart::Frequency => &validity::LOOP_CORNER,
                CornerPart::Damping => &validity::LOOP_DAMPING,
            },
        }
    }

    pub fn channels(c: Channel) -> &'static [Channel] {
        match c {
            Channel::Both => &[Channel::X, Channel::Y],
            Channel::X => &[Channel::X],
            Channel::Y => &[Channel::Y],
        }
    }

    /// The corner of w(s) it sets: (zero?, index from 0, part).
    pub fn corner(self) -> Option<(bool, usize, CornerPart)> {
        match self {
            LotParameter::Lag(_) => Some((false, 0, CornerPart::Frequency)),
            LotParameter::Filter(_) => Some((false, 1, CornerPart::Frequency)),
            LotParameter::FilterDamping(_) => Some((false, 1, CornerPart::Damping)),
            LotParameter::Zero(_, i, p) => Some((true, i as usize - 1, p)),
            LotParameter::Pole(_, i, p) => Some((false, i as usize - 1, p)),
            _ => None,
        }
    }

    /// The same parameter of another channel (the rotor's: itself).
    pub fn with_channel(self, c: Channel) -> LotParameter {
        match self {
            LotParameter::Gain(_) => LotParameter::Gain(c),
            LotParameter::Lag(_) => LotParameter::Lag(c),
            LotParameter::Filter(_) => LotParameter::Filter(c),
            LotParameter::FilterDamping(_) => LotParameter::FilterDamping(c),
            LotParameter::Zero(_, i, p) => LotParameter::Zero(c, i, p),
            LotParameter::Pole(_, i, p) => LotParameter::Pole(c, i, p),
            rotor => rotor,
        }
    }

    pub fn channel(self) -> Option<Channel> {
        match self {
            LotParameter::Gain(c)
            | LotParameter::Lag(c)
            | LotParameter::Filter(c)
            | LotParameter::FilterDamping(c)
            | LotParameter::Zero(c, ..)
            | LotParameter::Pole(c, ..) => Some(c),
            _ => None,
        }
    }

    /// Its value in `gyro`, None when the gyro's loop has no such corner (or
    /// the two channels of `[gyro.loop]` differ in it).
    pub fn value(self, gyro: &Gyro) -> Option<f64> {
        match self {
            LotParameter::AngularMomentum => return Some(gyro.angular_momentum),
            LotParameter::Inertia => return Some(gyro.inertia),
            LotParameter::RotorMass => return Some(gyro.rotor_mass),
            _ => {}
        }
        let channel = self.channel().expect("a loop parameter has a channel");
        let values: Vec<Option<f64>> = Self::channels(channel)
            .iter()
            .map(|&c| {
                let l = loop_of(gyro, c);
                match self.corner() {
                    None => Some(l.gain),
                    Some((zero, i, part)) => {
                        let corners = l.corners.as_ref()?;
                        let list = if zero { &corners.0 } else { &corners.1 };
                        match (list.get(i)?, part) {
                            (
                                Corner::Real { hz } | Corner::Pair { hz, .. },
                                CornerPart::Frequency,
                            ) => Some(*hz),
                            (Corner::Pair { damping, .. }, CornerPart::Damping) => Some(*damping),
                            (Corner::Real { .. }, CornerPart::Damping) => None,
                        }
                    }
                }
            })
            .collect();
        let first = values[0]?;
        values.iter().all(|v| *v == Some(first)).then_some(first)
    }

    /// Set it in `gyro` (both channels for `[gyro.loop]`). The loop's
    /// polynomials are rebuilt from its corners exactly as the study built them,
    /// so setting the nominal value gives the nominal gyro bit for bit.
    pub fn apply(self, gyro: &mut Gyro, v: f64) {
        match self {
            LotParameter::AngularMomentum => gyro.angular_momentum = v,
            LotParameter::Inertia => gyro.inertia = v,
            LotParameter::RotorMass => gyro.rotor_mass = v,
            _ => {
                let channel = self.channel().expect("a loop parameter has a channel");
                for &c in Self::channels(channel) {
                    let l = loop_of_mut(gyro, c);
                    match self.corner() {
                        None => l.gain = v,
                        Some((zero, i, part)) => {
                            let (mut zeros, mut poles) = l
                                .corners
                                .clone()
                                .expect("the study checked that the loop has this corner");
                            let list = if zero { &mut zeros } else { &mut poles };
                            match (&mut list[i], part) {
                                (
                                    Corner::Real { hz } | Corner::Pair { hz, .. },
                                    CornerPart::Frequency,
                                ) => *hz = v,
                                (Corner::Pair { damping, .. }, CornerPart::Damping) => *damping = v,
                                (Corner::Real { .. }, CornerPart::Damping) => {
                                    unreachable!("the study refuses a damping on a real corner")
                                }
                            }
                            *l = Loop::from_corners(l.gain, &zeros, &poles);
                        }
                    }
                }
            }
        }
    }
}

fn loop_of(gyro: &Gyro, c: Channel) -> &Loop {
    match c {
        Channel::Y => &gyro.loop_y,
        _ => &gyro.loop_x,
    }
}

fn loop_of_mut(gyro: &mut Gyro, c: Channel) -> &mut Loop {
    match c {
        Channel::Y => &mut gyro.loop_y,
        _ => &mut gyro.loop_x,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_unique_and_round_trip() {
        let all = LotParameter::all();
        for (p, k) in all {
            assert_eq!(LotParameter::from_key(k), Some(*p), "{k}");
        }
        let mut keys: Vec<&String> = all.iter().map(|(_, k)| k).collect();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), all.len());
        assert_eq!(
            LotParameter::Pole(Channel::Y, 2, CornerPart::Damping).key(),
            "pole2_damping_y"
        );
        assert_eq!(
            LotParameter::Pole(Channel::Y, 2, CornerPart::Damping).study_key(),
            "gyro.loop_y.poles[1].damping"
        );
    }

    #[test]
    fn setting_the_nominal_value_gives_the_same_gyro() {
        let g = Gyro::mg4();
        for p in [
            LotParameter::Gain(Channel::Both),
            LotParameter::Lag(Channel::X),
            LotParameter::Filter(Channel::Both),
            LotParameter::FilterDamping(Channel::Y),
            LotParameter::Pole(Channel::Both, 2, CornerPart::Damping),
            LotParameter::AngularMomentum,
        ] {
            let mut h = g.clone();
            p.apply(&mut h, p.value(&g).unwrap());
            assert_eq!(h, g, "{p:?}");
        }
    }

    #[test]
    fn a_shared_parameter_sets_both_channels_and_a_channel_one() {
        let mut g = Gyro::mg4();
        LotParameter::Lag(Channel::Both).apply(&mut g, 60.0);
        assert_eq!(g.loop_x, g.loop_y);
        assert_eq!(g.loop_x, Loop::lag_filter(219.0, 60.0, 190.0, 0.47));
        LotParameter::FilterDamping(Channel::Y).apply(&mut g, 0.5);
        assert_eq!(g.loop_y, Loop::lag_filter(219.0, 60.0, 190.0, 0.5));
        assert_eq!(g.loop_x, Loop::lag_filter(219.0, 60.0, 190.0, 0.47));
        assert_eq!(LotParameter::FilterDamping(Channel::Both).value(&g), None);
    }
}
