//! PNG charts with plotters: axes with units, a legend, values marked where asked.

use super::files::via_temp;
use crate::error::Result;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

pub fn register_font() {
    REGISTER.call_once(|| {
        // The font is bundled; registering it cannot fail for valid bytes.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

#[derive(Debug, Clone)]
pub struct Panel {
    pub caption: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub log_x: bool,
    pub log_y: bool,
    /// Lines of text drawn in the upper left corner.
    pub notes: Vec<String>,
}

#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
}

const WIDTH: u32 = 1000;
const PANEL_HEIGHT: u32 = 600;

/// Draw `figure` to `path` (PNG), via a temporary file.
pub fn draw(path: &Path, figure: &Figure) -> Result<()> {
    register_font();
    // The file's name only: `path` is in the run's staging directory.
    let name = path
        .file_name()
        .unwrap_or(path.as_os_str())
        .to_string_lossy();
    for why in blank_panels(figure) {
        eprintln!("warning: {name}: {why}");
    }
    let height = PANEL_HEIGHT * figure.panels.len().max(1) as u32 + 50;
    // The encoder picks PNG from the extension, so the temporary name ends in .png.
    via_temp(path, ".png", |tmp| render(tmp, figure, height))
}

/// Why a panel of `figure` draws no line: every value zero (or none positive) on
/// a logarithmic axis, such as a drift plot of a study with no drift factors.
pub fn blank_panels(figure: &Figure) -> Vec<String> {
    figure
        .panels
        .iter()
        .filter(|p| p.log_y && !p.series.is_empty())
        .filter(|p| {
            !p.series
                .iter()
                .flat_map(|s| &s.points)
                .any(|pt| drawable(pt.1, true).is_some())
        })
        .map(|p| {
            format!(
                "{}{} has no positive value to draw on its logarithmic axis \
                 (log_y = true on values that are all zero), so the plot is empty",
                p.y_label,
                if p.caption.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", p.caption)
                }
            )
        })
        .collect()
}

fn render(
    tmp: &Path,
    figure: &Figure,
    height: u32,
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(tmp, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&figure.title, ("sans-serif", 26))?;
    let areas = root.split_evenly((figure.panels.len().max(1), 1));
    for (panel, area) in figure.panels.iter().zip(areas) {
        draw_panel(&area, panel)?;
    }
    root.present()?;
    Ok(())
}

/// Values beyond this magnitude are drawn at it: a chart cannot show them, and
/// spans of two such values still fit an f64 (plotters' tick search needs a
/// finite, non-degenerate range or it does not return).
const PLOT_LIMIT: f64 = 1e300;
/// A log axis spans at most 1e-100..1e100: plotters' log ticks do not return
/// for an axis of hundreds of decades.
const LOG_FLOOR: f64 = 1e-100;
const LOG_CEILING: f64 = 1e100;

/// A finite value as it is drawn; None for what the axis cannot show.
fn drawable(v: f64, log: bool) -> Option<f64> {
    if !v.is_finite() || (log && v <= 0.0) {
        return None;
    }
    // Subnormal values would make a zero-width padded range.
    if !log && v.abs() < LOG_FLOOR {
        return Some(0.0);
    }
    Some(if log {
        v.clamp(LOG_FLOOR, LOG_CEILING)
    } else {
        v.clamp(-PLOT_LIMIT, PLOT_LIMIT)
    })
}

fn range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter_map(|v| drawable(v, log)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (if log { 1e-3 } else { 0.0 }, 1.0);
    }
    if log {
        return (lo / 1.5, hi * 1.5);
    }
    // A span too small to tick (or zero) is widened about the value.
    if hi - lo <= 1e-9 * lo.abs().max(hi.abs()) {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    let lo = if lo >= 0.0 && lo - pad < 0.0 {
        0.0
    } else {
        lo - pad
    };
    (lo, hi + pad)
}

/// Tick labels: powers of ten on a log axis, plain numbers otherwise.
pub fn tick(v: f64, log: bool) -> String {
    if log {
        format!("{v:.0e}")
    } else if v.abs() >= 1e6 {
        // Plain digits of a huge value would fill the chart.
        format!("{v:.3e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_string()
        }
    }
}

/// The most points a line is drawn with: far more than the figure has pixel
/// columns, so a longer line drawn from its extremes looks the same.
pub const MAX_DRAWN_POINTS: usize = 4000;

/// At most `max` points of a line (x ascending), the same to the eye: the line is
/// cut into `max / 2` runs and each run keeps its lowest and highest point, in
/// order, so no peak or dip is lost. A line of at most `max` points is kept whole.
pub fn decimate(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 4 {
        return points.to_vec();
    }
    let runs = max / 2;
    let mut out = Vec::with_capacity(max + 2);
    for r in 0..runs {
        let run = &points[r * points.len() / runs..(r + 1) * points.len() / runs];
        let finite = |p: &&(f64, f64)| p.1.is_finite();
        let lo = run
            .iter()
            .enumerate()
            .filter(|(_, p)| finite(p))
            .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
        let hi = run
            .iter()
            .enumerate()
            .filter(|(_, p)| finite(p))
            .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
        match (lo, hi) {
            (Some((i, a)), Some((j, b))) if i < j => out.extend([*a, *b]),
            (Some((i, a)), Some((j, b))) if i > j => out.extend([*b, *a]),
            (Some((_, a)), _) => out.push(*a),
            _ => out.extend(run.first().copied()),
        }
    }
    if let (Some(&last), Some(&end)) = (out.last(), points.last()) {
        if last != end {
            out.push(end);
        }
    }
    out
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
) -> std::result::Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let xs = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1));
    let (x0, x1) = range(xs, panel.log_x);
    let (y0, y1) = range(ys, panel.log_y);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(90);
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart;
            let log_x = panel.log_x;
            let log_y = panel.log_y;
            chart
                .configure_mesh()
                .x_label_formatter(&|v: &f64| tick(*v, log_x))
                .y_label_formatter(&|v: &f64| tick(*v, log_y))
                .x_desc(&panel.x_label)
                .y_desc(&panel.y_label)
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 18))
                .draw()?;
            for (i, s) in panel.series.iter().enumerate() {
                let color = Palette99::pick(i).to_rgba();
                chart
                    .draw_series(LineSeries::new(
                        decimate(&s.points, MAX_DRAWN_POINTS)
                            .into_iter()
                            .filter_map(|p| {
                                Some((drawable(p.0, panel.log_x)?, drawable(p.1, panel.log_y)?))
                            }),
                        color.stroke_width(2),
                    ))?
                    .label(&s.label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 16))
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }};
    }
    match (panel.log_x, panel.log_y) {
        (false, false) => finish!(builder.build_cartesian_2d(x0..x1, y0..y1)?),
        (false, true) => finish!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?),
        (true, false) => finish!(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?),
        (true, true) => {
            finish!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?)
        }
    }
    for (i, note) in panel.notes.iter().enumerate() {
        area.draw(&Text::new(
            note.clone(),
            (120, 60 + 22 * i as i32),
            ("sans-serif", 16).into_font().color(&BLACK),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes_and_order() {
        let line: Vec<(f64, f64)> = (0..100_000)
            .map(|i| {
                (
                    i as f64,
                    if i == 54_321 {
                        9.0
                    } else {
                        (i as f64 * 0.01).sin()
                    },
                )
            })
            .collect();
        let d = decimate(&line, MAX_DRAWN_POINTS);
        assert!(d.len() <= MAX_DRAWN_POINTS + 1, "{}", d.len());
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(d.contains(&(54_321.0, 9.0)));
        assert_eq!(d.first(), line.first());
        assert_eq!(d.last(), line.last());
        let min = line.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert!(d.iter().any(|p| p.1 == min));
        assert_eq!(decimate(&line[..10], MAX_DRAWN_POINTS), line[..10].to_vec());
    }

    #[test]
    fn ranges_stay_finite_and_non_degenerate() {
        let cases: [&[f64]; 6] = [
            &[1e308, -1e308],
            &[f64::MAX, 0.0, f64::NAN, f64::INFINITY],
            &[5e-324, 5e-324],
            &[1.0, 1.0 + 1e-15],
            &[],
            &[0.0, 0.0],
        ];
        for values in cases {
            for log in [false, true] {
                let (lo, hi) = range(values.iter().copied(), log);
                assert!(
                    lo.is_finite() && hi.is_finite() && hi > lo,
                    "{values:?} {log}: {lo} {hi}"
                );
                assert!((hi - lo).is_finite(), "{values:?}");
                assert!(!log || lo > 0.0, "{values:?}: {lo} {hi}");
            }
        }
    }

    #[test]
    fn a_figure_of_huge_values_is_drawn_promptly() {
        let dir = std::env::temp_dir().join(format!("gyrotol-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let started = std::time::Instant::now();
        for log_y in [false, true] {
            let figure = Figure {
                title: "huge".into(),
                panels: vec![Panel {
                    caption: String::new(),
                    x_label: "x".into(),
                    y_label: "y".into(),
                    series: vec![Series {
                        label: "s".into(),
                        points: vec![
                            (1.0, 1e308),
                            (2.0, -1e308),
                            (3.0, f64::NAN),
                            (4.0, 1e-320),
                            (5.0, 1e-300),
                        ],
                    }],
                    log_x: false,
                    log_y,
                    notes: vec![],
                }],
            };
            draw(&dir.join(format!("huge-{log_y}.png")), &figure).unwrap();
        }
        assert!(started.elapsed().as_secs() < 20);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
