//! `[[sweep]]` cases (one factor at a time, the paper's method) and `[[plot]]`s.

use super::defects::{refusal, Refusal};
use super::raw::{PlotQuantity, RawPlot, RawSweep, Q};
use super::source::Source;
use crate::error::Result;
use crate::model::factors::Factor;
use crate::sampling::distributions::Distribution;
use crate::units::Compact;

#[derive(Debug, Clone, PartialEq)]
pub struct SweepValue {
    pub si: f64,
    /// The number and unit as written, for the `value`/`value_unit` columns.
    pub number: f64,
    pub unit: String,
}

/// What a sweep case varies: a factor, the calibration frequency of the
/// axis-corrected reduction (each value its one calibration frequency), or the
/// dwell per frequency (each value a time, rounded up to whole periods; the
/// noise's σ is what it moves).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Swept {
    Factor(Factor),
    Calibration,
    Dwell,
}

impl Swept {
    pub fn key(self) -> &'static str {
        match self {
            Swept::Factor(f) => f.key(),
            Swept::Calibration => "calibration",
            Swept::Dwell => "dwell",
        }
    }

    fn kind(self) -> crate::units::Kind {
        match self {
            Swept::Factor(f) => f.kind(),
            Swept::Calibration => crate::units::Kind::Frequency,
            Swept::Dwell => crate::units::Kind::Time,
        }
    }
}

/// One factor over a list of values, with other factors as in `[defects]` plus `set`.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCase {
    pub name: String,
    pub factor: Swept,
    pub values: Vec<SweepValue>,
    pub set: Vec<(Factor, f64)>,
}

/// A value a sweep gives a factor obeys the rules every value of that factor
/// obeys wherever it is written (`defects::refusal`): d ≥ 0, 1 + κ > 0, its range.
fn obeys_factor_rules(factor: Factor, key: &str, q: &Q, si: f64, source: &Source) -> Result<()> {
    match refusal(factor, &Distribution::constant(si)) {
        None => Ok(()),
        Some(Refusal::Distribution(reason) | Refusal::Value(reason)) => {
            Err(source.invalid(Some(q.span()), key, q.get_ref(), reason))
        }
    }
}

