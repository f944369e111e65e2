//! PNG charts with plotters, in one style for every figure: lines told apart by
//! colour (Okabe–Ito, safe for colour-blind readers) and dash, ticks a person
//! reads (1-2-5 steps, 1-2-5 decades on log axes), units on the axes, shaded
//! bands and reference levels, and the legend and notes in a strip below the
//! plot, where they cannot cover data.

mod data;
mod panel;

use super::files::via_temp;
use super::ticks;
use crate::error::Result;
pub use data::coinciding;
use data::drawable;
use panel::{draw_panel, strip_height};
use plotters::element::DashedPathElement;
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

/// Okabe & Ito's palette, yellow last (it is faint on white), then the grey
/// of what is drawn for context only (`GREY`).
pub const PALETTE: [RGBColor; 9] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
    RGBColor(240, 228, 66),  // yellow
    RGBColor(150, 150, 150), // grey
];

/// The index of the palette's grey: values outside a spec's band.
pub const GREY: usize = 8;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    Solid,
    Dashed,
    Dotted,
    Long,
    /// Points not joined: a cloud of samples.
    Points,
}

impl Dash {
    /// (dash, gap) in pixels; None for a solid line.
    fn pattern(self) -> Option<(i32, i32)> {
        match self {
            Dash::Solid | Dash::Points => None,
            Dash::Dashed => Some((9, 5)),
            Dash::Dotted => Some((2, 4)),
            Dash::Long => Some((18, 6)),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Style {
    /// Index into PALETTE.
    pub colour: usize,
    pub dash: Dash,
    pub width: u32,
}

impl Style {
    /// The n-th line of a panel: seven colours and four dashes cycle together,
    /// so 28 lines differ in both, and two lines that coincide still show both
    /// (a dashed one over a solid one).
    pub fn nth(n: usize) -> Style {
        const DASHES: [Dash; 4] = [Dash::Solid, Dash::Dashed, Dash::Dotted, Dash::Long];
        Style {
            colour: n % 7,
            dash: DASHES[n % 4],
            width: 2,
        }
    }

    fn colour(&self) -> RGBColor {
        PALETTE[self.colour % PALETTE.len()]
    }
}

#[derive(Debug, Clone, Default)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// None: the series' place in the panel picks it (`Style::nth`).
    pub style: Option<Style>,
}

impl Series {
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            style: None,
        }
    }

    pub fn styled(mut self, style: Style) -> Series {
        self.style = Some(style);
        self
    }
}

/// A region between two curves (an interval), filled in a light colour.
#[derive(Debug, Clone)]
pub struct Band {
    pub label: String,
    pub lower: Vec<(f64, f64)>,
    pub upper: Vec<(f64, f64)>,
    pub colour: usize,
}

/// A reference value drawn across the plot: a spec's level, a probability.
#[derive(Debug, Clone)]
pub struct Level {
    pub label: String,
    pub value: f64,
    /// At an x value (a vertical line) rather than a y value.
    pub vertical: bool,
}

/// A shaded span of x, such as a spec's band.
#[derive(Debug, Clone)]
pub struct Shade {
    pub label: String,
    pub from: f64,
    pub to: f64,
}

impl Shade {
    /// A spec's band of frequencies, labelled "band 10–100 Hz".
    pub fn band(from: f64, to: f64) -> Shade {
        Shade {
            label: format!(
                "band {}–{} Hz",
                crate::units::plain(from),
                crate::units::plain(to)
            ),
            from,
            to,
        }
    }
}

#[derive(Debug, Clone, Default)]
pub struct Panel {
    pub caption: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub log_x: bool,
    pub log_y: bool,
    /// Lines of text below the legend.
    pub notes: Vec<String>,
    pub bands: Vec<Band>,
    pub levels: Vec<Level>,
    pub shade: Option<Shade>,
    /// The y range to show, where the data's own would mislead (a yield near
    /// 1); values outside it are not drawn (the line breaks there).
    pub y_range: Option<(f64, f64)>,
    /// The x range to show (a panel whose lines may all be empty keeps its grid's).
    pub x_range: Option<(f64, f64)>,
}

#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
}

