//! A comparison (`analysis::compare`) for people and programs: the console's
//! account, and `compare.parquet`, `compare.png` and `compare.html`, staged
//! and published as a run's files are.

use crate::analysis::compare::Comparison;
use crate::error::{Error, Result};
use crate::units::plain;
use std::path::Path;

/// The files a comparison writes.
pub const FILES: [&str; 3] = ["compare.parquet", "compare.png", "compare.html"];

/// The key of compare.parquet's metadata naming the two runs and their provenance.
pub const COMPARE_KEY: &str = "gyrotol.compare";

impl Comparison {
    /// The console's account.
    pub fn text(&self) -> String {
        let (a, b) = (&self.a, &self.b);
        let y = |j: (f64, f64, f64)| format!("{:.5} [{:.5}, {:.5}]", j.0, j.1, j.2);
        let verdict = |j: (f64, f64, f64), p: f64| if j.1 >= p { "PASS" } else { "FAIL" };
        let (d, lo, hi) = self.joint_difference;
        let mut out = format!(
            "A: {} ({}): joint yield {} over {} samples: {}\n\
             B: {} ({}): joint yield {} over {} samples: {}\n\
             A − B: {} (95 %, Newcombe): {}\n",
            a.study,
            a.dir.display(),
            y(a.joint),
            a.samples,
            verdict(a.joint, a.probability),
            b.study,
            b.dir.display(),
            y(b.joint),
            b.samples,
            verdict(b.joint, b.probability),
            crate::units::interval(d, lo, hi, 3),
            if self.significant() {
                if d > 0.0 {
                    "A's yield is higher, beyond chance"
                } else {
                    "B's yield is higher, beyond chance"
                }
            } else {
                "no difference beyond chance"
            }
        );
        if self.same_run {
            out += &format!(
                "note: A and B are the same run ({}): it is compared with itself, so every \
                 difference is 0\n",
                a.dir.display()
            );
        }
        // The frequency where each spec's yields differ most.
        for (name, _, _, band) in &a.specs {
            if let Some((_, f, (d, lo, hi))) = self
                .rows
                .iter()
                .filter(|r| &r.0 == name && r.2 .0.is_finite())
                .filter(|r| r.1 >= band[0] && r.1 <= band[1])
                .max_by(|x, y| x.2 .0.abs().total_cmp(&y.2 .0.abs()))
            {
                out += &format!(
                    "  {name}: largest yield difference in its band {} at {} Hz\n",
                    crate::units::interval(*d, *lo, *hi, 3),
                    plain(*f)
                );
            }
        }
        out
    }
}

/// `compare.parquet`, `compare.png` and `compare.html` into `out`.
/// `names`: what the caller calls its options, and where `out` came from.
pub fn write(
    out: &Path,
    c: &Comparison,
    force: bool,
    (names, named): (&crate::names::OptionNames, &str),
) -> Result<Vec<String>> {
    // A run's directory is replaced whole by its next run, which would carry
    // these files along as the user's, beside results they no longer describe.
    if out.join("summary.json").exists() || holds_a_run(out) {
        return Err(Error::invalid(
            names.location,
            names.out,
            out.display().to_string(),
            "is a run's results directory; write the comparison into a directory of its own \
             (the default, beside run A, is compare-A-vs-B)",
        ));
    }
    // Staged as a run's results are: the same refusals (`/`, a file, a user's
    // compare.html), all three files or none, and the earlier comparison
    // replaced only with --force.
    let files: Vec<String> = FILES.iter().map(|f| f.to_string()).collect();
    let staged = crate::output::publish::Staged::begin(out, &files, force, (named, names))?;
    let dir = staged.path().to_path_buf();
    write_files(&dir, c).map_err(crate::output::publish::as_published_error)?;
    staged.publish()?;
    Ok(files)
}

/// Whether `dir`'s manifest lists files a comparison does not write: the
/// results of a run.
fn holds_a_run(dir: &Path) -> bool {
    crate::output::publish::listed_files(dir)
        .is_some_and(|files| files.iter().any(|f| !FILES.contains(&f.as_str())))
}

