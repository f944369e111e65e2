//! A Monte Carlo run's headline, its specs' table, why failing samples fail and
//! the worst frequencies, for the console and the report's page.

use super::table;
use super::{quantile_text, thousands};
use crate::analysis::attribution::Failures;
use crate::analysis::monte_carlo::{AutoOutcome, McResult, SpecSummary, Summary};
use crate::study::Study;
use crate::units::sig;
use crate::units::Compact;

/// How a `samples = "auto"` run ended, one line; empty for a fixed count.
pub fn auto_line(auto: Option<&AutoOutcome>) -> String {
    match auto {
        None => String::new(),
        Some(a) if a.reached => format!(
            "  auto: 95 % half-width {:.2e} ≤ target {:.2e} after {} samples\n",
            a.achieved_half_width, a.target_half_width, a.samples
        ),
        Some(a) => format!(
            "  auto: TARGET NOT REACHED: 95 % half-width {:.2e} > target {:.2e} after {} samples, the study's max_samples ({})\n",
            a.achieved_half_width, a.target_half_width, a.samples, a.max_samples
        ),
    }
}

/// The warning of an automatic run that stopped at max_samples.
pub fn auto_warning(auto: Option<&AutoOutcome>) -> Option<String> {
    auto.filter(|a| !a.reached).map(|a| {
        format!(
            "samples = \"auto\" stopped at max_samples = {} with the headline yield's 95 % half-width {:.2e}, above its target {:.2e}",
            a.max_samples, a.achieved_half_width, a.target_half_width
        )
    })
}

/// The table of each spec alone: its band-worst metric over its band.
pub fn spec_cells(s: &Summary) -> (Vec<String>, Vec<Vec<String>>) {
    let spec_rows: Vec<Vec<String>> = s
        .specs
        .iter()
        .map(|p| {
            let b = &p.band_worst;
            vec![
                p.name.clone(),
                p.metric.clone(),
                format!("{}–{}", Compact(p.band_hz[0]), Compact(p.band_hz[1])),
                crate::output::limit_text(p.max_error, &p.metric_unit, p.max_error_deg_s),
                format!("{:.5}", b.yield_),
                format!("[{:.5}, {:.5}]", b.yield_lo, b.yield_hi),
                quantile_text(b.p50, b.max.is_some()),
                quantile_text(b.p_study, b.max.is_some()),
                b.max.map_or("—".into(), |m| sig(m, 3)),
                if p.pass { "PASS" } else { "FAIL" }.into(),
            ]
        })
        .collect();
    // The quantile at the study's probability, the one each spec is met with.
    let headers = [
        "spec",
        "metric",
        "band Hz",
        "max_error",
        "yield",
        "95 % interval",
        "p50",
        &crate::units::percentile(s.probability),
        "max",
        "alone",
    ]
    .map(String::from)
    .to_vec();
    (headers, spec_rows)
}

pub fn monte_carlo_report(study: &Study, r: &McResult, s: &Summary) -> String {
    let mut out = format!(
        "{}: {} samples ({}, seed {}), {} frequencies, {:.1} s on {} [{}] ({:.3e} evaluations/s)\n\n",
        study.name,
        s.samples,
        format!("{:?}", s.design).to_lowercase(),
        s.seed,
        s.frequencies,
        s.elapsed_s,
        s.backend,
        s.adapter.name,
        s.evals_per_s
    );
    if !s.adapter.choice.is_empty() {
        out += &format!("backend: {}\n\n", s.adapter.choice);
    }
    if let Some(c) = &r.plan.correction {
        let at: Vec<String> = c
            .calibration_hz
            .iter()
            .map(|f| format!("{} Hz", Compact(*f)))
            .collect();
        out += &format!(
            "reduction: axis-corrected, φ̂ per sample from the outputs at {}\n\n",
            at.join(", ")
        );
    }
    if let Some(n) = &r.noise_share {
        out += &noise_share_line(&r.plan.freqs, n);
    }
    let met = match s.specs.as_slice() {
        [one] => spec_text(one),
        many => format!("all {} specs met at once", many.len()),
    };
    out += &format!(
        "headline: yield P({}) = {:.5}  [{:.5}, {:.5}] (95 %), required {}: {}\n",
        met,
        s.joint.yield_,
        s.joint.yield_lo,
        s.joint.yield_hi,
        s.probability,
        if s.pass { "PASS" } else { "FAIL" }
    );
    out += &auto_line(s.auto.as_ref());
    if let Some(lot) = &s.lot {
        out += &lot_line(lot, s.samples, s.probability);
    }
    let (headers, spec_rows) = spec_cells(s);
    out += "\neach spec alone: its band-worst metric over its band, in its unit\n";
    let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
    out += &table(&headers, &spec_rows);
    out += "\n\n";
    out += &failures_text(&s.failures);
    let take = if r.plan.specs.len() == 1 { 5 } else { 3 };
    for si in 0..r.plan.specs.len() {
        out += &worst_frequencies(r, si, take, s.probability);
    }
    out
}

