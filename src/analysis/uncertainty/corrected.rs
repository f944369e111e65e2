//! The corrected value's error across a band (docs/record.md, conformity):
//! a certificate states Ŵ − Ē, where Ē is the pass's mean of e at each
//! frequency, so what is left of the error in a sample is e − Ē. Whether a
//! sample meets a spec over its band depends on that residual at every
//! frequency of the band at once, so this second pass takes the uncertainty
//! pass's own samples again, block by block, and keeps for each sample and
//! spec only whether it has failed yet.

use super::{Drawn, UncertaintyResult, BLOCK};
use crate::engine::cpu::SimdLevel;
use crate::engine::plan::Plan;
use crate::engine::stages::evaluate::{stream_errors, Columns, ErrorSink, LANES};
use crate::model::metrics::Metric;
use crate::model::C64;
use rayon::prelude::*;

/// Of the samples that give a measurement (a lot's unstable units give none),
/// how many meet each of the asked specs at every frequency of its band once
/// the correction −Ē is applied.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CorrectedPasses {
    pub measured: u64,
    /// Per asked spec, in the order asked.
    pub passed: Vec<u64>,
}

/// `specs`: indices into the plan's specs, none of them a drift spec (a
/// drift is the installation's, not a measured value's: it has no e − Ē).
pub fn corrected_passes(u: &UncertaintyResult, specs: &[usize]) -> CorrectedPasses {
    let plan = &u.plan;
    assert!(
        specs.iter().all(|&s| plan.specs[s].metric != Metric::Drift),
        "a drift spec has no corrected value"
    );
    let bias: Vec<C64> = u.frequencies.iter().map(|f| f.bias).collect();
    let blocks = u.samples.div_ceil(BLOCK);
    let simd = SimdLevel::detect();
    (0..blocks)
        .into_par_iter()
        .map(|b| {
            let range = b * BLOCK..((b + 1) * BLOCK).min(u.samples);
            block_passes(plan, &bias, specs, range, simd)
        })
        .reduce(
            || CorrectedPasses {
                measured: 0,
                passed: vec![0; specs.len()],
            },
            |mut a, b| {
                a.measured += b.measured;
                a.passed
                    .iter_mut()
                    .zip(&b.passed)
                    .for_each(|(a, b)| *a += b);
                a
            },
        )
}

fn block_passes(
    plan: &Plan,
    bias: &[C64],
    specs: &[usize],
    range: std::ops::Range<u64>,
    simd: SimdLevel,
) -> CorrectedPasses {
    let drawn = Drawn::of(plan, range.clone());
    let len = (range.end - range.start) as usize;
    // failed[s * len + i]: sample i has failed spec s at some frequency so far.
    let mut failed = vec![false; specs.len() * len];
    let columns = match &drawn {
        Drawn::Nominal { coefficients, .. } => Some(Columns::of(plan, range.start, coefficients)),
        Drawn::Lot(_) => None,
    };
    let mut stable = vec![true; len];
    if let Drawn::Lot(samples) = &drawn {
        for (s, ok) in samples.iter().zip(stable.iter_mut()) {
            *ok = s.stable;
        }
    }
    for (fi, &bias) in bias.iter().enumerate() {
        let band: Vec<(usize, Limit)> = specs
            .iter()
            .enumerate()
            .filter(|(_, &s)| plan.specs[s].in_band[fi])
            .map(|(k, &s)| (k, Limit::of(plan.specs[s].metric, plan.specs[s].max_error)))
            .collect();
        if band.is_empty() {
            continue;
        }
        let mut check = Check {
            band: &band,
            bias,
            len,
            failed: &mut failed,
        };
        match (&columns, &drawn) {
            (Some(columns), _) => {
                let mut sink = Sink {
                    check,
                    w: plan.w_y0[fi],
                    next: 0,
                };
                stream_errors(plan, fi, &columns.block(&[], &[]), simd, &mut sink);
                debug_assert_eq!(sink.next, len, "the stream gives every sample once");
            }
            (None, Drawn::Lot(samples)) => {
                for (i, s) in samples.iter().enumerate().filter(|(_, s)| s.stable) {
                    let fb = plan.basis_at(s.gyro.as_ref(), fi);
                    let e = plan.measured_error(&s.coefficients, &fb, fi, s.index);
                    check.sample(i, e, fb.w_y0);
                }
            }
            (None, Drawn::Nominal { .. }) => unreachable!("the plan's gyro has its columns"),
        }
    }
    let measured = stable.iter().filter(|&&s| s).count() as u64;
    let passed = (0..specs.len())
        .map(|k| {
            failed[k * len..(k + 1) * len]
                .iter()
                .zip(&stable)
                .filter(|(&f, &s)| s && !f)
                .count() as u64
        })
        .collect();
    CorrectedPasses { measured, passed }
}