/// The three files into the staging directory `out`.
fn write_files(out: &Path, c: &Comparison) -> Result<()> {
    use crate::output::plots::{Band, Figure, Level, Panel, Series};
    use crate::output::table::{Column, Table};
    let col = |f: &dyn Fn(usize) -> f64| Column::F64((0..c.rows.len()).map(f).collect());
    // The p99.73 columns' unit where every spec shares it; else per row in metric_unit.
    let first = c.a.rows.first().map_or("", |r| r.metric_unit.as_str());
    let unit = if c.a.rows.iter().all(|r| r.metric_unit == first) {
        first
    } else {
        crate::output::table::PER_ROW_UNIT
    };
    let mut t = Table::new();
    t.push(
        "spec",
        "",
        Column::Str(c.rows.iter().map(|r| r.0.clone()).collect()),
    )
    .push("freq_hz", "Hz", col(&|i| c.rows[i].1))
    .push("yield_a", "1", col(&|i| c.a.rows[i].yield_.0))
    .push("yield_b", "1", col(&|i| c.b.rows[i].yield_.0))
    .push("difference", "1", col(&|i| c.rows[i].2 .0))
    .push("difference_lo", "1", col(&|i| c.rows[i].2 .1))
    .push("difference_hi", "1", col(&|i| c.rows[i].2 .2))
    .push(
        "p99_73_a",
        unit,
        Column::F64Opt(c.a.rows.iter().map(|r| r.p99_73).collect()),
    )
    .push(
        "p99_73_b",
        unit,
        Column::F64Opt(c.b.rows.iter().map(|r| r.p99_73).collect()),
    )
    .push(
        "metric_unit",
        "",
        Column::Str(c.a.rows.iter().map(|r| r.metric_unit.clone()).collect()),
    );
    // Absolute, so that the file names its runs wherever it is read.
    let dir = |d: &Path| {
        std::fs::canonicalize(d)
            .unwrap_or_else(|_| d.to_path_buf())
            .display()
            .to_string()
    };
    let runs = serde_json::json!({
        "a": { "dir": dir(&c.a.dir), "provenance": c.a.provenance },
        "b": { "dir": dir(&c.b.dir), "provenance": c.b.provenance },
    });
    t.metadata.push((COMPARE_KEY.to_string(), runs.to_string()));
    t.write_parquet(&out.join("compare.parquet"))?;
    let panels =
        c.a.specs
            .iter()
            .map(|(name, _, _, band)| {
                let mine: Vec<&(String, f64, (f64, f64, f64))> =
                    c.rows.iter().filter(|r| &r.0 == name).collect();
                let pts = |k: usize| -> Vec<(f64, f64)> {
                    mine.iter()
                        .map(|r| (r.1, [r.2 .0, r.2 .1, r.2 .2][k]))
                        .collect()
                };
                // The y range of the band's differences: outside it the spec does not apply.
                let (lo, hi) = mine
                    .iter()
                    .filter(|r| r.1 >= band[0] && r.1 <= band[1])
                    .flat_map(|r| [r.2 .1, r.2 .2])
                    .filter(|v| v.is_finite())
                    .fold((0f64, 0f64), |(a, b), v| (a.min(v), b.max(v)));
                let pad = 0.1 * (hi - lo).max(1e-6);
                Panel {
                    caption: name.clone(),
                    x_label: "frequency f, Hz".into(),
                    y_label: "yield A − yield B".into(),
                    series: vec![Series::line("A − B", pts(0))],
                    bands: vec![Band {
                        label: "95 % interval (Newcombe)".into(),
                        lower: pts(1),
                        upper: pts(2),
                        colour: 0,
                    }],
                    levels: vec![Level {
                        label: "no difference".into(),
                        value: 0.0,
                        vertical: false,
                    }],
                    shade: Some(crate::output::plots::Shade::band(band[0], band[1])),
                    y_range: Some((lo - pad, hi + pad)),
                    notes: vec![format!(
                        "A: {}; B: {}; outside the band, differences beyond the axis are not drawn",
                        c.a.dir.display(),
                        c.b.dir.display()
                    )],
                    ..Default::default()
                }
            })
            .collect();
    let figure = Figure {
        title: "Yield difference A − B per frequency".to_string(),
        panels,
    };
    crate::output::plots::draw(&out.join("compare.png"), &figure)?;
    let png = std::fs::read(out.join("compare.png"))
        .map_err(|e| Error::output_io(out.join("compare.png"), e))?;
    let page = crate::output::html::comparison_page(&c.text(), &crate::output::html::base64(&png));
    crate::output::files::write_atomically(&out.join("compare.html"), |f| {
        std::io::Write::write_all(f, page.as_bytes())
    })
}