/// `default_figures`: the study has no `[[plot]]`, so each case's name becomes
/// the file name of its figure and is held to the rule a plot's `file` obeys.
pub fn sweeps(
    raw: &[RawSweep],
    gyro: &crate::model::gyro::Gyro,
    lowest_hz: f64,
    default_figures: bool,
    source: &Source,
) -> Result<Vec<SweepCase>> {
    let mut cases: Vec<SweepCase> = Vec::new();
    for (i, s) in raw.iter().enumerate() {
        let key = format!("sweep[{i}]");
        let factor = match s.factor.get_ref().as_str() {
            "calibration" => Swept::Calibration,
            "dwell" => Swept::Dwell,
            name => Swept::Factor(Factor::from_key(name).ok_or_else(|| {
                let accepted: Vec<&str> = Factor::ALL.iter().map(|f| f.key()).collect();
                source.invalid(
                    Some(s.factor.span()),
                    &format!("{key}.factor"),
                    format!("\"{}\"", s.factor.get_ref()),
                    format!(
                        "unknown factor (accepted: {}, calibration for the \
                         axis-corrected reduction's calibration frequency, or dwell \
                         for the dwell per frequency)",
                        accepted.join(", ")
                    ),
                )
            })?),
        };
        if s.values.get_ref().is_empty() {
            return Err(source.invalid(
                Some(s.values.span()),
                &format!("{key}.values"),
                "[]",
                "needs at least one value",
            ));
        }
        let mut values = Vec::new();
        for (j, q) in s.values.get_ref().iter().enumerate() {
            let at = format!("{key}.values[{j}]");
            let v = source.quantity(&at, q, factor.kind())?;
            match factor {
                Swept::Factor(f) => obeys_factor_rules(f, &at, q, v.si, source)?,
                Swept::Calibration => {
                    source.within(
                        Some(q.span()),
                        &at,
                        q.get_ref(),
                        v.si,
                        &crate::model::validity::FREQUENCY,
                    )?;
                    if let Some(reason) = super::reduction::calibration_refusal(gyro, &[v.si]) {
                        return Err(source.invalid(Some(q.span()), &at, q.get_ref(), reason));
                    }
                }
                // As `bench.dwell`: at least one period at the lowest frequency.
                Swept::Dwell if v.si * lowest_hz < 1.0 - 1e-9 => {
                    return Err(source.invalid(
                        Some(q.span()),
                        &at,
                        q.get_ref(),
                        format!(
                            "is shorter than one period at {} ({} s): the correlation \
                             needs whole periods",
                            crate::error::format_hz(lowest_hz),
                            crate::units::sig(1.0 / lowest_hz, 3)
                        ),
                    ));
                }
                Swept::Dwell => {}
            }
            values.push(SweepValue {
                si: v.si,
                number: v.number,
                unit: v.unit,
            });
        }
        let mut set = Vec::new();
        for (k, q) in s.set.iter().flatten() {
            let f = Factor::from_key(k).ok_or_else(|| {
                source.invalid(
                    Some(q.span()),
                    &format!("{key}.set.{k}"),
                    q.get_ref(),
                    "unknown factor",
                )
            })?;
            if Swept::Factor(f) == factor
                || matches!(factor, Swept::Factor(g) if Some(f) == g.alternative())
            {
                return Err(source.invalid(
                    Some(q.span()),
                    &format!("{key}.set.{k}"),
                    q.get_ref(),
                    "is the factor this case sweeps",
                ));
            }
            let v = source.si(&format!("{key}.set.{k}"), q, f.kind())?;
            obeys_factor_rules(f, &format!("{key}.set.{k}"), q, v, source)?;
            set.push((f, v));
        }
        let name = s
            .name
            .as_ref()
            .map_or_else(|| factor.key().to_string(), |n| n.get_ref().clone());
        let name_span = s.name.as_ref().map_or(s.factor.span(), |n| n.span());
        if default_figures {
            if let Some(why) = file_name_refusal(&format!("{name}.png")) {
                return Err(source.invalid(
                    Some(name_span),
                    &format!("{key}.name"),
                    format!("\"{name}\""),
                    format!(
                        "names the case's figure, {name}.png, written into the output \
                         directory (the study has no [[plot]]): {why}"
                    ),
                ));
            }
        }
        if cases.iter().any(|c| c.name == name) {
            return Err(source.invalid(
                Some(name_span),
                &format!("{key}.name"),
                &name,
                "two sweep cases share this name; give each a distinct `name`",
            ));
        }
        cases.push(SweepCase {
            name,
            factor,
            values,
            set,
        });
    }
    Ok(cases)
}

#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    pub file: String,
    pub title: String,
    pub quantity: PlotQuantity,
    pub cases: Vec<String>,
    pub mark_hz: Vec<f64>,
    pub mark_max: bool,
    pub log_y: bool,
}

/// The most lines one plot draws (cases × their values): more than a palette and
/// a legend can tell apart.
pub const MAX_LINES_PER_PLOT: usize = 16;
/// The most `mark_hz` values one plot prints (each line's value at each mark).
pub const MAX_MARKS_PER_PLOT: usize = 16;