const WIDTH: u32 = 1000;
/// Lines of at most this many points are drawn with a marker at each.
const MARKED_POINTS: usize = 12;
const PANEL_HEIGHT: u32 = 560;
/// Legend and note lines, in pixels, and the width of a character of their font.
const LINE: u32 = 22;
const CHAR: f64 = 8.4;
const FONT_SIZE: u32 = 16;

/// Draw `figure` to `path` (PNG), via a temporary file. Lines drawn over
/// each other get a note saying so.
pub fn draw(path: &Path, figure: &Figure) -> Result<()> {
    register_font();
    let mut figure = figure.clone();
    for p in &mut figure.panels {
        let notes = coinciding(&p.series);
        p.notes.extend(notes);
    }
    let figure = &figure;
    // The file's name only: `path` is in the run's staging directory.
    let name = path
        .file_name()
        .unwrap_or(path.as_os_str())
        .to_string_lossy();
    for why in blank_panels(figure) {
        super::notice::warning(format!("{name}: {why}"));
    }
    let heights: Vec<u32> = figure
        .panels
        .iter()
        .map(|p| PANEL_HEIGHT + strip_height(p))
        .collect();
    let height = heights.iter().sum::<u32>().max(PANEL_HEIGHT) + 50;
    // The encoder picks PNG from the extension, so the temporary name ends in .png.
    via_temp(path, ".png", |tmp| render(tmp, figure, height, &heights))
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
    heights: &[u32],
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    let mut pixels = vec![0u8; 3 * WIDTH as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE)?;
        // A long title is set smaller rather than cut at the edges.
        let size = (24.0f64)
            .min((WIDTH - 40) as f64 / (0.55 * figure.title.chars().count().max(1) as f64));
        let mut rest = root.titled(&figure.title, ("sans-serif", size.max(12.0)))?;
        for (panel, &h) in figure.panels.iter().zip(heights) {
            let (area, below) = rest.split_vertically(h);
            draw_panel(&area, panel)?;
            rest = below;
        }
        root.present()?;
    }
    // Encoded here rather than by plotters, whose errors read "ImageError(IoError(Os { … }))".
    image::save_buffer_with_format(
        tmp,
        &pixels,
        WIDTH,
        height,
        image::ColorType::Rgb8,
        image::ImageFormat::Png,
    )?;
    Ok(())
}

/// What the legend shows for one entry.
enum Swatch {
    Line(Style),
    Fill(RGBAColor),
    Level,
}

#[cfg(test)]
mod tests {
    use super::data::{decimate, range, MAX_DRAWN_POINTS};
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
    fn lines_differ_in_colour_or_dash_for_28_series() {
        let styles: Vec<Style> = (0..28).map(Style::nth).collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert!(a.colour != b.colour || a.dash != b.dash);
            }
        }
        // Neighbours differ in both.
        for w in styles.windows(2) {
            assert!(w[0].colour != w[1].colour && w[0].dash != w[1].dash);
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
                    x_label: "x".into(),
                    y_label: "y".into(),
                    series: vec![Series::line(
                        "s",
                        vec![
                            (1.0, 1e308),
                            (2.0, -1e308),
                            (3.0, f64::NAN),
                            (4.0, 1e-320),
                            (5.0, 1e-300),
                        ],
                    )],
                    log_y,
                    ..Default::default()
                }],
            };
            draw(&dir.join(format!("huge-{log_y}.png")), &figure).unwrap();
        }
        assert!(started.elapsed().as_secs() < 20);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_figure_that_cannot_be_written_says_why_in_words() {
        let figure = Figure {
            title: "t".into(),
            panels: vec![Panel {
                series: vec![Series::line("s", vec![(1.0, 1.0), (2.0, 2.0)])],
                ..Default::default()
            }],
        };
        let path = std::env::temp_dir().join(format!("gyrotol-no-dir-{}", std::process::id()));
        let err = draw(&path.join("f.png"), &figure).unwrap_err().to_string();
        // The operating system's words, as std::io::Error prints them.
        assert!(err.contains("f.png") && err.contains("(os error "), "{err}");
        assert!(!err.contains("IoError") && !err.contains("Os {"), "{err}");
    }
}
