//! `report.html`: one self-contained page per run for the person who plans
//! the bench test or signs it off: the verdict and by how much, the specs, the
//! tables and figures (embedded, no network), for allocations the conclusion
//! in words, and the inputs and provenance. It prints to PDF from a browser.

use super::console;
use crate::analysis::allocation::AllocationReport;
use crate::analysis::monte_carlo::{McResult, Summary};
use crate::analysis::point::PointRow;
use crate::analysis::sweep::SweepLine;
use crate::error::Result;
use crate::study::Study;
use std::fmt::Write as _;
use std::path::Path;

pub const FILE: &str = "report.html";

/// What a run computed, by kind: what the page is built from.
pub enum Content<'a> {
    Point {
        rows: &'a [PointRow],
    },
    Sweep {
        lines: &'a [SweepLine],
    },
    MonteCarlo {
        result: &'a McResult,
        summary: &'a Summary,
    },
    Allocate {
        report: &'a AllocationReport,
    },
    Uncertainty {
        result: &'a crate::analysis::uncertainty::UncertaintyResult,
    },
    Dwell {
        plan: &'a crate::analysis::dwell::DwellPlan,
    },
    /// A reduced record, as its certificate (src/output/certificate.rs).
    Certificate {
        reduced: &'a crate::analysis::reduce::Reduced,
        item: &'a super::certificate::Item,
    },
}

/// The verdict of a run: whether it passes, and the sentence that says by how much.
pub struct Verdict {
    pub pass: bool,
    pub text: String,
}

/// A figure for the report: a PNG file already in the run's directory, and
/// what it shows.
pub struct Embed {
    pub file: String,
    pub caption: String,
}

impl Embed {
    pub fn new(file: impl Into<String>, caption: impl Into<String>) -> Self {
        Embed {
            file: file.into(),
            caption: caption.into(),
        }
    }
}

/// Write `report.html` into `dir`, embedding `figures`.
/// `overridden`: the command line's options that changed the file's
/// sampling, in words (`SamplingOverrides::described`).
pub fn write(
    dir: &Path,
    study: &Study,
    content: &Content,
    figures: &[Embed],
    overridden: &[String],
) -> Result<()> {
    let mut embedded = Vec::new();
    for f in figures {
        let path = dir.join(&f.file);
        // A figure this run just wrote: failing to read it back is a failure of
        // writing the report, not of the user's input.
        let bytes = std::fs::read(&path).map_err(|e| crate::error::Error::output_io(&path, e))?;
        embedded.push((f, base64(&bytes)));
    }
    let page = page(study, content, &embedded, overridden);
    super::files::write_atomically(&dir.join(FILE), |f| {
        std::io::Write::write_all(f, page.as_bytes())
    })
}

/// The verdict of a Monte Carlo or allocation run; None for point and sweep
/// studies, which state values rather than test a spec.
pub fn verdict(content: &Content) -> Option<Verdict> {
    let met = |specs: usize| {
        if specs == 1 {
            "the spec met"
        } else {
            "every spec met at once"
        }
    };
    let (joint, probability, what) = match content {
        Content::MonteCarlo { summary, .. } => (
            &summary.joint,
            summary.probability,
            met(summary.specs.len()).to_string(),
        ),
        Content::Allocate { report } => (
            &report.summary.baseline_joint,
            report.summary.probability,
            format!(
                "{} at the study's tolerances",
                met(report.summary.specs.len())
            ),
        ),
        _ => return None,
    };
    let pass = joint.yield_lo >= probability;
    let margin = joint.yield_lo - probability;
    let fail_now = 1.0 - joint.yield_;
    let allowed = 1.0 - probability;
    Some(Verdict {
        pass,
        text: format!(
            "{}: yield P({what}) = {} [{}, {}] (95 %) against the required {}; {}",
            if pass { "PASS" } else { "FAIL" },
            fixed(joint.yield_),
            fixed(joint.yield_lo),
            fixed(joint.yield_hi),
            crate::units::plain(probability),
            if pass {
                format!(
                    "the lower bound clears it by {} (failing fraction {} of the {} allowed)",
                    crate::units::sig(margin, 2),
                    crate::units::sig(fail_now, 3),
                    crate::units::sig(allowed, 2)
                )
            } else if fail_now <= allowed {
                // The point estimate passes; the 95 % bound does not.
                format!(
                    "the lower bound falls short by {}: the failing fraction, {}, is within \
                     the {} allowed, but not with 95 % confidence (more samples may settle it)",
                    crate::units::sig(-margin, 2),
                    crate::units::sig(fail_now, 3),
                    crate::units::sig(allowed, 2)
                )
            } else {
                format!(
                    "the lower bound falls short by {} (failing fraction {}, {}× the {} allowed)",
                    crate::units::sig(-margin, 2),
                    crate::units::sig(fail_now, 3),
                    crate::units::sig(fail_now / allowed, 3),
                    crate::units::sig(allowed, 2)
                )
            }
        ),
    })
}

