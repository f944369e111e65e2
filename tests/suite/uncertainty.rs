//! The uncertainty study (docs/model.md §12): its intervals, regions and
//! validation held to JCGM 101 §9.2's and JCGM 102 §9.2's published examples
//! and to closed forms, its bias and covariance to the first-principles model
//! sample by sample, the GUM framework validated in a linear case and refused,
//! with its reason, in a φ-dominated one, and the adaptive procedure.

use crate::common::*;
use crate::independent_model::independent_error;
use gyrotol::analysis::uncertainty::accumulate::{distance_square, moments, shape_inverse};
use gyrotol::analysis::uncertainty::{run, UncertaintyResult};
use gyrotol::model::C64;
use gyrotol::sampling::design::{Design, DesignName};
use gyrotol::sampling::distributions::{Distribution, Normal, Uniform};
use gyrotol::stats::coverage::{
    gaussian_factor, gaussian_region_factor, numerical_tolerance, sorted_shortest,
    sorted_symmetric, LinearHistogram, Validation,
};
use gyrotol::study::Study;

const M: u64 = 1_000_000;

/// M draws of `inputs` (one design dimension each), mapped by `model`.
fn monte_carlo(inputs: &[Distribution], model: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let design = Design::new(DesignName::Mc, 101, M, inputs.len()).unwrap();
    let mut out: Vec<f64> = (0..M)
        .map(|i| {
            let x: Vec<f64> = inputs
                .iter()
                .enumerate()
                .map(|(d, dist)| dist.quantile(&design.draw(i, d)))
                .collect();
            model(&x)
        })
        .collect();
    out.sort_by(f64::total_cmp);
    out
}

fn normal(sd: f64) -> Distribution {
    Distribution::Normal(Normal::new(0.0, sd).unwrap())
}

/// A rectangular distribution of standard deviation `sd`: half-width √3·sd.
fn rectangular(sd: f64) -> Distribution {
    let a = 3f64.sqrt() * sd;
    Distribution::Uniform(Uniform::new(-a, a).unwrap())
}

/// The GUM's interval of Y = ΣX_i (c_i = 1), and its validation against the
/// Monte Carlo interval of `sorted`, both as sorted values and through the
/// linear histogram a run keeps.
fn additive(inputs: &[Distribution]) -> ((f64, f64), (f64, f64), Validation, Validation) {
    let sorted = monte_carlo(inputs, |x| x.iter().sum());
    let u: f64 = inputs.iter().map(|d| d.variance()).sum::<f64>().sqrt();
    let k = gaussian_factor(0.95);
    let gum = (-k * u, k * u);
    let mc = sorted_symmetric(&sorted, 0.95);
    let mut h = LinearHistogram::new(sorted[0], sorted[sorted.len() - 1]);
    for &y in &sorted {
        h.add(y);
    }
    let from_histogram = h.symmetric(0.95);
    let delta = numerical_tolerance(u, 2);
    (
        gum,
        mc,
        Validation::of(gum, mc, delta),
        Validation::of(gum, from_histogram, delta),
    )
}

#[test]
fn jcgm_101_9_2_2_four_normal_inputs_validate_the_gum() {
    // Printed: GUF and MCM (10^6) both [−3.92, 3.92], u = 2.00.
    let (gum, mc, v, vh) = additive(&[normal(1.0), normal(1.0), normal(1.0), normal(1.0)]);
    assert!((gum.1 - 3.92).abs() < 0.005, "{gum:?}");
    assert!(
        (mc.0 + 3.92).abs() < 0.01 && (mc.1 - 3.92).abs() < 0.01,
        "{mc:?}"
    );
    assert!((v.tolerance - 0.05).abs() < 1e-15);
    assert!(v.holds() && vh.holds(), "{v:?} {vh:?}");
}

