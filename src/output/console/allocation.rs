//! An allocation's tolerance table and its conclusion in words, for the console
//! and the report's page.

use super::display_unit;
use super::monte_carlo::{auto_line, lot_line, spec_text};
use super::table;
use crate::analysis::allocation::AllocationReport;
use crate::units::sig;

/// A Sobol' index as the printed tables show it: its interval clipped to
/// [0, 1] (the bootstrap may leave it), and "< X" when it cannot be told from
/// zero (its interval reaches 0) or lies below `resolution`, the typical 95 %
/// half-width of the indices beside it: noise is not printed as a value.
pub fn printed_index(v: f64, lo: f64, hi: f64, resolution: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    let (lo, hi) = (lo.clamp(0.0, 1.0), hi.clamp(0.0, 1.0));
    if lo <= 0.0 || v < resolution {
        return format!("< {}", sig(hi.max(resolution).max(1e-12), 1));
    }
    format!(
        "{} [{}, {}]",
        sig(v.clamp(0.0, 1.0), 2),
        sig(lo, 2),
        sig(hi, 2)
    )
}

/// The printed tolerance table: per factor, its kind, the study's tolerance,
/// ST, its share, and each allocation (alone with its verification, joint,
/// weighted), in the unit people use for it.
pub fn tolerance_cells(r: &AllocationReport) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let resolutions = crate::output::tolerance::row_resolutions(&r.rows);
    // Three significant figures: the model does not know a tolerance better.
    let show = |v: f64, scale: f64| sig(v * scale, 3);
    let limit = |v: Option<f64>, bounded: bool, scale: f64| match v {
        None => "unreachable".to_string(),
        Some(v) if !bounded => format!("> {}", show(v, scale)),
        Some(v) => show(v, scale),
    };
    let rows: Vec<Vec<String>> = r
        .rows
        .iter()
        .zip(&r.plan.random)
        .zip(&resolutions)
        .map(|((row, f), &resolution)| {
            let (unit, scale) = display_unit(f.factor);
            vec![
                format!("{} [{unit}]", row.factor),
                row.tolerance_kind.clone(),
                // A half-width or 3σ is about the centre (τ uniform on 0–20 µs:
                // 10 ± 10 µs); a distance's largest value is from zero.
                if row.tolerance_kind == "max" {
                    "-".into()
                } else {
                    show(f.distribution.center(), scale)
                },
                show(row.study_tolerance, scale),
                printed_index(row.st, row.st_lo, row.st_hi, resolution),
                if row.st >= resolution && row.st_lo > 0.0 {
                    sig(row.contribution_pct, 2)
                } else {
                    "≈ 0".into()
                },
                limit(row.max_tolerance_alone, row.alone_bounded, scale),
                match row.verified_yield_lo {
                    None => "-".into(),
                    Some(lo) => format!("{lo:.4}{}", if row.verified { " ok" } else { " NO" }),
                },
                limit(row.tolerance_joint, true, scale),
                limit(row.tolerance_weighted, true, scale),
            ]
        })
        .collect();
    let headers = vec![
        "factor",
        "kind",
        "centre",
        "study",
        "ST [95 %]",
        "share %",
        "alone",
        "alone: yield lo",
        "joint",
        "weighted",
    ];
    (headers, rows)
}