fn fixed(p: f64) -> String {
    format!("{p:.5}")
}

/// `figures`: each with its PNG in base64.
fn page(
    study: &Study,
    content: &Content,
    figures: &[(&Embed, String)],
    overridden: &[String],
) -> String {
    let mut h = String::new();
    let title = format!("{} — gyrotol", study.name);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{}</style>\n</head>\n<body>\n",
        escape(&title),
        STYLE
    );
    let heading = match content {
        Content::Certificate { .. } => {
            "Calibration certificate: the dynamic error W_y0 of a DTG rate sensor".to_string()
        }
        _ => study.name.clone(),
    };
    let _ = writeln!(h, "<header><h1>{}</h1>", escape(&heading));
    let _ = writeln!(
        h,
        "<p class=\"kind\">{} study · gyrotol {} · {}</p></header>",
        study.kind.name(),
        env!("CARGO_PKG_VERSION"),
        escape(&study.source)
    );
    match verdict(content) {
        Some(v) => {
            let _ = writeln!(
                h,
                "<section id=\"verdict\" class=\"verdict {}\"><h2>Verdict</h2><p>{}</p>{}</section>",
                if v.pass { "pass" } else { "fail" },
                escape(&v.text),
                duration_line(study)
            );
        }
        None => {
            let _ = writeln!(
                h,
                "<section id=\"verdict\" class=\"verdict info\"><h2>Result</h2><p>{}</p></section>",
                escape(&info_line(content))
            );
        }
    }
    specs(&mut h, study);
    correlations(&mut h, content);
    match content {
        Content::MonteCarlo { result, summary } => {
            let (headers, rows) = console::spec_cells(summary);
            let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
            section_table(&mut h, "Each spec alone", &headers, &rows);
            pre(
                &mut h,
                "The run in full",
                &console::monte_carlo_report(study, result, summary),
            );
        }
        Content::Allocate { report } => {
            conclusion(&mut h, report);
            let (headers, rows) = console::tolerance_cells(report);
            section_table(&mut h, "Tolerance table", &headers, &rows);
            if let Some(t) = &report.summary.allocation.dwell_trade {
                let (headers, rows) = console::trade_cells(report, t);
                let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
                section_table(
                    &mut h,
                    "Tolerance–dwell trade: the cost-weighted tolerances at each dwell",
                    &headers,
                    &rows,
                );
            }
            pre(
                &mut h,
                "The allocation in full",
                &console::allocation_report(report),
            );
        }
        Content::Point { rows } => {
            pre(&mut h, "Values", &console::point_table(rows, 40));
        }
        Content::Sweep { lines } => {
            pre(&mut h, "Lines", &console::sweep_table(lines));
        }
        Content::Uncertainty { result } => {
            let (headers, rows) = console::certificate_cells(result);
            let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
            section_table(
                &mut h,
                "Calibration certificate: corrections and expanded uncertainties",
                &headers,
                &rows,
            );
            let worst = console::worst(result);
            let (headers, rows) = console::budget_cells(worst);
            let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
            section_table(
                &mut h,
                &format!(
                    "Uncertainty budget at {} Hz (the widest magnitude interval; shares of \
                     u²(Re e) + u²(Im e), with the correlations)",
                    crate::units::plain(worst.freq_hz)
                ),
                &headers,
                &rows,
            );
            pre(
                &mut h,
                "The run in full",
                &console::uncertainty_report(result),
            );
        }
        Content::Dwell { plan } => {
            pre(&mut h, "The dwell plan", &super::dwell::text(plan));
        }
        Content::Certificate { reduced, item } => {
            super::certificate::sections(&mut h, study, reduced, item);
        }
    }
    if !figures.is_empty() {
        let _ = writeln!(h, "<section id=\"figures\"><h2>Figures</h2>");
        for (f, data) in figures {
            let _ = writeln!(
                h,
                "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\">\
                 <figcaption>{0} <span class=\"file\">{2}</span></figcaption></figure>",
                escape(&f.caption),
                data,
                escape(&f.file)
            );
        }
        let _ = writeln!(h, "</section>");
    }
    inputs(&mut h, study, overridden);
    let _ = writeln!(h, "</body>\n</html>");
    h
}