#[test]
fn jcgm_101_9_2_3_four_rectangular_inputs_validate_the_gum() {
    // Printed: GUF [−3.92, 3.92]; MCM [−3.88, 3.88]; the closed form of the
    // sum of four rectangular variables of sd 1: ±2√3 [2 − (3/5)^¼] = ±3.8794.
    let (gum, mc, v, vh) = additive(&[
        rectangular(1.0),
        rectangular(1.0),
        rectangular(1.0),
        rectangular(1.0),
    ]);
    let closed = 2.0 * 3f64.sqrt() * (2.0 - 0.6f64.powf(0.25));
    assert!((closed - 3.8794).abs() < 1e-4);
    assert!(
        (mc.1 - closed).abs() < 0.01 && (mc.0 + closed).abs() < 0.01,
        "{mc:?}"
    );
    assert!((gum.1 - 3.92).abs() < 0.005);
    // The ends differ by 0.04 < δ = 0.05: validated, as §9.2.3 says.
    assert!(v.holds() && vh.holds(), "{v:?} {vh:?}");
    // A symmetric output: the shortest interval is the symmetric one.
    let sorted = monte_carlo(&vec![rectangular(1.0); 4], |x| x.iter().sum());
    let s = sorted_shortest(&sorted, 0.95);
    assert!((s.1 - s.0 - 2.0 * closed).abs() < 0.02, "{s:?}");
}

#[test]
fn jcgm_101_9_2_4_a_dominant_rectangular_input_fails_the_gum() {
    // Printed: GUF u = 10.1, [−19.9, 19.9]; MCM [−17.0, 17.0]; δ = 0.5: not validated.
    let (gum, mc, v, vh) = additive(&[
        rectangular(1.0),
        rectangular(1.0),
        rectangular(1.0),
        rectangular(10.0),
    ]);
    assert!((gum.1 - 19.9).abs() < 0.05, "{gum:?}");
    assert!(
        (mc.1 - 17.0).abs() < 0.05 && (mc.0 + 17.0).abs() < 0.05,
        "{mc:?}"
    );
    assert!((v.tolerance - 0.5).abs() < 1e-15);
    assert!(!v.holds() && !vh.holds());
}

#[test]
fn a_skewed_output_has_a_shorter_shortest_interval() {
    // Y = X² with X standard normal is χ²₁: its shortest 95 % interval starts
    // at 0 and ends at χ²₁(0.95) = 3.8415; the symmetric one is
    // [χ²₁(0.025), χ²₁(0.975)] = [0.000982, 5.0239].
    let sorted = monte_carlo(&[normal(1.0)], |x| x[0] * x[0]);
    let s = sorted_shortest(&sorted, 0.95);
    assert!(s.0 < 1e-4 && (s.1 - 3.8415).abs() < 0.02, "{s:?}");
    let y = sorted_symmetric(&sorted, 0.95);
    assert!(
        (y.0 - 0.000982).abs() < 1e-4 && (y.1 - 5.0239).abs() < 0.03,
        "{y:?}"
    );
    let mut h = LinearHistogram::new(0.0, sorted[sorted.len() - 1]);
    for &v in &sorted {
        h.add(v);
    }
    let hs = h.shortest(0.95);
    assert!(hs.0 < 2e-3 && (hs.1 - 3.8415).abs() < 0.02, "{hs:?}");
}

/// JCGM 102 §9.2's bivariate example, Y1 = X1 + X3, Y2 = X2 + X3: the
/// Monte Carlo coverage factor of the 95 % elliptical region.
fn bivariate_k(x3: Distribution) -> f64 {
    let design = Design::new(DesignName::Mc, 7, M, 3).unwrap();
    let n = normal(1.0);
    let ys: Vec<C64> = (0..M)
        .map(|i| {
            let x1 = n.quantile(&design.draw(i, 0));
            let x2 = n.quantile(&design.draw(i, 1));
            let x3 = x3.quantile(&design.draw(i, 2));
            C64::new(x1 + x3, x2 + x3)
        })
        .collect();
    let (mean, cov) = moments(&ys);
    let inverse = shape_inverse(cov);
    let mut d: Vec<f64> = ys
        .iter()
        .map(|&y| distance_square(y, mean, &inverse))
        .collect();
    d.sort_by(f64::total_cmp);
    let mut h = LinearHistogram::new(0.0, 2.0 * d[d.len() - 1]);
    for &v in &d {
        h.add(v);
    }
    let sorted_k = d[(0.95 * M as f64) as usize].sqrt();
    let histogram_k = h.quantile(0.95).sqrt();
    assert!(
        (sorted_k - histogram_k).abs() < 2e-3,
        "{sorted_k} {histogram_k}"
    );
    histogram_k
}