/// A spec's limit as a test on the residual r = e − Ē, in squares and
/// products only: a square root or an arctangent per sample and frequency
/// would cost more than the pass's e itself. Each test is the metric's
/// (`model::metrics`) `|value| ≤ max_error` rewritten, so they differ only
/// where a value lies within rounding of the limit; a NaN fails each.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Limit {
    /// |r|² ≤ m² |W|².
    Complex { square: f64 },
    /// |r|² ≤ m².
    Absolute { square: f64 },
    /// (1 − m)² |W|² ≤ |W + r|² ≤ (1 + m)² |W|².
    Magnitude { low: f64, high: f64 },
    /// |arg((W + r) W̄)| ≤ p: with (a, b) that product, a ≥ cos p · |(a, b)|.
    Phase { cos: f64, cos_square: f64 },
}

impl Limit {
    pub(crate) fn of(metric: Metric, max_error: f64) -> Limit {
        let m = max_error;
        match metric {
            Metric::Complex => Limit::Complex { square: m * m },
            Metric::Absolute => Limit::Absolute { square: m * m },
            Metric::Magnitude => Limit::Magnitude {
                low: if m < 1.0 { (1.0 - m) * (1.0 - m) } else { 0.0 },
                high: (1.0 + m) * (1.0 + m),
            },
            Metric::Phase => {
                let c = m.min(180.0).to_radians().cos();
                Limit::Phase {
                    cos: c,
                    cos_square: c * c,
                }
            }
            Metric::Drift => unreachable!("a drift spec has no corrected value"),
        }
    }

    #[inline(always)]
    pub(crate) fn meets(self, r: C64, w: C64) -> bool {
        match self {
            Limit::Complex { square } => r.norm_sqr() <= square * w.norm_sqr(),
            Limit::Absolute { square } => r.norm_sqr() <= square,
            Limit::Magnitude { low, high } => {
                let (v, w2) = ((w + r).norm_sqr(), w.norm_sqr());
                v <= high * w2 && v >= low * w2
            }
            Limit::Phase { cos, cos_square } => {
                let z = (w + r) * w.conj();
                let (a, norm_square) = (z.re, z.norm_sqr());
                // a ≥ cos·|z|, squared on the side where both are of one sign.
                if cos >= 0.0 {
                    a >= 0.0 && a * a >= cos_square * norm_square
                } else {
                    a >= 0.0 || a * a <= cos_square * norm_square
                }
            }
        }
    }
}

/// The specs in band at one frequency, marking the samples that fail them.
struct Check<'a> {
    /// (position among the asked specs, its limit).
    band: &'a [(usize, Limit)],
    bias: C64,
    len: usize,
    failed: &'a mut [bool],
}

impl Check<'_> {
    #[inline(always)]
    fn sample(&mut self, i: usize, e: C64, w_y0: C64) {
        let residual = e - self.bias;
        for &(k, limit) in self.band {
            if !limit.meets(residual, w_y0) {
                self.failed[k * self.len + i] = true;
            }
        }
    }
}

/// The lane kernel's e of the plan's gyro, in sample order, into `Check`.
struct Sink<'a> {
    check: Check<'a>,
    w: C64,
    next: usize,
}

