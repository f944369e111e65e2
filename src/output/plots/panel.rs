//! One panel drawn: its axes with their ticks, its series, bands and levels,
//! and the strip below it with the legend and the notes.

use super::data::{decimate, drawable, range, MAX_DRAWN_POINTS};
use super::ticks::{self, Ticks};
use super::*;

pub(super) fn legend(panel: &Panel) -> Vec<(String, Swatch)> {
    let mut out: Vec<(String, Swatch)> = panel
        .series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.label.is_empty())
        .map(|(i, s)| {
            (
                s.label.clone(),
                Swatch::Line(s.style.unwrap_or(Style::nth(i))),
            )
        })
        .collect();
    for b in &panel.bands {
        out.push((b.label.clone(), Swatch::Fill(band_colour(b.colour))));
    }
    for l in &panel.levels {
        out.push((l.label.clone(), Swatch::Level));
    }
    if let Some(s) = &panel.shade {
        out.push((s.label.clone(), Swatch::Fill(SHADE)));
    }
    out.retain(|(label, _)| !label.is_empty());
    out
}

pub(super) const SHADE: RGBAColor = RGBAColor(120, 120, 120, 0.13);

pub(super) fn band_colour(i: usize) -> RGBAColor {
    PALETTE[i % PALETTE.len()].mix(0.22)
}

/// Where each legend entry goes in the strip: (x, row), flowing left to right
/// and wrapping at the figure's width; and the number of rows.
pub(super) fn legend_layout(entries: &[(String, Swatch)]) -> (Vec<(i32, i32)>, u32) {
    let (left, right) = (100, WIDTH as i32 - 20);
    let (mut x, mut row) = (left, 0);
    let mut at = Vec::with_capacity(entries.len());
    for (label, _) in entries {
        let w = (64.0 + CHAR * label.chars().count() as f64) as i32;
        if x > left && x + w > right {
            x = left;
            row += 1;
        }
        at.push((x, row));
        x += w;
    }
    let rows = if entries.is_empty() {
        0
    } else {
        row as u32 + 1
    };
    (at, rows)
}

pub(super) fn strip_height(panel: &Panel) -> u32 {
    let (_, rows) = legend_layout(&legend(panel));
    10 + LINE * (rows + wrapped(&panel.notes).len() as u32)
}

/// The notes, each wrapped at words to the strip's width.
pub(super) fn wrapped(notes: &[String]) -> Vec<String> {
    let width = ((WIDTH - 120) as f64 / CHAR) as usize;
    let mut out = Vec::new();
    for note in notes {
        let mut line = String::new();
        for word in note.split(' ') {
            if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
                out.push(std::mem::take(&mut line));
                line.push_str("    ");
            } else if !line.is_empty() && !line.ends_with("    ") {
                line.push(' ');
            }
            line.push_str(word);
        }
        out.push(line);
    }
    out
}

/// An axis in the coordinates it is drawn in: log10 of the value on a log axis.
pub(super) struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
    ticks: Ticks,
}

impl Axis {
    fn new(lo: f64, hi: f64, log: bool) -> Axis {
        let ticks = if log {
            ticks::log(lo, hi)
        } else {
            ticks::linear(lo, hi)
        };
        let t = |v: f64| if log { v.log10() } else { v };
        Axis {
            log,
            lo: t(lo),
            hi: t(hi),
            ticks,
        }
    }

    fn at(&self, v: f64) -> Option<f64> {
        let v = drawable(v, self.log)?;
        Some(if self.log { v.log10() } else { v })
    }

    fn keyed(&self) -> ticks::Keyed {
        ticks::Keyed {
            lo: self.lo,
            hi: self.hi,
            keys: self
                .ticks
                .values
                .iter()
                .map(|&v| if self.log { v.log10() } else { v })
                .collect(),
        }
    }

    fn label(&self, t: f64) -> String {
        // The tick nearest the coordinate plotters asks about.
        let v = if self.log { 10f64.powf(t) } else { t };
        self.ticks.label_of(v)
    }
}

