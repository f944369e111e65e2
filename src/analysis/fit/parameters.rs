//! Which of a study's keys a fit may adjust (docs/record.md, "Fitting the
//! unit"): the loop's parameters as the study writes its loop (the MG-4
//! form's gain, lag, filter and filter_damping, or each zero's and pole's
//! frequency and damping of a w(s) given by its corners), the rotor's
//! inertia (H/A is what the responses see), and the installation factors.
//! Whether the record identifies them is for `identify` to say.

use crate::error::{Error, Result};
use crate::model::factors::Factor;
use crate::model::lot::{Channel, LotParameter};
use crate::study::Study;

/// The flag that names them, in messages.
pub const FLAG: &str = "--parameters";

/// A parameter of the fit: a gyro key or an installation factor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FitParameter(pub Factor);

impl FitParameter {
    /// Its name in `--parameters`, fit.json and `[correlation]`.
    pub fn key(self) -> &'static str {
        self.0.key()
    }

    /// The study key that sets it: `gyro.loop.gain`, `defects.phi`.
    pub fn study_key(self) -> String {
        match self.0 {
            Factor::Lot(p) => p.study_key(),
            f => format!("defects.{}", f.key()),
        }
    }

    pub fn unit(self) -> &'static str {
        self.0.kind().si_unit()
    }

    /// Its value in the study's nominal unit and installation, SI.
    pub fn start(self, study: &Study) -> f64 {
        match self.0 {
            Factor::Lot(p) => p
                .value(&study.gyro)
                .expect("only parameters the study's gyro has are fitted"),
            f => study
                .defects
                .list
                .iter()
                .find(|d| d.factor == f)
                .map_or(0.0, |d| d.distribution.center()),
        }
    }
}

/// How the study writes its loop: by zeros and poles (then its corners are
/// named `pole1`, `pole2_damping`, …; else the MG-4 form's `lag`, `filter`,
/// `filter_damping` name the same corners), and each channel apart
/// (`[gyro.loop_x]`, `[gyro.loop_y]`: then each channel's parameters are
/// fitted apart, as the study spreads them, even where their nominal values
/// agree).
fn written_loops(study: &Study) -> (bool, bool) {
    let Ok(t) = study.text.parse::<toml::Table>() else {
        return (false, false);
    };
    let gyro = t.get("gyro").and_then(|g| g.as_table());
    let section = |l: &str| gyro.and_then(|g| g.get(l)).and_then(|l| l.as_table());
    let corners = ["loop", "loop_x", "loop_y"]
        .iter()
        .any(|l| section(l).is_some_and(|l| l.contains_key("poles") || l.contains_key("zeros")));
    let split = ["loop_x", "loop_y"].iter().any(|l| section(l).is_some());
    (corners, split)
}

/// The gyro's loop parameters the study's loop has, one channel's pair as
/// `[gyro.loop]`'s where the study writes one loop for both.
fn loop_parameters(study: &Study) -> Vec<Factor> {
    let has = |p: LotParameter| p.value(&study.gyro).is_some();
    let (corners, split) = written_loops(study);
    LotParameter::all()
        .iter()
        .map(|(p, _)| *p)
        .filter(|p| p.channel().is_some() && has(*p))
        .filter(|p| match p {
            LotParameter::Lag(_) | LotParameter::Filter(_) | LotParameter::FilterDamping(_) => {
                !corners
            }
            LotParameter::Zero(..) | LotParameter::Pole(..) => corners,
            _ => true,
        })
        .filter(|p| match p.channel() {
            Some(Channel::Both) => !split,
            // A channel's own key where the study writes the channels apart,
            // or where [gyro.loop]'s does not serve both.
            Some(_) => split || !has(p.with_channel(Channel::Both)),
            None => true,
        })
        .map(Factor::Lot)
        .collect()
}

/// What a fit adjusts unless told: the loop as the study writes it and φ.
pub fn default_parameters(study: &Study) -> Vec<FitParameter> {
    loop_parameters(study)
        .into_iter()
        .chain([Factor::Phi])
        .map(FitParameter)
        .collect()
}

/// Every key `--parameters` may name for this study.
fn available(study: &Study) -> Vec<Factor> {
    let mut all = loop_parameters(study);
    all.push(Factor::Lot(LotParameter::Inertia));
    all.extend(Factor::ALL);
    all
}

/// `--parameters gain,lag,phi`, checked against the study.
pub fn parse(text: &str, study: &Study) -> Result<Vec<FitParameter>> {
    let refuse = |reason: String| Error::invalid("command line", FLAG, text, reason);
    let names: Vec<&str> = text.split(',').map(str::trim).collect();
    if names.iter().any(|n| n.is_empty()) {
        return Err(refuse(
            "names the parameters to fit, separated by commas: gain,lag,phi".into(),
        ));
    }
    let available = available(study);
    let listed = || {
        available
            .iter()
            .map(|f| f.key())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out: Vec<FitParameter> = Vec::new();
    for name in names {
        let factor = match name {
            "angular_momentum" => {
                return Err(refuse(
                    "H enters the responses only as H/A, the nutation rate: fit inertia, \
                     with H held at the study's value"
                        .into(),
                ))
            }
            "rotor_mass" => {
                return Err(refuse(
                    "m enters only the drift of dz, q and eta, in the products m·dz, m·q, \
                     m²·eta: fit those instead"
                        .into(),
                ))
            }
            _ => Factor::from_any_key(name),
        };
        let Some(factor) = factor.filter(|f| available.contains(f)) else {
            let why = match Factor::from_any_key(name) {
                Some(Factor::Lot(_)) => format!(
                    "the study's loop has no {name} (its loop parameters: {})",
                    loop_parameters(study)
                        .iter()
                        .map(|f| f.key())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                _ => format!(
                    "{name} is not a parameter of this study; those that are: {}",
                    listed()
                ),
            };
            return Err(refuse(why));
        };
        if out.iter().any(|p| p.0 == factor) {
            return Err(refuse(format!("names {name} twice")));
        }
        if let Some(a) = factor.alternative() {
            if out.iter().any(|p| p.0 == a) {
                return Err(refuse(format!(
                    "names {name} and {}, one quantity in two units: name one",
                    a.key()
                )));
            }
        }
        out.push(FitParameter(factor));
    }
    Ok(out)
}