#[test]
fn jcgm_102_9_2_bivariate_regions() {
    // Closed form for the Gaussian: √χ²₂(0.95) = √(−2 ln 0.05) = 2.4477.
    assert!((gaussian_region_factor(0.95) - 2.4477).abs() < 1e-4);
    // Printed (Monte Carlo, 10^6): 2.45 with X3 normal, 2.38 with X3
    // rectangular of sd 1, 2.28 with X3 rectangular of sd 3.
    assert!((bivariate_k(normal(1.0)) - 2.45).abs() < 0.01);
    assert!((bivariate_k(rectangular(1.0)) - 2.38).abs() < 0.01);
    assert!((bivariate_k(rectangular(3.0)) - 2.28).abs() < 0.01);
}

fn study(header: &str, freqs: &str, defects: &str) -> Study {
    let text = format!(
        "[study]\nname = \"u\"\nkind = \"uncertainty\"\n{header}\n\
         [grid]\nhz = [{freqs}]\n[defects]\n{defects}"
    );
    Study::parse(&text, "u.toml", "u").unwrap()
}

fn evaluate(study: &Study) -> UncertaintyResult {
    run(study, Default::default(), &|_| {}).unwrap()
}

#[test]
fn the_bias_and_covariance_are_the_first_principles_samples() {
    let s = study(
        "samples = 20000",
        "2, 40, 90",
        "phi = { tol = \"30 arcmin\", dist = \"normal\" }\n\
         d = { dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }\n\
         alpha1 = { tol = \"20 arcmin\", dist = \"uniform\" }\n\
         dz = { tol = \"0.37 um\", dist = \"normal\" }\n",
    );
    let r = evaluate(&s);
    assert_eq!(r.samples, 20000);
    for (fi, f) in r.frequencies.iter().enumerate() {
        let es: Vec<C64> = (0..r.samples)
            .map(|i| independent_error(&s.gyro, &s.bench, &r.plan.factors(i), f.freq_hz))
            .collect();
        let (mean, cov) = moments(&es);
        let scale = cov[0].max(cov[2]).sqrt();
        assert!(
            (f.bias - mean).norm() < 1e-9 * scale,
            "{fi}: {} {mean}",
            f.bias
        );
        assert_rel("u_re", f.u_re, cov[0].sqrt(), 1e-8);
        assert_rel("u_im", f.u_im, cov[2].sqrt(), 1e-8);
        assert!((f.r_re_im - cov[1] / (cov[0] * cov[2]).sqrt()).abs() < 1e-8);
        // The magnitude interval: the histogram's ends against the sorted values'.
        let w = gyrotol::model::transfer::ClosedLoop::at(&s.gyro, f.freq_hz).w_yx;
        let mut m: Vec<f64> = es
            .iter()
            .map(|&e| ((w + e).norm() - w.norm()) / w.norm())
            .collect();
        m.sort_by(f64::total_cmp);
        let (lo, hi) = sorted_symmetric(&m, r.probability);
        let spread = m[m.len() - 1] - m[0];
        assert!(
            (f.magnitude.symmetric.0 - lo).abs() < 2e-3 * spread
                && (f.magnitude.symmetric.1 - hi).abs() < 2e-3 * spread,
            "{fi}: {:?} against [{lo}, {hi}]",
            f.magnitude.symmetric
        );
    }
}