pub(super) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
) -> std::result::Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let entries = legend(panel);
    let strip = strip_height(panel);
    let (chart_area, strip_area) = area.split_vertically(area.dim_in_pixel().1 - strip);
    let xs = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .chain(panel.bands.iter().flat_map(|b| b.lower.iter().map(|p| p.0)))
        .chain(panel.levels.iter().filter(|l| l.vertical).map(|l| l.value));
    let ys = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(
            panel
                .bands
                .iter()
                .flat_map(|b| b.lower.iter().chain(&b.upper).map(|p| p.1)),
        )
        .chain(panel.levels.iter().filter(|l| !l.vertical).map(|l| l.value));
    let (x0, x1) = match panel.x_range {
        Some(r) if r.1 > r.0 && (!panel.log_x || r.0 > 0.0) => r,
        _ => range(xs, panel.log_x),
    };
    let (y0, y1) = match panel.y_range {
        Some(r) if r.1 > r.0 && (!panel.log_y || r.0 > 0.0) => r,
        _ => range(ys, panel.log_y),
    };
    let (x, y) = (
        Axis::new(x0, x1, panel.log_x),
        Axis::new(y0, y1, panel.log_y),
    );
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&panel.caption, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(x.keyed(), y.keyed())?;
    chart
        .configure_mesh()
        .x_label_formatter(&|t: &f64| x.label(*t))
        .y_label_formatter(&|t: &f64| y.label(*t))
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", FONT_SIZE))
        .axis_desc_style(("sans-serif", 17))
        .draw()?;
    if let Some(s) = &panel.shade {
        if let (Some(a), Some(b)) = (x.at(s.from), x.at(s.to)) {
            let (a, b) = (a.clamp(x.lo, x.hi), b.clamp(x.lo, x.hi));
            chart.draw_series(std::iter::once(Rectangle::new(
                [(a, y.lo), (b, y.hi)],
                SHADE.filled(),
            )))?;
        }
    }
    for b in &panel.bands {
        // Runs of x where the interval meets the y range: a polygon each,
        // clamped to the range; where it lies wholly outside, nothing.
        let mut runs: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new()];
        for (l, u) in b.lower.iter().zip(&b.upper) {
            match (x.at(l.0), y.at(l.1), y.at(u.1)) {
                (Some(t), Some(lo), Some(hi)) if hi >= y.lo && lo <= y.hi => runs
                    .last_mut()
                    .expect("one run at least")
                    .push((t, lo.max(y.lo), hi.min(y.hi))),
                _ => runs.push(Vec::new()),
            }
        }
        for run in runs.into_iter().filter(|r| r.len() >= 2) {
            let outline: Vec<(f64, f64)> = run
                .iter()
                .map(|p| (p.0, p.2))
                .chain(run.iter().rev().map(|p| (p.0, p.1)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(
                outline,
                band_colour(b.colour).filled(),
            )))?;
        }
    }
    for (i, s) in panel.series.iter().enumerate() {
        let style = s.style.unwrap_or(Style::nth(i));
        let colour = style.colour().stroke_width(style.width);
        // The line breaks where a value leaves the y range (or cannot be drawn).
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for p in decimate(&s.points, MAX_DRAWN_POINTS) {
            match (x.at(p.0), y.at(p.1)) {
                (Some(u), Some(v)) if v >= y.lo - 1e-12 && v <= y.hi + 1e-12 => {
                    runs.last_mut().expect("one run at least").push((u, v))
                }
                _ => runs.push(Vec::new()),
            }
        }
        // A line of a few points (a grid of a few frequencies) marks them, so
        // that the straight lines between are not read as evaluated; a step
        // outline (x repeated at each edge) is left as it is.
        let sparse =
            s.points.len() <= MARKED_POINTS && s.points.windows(2).all(|w| w[0].0 < w[1].0);
        if sparse {
            let dots: Vec<(f64, f64)> = runs.iter().flatten().copied().collect();
            chart.draw_series(
                dots.into_iter()
                    .map(|p| Circle::new(p, 4, style.colour().filled())),
            )?;
        }
        if style.dash == Dash::Points {
            let dots: Vec<(f64, f64)> = runs.into_iter().flatten().collect();
            chart.draw_series(
                dots.into_iter()
                    .map(|p| Circle::new(p, 1, style.colour().mix(0.5).filled())),
            )?;
            continue;
        }
        for points in runs.into_iter().filter(|r| !r.is_empty()) {
            match style.dash.pattern() {
                // Segment by segment: plotters joins a thick polyline with miters,
                // and at a sharp spike the miter's tip reaches far past the
                // point, out of the panel (noisy yield differences).
                None if points.len() > 1 => {
                    for pair in points.windows(2) {
                        chart.draw_series(LineSeries::new(pair.iter().copied(), colour))?;
                    }
                }
                None => {
                    chart.draw_series(LineSeries::new(points, colour))?;
                }
                Some((on, off)) => {
                    chart.draw_series(DashedLineSeries::new(points, on, off, colour))?;
                }
            }
        }
    }
    for l in &panel.levels {
        let style = BLACK.stroke_width(2);
        let line = if l.vertical {
            x.at(l.value).map(|v| vec![(v, y.lo), (v, y.hi)])
        } else {
            y.at(l.value).map(|v| vec![(x.lo, v), (x.hi, v)])
        };
        if let Some(line) = line {
            chart.draw_series(DashedLineSeries::new(line, 12, 6, style))?;
        }
    }
    draw_strip(&strip_area, &entries, &panel.notes)
}

/// The legend, in columns, then the notes, below the plot.
pub(super) fn draw_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(String, Swatch)],
    notes: &[String],
) -> std::result::Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", FONT_SIZE).into_font().color(&BLACK);
    let (at, rows) = legend_layout(entries);
    let left = 100;
    for ((label, swatch), &(x, row)) in entries.iter().zip(&at) {
        let y = 8 + row * LINE as i32 + LINE as i32 / 2;
        match swatch {
            Swatch::Line(s) => {
                let style = s.colour().stroke_width(s.width.max(2) + 1);
                let path = vec![(x, y), (x + 32, y)];
                if s.dash == Dash::Points {
                    for dx in [4, 12, 20, 28] {
                        area.draw(&Circle::new((x + dx, y), 2, s.colour().filled()))?;
                    }
                    area.draw(&Text::new(label.clone(), (x + 40, y - 9), font.clone()))?;
                    continue;
                }
                match s.dash.pattern() {
                    None => area.draw(&PathElement::new(path, style))?,
                    Some((on, off)) => area.draw(&DashedPathElement::new(path, on, off, style))?,
                }
            }
            Swatch::Fill(c) => {
                area.draw(&Rectangle::new([(x, y - 7), (x + 32, y + 7)], c.filled()))?
            }
            Swatch::Level => area.draw(&DashedPathElement::new(
                vec![(x, y), (x + 32, y)],
                12,
                6,
                BLACK.stroke_width(2),
            ))?,
        }
        area.draw(&Text::new(label.clone(), (x + 40, y - 9), font.clone()))?;
    }
    let rows = rows as i32;
    for (i, note) in wrapped(notes).iter().enumerate() {
        let y = 8 + (rows + i as i32) * LINE as i32 + 2;
        area.draw(&Text::new(note.clone(), (left, y), font.clone()))?;
    }
    Ok(())
}
