//! The files of a dwell study: the plan per frequency, a JSON summary, the
//! figure of dwell and noise against frequency, and the console's account.

use super::plots::{self, Figure, Panel, Series};
use super::table::{Column, Table};
use crate::analysis::dwell::DwellPlan;
use crate::analysis::provenance::{Provenance, PARQUET_KEY};
use crate::error::Result;
use crate::study::Study;
use crate::units::sig;
use std::path::Path;

pub const FILES: [&str; 3] = ["dwell_plan.parquet", "dwell_plan.json", "dwell.png"];

pub const FIGURE_CAPTIONS: [(&str, &str); 1] = [(
    FILES[2],
    "The planned dwell at each frequency against the study's (top), and the \
     measurement noise σ/|W_y0| it leaves (bottom): long where |W_y0| is small.",
)];

/// What dwell_plan.json holds: the plan and the study it answers.
#[derive(serde::Serialize)]
struct Summary<'a> {
    study: &'a str,
    #[serde(flatten)]
    plan: &'a DwellPlan,
    provenance: Provenance,
}

pub fn write(dir: &Path, study: &Study, plan: &DwellPlan) -> Result<()> {
    let provenance = Provenance::of(study, None);
    let mut t = Table::new();
    let f64s = |v: &[f64]| Column::F64(v.to_vec());
    t.push("freq_hz", "Hz", f64s(&plan.freq_hz))
        .push("dwell_s", "s", f64s(&plan.dwell_s))
        .push(
            "periods",
            "1",
            Column::F64(
                plan.freq_hz
                    .iter()
                    .zip(&plan.dwell_s)
                    .map(|(f, t)| (f * t).round())
                    .collect(),
            ),
        )
        .push("study_dwell_s", "s", f64s(&plan.study_dwell_s))
        .push("noise_relative", "1", f64s(&plan.noise_relative))
        .push(
            "in_band",
            "1",
            Column::F64(plan.in_band.iter().map(|&b| b as u8 as f64).collect()),
        );
    t.with_metadata(PARQUET_KEY, provenance.for_tables())
        .write_parquet(&dir.join(FILES[0]))?;
    super::files::write_json(
        &dir.join(FILES[1]),
        &Summary {
            study: &study.name,
            plan,
            provenance,
        },
    )?;
    plots::draw(&dir.join(FILES[2]), &figure(study, plan))
}

fn figure(study: &Study, plan: &DwellPlan) -> Figure {
    let points = |v: &[f64]| -> Vec<(f64, f64)> {
        plan.freq_hz
            .iter()
            .copied()
            .zip(v.iter().copied())
            .collect()
    };
    let dwell = Panel {
        caption: "(a) dwell".into(),
        x_label: "frequency f, Hz".into(),
        y_label: "dwell, s".into(),
        series: vec![
            Series::line("planned", points(&plan.dwell_s)),
            Series::line("the study's", points(&plan.study_dwell_s)),
        ],
        log_y: true,
        notes: vec![format!(
            "test {} s with the plan, {} s with the study's dwell (settling included)",
            sig(plan.duration_s, 4),
            sig(plan.study_duration_s, 4)
        )],
        ..Default::default()
    };
    let noise = Panel {
        caption: "(b) noise at the planned dwell".into(),
        x_label: "frequency f, Hz".into(),
        y_label: "σ / |W_y0| (each of Re, Im)".into(),
        series: vec![Series::line("planned", points(&plan.noise_relative))],
        log_y: true,
        ..Default::default()
    };
    Figure {
        title: format!("Dwell plan: {}", study.name),
        panels: vec![dwell, noise],
    }
}

/// The console's account: the verdict, the duration, the calibration dwell
/// and a short table of the plan.
pub fn text(plan: &DwellPlan) -> String {
    let v = &plan.verification;
    let mut out = format!(
        "dwell plan: test {} s ({} min) against {} s with the study's dwell; \
         joint yield {:.5} [{:.5}, {:.5}] over {} samples ({} yield runs)\n",
        sig(plan.duration_s, 4),
        sig(plan.duration_s / 60.0, 3),
        sig(plan.study_duration_s, 4),
        plan.search_yield.0,
        plan.search_yield.1,
        plan.search_yield.2,
        plan.samples,
        plan.runs
    );
    out += &format!(
        "verified on {} new samples (seed {}): yield {:.5} [{:.5}, {:.5}] against {}: {}\n",
        v.samples,
        v.seed,
        v.yield_,
        v.yield_lo,
        v.yield_hi,
        plan.probability,
        if v.verified {
            "verified"
        } else {
            "NOT verified (its lower bound is below the probability: run more samples)"
        }
    );
    for (f, t) in &plan.calibration {
        out += &format!(
            "calibration at {}: dwell {} s ({} periods)\n",
            crate::error::format_hz(*f),
            sig(*t, 4),
            (f * t).round()
        );
    }
    // At most a dozen rows: the plan's longest dwells and its ends.
    let n = plan.freq_hz.len();
    let mut rows: Vec<usize> = (0..n).collect();
    rows.sort_by(|&a, &b| plan.dwell_s[b].total_cmp(&plan.dwell_s[a]));
    rows.truncate(10);
    rows.extend([0, n - 1]);
    rows.sort_unstable();
    rows.dedup();
    out += "\n  freq Hz    dwell s  periods  study s  σ/|W_y0|\n";
    for i in rows {
        out += &format!(
            "{:>9} {:>10} {:>8} {:>8} {:>9}{}\n",
            sig(plan.freq_hz[i], 4),
            sig(plan.dwell_s[i], 4),
            (plan.freq_hz[i] * plan.dwell_s[i]).round(),
            sig(plan.study_dwell_s[i], 3),
            sig(plan.noise_relative[i], 3),
            if plan.in_band[i] {
                ""
            } else {
                "  (no spec: the study's dwell)"
            }
        );
    }
    out +=
        "(the ten longest dwells and the grid's ends; every frequency is in dwell_plan.parquet)\n";
    out
}
