//! The reduced record for people: φ̂ and the measured value per frequency.

use super::table;
use crate::analysis::reduce::Reduced;
use crate::units::sig;

/// At most this many frequencies in the table (measured.parquet has all).
const SHOWN: usize = 12;

pub fn reduce_report(r: &Reduced) -> String {
    let mut out = String::new();
    if let Some(phi) = r.phi_hat {
        out += &format!(
            "axis-corrected: φ̂ = {} arcmin from the record's calibration frequencies\n",
            sig(phi.to_degrees() * 60.0, 4)
        );
    }
    let p = crate::units::percentile(r.probability);
    out += &match &r.uncertainty {
        Some(u) => format!(
            "the measured W_y0 corrected by −E[e], with the {p} intervals of the study's \
             installation and noise ({} samples)\n",
            crate::units::plain(u.samples as f64)
        ),
        None => "nothing in the study is random: the record's values stand, with no uncertainty\n"
            .into(),
    };
    let mag = format!("|W_y0| {p} interval");
    let ph = format!("phase {p} interval, deg");
    let headers = [
        "f, Hz",
        "|W_y0|",
        mag.as_str(),
        "phase, deg",
        ph.as_str(),
        "u(Re)",
        "u(Im)",
    ];
    let step = r.frequencies.len().div_ceil(SHOWN).max(1);
    let rows: Vec<Vec<String>> = r
        .frequencies
        .iter()
        .step_by(step)
        .map(|f| {
            vec![
                sig(f.freq_hz, 4),
                sig(f.magnitude, 5),
                format!(
                    "[{}, {}]",
                    sig(f.magnitude_interval.0, 5),
                    sig(f.magnitude_interval.1, 5)
                ),
                sig(f.phase_deg, 5),
                format!(
                    "[{}, {}]",
                    sig(f.phase_interval_deg.0, 5),
                    sig(f.phase_interval_deg.1, 5)
                ),
                sig(f.u_re, 2),
                sig(f.u_im, 2),
            ]
        })
        .collect();
    out += &table(&headers, &rows);
    if step > 1 {
        out += &format!(
            "\n({} of {} frequencies shown; measured.parquet has all)",
            rows.len(),
            r.frequencies.len()
        );
    }
    for c in &r.conformity {
        out += &format!(
            "\nspec {} ({} ≤ {} over {}–{} Hz, {} of the record's frequencies): {} meets it \
             with probability {} against the {} it asks: {}",
            c.spec,
            c.metric,
            crate::output::limit_text(c.max_error, &c.unit, None),
            crate::units::plain(c.band_hz[0]),
            crate::units::plain(c.band_hz[1]),
            c.frequencies,
            error_of_text(c.error_of),
            crate::units::interval(c.probability, c.probability_lo, c.probability_hi, 5),
            sig(c.required, 5),
            if c.conforms {
                "conforms"
            } else {
                "does not conform"
            }
        );
    }
    for name in &r.unassessed {
        out += &format!("\nspec {name}: no frequency of the record lies in its band; not assessed");
    }
    out
}

/// What a conformance probability is of, in words.
pub fn error_of_text(of: crate::analysis::reduce::ErrorOf) -> &'static str {
    match of {
        crate::analysis::reduce::ErrorOf::CorrectedValue => "the corrected value",
        crate::analysis::reduce::ErrorOf::InstallationDrift => {
            "the installation's drift during the test (no correction undoes it)"
        }
    }
}