/// With a dwell given, what the measurement costs: the test's duration.
fn duration_line(study: &Study) -> String {
    if study.measurement.dwell.is_none() {
        return String::new();
    }
    let t = study
        .measurement
        .duration(&study.grid, study.reduction.calibration());
    format!(
        "<p>The test takes {} s ({} min) at the study's dwell: the dwells and {} s \
         of settling per frequency.</p>",
        crate::units::sig(t, 4),
        crate::units::sig(t / 60.0, 3),
        crate::units::sig(study.measurement.settle, 3)
    )
}

fn info_line(content: &Content) -> String {
    match content {
        Content::Point { rows } => format!(
            "the estimate's errors at {} for the nominal installation",
            crate::units::count(rows.len(), "frequency", "frequencies")
        ),
        Content::Sweep { lines } => format!(
            "{} of the estimate's errors against frequency",
            crate::units::count(lines.len(), "line", "lines")
        ),
        Content::Uncertainty { result } => format!(
            "the uncertainty of the measured dynamic error at {}, coverage probability {}, \
             from {} samples; the GUM framework validated at {} of them",
            crate::units::count(result.frequencies.len(), "frequency", "frequencies"),
            crate::units::plain(result.probability),
            result.samples,
            result.frequencies.iter().filter(|f| f.gum_valid()).count()
        ),
        Content::Dwell { plan } => format!(
            "the shortest dwell per frequency that meets the specs with the noise: a \
             test of {} s against {} s with the study's dwell, {}",
            crate::units::sig(plan.duration_s, 4),
            crate::units::sig(plan.study_duration_s, 4),
            if plan.verification.verified {
                "verified by an independent run"
            } else {
                "NOT verified by the independent run"
            }
        ),
        Content::Certificate { reduced, item } => super::certificate::info_line(reduced, item),
        _ => String::new(),
    }
}

fn specs(h: &mut String, study: &Study) {
    if !study.kind.has_specs() {
        return;
    }
    let rows: Vec<Vec<String>> = study
        .specs
        .iter()
        .map(|s| {
            vec![
                s.name.clone(),
                s.metric.name().to_string(),
                super::limit_text(
                    s.max_error,
                    s.metric.unit(),
                    s.max_rate(study.bench.amplitude).map(f64::to_degrees),
                ),
                format!(
                    "{}–{} Hz",
                    crate::units::plain(s.band_hz.0),
                    crate::units::plain(s.band_hz.1)
                ),
            ]
        })
        .collect();
    section_table(
        h,
        &format!(
            "Specs, met jointly with probability {}",
            crate::units::plain(study.probability())
        ),
        &["spec", "metric", "max_error", "band"],
        &rows,
    );
}