impl ErrorSink for Sink<'_> {
    type Lanes = ();

    fn begin(&mut self) {}

    #[inline(always)]
    fn lanes(&mut self, _: &mut (), re: &[f64; LANES], im: &[f64; LANES]) {
        for l in 0..LANES {
            self.one(&mut (), re[l], im[l]);
        }
    }

    #[inline(always)]
    fn one(&mut self, _: &mut (), re: f64, im: f64) {
        self.check.sample(self.next, C64::new(re, im), self.w);
        self.next += 1;
    }

    fn end(&mut self, _: ()) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::Study;

    /// The axis-corrected reduction with a random reference delay and noise
    /// (every branch of the lanes' e), two specs with bands of their own.
    const STUDY: &str = "[study]\nname = \"c\"\nkind = \"monte_carlo\"\nsamples = 20000\nseed = 3\n\
        [bench]\ndwell = \"2 s\"\n[grid]\nhz = [0.7, 12, 41.15, 95]\n\
        [defects]\nphi = { tol = \"3 deg\", dist = \"normal\" }\n\
        tau = { tol = \"50 us\", dist = \"uniform\" }\n\
        [noise]\narw = \"0.5 deg/sqrt(h)\"\n\
        [reduction]\nmethod = \"axis_corrected\"\ncalibration = [\"1 Hz\"]\n\
        [[spec]]\nmetric = \"complex\"\nmax_error = 0.02\nband = [\"10 Hz\", \"95 Hz\"]\nprobability = 0.9\n\
        [[spec]]\nmetric = \"phase\"\nmax_error = \"1 deg\"\nband = [\"0.7 Hz\", \"41.15 Hz\"]\nprobability = 0.9\n";

    /// What the pass counts, from the plan's reference path sample by sample.
    fn reference(u: &UncertaintyResult, specs: &[usize]) -> (u64, Vec<u64>) {
        let plan = &u.plan;
        let mut passed = vec![0; specs.len()];
        let mut measured = 0;
        for i in 0..u.samples {
            let s = plan.sample(i);
            if !s.stable {
                continue;
            }
            measured += 1;
            for (k, &spec) in specs.iter().enumerate() {
                let spec = &plan.specs[spec];
                let meets = (0..plan.freqs.len())
                    .filter(|&fi| spec.in_band[fi])
                    .all(|fi| {
                        let fb = plan.basis_at(s.gyro.as_ref(), fi);
                        let e = plan.measured_error(&s.coefficients, &fb, fi, s.index);
                        let residual = e - u.frequencies[fi].bias;
                        spec.metric
                            .value(residual, C64::new(0.0, 0.0), fb.w_y0, 0.0)
                            .abs()
                            <= spec.max_error
                    });
                passed[k] += meets as u64;
            }
        }
        (measured, passed)
    }

    fn check(text: &str) {
        let mut study = Study::parse(text, "test", "c").expect("the test study is valid");
        // As reduce runs it: the uncertainty pass of a study with specs.
        study.kind = crate::study::StudyKind::Uncertainty;
        let u = super::super::run(&study, Default::default(), &|_| {}).expect("the pass runs");
        let specs = [0, 1];
        let got = corrected_passes(&u, &specs);
        let (measured, passed) = reference(&u, &specs);
        assert_eq!(got.measured, measured);
        assert_eq!(got.passed, passed, "of {measured}");
        // Neither all nor none: the counts say something.
        assert!(passed
            .iter()
            .all(|&p| p > measured / 20 && p < measured - measured / 20));
    }

    /// Each limit's test against the metric's value, over residuals from
    /// tiny to larger than W and limits from tight to beyond 90° and 100 %:
    /// the same answer wherever the value is not within rounding of the limit.
    #[test]
    fn each_limit_is_its_metric_s_test() {
        let key = crate::sampling::philox::key(7);
        let uniform =
            |i: u64, d: u32| crate::sampling::philox::draw(key, i, d, 0) as f64 / 2f64.powi(32);
        let w = C64::new(0.3, -0.2);
        let mut checked = 0;
        for metric in [
            Metric::Complex,
            Metric::Absolute,
            Metric::Magnitude,
            Metric::Phase,
        ] {
            let limits: &[f64] = match metric {
                Metric::Phase => &[0.01, 1.0, 45.0, 89.0, 91.0, 135.0, 179.0, 180.0, 200.0],
                _ => &[1e-4, 0.01, 0.5, 0.99, 1.0, 1.5, 3.0],
            };
            for &m in limits {
                let limit = Limit::of(metric, m);
                for i in 0..4000u64 {
                    let scale = 10f64.powf(-4.0 + 5.0 * uniform(i, 0));
                    let angle = std::f64::consts::TAU * uniform(i, 1);
                    let r = C64::from_polar(scale, angle);
                    let v = metric.value(r, C64::new(0.0, 0.0), w, 0.0).abs();
                    if (v - m).abs() <= 1e-9 * m {
                        continue;
                    }
                    assert_eq!(
                        limit.meets(r, w),
                        v <= m,
                        "{metric:?} ≤ {m}: r = {r}, value {v}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 100_000);
        let nan = C64::new(f64::NAN, 0.0);
        for metric in [
            Metric::Complex,
            Metric::Absolute,
            Metric::Magnitude,
            Metric::Phase,
        ] {
            assert!(
                !Limit::of(metric, 1.0).meets(nan, w),
                "{metric:?}: NaN fails"
            );
        }
    }

    #[test]
    fn the_pass_counts_what_the_reference_path_gives() {
        check(STUDY);
    }

    #[test]
    fn a_lot_s_pass_counts_what_the_reference_path_gives() {
        let lot = STUDY.replace(
            "[noise]",
            "[gyro.loop]\ngain = { tol = \"2 %\", dist = \"normal\" }\n[noise]",
        );
        check(&lot);
    }
}