#[test]
fn a_linear_case_validates_the_gum_framework() {
    // Only the gyro's Δz and q vary, the offset held at 5 mm: e is linear in
    // them, so Re e and Im e are Gaussian, and at high frequency the
    // magnitude and phase are nearly linear in e. One significant digit: at
    // two, the tolerance is finer than the Monte Carlo interval's own
    // noise at this many samples (JCGM 101 §8 asks M large enough for it).
    let s = study(
        "samples = 200000\ndigits = 1",
        "60, 80, 100",
        "d = \"5 mm\"\ndz = { tol = \"0.37 um\", dist = \"normal\" }\n\
         q = { tol = \"0.37 um\", dist = \"normal\" }\n",
    );
    let r = evaluate(&s);
    for f in &r.frequencies {
        assert!(f.gum_valid(), "{} Hz: {:?}", f.freq_hz, f.why_not);
        assert_rel("u_re", f.u_re, f.gum.u_re, 0.01);
        assert_rel("u_im", f.u_im, f.gum.u_im, 0.01);
        // A Gaussian region: the samples' coverage factor is χ²₂'s.
        assert!(
            (f.region_k - f.region_k_gaussian).abs() < 0.02,
            "{}",
            f.region_k
        );
        let total: f64 = f.gum.lines.iter().map(|l| l.share).sum();
        assert!((total - 1.0).abs() < 1e-12);
    }
}

#[test]
fn phi_at_low_frequency_fails_the_gum_framework_and_says_why() {
    // e ≈ sin φ W_xx + (cos φ − 1) W_y0: about φ = 0 the magnitude error
    // grows with φ², which a first-order budget cannot carry.
    let s = study(
        "samples = 100000",
        "1, 2",
        "phi = { tol = \"30 arcmin\", dist = \"normal\" }\n",
    );
    let r = evaluate(&s);
    for f in &r.frequencies {
        let why = f
            .why_not
            .as_deref()
            .expect("the GUM fails at low frequency");
        assert!(
            why.contains("magnitude") && why.contains("phi") && why.contains("square"),
            "{why}"
        );
        // The magnitude error is never negative to first order: the Monte
        // Carlo mean lies above the GUM's estimate, which is 0.
        assert!(f.magnitude.mean > 0.0 && f.gum.at_estimate.magnitude.abs() < 1e-12);
        // Its shortest interval is shorter than the symmetric one (a skewed output).
        let width = |i: (f64, f64)| i.1 - i.0;
        assert!(width(f.magnitude.shortest) < width(f.magnitude.symmetric));
    }
}

#[test]
fn auto_stops_when_every_frequency_is_stable() {
    let s = study(
        "samples = \"auto\"\nmax_samples = 400000\ndigits = 1",
        "60, 100",
        "d = \"5 mm\"\ndz = { tol = \"0.37 um\", dist = \"normal\" }\n",
    );
    let r = evaluate(&s);
    let a = r.adaptive.as_ref().expect("an auto run");
    assert_eq!(
        a.batch, 10_000,
        "JCGM 101 §7.9.4: M = max(100/(1 − p), 10⁴)"
    );
    let (hz, n) = a.settled_last.expect("every frequency settles");
    assert!(a.unsettled_hz.is_empty());
    assert_eq!(
        n, r.samples,
        "it stops at the batch the last frequency settled"
    );
    assert!(r.samples.is_multiple_of(10_000) && r.samples < 400_000);
    assert!(r.frequencies.iter().any(|f| f.freq_hz == hz));
    assert!(r.frequencies.iter().all(|f| f.settled_after.is_some()));
}