pub fn allocation_report(r: &AllocationReport) -> String {
    let s = &r.summary;
    let a = &s.allocation;
    let specs: Vec<String> = s.specs.iter().map(spec_text).collect();
    let mut out = format!(
        "{}: {} with probability {} ({} backend, {})\n",
        s.study,
        specs.join(" and "),
        s.probability,
        s.backend,
        s.adapter.name
    );
    out += &format!(
        "at the study's tolerances: joint yield {:.5} [{:.5}, {:.5}] over {} samples\n",
        s.baseline_joint.yield_,
        s.baseline_joint.yield_lo,
        s.baseline_joint.yield_hi,
        s.baseline_samples
    );
    out += &auto_line(s.baseline_auto.as_ref());
    if let Some(lot) = &s.baseline_lot {
        out += &lot_line(lot, s.baseline_samples, s.probability);
    }
    for c in &s.correlations {
        out += &format!(
            "correlated: {}, {} asked {} (normal scores); the samples' rank correlation {:.3}\n",
            c.pair[0],
            c.pair[1],
            crate::units::plain(c.asked),
            c.rank
        );
    }
    let mut groups: Vec<&str> = r
        .summary
        .table
        .iter()
        .map(|row| row.sobol_input.as_str())
        .filter(|g| g.contains(" + "))
        .collect();
    let mut seen = Vec::new();
    groups.retain(|g| {
        let first = !seen.contains(g);
        seen.push(*g);
        first
    });
    if !groups.is_empty() {
        out += &format!(
            "Sobol' indices assume independent inputs: {} indexed as one input each \
             (each member shows its group's S1 and ST)\n",
            groups.join("; ")
        );
    }
    out += "\n";
    let (headers, rows) = tolerance_cells(r);
    out += &table(&headers, &rows);
    out += "\nkind: what every tolerance of the row is: ± a half-width or 3σ about the centre, or the \
            max of a distance (from zero); \
            alone: each factor's largest tolerance with the others at the study's, \
            verified on new samples (its 95 % lower yield bound); \
            \"> X\": the spec sets no limit up to X, the end of the model's range of validity";
    out += &format!("\nS1, ST: of {}", s.sensitivity_of);
    if s.specs.len() > 1 {
        let of: Vec<String> = r
            .rows
            .iter()
            .map(|row| format!("{} {}", row.factor, row.indices_of))
            .collect();
        out += &format!(" ({})", of.join(", "));
    }
    if r.plan.noise.is_some() {
        // One ST per Sobol' input (a correlated group's members repeat it).
        let mut inputs: Vec<(&str, f64)> = Vec::new();
        for row in &r.rows {
            if !inputs.iter().any(|(g, _)| *g == row.sobol_input) {
                inputs.push((&row.sobol_input, row.st));
            }
        }
        let total: f64 = inputs.iter().map(|(_, st)| st).sum();
        out += &format!(
            "\nmeasurement noise: common to the pick-and-freeze matrices, so no factor's; \
             the factors' ST sum to {}, and the rest of the variance is the noise's \
             (alone or with the factors); share %: of the factors' part",
            crate::units::sig(total, 2)
        );
    }
    // A spec met with a wide margin still shares out its variance: say that its
    // factors' shares are of what moves it, not of what threatens it.
    for spec in &s.specs {
        let Some(q) = spec.band_worst.p_study.filter(|&q| q > 0.0) else {
            continue;
        };
        let margin = spec.max_error / q;
        let indexed: Vec<&str> = r
            .rows
            .iter()
            .filter(|row| row.indices_of == spec.name && row.contribution_pct >= 1.0)
            .map(|row| row.factor.as_str())
            .collect();
        if margin >= 3.0 && !indexed.is_empty() {
            out += &format!(
                "\n{} is met with a margin of {}× (its {} is {} against {}): the shares of \
                 {} are of what moves its error, not of what threatens the spec",
                spec.name,
                sig(margin, 2),
                crate::units::percentile(s.probability),
                sig(q, 3),
                crate::units::Rounded(spec.max_error),
                indexed.join(", ")
            );
        }
    }
    let verdict = |v: &Option<crate::analysis::allocation::Verification>| match v {
        Some(v) => format!(
            "yield {:.5} [{:.5}, {:.5}] over {} new samples: {}",
            v.yield_,
            v.yield_lo,
            v.yield_hi,
            v.samples,
            if v.verified {
                "verified"
            } else {
                "NOT verified"
            }
        ),
        None => "not reachable".into(),
    };
    out += "\n";
    out += &format!(
        "\njoint: every allocated tolerance × {}{}; {}\n",
        sig(a.joint.scale, 3),
        if a.joint.bounded {
            ""
        } else {
            " (the spec still holds there: max_relax or a factor's range of validity stopped the search)"
        },
        verdict(&a.verify_joint)
    );
    let weights: Vec<String> = r
        .plan
        .random
        .iter()
        .zip(&a.weights)
        .zip(&a.allocated)
        .filter(|(_, &on)| on)
        .map(|((f, w), _)| format!("{} {w}", f.factor.key()))
        .collect();
    out += &format!(
        "cost-weighted (weights: {}): {}\n",
        weights.join(", "),
        verdict(&a.verify_weighted)
    );
    if let Some(t) = &a.dwell_trade {
        out += &trade_text(r, t, &verdict(&t.verify));
    }
    if s.specs.len() > 1 {
        out += &spec_indices(r);
    }
    let Some(l) = &s.linearized else {
        out += if r.plan.correction.is_some() {
            "linearized: the closed forms cover the direct reduction only"
        } else {
            "linearized: no complex spec to compare the closed forms with"
        };
        return out;
    };
    out += &format!(
        "linearized: worst case {:.4} at {} Hz vs Monte Carlo max {:.4} (×{:.2}); RSS {:.4} at {} Hz vs Monte Carlo {} {:.4} (×{:.2})",
        l.worst_case,
        crate::units::sig(l.worst_case_frequency_hz, 4),
        l.monte_carlo_max,
        l.worst_case / l.monte_carlo_max,
        l.rss,
        crate::units::sig(l.rss_frequency_hz, 4),
        crate::units::percentile(s.probability),
        l.monte_carlo_quantile,
        l.rss / l.monte_carlo_quantile
    );
    out
}

