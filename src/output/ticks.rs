//! Axis ticks and their labels: 1-2-5 steps on a linear axis with as many
//! decimals as the step needs (so no two labels read the same), and on a log
//! axis powers of ten, or 1-2-5 (or 1…9) per decade when the axis spans only a
//! few, so that the region that matters is labelled.

/// Tick values, ascending, and their labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Ticks {
    pub values: Vec<f64>,
    pub labels: Vec<String>,
}

impl Ticks {
    /// The label of the tick nearest `v`.
    pub fn label_of(&self, v: f64) -> String {
        self.values
            .iter()
            .zip(&self.labels)
            .min_by(|a, b| (a.0 - v).abs().total_cmp(&(b.0 - v).abs()))
            .map(|(_, l)| l.clone())
            .unwrap_or_default()
    }
}

/// Ticks of a linear axis over [lo, hi]: about six, at multiples of 1, 2 or 5
/// times a power of ten.
pub fn linear(lo: f64, hi: f64) -> Ticks {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return Ticks {
            values: vec![lo],
            labels: vec![crate::units::sig(lo, 6)],
        };
    }
    let raw = span / 6.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * magnitude);
    let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
    let values: Vec<f64> = (first..=last).map(|k| k as f64 * step).collect();
    let largest = values.iter().fold(0f64, |m, v| m.max(v.abs()));
    let labels = values
        .iter()
        .map(|&v| linear_label(v, step, largest))
        .collect();
    Ticks { values, labels }
}

fn linear_label(v: f64, step: f64, largest: f64) -> String {
    if v.abs() < step * 1e-9 {
        return "0".into();
    }
    let step_exponent = step.log10().floor() as i32;
    if !(1e-3..1e6).contains(&largest) {
        let digits = (largest.log10().floor() as i32 - step_exponent).max(0) as usize;
        let s = format!("{v:.digits$e}");
        let (m, e) = s.split_once('e').expect("`{:e}` writes an exponent");
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        return format!("{m}e{e}");
    }
    let decimals = (-step_exponent).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Ticks of a log axis over [lo, hi] (both > 0).
pub fn log(lo: f64, hi: f64) -> Ticks {
    let decades = (hi / lo).log10();
    if !(decades.is_finite() && decades > 0.0) || lo <= 0.0 {
        return linear(lo, hi);
    }
    let mantissas: &[u32] = if decades > 4.5 {
        &[1]
    } else if decades > 2.5 {
        &[1, 2, 5]
    } else if decades > 1.2 {
        &[1, 2, 3, 5]
    } else if decades > 0.6 {
        // 7 and 9 crowd their neighbours' labels ("0.0080.0090.01").
        &[1, 2, 3, 4, 5, 6, 8]
    } else {
        &[1, 2, 3, 4, 5, 6, 7, 8, 9]
    };
    // Every stride-th power on an axis of many decades: about eight labels.
    let stride = if decades > 10.0 {
        (decades / 8.0).ceil() as i32
    } else {
        1
    };
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let mut values = Vec::new();
    let mut labels = Vec::new();
    for k in k0..=k1 {
        if k.rem_euclid(stride) != 0 {
            continue;
        }
        for &m in mantissas {
            let v = m as f64 * 10f64.powi(k);
            if v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12) {
                values.push(v);
                labels.push(log_label(m, k));
            }
        }
    }
    if values.len() < 3 && decades < 1.2 {
        // Less than a decade between two ticks: linear steps read better.
        return linear(lo, hi);
    }
    Ticks { values, labels }
}

/// m × 10^k from the integers, so that no float noise reaches the label.
fn log_label(m: u32, k: i32) -> String {
    match k {
        0..=5 => format!("{m}{}", "0".repeat(k as usize)),
        -4..=-1 => format!("0.{}{m}", "0".repeat((-k - 1) as usize)),
        _ => format!("{m}e{k}"),
    }
}

/// A linear f64 axis over [lo, hi] whose grid lines and labels sit at given
/// key points (plotters' own would pick its round numbers, not these).
#[derive(Debug, Clone)]
pub struct Keyed {
    pub lo: f64,
    pub hi: f64,
    pub keys: Vec<f64>,
}

impl plotters::coord::ranged1d::Ranged for Keyed {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = ((v - self.lo) / (self.hi - self.lo)).clamp(-10.0, 10.0);
        let t = if t.is_finite() { t } else { 0.0 };
        limit.0 + ((limit.1 - limit.0) as f64 * t).round() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.keys.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distinct(t: &Ticks) -> bool {
        let mut l = t.labels.clone();
        l.sort();
        l.dedup();
        l.len() == t.labels.len()
    }

    #[test]
    fn linear_ticks_are_round_and_read_apart() {
        let t = linear(0.00025, 0.00043);
        assert!(distinct(&t), "{:?}", t.labels);
        assert!(t.labels.len() >= 4, "{:?}", t.labels);
        assert_eq!(
            linear(0.0, 1.0).labels,
            ["0", "0.2", "0.4", "0.6", "0.8", "1"]
        );
        assert_eq!(linear(0.0, 100.0).values.len(), 6);
        let t = linear(2e6, 3e6);
        assert!(distinct(&t) && t.labels[0].contains('e'), "{:?}", t.labels);
        let t = linear(-1.0, 1.0);
        assert!(t.labels.contains(&"0".to_string()), "{:?}", t.labels);
        let t = linear(0.9970, 0.9990);
        assert!(distinct(&t), "{:?}", t.labels);
    }

    #[test]
    fn log_ticks_label_the_decades_that_matter() {
        // Fig. 5's axis, 0.25 to 12: 0.3 and 0.5 are labelled.
        let t = log(0.25, 12.0);
        assert!(t.labels.contains(&"0.3".to_string()), "{:?}", t.labels);
        assert!(t.labels.contains(&"0.5".to_string()), "{:?}", t.labels);
        assert!(t.labels.contains(&"2".to_string()) && t.labels.contains(&"10".to_string()));
        let t = log(0.3, 0.6);
        assert!(t.labels.len() >= 3 && distinct(&t), "{:?}", t.labels);
        let t = log(1e-9, 1.0);
        assert_eq!(t.labels.first().map(String::as_str), Some("1e-9"));
        assert!(t.labels.contains(&"0.001".to_string()));
        let t = log(1e-80, 1e10);
        assert!(t.labels.len() <= 12 && distinct(&t), "{:?}", t.labels);
        assert_eq!(log_label(5, -4), "0.0005");
        assert_eq!(log_label(2, 3), "2000");
        assert_eq!(log_label(1, 7), "1e7");
    }
}