#[test]
fn an_uncertainty_run_writes_its_tables_and_report() {
    let dir = scratch("uncertainty-run");
    let path = study_file(
        &dir,
        "u.toml",
        "[study]\nname = \"u\"\nkind = \"uncertainty\"\nsamples = 20000\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 8\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n\
         d = { dist = \"uniform\", min = \"0 mm\", max = \"5 mm\" }\n",
    );
    let out = dir.join("out");
    let o = gyrotol(&["run", &path, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    for f in [
        "uncertainty.parquet",
        "budget.parquet",
        "summary.json",
        "uncertainty.png",
        "plane.png",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let t = read_parquet(&out.join("uncertainty.parquet"));
    assert_eq!(t.height(), 8);
    for c in [
        "freq_hz",
        "bias_re",
        "bias_im",
        "u_re",
        "u_im",
        "r_re_im",
        "u_magnitude",
        "u_phase_deg",
        "magnitude_lo",
        "magnitude_hi",
        "phase_lo_deg",
        "phase_hi_deg",
        "magnitude_shortest_lo",
        "magnitude_shortest_hi",
        "phase_shortest_lo_deg",
        "phase_shortest_hi_deg",
        "region_k",
        "region_k_gaussian",
        "guf_u_re",
        "guf_u_im",
        "guf_r_re_im",
        "guf_valid",
    ] {
        assert!(t.column(c).is_ok(), "uncertainty.parquet lacks {c}");
    }
    let b = read_parquet(&out.join("budget.parquet"));
    assert_eq!(b.height(), 8 * 2, "one row per frequency and input");
    assert_eq!(
        str_column(&b, "unit")[..2],
        ["rad".to_string(), "m".to_string()]
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Calibration certificate") && html.contains("Uncertainty budget at"));
    assert!(o.stdout.contains("GUM framework validated"), "{}", o.stdout);
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["samples"], 20000);
    assert_eq!(summary["coverage_probability"], 0.95);
}

#[test]
fn uncertainty_settings_are_refused_with_their_key() {
    let dir = scratch("uncertainty-refusals");
    let base = |header: &str, rest: &str| {
        format!(
            "[study]\nname = \"u\"\nkind = \"uncertainty\"\nsamples = 1000\n{header}\n\
             [grid]\nhz = [10]\n[defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n{rest}"
        )
    };
    let cases: [(String, &[&str]); 6] = [
        (base("probability = 1.5", ""), &["study.probability", "1.5"]),
        (
            base("probability = 0.9999", ""),
            &["study.probability", "0.999"],
        ),
        (base("digits = 0", ""), &["study.digits", "0"]),
        (
            base("", "[spec]\nmax_error = 0.05\n"),
            &["[spec]", "monte_carlo and allocate"],
        ),
        (base("half_width = 0.01", ""), &["study.half_width"]),
        (
            small_mc("probability = 0.95\n", PHI_SD_1DEG),
            &["study.probability", "uncertainty studies"],
        ),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let path = study_file(&dir, &format!("bad{i}.toml"), text);
        refused(&["check", &path], expect);
    }
}

#[test]
fn factors_that_do_not_move_e_state_a_zero_uncertainty() {
    // η alone on the vertical bench with d = 0 enters no term of e: every
    // sample's error is the nominal one, to rounding.
    let s = study(
        "samples = 20000",
        "1, 10, 100",
        "eta = { tol = \"0.168 um/N\", dist = \"normal\" }\n",
    );
    let r = evaluate(&s);
    for f in &r.frequencies {
        assert!(
            f.no_spread && f.gum_valid(),
            "{} Hz: {:?}",
            f.freq_hz,
            f.why_not
        );
    }
    let text = gyrotol::output::console::uncertainty_report(&r);
    assert!(text.contains("do not move e beyond rounding"), "{text}");
}

#[test]
fn too_few_samples_for_the_coverage_probability_are_warned_of() {
    let s = study(
        "samples = 2000",
        "10",
        "phi = { tol = \"10 arcmin\", dist = \"normal\" }\n",
    );
    let r = evaluate(&s);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("JCGM 101 §7.2") && w.contains("2000 samples")),
        "{:?}",
        r.warnings
    );
    let one = study(
        "samples = 1",
        "10",
        "phi = { tol = \"10 arcmin\", dist = \"normal\" }\n",
    );
    let e = run(&one, Default::default(), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("at least two samples") && !e.contains("unstable"),
        "{e}"
    );
}

#[test]
fn a_coverage_probability_is_a_fraction_or_a_percentage() {
    let s = study(
        "samples = 1000\nprobability = \"99 %\"",
        "10",
        "phi = { tol = \"10 arcmin\", dist = \"normal\" }\n",
    );
    assert!((s.uncertainty.probability - 0.99).abs() < 1e-15);
}
