//! The report of a reduced record, written as a calibration certificate
//! reads (CERTIFICATE.md; ISO/IEC 17025 §7.8): the item and the record, the
//! bench and the date, the method, the results with their uncertainty
//! statement, the conformity to the study's specs, the budget, and what the
//! values assume. report.html's body for `reduce` (src/output/html.rs).

use super::html::{escape, pre, section_table};
use crate::analysis::reduce::Reduced;
use crate::study::Study;
use crate::units::sig;
use std::collections::BTreeMap;
use std::fmt::Write;

/// What the certificate is of: the record and its header, and the day it is issued.
pub struct Item {
    pub record: String,
    pub record_sha256: String,
    pub header: BTreeMap<String, String>,
    /// The date of the reduction, ISO 8601 (UTC).
    pub issued: String,
}

/// Today's date in UTC, ISO 8601, from the system clock.
pub fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (year, month, day) = civil(secs.div_euclid(86_400));
    format!("{year:04}-{month:02}-{day:02}")
}

/// (year, month, day) of the day `days` after 1970-01-01 (Hinnant's
/// civil-from-days, proleptic Gregorian).
fn civil(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    (yoe + era * 400 + i64::from(month <= 2), month, day)
}

/// The certificate's one-line result.
pub fn info_line(r: &Reduced, item: &Item) -> String {
    format!(
        "the dynamic error W_y0 of the item ({}) measured at {}, corrected, with its \
         expanded uncertainty at a coverage probability of {}",
        item.header
            .get("sensor")
            .map_or("the record names no sensor", String::as_str),
        crate::units::count(r.frequencies.len(), "frequency", "frequencies"),
        crate::units::plain(r.probability)
    )
}