/// Each spec's total index ST of its band-worst metric, factor by factor.
/// The tolerance–dwell trade's rungs as a table, and its choice verified.
pub fn trade_cells(
    r: &AllocationReport,
    t: &crate::analysis::allocation::DwellTrade,
) -> (Vec<String>, Vec<Vec<String>>) {
    let allocated: Vec<usize> = (0..r.plan.random.len())
        .filter(|&i| r.summary.allocation.allocated[i])
        .collect();
    let mut headers: Vec<String> = ["dwell ×", "duration", "Σ w ln T", "objective"]
        .map(String::from)
        .to_vec();
    for &i in &allocated {
        let f = r.plan.random[i].factor;
        headers.push(format!("{} [{}]", f.key(), display_unit(f).0));
    }
    headers.push(String::new());
    let rows = t
        .rungs
        .iter()
        .enumerate()
        .map(|(k, rung)| {
            let met = rung.tolerance_value.is_finite();
            let mut cells = vec![
                crate::units::plain(rung.dwell_scale),
                crate::units::duration(rung.duration_s),
                if met {
                    sig(rung.tolerance_value, 4)
                } else {
                    "unreachable".into()
                },
                if met {
                    sig(rung.objective, 4)
                } else {
                    "-".into()
                },
            ];
            for &i in &allocated {
                let scale = display_unit(r.plan.random[i].factor).1;
                cells.push(if met {
                    sig(rung.tolerances[i] * scale, 3)
                } else {
                    "-".into()
                });
            }
            cells.push(
                match (k == t.chosen, rung.dwell_scale == 1.0) {
                    (true, true) => "chosen (the study's dwell)",
                    (true, false) => "chosen",
                    (false, true) => "the study's dwell",
                    (false, false) => "",
                }
                .into(),
            );
            cells
        })
        .collect();
    (headers, rows)
}

fn trade_text(
    r: &AllocationReport,
    t: &crate::analysis::allocation::DwellTrade,
    verdict: &str,
) -> String {
    let (headers, rows) = trade_cells(r, t);
    let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
    let best = &t.rungs[t.chosen];
    let k = best.dwell_scale.log2().round() as i32;
    let edge = if k == crate::analysis::allocation::TRADE_SCALES.1 {
        " (the ladder's longest dwell: a longer one may pay more)"
    } else if k == crate::analysis::allocation::TRADE_SCALES.0 {
        " (the ladder's shortest dwell: a shorter one may pay more)"
    } else {
        ""
    };
    format!(
        "\ntolerance–dwell trade: the cost-weighted tolerances at every dwell × 2^k, \
         maximizing Σ w ln T − {}·(duration in s)\n{}\nchosen: every dwell × {}{edge}, the \
         test {}: {verdict}\n",
        sig(t.weight_per_s, 3),
        table(&headers, &rows),
        crate::units::plain(best.dwell_scale),
        crate::units::duration(best.duration_s),
    )
}

pub(crate) fn spec_indices(r: &AllocationReport) -> String {
    let s = &r.summary;
    let mut header = vec!["factor".to_string()];
    header.extend(s.sensitivity.iter().map(|o| format!("ST {}", o.output)));
    let rows: Vec<Vec<String>> = r
        .plan
        .random
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut row = vec![f.factor.key().to_string()];
            row.extend(s.sensitivity.iter().map(|o| {
                let e = &o.factors[i].indices;
                let resolution = crate::output::tolerance::resolution(
                    o.factors.iter().map(|f| (f.indices.st_lo, f.indices.st_hi)),
                );
                if e.st.is_finite() {
                    printed_index(e.st, e.st_lo, e.st_hi, resolution)
                } else {
                    "undefined".into()
                }
            }));
            row
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    format!(
        "\ntotal indices by spec (its band-worst metric) and of the joint failure \
         (undefined where no sample fails; noisy where few do; \"< X\": below what the \
         estimate resolves)\n{}\n",
        table(&header, &rows)
    )
}