/// The allocation's conclusion in words, from the table's numbers.
fn conclusion(h: &mut String, r: &AllocationReport) {
    let resolutions = super::tolerance::row_resolutions(&r.rows);
    let baseline_passes = r.summary.baseline_joint.yield_lo >= r.summary.probability;
    let mut lines = Vec::new();
    for ((row, f), &resolution) in r.rows.iter().zip(&r.plan.random).zip(&resolutions) {
        let (unit, scale) = console::display_unit(f.factor);
        let kind = match row.tolerance_kind.as_str() {
            "" => String::new(),
            k => format!(" ({k})"),
        };
        let v = |x: f64| crate::units::sig(x * scale, 3);
        let alone = match (row.max_tolerance_alone, row.alone_bounded) {
            (None, _) if !baseline_passes => {
                "no tolerance of it alone meets the specs while the others stay at the \
                 study's, which already fail them"
                    .to_string()
            }
            (None, _) => "cannot meet the specs on its own, even held far tighter".to_string(),
            (Some(t), false) => format!(
                "sets no limit up to {} {unit}{kind}, the end of the model's range",
                v(t)
            ),
            (Some(t), true) => format!("may spread up to {} {unit}{kind} on its own", v(t)),
        };
        let index = if row.st_lo > 0.0 && row.st >= resolution {
            format!(
                "ST {} of the {} spec's band-worst error",
                crate::units::sig(row.st.clamp(0.0, 1.0), 2),
                row.indices_of
            )
        } else {
            format!(
                "an index below what the estimate resolves in the {} spec",
                row.indices_of
            )
        };
        lines.push(format!(
            "{}: studied at {} {unit}{kind}, {index}; {alone}.",
            row.factor,
            v(row.study_tolerance)
        ));
    }
    let a = &r.summary.allocation;
    let verified = |v: &Option<crate::analysis::allocation::Verification>| match v {
        Some(v) if v.verified => " (verified on new samples)",
        Some(_) => " (NOT verified on new samples)",
        None => "",
    };
    let scale = crate::units::sig(a.joint.scale, 3);
    let joint = if !a.joint.reachable {
        "No common scaling of the allocated tolerances meets the specs.".to_string()
    } else if a.joint.scale < 1.0 {
        format!(
            "The specs are not met at the study's tolerances: every allocated tolerance must be \
             tightened to {scale}× its value for them to hold at the required probability{}.",
            verified(&a.verify_joint)
        )
    } else {
        format!(
            "Held together, every allocated tolerance can be scaled by {scale} and the specs \
             still hold at the required probability{}.",
            verified(&a.verify_joint)
        )
    };
    let weighted = match &a.verify_weighted {
        Some(_) => format!(
            "The cost-weighted allocation (the table's last column) holds them too{}.",
            verified(&a.verify_weighted)
        ),
        None => "No cost-weighted allocation meets the specs.".to_string(),
    };
    let _ = writeln!(
        h,
        "<section id=\"conclusion\"><h2>What it means</h2><p>{} {}</p><ul>",
        escape(&joint),
        escape(&weighted)
    );
    for l in lines {
        let _ = writeln!(h, "<li>{}</li>", escape(&l));
    }
    let _ = writeln!(h, "</ul></section>");
}

/// The correlations asked and those the samples carry, where a study has any.
fn correlations(h: &mut String, content: &Content) {
    let (list, sobol) = match content {
        Content::MonteCarlo { summary, .. } => (&summary.correlations, false),
        Content::Allocate { report } => (&report.summary.correlations, true),
        Content::Uncertainty { result } => (&result.correlations, false),
        Content::Certificate { reduced, .. } => match &reduced.uncertainty {
            Some(u) => (&u.correlations, false),
            None => return,
        },
        _ => return,
    };
    if list.is_empty() {
        return;
    }
    let rows: Vec<Vec<String>> = list
        .iter()
        .map(|c| {
            vec![
                format!("{}, {}", c.pair[0], c.pair[1]),
                crate::units::plain(c.asked),
                format!("{:.3}", c.expected_rank),
                format!("{:.3}", c.rank),
                c.samples.to_string(),
            ]
        })
        .collect();
    section_table(
        h,
        "Correlated inputs (Gaussian copula)",
        &[
            "pair",
            "coefficient asked (normal scores)",
            "rank correlation expected",
            "rank correlation of the samples",
            "samples",
        ],
        &rows,
    );
    if sobol {
        let _ = writeln!(
            h,
            "<p>Sobol' indices assume independent inputs: the factors a correlation joins \
             are indexed as one group (the table's <code>sobol_input</code>), each member \
             showing its group's S1 and ST.</p>"
        );
    }
}