/// Where the noise's share of e's variance is largest and smallest.
pub(crate) fn noise_share_line(
    freqs: &[f64],
    n: &crate::analysis::noise_share::NoiseShare,
) -> String {
    let at = |pick: fn(f64, f64) -> bool| {
        let mut best = 0;
        for (i, &v) in n.share.iter().enumerate() {
            if pick(v, n.share[best]) {
                best = i;
            }
        }
        format!(
            "{:.1} % at {} Hz",
            100.0 * n.share[best],
            Compact(freqs[best])
        )
    };
    format!(
        "measurement noise: its share of e's variance is largest, {}, and smallest, {} \
         (the rest is the installation's; noise_share.png)\n\n",
        at(|v, b| v > b),
        at(|v, b| v < b)
    )
}

/// What the lot's spread did to the loops: every sample stable, or how many
/// were not (and so failed).
pub(crate) fn lot_line(
    lot: &crate::analysis::monte_carlo::LotSummary,
    samples: u64,
    probability: f64,
) -> String {
    let verb = if lot.parameters.len() == 1 {
        "varies"
    } else {
        "vary"
    };
    let what = format!("lot: {} {verb}", lot.parameters.join(", "));
    if lot.unstable == 0 {
        return format!("{what}; every sample's closed loop is stable\n");
    }
    let mut out = format!(
        "{what}; {} of {} samples ({:.3} %) have an unstable closed loop: they fail \
         every spec and are left out of the quantiles\n",
        thousands(lot.unstable),
        thousands(samples),
        lot.unstable_fraction * 100.0
    );
    if lot.unstable_fraction > 1.0 - probability {
        out += &format!(
            "  the unstable units alone keep every yield below {:.5}, under the required {probability}: \
             no installation tolerance can meet the spec; narrow the lot's spread or change its loop\n",
            1.0 - lot.unstable_fraction
        );
    }
    out
}

/// "Of 1 204 failing samples, complex: 1 180 through phi, 24 through tau".
pub fn failures_text(f: &Failures) -> String {
    if f.failing == 0 {
        return "no sample fails\n".into();
    }
    let mut out = format!("of {} failing samples", thousands(f.failing));
    if f.attributed < f.failing {
        out += &format!(" (the first {} attributed)", thousands(f.attributed));
    }
    out += ", the factor whose removal helps most at the sample's worst frequency:\n";
    for spec in f.by_spec.iter().filter(|s| s.failing > 0) {
        let causes: Vec<String> = spec
            .causes
            .iter()
            .map(|c| format!("{} through {}", thousands(c.samples), c.cause))
            .collect();
        out += &format!(
            "  {}: {} fail, {}\n",
            spec.spec,
            thousands(spec.failing),
            causes.join(", ")
        );
    }
    out
}

/// The `take` frequencies of spec `si`'s band with the lowest yield (then the
/// highest quantile at the study's probability `p`).
pub(crate) fn worst_frequencies(r: &McResult, si: usize, take: usize, p: f64) -> String {
    let spec = &r.plan.specs[si];
    let freqs = &r.acc.specs[si].frequencies;
    let rows: Vec<Vec<String>> = crate::analysis::monte_carlo::worst_frequencies(r, si, p)
        .into_iter()
        .take(take)
        .map(|i| {
            let a = &freqs[i];
            let (y, lo, hi) = a.yield_interval();
            vec![
                crate::units::Rounded(r.plan.freqs[i]).to_string(),
                quantile_text(a.quantile_known(0.5), a.n > 0),
                quantile_text(a.quantile_known(p), a.n > 0),
                if a.n > 0 {
                    sig(a.max(), 3)
                } else {
                    "—".into()
                },
                format!("{y:.5}"),
                format!("[{lo:.5}, {hi:.5}]"),
            ]
        })
        .collect();
    let unit = if spec.metric.unit() == "1" {
        String::new()
    } else {
        format!(", {}", spec.metric.unit())
    };
    let what = if spec.name == spec.metric.name() {
        format!("{}{unit}", spec.name)
    } else {
        format!("{}: {}{unit}", spec.name, spec.metric.name())
    };
    let mut out = format!("\nworst frequencies in the band of {what}\n");
    out += &table(
        &[
            "freq Hz",
            "p50",
            &crate::units::percentile(p),
            "max",
            "yield",
            "95 % interval",
        ],
        &rows,
    );
    out
}

/// "drift ≤ 2 deg/h over 10–100 Hz", "absolute ≤ 0.005 (0.25 deg/s) over 10–100 Hz".
pub(crate) fn spec_text(p: &SpecSummary) -> String {
    format!(
        "{} ≤ {} over {}–{} Hz",
        p.name,
        crate::output::limit_text(p.max_error, &p.metric_unit, p.max_error_deg_s),
        Compact(p.band_hz[0]),
        Compact(p.band_hz[1])
    )
}
