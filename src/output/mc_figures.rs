//! The figures of a Monte Carlo run, one panel per spec: the metric's
//! quantiles against frequency, the yield against frequency with its
//! interval, and the distribution of the band-worst metric; each with the
//! spec's level and its band shaded.

use super::plots::{Band, Figure, Level, Panel, Series, Shade, Style};
use crate::analysis::noise_share::NoiseShare;
use crate::engine::plan::{Plan, PlanSpec};
use crate::stats::accumulator::{Accumulators, MetricAccumulator};
use crate::stats::histogram;
use crate::units::sig;

pub const FILES: [&str; 3] = ["quantiles.png", "yield.png", "band_worst.png"];

/// What each of FILES shows, for the report's captions: how to read it, which
/// its own title does not say.
pub const FIGURE_CAPTIONS: [(&str, &str); 3] = [
    (
        FILES[0],
        "How large each spec's metric gets at each frequency: its median, its quantile at \
         the study's probability and its maximum over the samples, against the spec's limit.",
    ),
    (
        FILES[1],
        "The share of the samples that meet each spec at each frequency, with its 95 % \
         interval, against the required probability.",
    ),
    (
        FILES[2],
        "How each spec's band-worst metric (a sample's worst over the band) is spread over \
         the samples: those left of the limit meet the spec.",
    ),
];

/// The figure of the noise's share of e's variance, where a run has noise.
pub const NOISE_SHARE: &str = "noise_share.png";

const NOISE_SHARE_CAPTION: &str = "How much of the measured error's spread at each frequency is \
     the measurement noise's rather than the installation's: the noise's share of u²(Re e) + \
     u²(Im e), from the run's first samples (the rest is the installation's).";

/// The figures' files of a run: FILES, and NOISE_SHARE where it has noise.
pub fn files(noisy: bool) -> Vec<&'static str> {
    captions(noisy).into_iter().map(|(f, _)| f).collect()
}

/// FIGURE_CAPTIONS, and NOISE_SHARE's where the run has noise.
pub fn captions(noisy: bool) -> Vec<(&'static str, &'static str)> {
    let mut c = FIGURE_CAPTIONS.to_vec();
    if noisy {
        c.push((NOISE_SHARE, NOISE_SHARE_CAPTION));
    }
    c
}

/// The noise's share of e's variance against frequency, one line.
pub fn noise_share(plan: &Plan, share: &NoiseShare, study: &str) -> Figure {
    let points = plan
        .freqs
        .iter()
        .copied()
        .zip(share.share.iter().copied())
        .collect();
    // Shares span decades where the installation dominates: a log axis then.
    let least = share.share.iter().copied().fold(1.0, f64::min);
    let log_y = least > 0.0 && least < 0.05;
    Figure {
        title: format!("The measurement noise's share of the error — {study}"),
        panels: vec![Panel {
            caption: "noise against installation".into(),
            x_label: "frequency f, Hz".into(),
            y_label: "the noise's share of u²(Re e) + u²(Im e)".into(),
            series: vec![Series::line("measurement noise", points)],
            levels: vec![Level {
                label: "half".into(),
                value: 0.5,
                vertical: false,
            }],
            notes: vec![format!(
                "from the run's first {} samples, their installation in common with and \
                 without the noise",
                share.samples
            )],
            log_y,
            y_range: Some((if log_y { 0.5 * least } else { 0.0 }, 1.0)),
            x_range: grid_range(plan),
            log_x: log_grid(&plan.freqs),
            ..Default::default()
        }],
    }
}

/// The three figures, in FILES' order.
pub fn figures(plan: &Plan, acc: &Accumulators, probability: f64, study: &str) -> [Figure; 3] {
    let each = |f: &dyn Fn(&PlanSpec, &crate::stats::accumulator::SpecAccumulators) -> Panel| {
        plan.specs
            .iter()
            .zip(&acc.specs)
            .map(|(s, a)| f(s, a))
            .collect::<Vec<_>>()
    };
    [
        Figure {
            title: format!("The metric against frequency — {study}"),
            panels: each(&|s, a| quantiles(plan, s, &a.frequencies, probability)),
        },
        Figure {
            title: format!("The yield against frequency — {study}"),
            panels: each(&|s, a| yields(plan, s, &a.frequencies, probability)),
        },
        Figure {
            title: format!("The band-worst metric over the samples — {study}"),
            panels: each(&|s, a| band_worst(s, &a.band_worst, probability)),
        },
    ]
}