pub(super) fn section_table(h: &mut String, title: &str, headers: &[&str], rows: &[Vec<String>]) {
    let labelled = headers.iter().all(|c| c.is_empty());
    let _ = writeln!(
        h,
        "<section class=\"table\"><h2>{}</h2><table{}>",
        escape(title),
        if labelled {
            " class=\"fields\""
        } else if headers.len() > 9 {
            " class=\"wide\""
        } else {
            ""
        }
    );
    // A table of label and value has no header row to print.
    if !labelled {
        let _ = write!(h, "<thead><tr>");
        for c in headers {
            let _ = write!(h, "<th>{}</th>", escape(c));
        }
        let _ = write!(h, "</tr></thead>");
    }
    let _ = writeln!(h, "<tbody>");
    for r in rows {
        let _ = write!(h, "<tr>");
        for c in r {
            let _ = write!(h, "<td>{}</td>", escape(c));
        }
        let _ = writeln!(h, "</tr>");
    }
    let _ = writeln!(h, "</tbody></table></section>");
}

pub(super) fn pre(h: &mut String, title: &str, text: &str) {
    let _ = writeln!(
        h,
        "<section class=\"text\"><h2>{}</h2><pre>{}</pre></section>",
        escape(title),
        escape(text)
    );
}

fn inputs(h: &mut String, study: &Study, overridden: &[String]) {
    let _ = writeln!(
        h,
        "<section id=\"inputs\"><h2>Inputs and provenance</h2>\
         <p>study file <code>{}</code>, SHA-256 <code>{}</code>, gyrotol {}; command line \
         <code>{}</code>{}</p><pre>{}</pre></section>",
        escape(&study.source),
        escape(&study.sha256),
        env!("CARGO_PKG_VERSION"),
        escape(&crate::analysis::provenance::command_line().0.join(" ")),
        if overridden.is_empty() {
            String::new()
        } else {
            format!(
                " (its options override the file's sampling: {})",
                escape(&overridden.join(", "))
            )
        },
        escape(&study.text)
    );
}

/// `compare.html`: the comparison's account and its figure.
pub fn comparison_page(text: &str, png_base64: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>comparison — gyrotol</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
         <h1>Two runs compared</h1>\n<section id=\"verdict\" class=\"verdict info\"><h2>Result</h2>\
         <pre>{}</pre></section>\n<section id=\"figures\"><h2>Figure</h2><figure>\
         <img alt=\"compare.png\" src=\"data:image/png;base64,{png_base64}\"><figcaption>yield A − yield B \
         per frequency, with its 95 % interval</figcaption></figure></section>\n</body>\n</html>\n",
        escape(text)
    )
}

pub(super) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

/// Standard base64 (RFC 4648) with padding, for the embedded figures.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

const STYLE: &str = "\
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;max-width:1060px;margin:2em auto;padding:0 1em;color:#111;line-height:1.4}\
h1{font-size:1.7em;margin-bottom:0.1em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}\
.kind{color:#555;margin-top:0}\
.verdict{padding:0.6em 1em;border-radius:6px;border:2px solid}\
.verdict h2{border:none;margin:0.2em 0}\
.pass{background:#e6f4ea;border-color:#009E73}.fail{background:#fdecea;border-color:#D55E00}.info{background:#eef4fb;border-color:#0072B2}\
table{border-collapse:collapse;font-size:0.92em}th,td{border:1px solid #bbb;padding:0.25em 0.55em;text-align:right;white-space:nowrap}\
th{background:#f2f2f2;white-space:normal}section.table{overflow-x:auto}\
table.fields td{text-align:left;white-space:normal;overflow-wrap:anywhere}table.wide{font-size:0.78em}table.wide td,table.wide th{padding:0.2em 0.35em}td:first-child,th:first-child{text-align:left}\
pre{background:#f7f7f7;padding:0.7em;overflow-x:auto;font-size:0.82em}\
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}figcaption{color:#555;font-size:0.9em}figcaption .file{font-family:monospace;color:#888}\
@media print{body{margin:0;max-width:none}section,figure,table{break-inside:avoid}pre{white-space:pre-wrap}a{color:inherit}}\
";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foob"), "Zm9vYg==");
        assert_eq!(base64(b"fooba"), "Zm9vYmE=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(escape("a < b & \"c\""), "a &lt; b &amp; &quot;c&quot;");
    }
}