pub fn sections(h: &mut String, study: &Study, r: &Reduced, item: &Item) {
    let stated = |k: &str| item.header.get(k).cloned();
    let bench = format!(
        "angular-oscillation bench, axis {}, rate amplitude {}{}",
        stated("axis").unwrap_or_else(|| "as the study plans".into()),
        stated("amplitude").unwrap_or_else(|| {
            format!(
                "{} deg/s",
                crate::units::plain(study.bench.amplitude.to_degrees())
            )
        }),
        stated("latitude").map_or(String::new(), |l| format!(", latitude {l}"))
    );
    let rows = vec![
        vec![
            "item".to_string(),
            stated("sensor").unwrap_or_else(|| "(the record states no sensor)".into()),
        ],
        vec![
            "measurand".into(),
            "the dynamic error W_y0(f): the y output per unit rate about x, complex".into(),
        ],
        vec![
            "record".into(),
            format!("{} (SHA-256 {})", item.record, item.record_sha256),
        ],
        vec!["bench".into(), bench],
        vec!["date of the reduction".into(), item.issued.clone()],
        vec![
            "planned with".into(),
            format!("{} ({})", study.name, study.source),
        ],
    ];
    section_table(h, "Certificate", &["", ""], &rows);
    let method = match r.phi_hat {
        None => "the direct reduction: Ŵ = ŷ, the y output over the reference (docs/model.md §6)"
            .to_string(),
        Some(phi) => format!(
            "the axis-corrected reduction: Ŵ = ŷ cos φ̂ + x̂ sin φ̂, with φ̂ = {} arcmin from the \
             record's rows at {} Hz (docs/model.md §9)",
            sig(phi.to_degrees() * 60.0, 4),
            study
                .reduction
                .calibration()
                .iter()
                .map(|f| crate::units::plain(*f))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let evaluation = match &r.uncertainty {
        Some(u) => format!(
            "the value is Ŵ − E[e], e the estimate's error from the installation factors and \
             the noise the study states; its uncertainty is e's distribution, propagated by \
             the Monte Carlo method of JCGM 101 ({} samples) with the GUM's law of propagation \
             beside it (JCGM 100), the complex value's region by JCGM 102",
            u.samples
        ),
        None => "nothing in the study is random: the value is Ŵ corrected by e at the nominal \
                 installation, with no uncertainty stated"
            .into(),
    };
    let _ = writeln!(
        h,
        "<section class=\"text\"><h2>Method</h2><p>{}.</p><p>{}.</p></section>",
        escape(&method),
        escape(&evaluation)
    );
    let p = crate::units::percentile(r.probability);
    let headers = [
        "f, Hz".to_string(),
        "|W_y0|".into(),
        format!("|W_y0| {p} interval"),
        "phase, deg".into(),
        format!("phase {p} interval, deg"),
        "Re W_y0".into(),
        "Im W_y0".into(),
        "u(Re)".into(),
        "u(Im)".into(),
        "r(Re, Im)".into(),
        "k (region)".into(),
        "correction −E[e]".into(),
    ];
    let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
    let rows: Vec<Vec<String>> = r
        .frequencies
        .iter()
        .map(|f| {
            vec![
                sig(f.freq_hz, 5),
                sig(f.magnitude, 6),
                format!(
                    "[{}, {}]",
                    sig(f.magnitude_interval.0, 6),
                    sig(f.magnitude_interval.1, 6)
                ),
                sig(f.phase_deg, 6),
                format!(
                    "[{}, {}]",
                    sig(f.phase_interval_deg.0, 6),
                    sig(f.phase_interval_deg.1, 6)
                ),
                sig(f.value.re, 6),
                sig(f.value.im, 6),
                sig(f.u_re, 2),
                sig(f.u_im, 2),
                format!("{:.2}", f.r_re_im),
                sig(f.region_k, 3),
                format!(
                    "{} {} {}i",
                    sig(f.correction.re, 2),
                    if f.correction.im < 0.0 { "−" } else { "+" },
                    sig(f.correction.im.abs(), 2)
                ),
            ]
        })
        .collect();
    section_table(h, "Results", &headers, &rows);
    let statement = match &r.uncertainty {
        Some(_) => format!(
            "The standard uncertainties u(Re), u(Im) and their correlation r are those of the \
             value's real and imaginary parts. The intervals are probabilistically symmetric \
             coverage intervals for |W_y0| and arg W_y0 at a coverage probability of {}, from \
             the Monte Carlo method (JCGM 101 §7.7); the complex value lies in the ellipse of \
             its covariance scaled by the coverage factor k of the table (the Monte Carlo \
             samples' own, measured.parquet's region_k; JCGM 102 §7.7) with that probability. They are valid for the unit as installed \
             on this bench, for the record named above.",
            crate::units::plain(r.probability)
        ),
        None => "No uncertainty is stated: the study gives no factor a distribution and no noise."
            .into(),
    };
    let _ = writeln!(
        h,
        "<section class=\"text\"><h2>Uncertainty statement</h2><p>{}</p></section>",
        escape(&statement)
    );
    if !r.conformity.is_empty() || !r.unassessed.is_empty() {
        let rows: Vec<Vec<String>> = r
            .conformity
            .iter()
            .map(|c| {
                vec![
                    c.spec.clone(),
                    super::console::error_of_text(c.error_of).into(),
                    format!(
                        "{} ≤ {}",
                        c.metric,
                        super::limit_text(c.max_error, &c.unit, None)
                    ),
                    format!(
                        "{}–{} Hz ({} frequenc{})",
                        crate::units::plain(c.band_hz[0]),
                        crate::units::plain(c.band_hz[1]),
                        c.frequencies,
                        if c.frequencies == 1 { "y" } else { "ies" }
                    ),
                    crate::units::plain(c.required),
                    crate::units::interval(c.probability, c.probability_lo, c.probability_hi, 5),
                    if c.conforms {
                        "conforms"
                    } else {
                        "does not conform"
                    }
                    .into(),
                ]
            })
            .chain(r.unassessed.iter().map(|n| {
                vec![
                    n.clone(),
                    String::new(),
                    String::new(),
                    "no record frequency in its band".into(),
                    String::new(),
                    String::new(),
                    "not assessed".into(),
                ]
            }))
            .collect();
        section_table(
            h,
            "Conformity of the test to the study's specs (JCGM 106 §7.3: the probability \
             that the error left in the stated value meets each over its band)",
            &[
                "spec",
                "error of",
                "limit",
                "band",
                "probability asked",
                "conformance probability [95 %]",
                "decision",
            ],
            &rows,
        );
    }
    if let Some(u) = &r.uncertainty {
        let worst = super::console::worst(u);
        let (headers, rows) = super::console::budget_cells(worst);
        let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
        section_table(
            h,
            &format!(
                "Uncertainty budget at {} Hz (the widest magnitude interval; shares of \
                 u²(Re e) + u²(Im e))",
                crate::units::plain(worst.freq_hz)
            ),
            &headers,
            &rows,
        );
    }
    let mut assumptions = vec![
        "The unit's responses are those of the study's model (docs/model.md): a DTG \
         rebalanced by its loop, the bench's rate about its axis, the installation factors \
         and the noise as the study states them; the record's frequencies are the bench's."
            .to_string(),
        "The magnitude and phase intervals are e's about its mean, moved onto the value: \
         first order in how far the unit is from the study's nominal gyro."
            .into(),
        "The noise is the study's model over its dwells; the record's own dwell_s must be \
         the study's, and its u_* columns are checked against the model (a u more than 1.5× \
         from it is warned of) but not used by the reduction (gyrotol fit uses them)."
            .into(),
    ];
    assumptions.extend(r.warnings.iter().map(|w| format!("Warning: {w}")));
    if !study.measurement.is_noisy() {
        assumptions.push(
            "The study models no measurement noise: the uncertainty stated is the \
             installation's alone."
                .into(),
        );
    }
    if study
        .defects
        .random()
        .iter()
        .any(|d| d.factor.lot().is_some())
    {
        assumptions.push(
            "The gyro's parameters are distributions (a lot, or a fitted unit's fitted.toml): \
             their uncertainty enters e's."
                .into(),
        );
    }
    let mut list = String::new();
    for a in &assumptions {
        let _ = write!(list, "<li>{}</li>", escape(a));
    }
    let _ = writeln!(
        h,
        "<section class=\"text\"><h2>Assumptions</h2><ul>{list}</ul></section>"
    );
    if let Some(u) = &r.uncertainty {
        pre(
            h,
            "The uncertainty evaluation in full",
            &super::console::uncertainty_report(u),
        );
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn civil_dates_of_known_days() {
        assert_eq!(super::civil(0), (1970, 1, 1));
        // 2000-02-29 is day 11016; 2026-12-24 is day 20811 (date -d @... +%F).
        assert_eq!(super::civil(11_016), (2000, 2, 29));
        assert_eq!(super::civil(20_811), (2026, 12, 24));
        assert_eq!(super::civil(-1), (1969, 12, 31));
    }
}