/// "complex error |e|/|W_y0|, 1" and the like: what the spec measures, with its unit.
fn metric_label(spec: &PlanSpec) -> String {
    let unit = spec.metric.unit();
    let name = spec.metric.name();
    let what = if spec.name == name {
        format!("{name} error")
    } else {
        format!("{} ({name} error)", spec.name)
    };
    if unit == "1" {
        format!("{what}, fraction")
    } else {
        format!("{what}, {unit}")
    }
}

/// The spec's limit with its unit: "0.05", "2 deg/h".
fn limit(spec: &PlanSpec) -> String {
    super::limit_text(
        spec.max_error,
        spec.metric.unit(),
        spec.max_rate.map(f64::to_degrees),
    )
}

fn spec_level(spec: &PlanSpec, vertical: bool) -> Level {
    Level {
        label: format!("spec: {}", limit(spec)),
        value: spec.max_error,
        vertical,
    }
}

/// The grid's span, so that a panel with nothing to draw keeps its axis.
fn grid_range(plan: &Plan) -> Option<(f64, f64)> {
    Some((*plan.freqs.first()?, *plan.freqs.last()?))
}

/// Whether the grid is spaced evenly in log f over a decade or more (`spacing
/// = "log"`): its figures then draw frequency on a log axis, as it was chosen.
fn log_grid(freqs: &[f64]) -> bool {
    let (Some(&first), Some(&last)) = (freqs.first(), freqs.last()) else {
        return false;
    };
    let step = |w: &[f64]| (w[1] / w[0]).ln();
    freqs.len() >= 3
        && first > 0.0
        && last >= 10.0 * first
        && freqs
            .windows(2)
            .all(|w| (step(w) / step(&freqs[..2]) - 1.0).abs() < 1e-6)
}

/// p50, the p-quantile at the study's probability and the maximum against
/// frequency, on a log axis (the metric spans decades over a grid).
fn quantiles(plan: &Plan, spec: &PlanSpec, rows: &[MetricAccumulator], p: f64) -> Panel {
    let line = |f: &dyn Fn(&MetricAccumulator) -> Option<f64>| -> Vec<(f64, f64)> {
        plan.freqs
            .iter()
            .zip(rows)
            .filter_map(|(&x, a)| Some((x, f(a)?)))
            .collect()
    };
    let pct = crate::units::percentile(p);
    let measured = rows.iter().any(|a| a.n > 0);
    let moves = rows.iter().any(|a| a.n > 0 && a.max() > 0.0);
    let mut notes = Vec::new();
    if !measured {
        notes.push("no sample was measured: every sample's closed loop is unstable".to_string());
    } else if !moves {
        notes.push(format!(
            "the {} error is 0 at every frequency: no random factor of the study moves it",
            spec.metric.name()
        ));
    }
    Panel {
        caption: spec.name.clone(),
        x_label: "frequency f, Hz".into(),
        y_label: metric_label(spec),
        series: vec![
            Series::line("median (p50)", line(&|a| a.quantile_known(0.5))).styled(Style {
                colour: 0,
                dash: super::plots::Dash::Solid,
                width: 2,
            }),
            Series::line(
                format!("{pct}, the study's probability"),
                line(&|a| a.quantile_known(p)),
            )
            .styled(Style {
                colour: 1,
                dash: super::plots::Dash::Solid,
                width: 3,
            }),
            Series::line(
                "maximum over the samples",
                line(&|a| (a.n > 0).then(|| a.max())),
            )
            .styled(Style {
                colour: 2,
                dash: super::plots::Dash::Dashed,
                width: 2,
            }),
        ],
        log_y: moves,
        levels: vec![spec_level(spec, false)],
        shade: Some(Shade::band(spec.band_hz.0, spec.band_hz.1)),
        notes,
        x_range: grid_range(plan),
        log_x: log_grid(&plan.freqs),
        ..Default::default()
    }
}

