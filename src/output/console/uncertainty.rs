//! An uncertainty run for people: the certificate's table (correction,
//! expanded uncertainty, coverage factor), where the GUM framework holds, how
//! the adaptive procedure ended, and the budget at the worst frequency.

use super::{table, thousands};
use crate::analysis::uncertainty::{FrequencyResult, UncertaintyResult};
use crate::units::{plain, sig};

/// The frequency whose magnitude interval is widest: the budget people read first.
pub fn worst(r: &UncertaintyResult) -> &FrequencyResult {
    // Where the factors move e at all; rounding's widths are noise.
    r.frequencies
        .iter()
        .filter(|f| !f.no_spread)
        .max_by(|a, b| width(a).total_cmp(&width(b)))
        .or_else(|| r.frequencies.first())
        .expect("a study has at least one frequency")
}

fn width(f: &FrequencyResult) -> f64 {
    f.magnitude.symmetric.1 - f.magnitude.symmetric.0
}

/// The certificate's table: per frequency, the corrections of the magnitude
/// (%) and the phase (°), the error's coverage interval (probabilistically
/// symmetric: about the mean only where the output is symmetric, so a
/// skewed one is stated by its ends), its expanded uncertainty U (half the
/// interval) and coverage factor k = U/u.
pub fn certificate_cells(r: &UncertaintyResult) -> (Vec<String>, Vec<Vec<String>>) {
    let headers = [
        "f, Hz",
        "magn. corr., %",
        "magnitude interval, %",
        "U, %",
        "k",
        "phase corr., °",
        "phase interval, °",
        "U, °",
        "k",
        "p",
        "GUM",
    ]
    .map(String::from)
    .to_vec();
    let rows = r
        .frequencies
        .iter()
        .map(|f| {
            let expanded = |i: &crate::analysis::uncertainty::Interval| {
                let u_exp = 0.5 * (i.symmetric.1 - i.symmetric.0);
                let k = if i.u > 0.0 { u_exp / i.u } else { 0.0 };
                (u_exp, k)
            };
            let (um, km) = expanded(&f.magnitude);
            let (up, kp) = expanded(&f.phase);
            let ends = |(lo, hi): (f64, f64), scale: f64| {
                format!("[{}, {}]", sig(scale * lo, 3), sig(scale * hi, 3))
            };
            if f.no_spread {
                // The factors do not move e here: nothing to state but zero.
                return vec![
                    sig(f.freq_hz, 4),
                    "0".into(),
                    "—".into(),
                    "0".into(),
                    "—".into(),
                    "0".into(),
                    "—".into(),
                    "0".into(),
                    "—".into(),
                    plain(r.probability),
                    "no spread".into(),
                ];
            }
            vec![
                sig(f.freq_hz, 4),
                sig(-100.0 * f.magnitude.mean, 3),
                ends(f.magnitude.symmetric, 100.0),
                sig(100.0 * um, 2),
                format!("{km:.2}"),
                sig(-f.phase.mean, 3),
                ends(f.phase.symmetric, 1.0),
                sig(up, 2),
                format!("{kp:.2}"),
                plain(r.probability),
                if f.gum_valid() { "yes" } else { "no" }.into(),
            ]
        })
        .collect();
    (headers, rows)
}

/// The budget at one frequency, one row per input.
pub fn budget_cells(f: &FrequencyResult) -> (Vec<String>, Vec<Vec<String>>) {
    let headers = [
        "input",
        "distribution",
        "estimate",
        "u",
        "unit",
        "c (Re e)",
        "c (Im e)",
        "contribution",
        "share of u²(e)",
    ]
    .map(String::from)
    .to_vec();
    let rows = f
        .gum
        .lines
        .iter()
        .map(|l| {
            vec![
                l.factor.clone(),
                l.distribution.to_string(),
                sig(l.estimate, 3),
                sig(l.standard_uncertainty, 3),
                l.unit.to_string(),
                sig(l.sensitivity.re, 3),
                sig(l.sensitivity.im, 3),
                sig(l.contribution, 3),
                format!("{:.1} %", 100.0 * l.share),
            ]
        })
        .collect();
    (headers, rows)
}

/// At most this many frequencies in the console's table (the parquet has all).
const SHOWN: usize = 12;

pub fn uncertainty_report(r: &UncertaintyResult) -> String {
    let mut s = String::new();
    let valid = r
        .frequencies
        .iter()
        .filter(|f| f.gum_valid() && !f.no_spread)
        .count();
    s += &format!(
        "{} samples, coverage probability {}, {} significant {}\n",
        thousands(r.samples),
        plain(r.probability),
        r.digits,
        if r.digits == 1 { "digit" } else { "digits" }
    );
    for c in &r.correlations {
        s += &format!(
            "correlated: {}, {} asked {} (normal scores); the samples' rank correlation {:.3}\n",
            c.pair[0],
            c.pair[1],
            plain(c.asked),
            c.rank
        );
    }
    let flat = r.frequencies.iter().filter(|f| f.no_spread).count();
    if flat > 0 {
        s += &format!(
            "at {} the random factors do not move e beyond rounding: its uncertainty is 0\n",
            crate::units::count(flat, "frequency", "frequencies")
        );
    }
    if let Some(a) = &r.adaptive {
        match a.settled_last {
            Some((hz, n)) => {
                s += &format!(
                    "adaptive (JCGM 101 §7.9, batches of {}): every frequency stable; the last, \
                     {} Hz, after {} samples\n",
                    thousands(a.batch),
                    plain(hz),
                    thousands(n)
                )
            }
            None => {
                s += &format!(
                "adaptive (JCGM 101 §7.9, batches of {}): {} not stable when max_samples ran out\n",
                thousands(a.batch),
                crate::units::count(a.unsettled_hz.len(), "frequency", "frequencies")
            )
            }
        }
    }
    if r.unstable > 0 {
        s += &format!(
            "{} samples had an unstable loop and are not measurements: left out\n",
            thousands(r.unstable)
        );
    }
    s += &format!(
        "GUM framework validated (JCGM 101 §8) at {valid} of {} frequencies\n\n",
        r.frequencies.len() - flat
    );
    let (headers, rows) = certificate_cells(r);
    let step = r.frequencies.len().div_ceil(SHOWN).max(1);
    let shown: Vec<Vec<String>> = rows.into_iter().step_by(step).collect();
    let h: Vec<&str> = headers.iter().map(String::as_str).collect();
    s += &table(&h, &shown);
    s.push('\n');
    if step > 1 {
        s += &format!(
            "({} of {} frequencies shown; uncertainty.parquet has all)\n",
            shown.len(),
            r.frequencies.len()
        );
    }
    let w = worst(r);
    s += &format!(
        "\nbudget at {} Hz (the frequency of the widest magnitude interval); each share is of \
         u²(Re e) + u²(Im e), with the correlations (a negative one makes a share negative):\n",
        plain(w.freq_hz)
    );
    let (headers, rows) = budget_cells(w);
    let h: Vec<&str> = headers.iter().map(String::as_str).collect();
    s += &table(&h, &rows);
    s.push('\n');
    if let Some(why) = &w.why_not {
        s += &format!("the GUM framework does not hold there: {why}\n");
    }
    s
}