pub fn plots(
    raw: &[RawPlot],
    cases: &[SweepCase],
    grid: &[f64],
    source: &Source,
    warnings: &mut Vec<String>,
) -> Result<Vec<PlotSpec>> {
    let mut out = Vec::new();
    for (i, p) in raw.iter().enumerate() {
        let key = format!("plot[{i}]");
        let file = p.file.get_ref();
        if let Some(why) = file_name_refusal(file) {
            return Err(source.invalid(
                Some(p.file.span()),
                &format!("{key}.file"),
                format!("\"{file}\""),
                format!(
                    "must be a file name ending in .png (it is written into the output \
                     directory): {why}"
                ),
            ));
        }
        let names: Vec<String> = p
            .cases
            .iter()
            .flatten()
            .map(|c| c.get_ref().clone())
            .collect();
        for c in p.cases.iter().flatten() {
            if !cases.iter().any(|s| &s.name == c.get_ref()) {
                let known: Vec<&str> = cases.iter().map(|s| s.name.as_str()).collect();
                return Err(source.invalid(
                    Some(c.span()),
                    &format!("{key}.cases"),
                    format!("\"{}\"", c.get_ref()),
                    format!("no sweep case has this name (cases: {})", known.join(", ")),
                ));
            }
        }
        let per_case = !matches!(
            p.quantity,
            PlotQuantity::TransferRatio | PlotQuantity::DynamicError
        );
        let lines: usize = cases
            .iter()
            .filter(|c| names.contains(&c.name))
            .map(|c| c.values.len())
            .sum();
        if per_case && lines > MAX_LINES_PER_PLOT {
            let span = p.cases.as_ref().and_then(|c| c.first()).map(|c| c.span());
            return Err(source.invalid(
                span,
                &format!("{key}.cases"),
                format!("{} cases", names.len()),
                format!(
                    "draw {lines} lines (cases × their values); a plot draws at most \
                     {MAX_LINES_PER_PLOT}, which its palette and legend can tell apart: \
                     split it into several plots"
                ),
            ));
        }
        if let Some(marks) = p
            .mark_hz
            .as_ref()
            .filter(|m| m.get_ref().len() > MAX_MARKS_PER_PLOT)
        {
            return Err(source.invalid(
                Some(marks.span()),
                &format!("{key}.mark_hz"),
                format!("{} values", marks.get_ref().len()),
                format!("a plot marks at most {MAX_MARKS_PER_PLOT} frequencies"),
            ));
        }
        if per_case && names.is_empty() {
            return Err(source.invalid(
                Some(p.file.span()),
                &format!("{key}.cases"),
                "(missing)",
                "an error or drift plot needs the sweep cases it draws",
            ));
        }
        if out.iter().any(|o: &PlotSpec| &o.file == file) {
            return Err(source.invalid(
                Some(p.file.span()),
                &format!("{key}.file"),
                format!("\"{file}\""),
                "two plots write the same file",
            ));
        }
        let log_y = p.log_y.as_ref().is_some_and(|l| *l.get_ref());
        if log_y && signed(p.quantity) {
            let l = p.log_y.as_ref().map(|l| l.span());
            return Err(source.invalid(
                l,
                &format!("{key}.log_y"),
                true,
                format!(
                    "{} takes negative values, which a logarithmic axis cannot show",
                    quantity_name(p.quantity)
                ),
            ));
        }
        let mark_hz = match &p.mark_hz {
            Some(marks) => marks_on_grid(marks, grid, &key, source, warnings)?,
            None => Vec::new(),
        };
        out.push(PlotSpec {
            file: file.clone(),
            title: p.title.clone().unwrap_or_else(|| default_title(p.quantity)),
            quantity: p.quantity,
            cases: names,
            mark_hz,
            mark_max: p.mark_max.unwrap_or(false),
            log_y,
        });
    }
    if raw.is_empty() {
        for c in cases {
            if c.values.len() > MAX_LINES_PER_PLOT {
                warnings.push(format!(
                    "sweep case \"{}\" has {} values, more lines than a plot can tell apart \
                     ({MAX_LINES_PER_PLOT}): it gets no default figure (its rows are in \
                     sweep.parquet); split it into cases of at most {MAX_LINES_PER_PLOT} values \
                     to draw it",
                    c.name,
                    c.values.len()
                ));
                continue;
            }
            let (title, quantity) = match c.factor {
                Swept::Dwell => (
                    format!("Noise against the dwell ({})", c.name),
                    PlotQuantity::NoiseRelative,
                ),
                _ => (
                    format!("Error from {} ({})", c.factor.key(), c.name),
                    PlotQuantity::ErrComplex,
                ),
            };
            out.push(PlotSpec {
                file: format!("{}.png", c.name),
                title,
                quantity,
                cases: vec![c.name.clone()],
                mark_hz: Vec::new(),
                mark_max: true,
                log_y: false,
            });
        }
    }
    Ok(out)
}

/// The longest figure name: the output directory holds it beside its
/// temporary `.NAME.tmp-PID.png`, and a file system's names end at 255 bytes.
pub const MAX_FILE_NAME_BYTES: usize = 200;