/// P(metric ≤ spec) per frequency with its Wilson 95 % interval, against the
/// probability the study requires.
fn yields(plan: &Plan, spec: &PlanSpec, rows: &[MetricAccumulator], p: f64) -> Panel {
    let (mut mid, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
    for (&f, a) in plan.freqs.iter().zip(rows) {
        let (y, l, h) = a.yield_interval();
        if y.is_finite() {
            mid.push((f, y));
            lo.push((f, l));
            hi.push((f, h));
        }
    }
    let in_band = |f: f64| f >= spec.band_hz.0 && f <= spec.band_hz.1;
    // Down to the lowest yield in the band (outside it the spec does not
    // apply, and lower values run along the axis), never flattening the
    // region about the requirement into a line.
    let lowest = plan
        .freqs
        .iter()
        .zip(rows)
        .filter(|(&f, _)| f >= spec.band_hz.0 && f <= spec.band_hz.1)
        .map(|(_, a)| a.yield_interval().1)
        .filter(|v| v.is_finite())
        .fold(p, f64::min);
    let bottom = (lowest - 0.1 * (1.0 - lowest))
        .max(0.0)
        .min(p - 0.5 * (1.0 - p));
    let below = mid.iter().map(|q| q.1).fold(f64::INFINITY, f64::min);
    let notes = if below < bottom {
        vec![format!(
            "outside the band the yield falls to {} (not drawn below the axis: the spec \
             does not apply there)",
            sig(below, 3)
        )]
    } else {
        Vec::new()
    };
    Panel {
        caption: spec.name.clone(),
        x_label: "frequency f, Hz".into(),
        y_label: format!("yield P(error ≤ {})", limit(spec)),
        series: {
            // Outside the band the spec does not apply: those yields in grey,
            // each side joined to the band's edge point, so that a low yield
            // there does not read as a failure.
            let band: Vec<(f64, f64)> = mid.iter().copied().filter(|p| in_band(p.0)).collect();
            let mut outside: Vec<(f64, f64)> = Vec::new();
            let below: Vec<(f64, f64)> = mid
                .iter()
                .copied()
                .filter(|p| p.0 < spec.band_hz.0)
                .collect();
            let above: Vec<(f64, f64)> = mid
                .iter()
                .copied()
                .filter(|p| p.0 > spec.band_hz.1)
                .collect();
            if !below.is_empty() {
                outside.extend(&below);
                outside.extend(band.first());
            }
            if !above.is_empty() {
                if !outside.is_empty() {
                    // A break: no grey line across the band.
                    let (a, b) = (band.first(), band.last());
                    let x = match (a, b) {
                        (Some(a), Some(b)) => 0.5 * (a.0 + b.0),
                        _ => 0.5 * (spec.band_hz.0 + spec.band_hz.1),
                    };
                    outside.push((x, f64::NAN));
                }
                outside.extend(band.last());
                outside.extend(&above);
            }
            let mut series = vec![Series::line("yield in the band", band)];
            if !outside.is_empty() {
                series.push(
                    Series::line("outside the band (no spec there)", outside).styled(
                        crate::output::plots::Style {
                            colour: crate::output::plots::GREY,
                            dash: crate::output::plots::Dash::Solid,
                            width: 2,
                        },
                    ),
                );
            }
            series
        },
        bands: vec![Band {
            label: "95 % interval (Wilson)".into(),
            lower: lo.into_iter().filter(|p| in_band(p.0)).collect(),
            upper: hi.into_iter().filter(|p| in_band(p.0)).collect(),
            colour: 0,
        }],
        levels: vec![Level {
            label: format!("required probability {}", sig(p, 6)),
            value: p,
            vertical: false,
        }],
        shade: Some(Shade::band(spec.band_hz.0, spec.band_hz.1)),
        y_range: Some((bottom, 1.0 + 0.02 * (1.0 - bottom))),
        x_range: grid_range(plan),
        log_x: log_grid(&plan.freqs),
        notes,
        ..Default::default()
    }
}

/// Raw histogram bins per drawn bin: 1/8 octave of the metric.
const GROUP: usize = histogram::PER_OCTAVE / 4;

/// The share of samples per eighth of an octave of the band-worst metric, as
/// steps on a log axis of the metric, with the spec's level.
fn band_worst(spec: &PlanSpec, a: &MetricAccumulator, p: f64) -> Panel {
    let total: u64 = a.counts.iter().sum::<u64>() + a.unstable;
    let regular = &a.counts[1..histogram::OVERFLOW];
    let groups: Vec<u64> = regular.chunks(GROUP).map(|c| c.iter().sum()).collect();
    // The tails holding under 1e-5 of the samples are left out: they would
    // stretch the axis over decades that show nothing.
    let tail = (total as f64 * 1e-5) as u64;
    let (mut below, mut first) = (0u64, None);
    for (g, &c) in groups.iter().enumerate() {
        below += c;
        if below > tail {
            first = Some(g);
            break;
        }
    }
    let (mut above, mut last) = (0u64, None);
    for (g, &c) in groups.iter().enumerate().rev() {
        above += c;
        if above > tail {
            last = Some(g);
            break;
        }
    }
    let mut steps = Vec::new();
    let mut left_out = 0;
    if let (Some(g0), Some(g1)) = (first, last) {
        // The outline starts and ends on the axis, so that even a histogram of
        // one or two groups reads as bars, not a floating segment.
        steps.push((histogram::square_edges(1 + g0 * GROUP).0.sqrt(), 0.0));
        left_out = groups[..g0].iter().sum::<u64>() + groups[g1 + 1..].iter().sum::<u64>();
        for (g, &count) in groups.iter().enumerate().take(g1 + 1).skip(g0) {
            let lo = histogram::square_edges(1 + g * GROUP).0.sqrt();
            let end = ((g + 1) * GROUP).min(regular.len());
            let hi = histogram::square_edges(end).1.sqrt();
            // Per eighth of an octave: the raw bins are linear within an
            // octave of m², so the groups differ in width.
            let share = count as f64 / total.max(1) as f64 / (8.0 * (hi / lo).log2());
            steps.push((lo, share));
            steps.push((hi, share));
        }
        let end = ((g1 + 1) * GROUP).min(regular.len());
        steps.push((histogram::square_edges(end).1.sqrt(), 0.0));
    }
    let mut notes = vec![format!(
        "{} samples; {} {} and maximum {}",
        total,
        crate::units::percentile(p),
        a.quantile_known(p)
            .map_or("above the histogram".into(), |q| sig(q, 3)),
        if a.n > 0 {
            sig(a.max(), 3)
        } else {
            "none".into()
        },
    )];
    let zero = a.counts[0];
    if zero > 0 && first.is_none() {
        notes.push(format!(
            "every measured sample's band-worst value is below {} (0 for this metric): \
             nothing to draw",
            sig(histogram::representative(0), 2)
        ));
    }
    let outside = a.counts[histogram::OVERFLOW] + left_out + if first.is_some() { zero } else { 0 };
    if outside > 0 {
        notes.push(format!(
            "{} in the far tails, each under 1e-5 of the samples, not drawn",
            crate::units::count(outside as usize, "sample", "samples")
        ));
    }
    if a.unstable > 0 {
        notes.push(format!(
            "{} unstable (failing every spec)",
            crate::units::count(a.unstable as usize, "sample", "samples")
        ));
    }
    let top = steps.iter().map(|q| q.1).fold(1e-6, f64::max);
    Panel {
        caption: format!("{}: the largest error over the band, per sample", spec.name),
        x_label: metric_label(spec),
        y_label: "share of the samples per 1/8 octave".into(),
        series: vec![Series::line("band-worst metric", steps)],
        log_x: true,
        levels: vec![spec_level(spec, true)],
        y_range: Some((0.0, 1.1 * top)),
        notes,
        ..Default::default()
    }
}