/// Why `file` cannot be the name of a figure inside the output directory, or
/// None: one plain name ending in .png, never a path (`/`, `\\`, `..`), a
/// hidden or temporary name, a control character, or longer than a file system
/// takes once gyrotol's temporary suffixes are added.
pub fn file_name_refusal(file: &str) -> Option<String> {
    if file.contains(['/', '\\']) {
        Some("it holds a path separator; a figure is written inside the output directory".into())
    } else if file.starts_with('.') {
        Some(
            "it starts with '.', which names a hidden file (or, with '..', the directory above)"
                .into(),
        )
    } else if let Some(c) = file.chars().find(|c| c.is_control()) {
        Some(format!("it holds the control character U+{:04X}", c as u32))
    } else if !file.ends_with(".png") || file.len() < 5 {
        Some("it does not end in .png after a name".into())
    } else if file.len() > MAX_FILE_NAME_BYTES {
        Some(format!(
            "it is {} bytes long; at most {MAX_FILE_NAME_BYTES} leave room for the temporary \
             name it is written under",
            file.len()
        ))
    } else {
        None
    }
}

/// Quantities with negative values: the magnitude and phase errors, and the
/// real and imaginary parts of W_y0 that a dynamic-error plot draws.
fn signed(q: PlotQuantity) -> bool {
    matches!(
        q,
        PlotQuantity::ErrMagnitude | PlotQuantity::ErrPhaseDeg | PlotQuantity::DynamicError
    )
}

fn quantity_name(q: PlotQuantity) -> &'static str {
    match q {
        PlotQuantity::TransferRatio => "transfer_ratio",
        PlotQuantity::DynamicError => "dynamic_error (its Re and Im panel)",
        PlotQuantity::ErrComplex => "err_complex",
        PlotQuantity::ErrMagnitude => "err_magnitude",
        PlotQuantity::ErrPhaseDeg => "err_phase_deg",
        PlotQuantity::ErrAbsolute => "err_absolute",
        PlotQuantity::DriftDegH => "drift_deg_h",
        PlotQuantity::NoiseRelative => "noise (σ / |W_y0|)",
    }
}

/// Each mark as the grid frequency it is drawn at: refused off the grid's
/// range, moved to the nearest grid point (with a warning) between points.
fn marks_on_grid(
    marks: &toml::Spanned<Vec<f64>>,
    grid: &[f64],
    key: &str,
    source: &Source,
    warnings: &mut Vec<String>,
) -> Result<Vec<f64>> {
    let (lo, hi) = (grid[0], grid[grid.len() - 1]);
    let mut out = Vec::new();
    let mut moved = Vec::new();
    for (j, &mark) in marks.get_ref().iter().enumerate() {
        let k = format!("{key}.mark_hz[{j}]");
        if !(mark >= lo && mark <= hi) {
            return Err(source.invalid(
                Some(marks.span()),
                &k,
                mark,
                format!(
                    "must be a frequency within the grid, {} to {} Hz",
                    Compact(lo),
                    Compact(hi)
                ),
            ));
        }
        let nearest = grid
            .iter()
            .copied()
            .min_by(|a, b| (a - mark).abs().total_cmp(&(b - mark).abs()))
            .unwrap_or(mark);
        // Grid points are computed (start + i·step), so "on the grid" allows rounding.
        if (nearest - mark).abs() > 1e-9 * mark {
            moved.push(format!(
                "`{k}` = {} Hz at the nearest, {} Hz",
                Compact(mark),
                Compact(nearest)
            ));
        }
        out.push(nearest);
    }
    // One warning for the plot, listing the marks moved.
    if !moved.is_empty() {
        warnings.push(format!(
            "{}: `{key}.mark_hz`: {} between grid points, drawn at the nearest grid frequency: {}",
            source.at(Some(marks.span())),
            if moved.len() == 1 {
                "1 mark lies".to_string()
            } else {
                format!("{} marks lie", moved.len())
            },
            moved.join(", ")
        ));
    }
    Ok(out)
}

fn default_title(q: PlotQuantity) -> String {
    match q {
        PlotQuantity::TransferRatio => "|W_y0 / W_xx|",
        PlotQuantity::DynamicError => "Dynamic error W_y0",
        PlotQuantity::ErrComplex => "Complex relative error |e| / |W_y0|",
        PlotQuantity::ErrMagnitude => "Magnitude error",
        PlotQuantity::ErrPhaseDeg => "Phase error",
        PlotQuantity::ErrAbsolute => "Absolute error |e| per unit input rate",
        PlotQuantity::DriftDegH => "Drift amplitude |e_drift| Ω0",
        PlotQuantity::NoiseRelative => "Measurement noise σ / |W_y0|",
    }
    .to_string()
}
