//! `[correlation]` as a user writes it (docs/model.md §13): each refusal
//! names its key and value; a Monte Carlo run states the rank correlations
//! its samples carry; the GUM's J U Jᵀ carries the correlation, as the Monte
//! Carlo method's samples do; an allocation indexes a correlated group as one.

use crate::common::*;
use gyrotol::analysis::uncertainty::run;
use gyrotol::study::Study;

fn mc(correlation: &str) -> String {
    format!(
        "[study]\nname = \"c\"\nkind = \"monte_carlo\"\nsamples = 4096\nbackend = \"cpu\"\n\
         [grid]\nhz = [10, 50]\n\
         [defects]\nphi = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
         alpha1 = {{ tol = \"10 arcmin\", dist = \"normal\" }}\n\
         alpha2 = {{ tol = \"10 arcmin\", dist = \"uniform\" }}\nd = \"2 mm\"\n\
         [spec]\nmax_error = \"30 %\"\nprobability = 0.9\n{correlation}"
    )
}

#[test]
fn correlation_refusals_name_the_key_and_value() {
    let dir = scratch("correlation-refusals");
    let cases: [(&str, &[&str]); 8] = [
        (
            "[correlation]\n\"phi, alpha1\" = 1.0\n",
            &["correlation.\"phi, alpha1\"", "strictly between"],
        ),
        (
            "[correlation]\n\"phi, alpha1\" = -1.5\n",
            &["correlation.\"phi, alpha1\"", "-1.5"],
        ),
        (
            "[correlation]\n\"phi, d\" = 0.5\n",
            &["correlation.\"phi, d\"", "d has no distribution"],
        ),
        (
            "[correlation]\n\"phi, phi\" = 0.5\n",
            &["correlation.\"phi, phi\"", "names phi twice"],
        ),
        (
            "[correlation]\n\"phi, alpha1\" = 0.5\n\"alpha1, phi\" = 0.2\n",
            &["given twice"],
        ),
        (
            "[correlation]\n\"phi, beta\" = 0.5\n",
            &["no random factor is named \"beta\"", "phi, alpha1, alpha2"],
        ),
        (
            "[correlation]\n\"phi\" = 0.5\n",
            &["correlation.\"phi\"", "name two random factors"],
        ),
        (
            "[correlation]\n\"phi, alpha1\" = 0.9\n\"alpha1, alpha2\" = 0.9\n\"phi, alpha2\" = -0.9\n",
            &[
                "not positive definite",
                "phi, alpha1 = 0.9",
                "alpha1, alpha2 = 0.9",
                "phi, alpha2 = -0.9",
            ],
        ),
    ];
    for (i, (section, expect)) in cases.iter().enumerate() {
        let path = study_file(&dir, &format!("bad{i}.toml"), &mc(section));
        refused(&["check", &path], expect);
    }
    // A point study does not sample: its [correlation] would be ignored.
    let point = study_file(
        &dir,
        "point.toml",
        "[study]\nname = \"p\"\nkind = \"point\"\n[correlation]\n\"phi, alpha1\" = 0.5\n",
    );
    refused(
        &["check", &point],
        &["[correlation]", "monte_carlo, allocate and uncertainty"],
    );
}

#[test]
fn a_monte_carlo_run_states_the_correlations_its_samples_carry() {
    let dir = scratch("correlation-mc");
    let path = study_file(
        &dir,
        "c.toml",
        &mc("[correlation]\n\"phi, alpha1\" = 0.6\n\"alpha2, alpha1\" = -0.3\n"),
    );
    let out = dir.join("out");
    let o = gyrotol(&["run", &path, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let s = read_json(&out.join("summary.json"));
    let c = s["correlations"].as_array().expect("the pairs");
    assert_eq!(c.len(), 2);
    for pair in c {
        let asked = pair["asked"].as_f64().unwrap();
        // A Gaussian copula's rank correlation: (6/π) asin(ρ/2).
        let expected = 6.0 / std::f64::consts::PI * (asked / 2.0).asin();
        assert!((pair["expected_rank"].as_f64().unwrap() - expected).abs() < 1e-12);
        let rank = pair["rank"].as_f64().unwrap();
        assert!((rank - expected).abs() < 3.0 / 64.0, "{pair}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Correlated inputs"));
    // The resolved study in the provenance carries the pairs as validated.
    let resolved = s["provenance"]["study"]["correlation"]
        .as_array()
        .expect("the pairs");
    assert_eq!(resolved.len(), 2);
}

#[test]
fn the_gum_carries_the_correlation_the_samples_carry() {
    // e is linear in Δz (offset held at 5 mm) and, for so small a φ, in φ:
    // the GUM's J U Jᵀ with r = 0.8 is exact, and the samples' covariance
    // must agree with it. Their contributions to Re e are of one order, so
    // the correlation's cross term moves u(Re e) by about a tenth.
    let text = |corr: &str| {
        format!(
            "[study]\nname = \"u\"\nkind = \"uncertainty\"\nsamples = 100000\ndigits = 1\n\
             [grid]\nhz = [60, 100]\n[defects]\nd = \"5 mm\"\n\
             phi = {{ dist = \"normal\", mean = \"0 deg\", sd = \"0.05 arcmin\" }}\n\
             dz = {{ tol = \"0.37 um\", dist = \"normal\" }}\n{corr}"
        )
    };
    let with = Study::parse(&text("[correlation]\n\"phi, dz\" = 0.8\n"), "u.toml", "u").unwrap();
    let without = Study::parse(&text(""), "u.toml", "u").unwrap();
    let r = run(&with, Default::default(), &|_| {}).unwrap();
    let r0 = run(&without, Default::default(), &|_| {}).unwrap();
    for (f, f0) in r.frequencies.iter().zip(&r0.frequencies) {
        assert_rel("u_re", f.u_re, f.gum.u_re, 0.01);
        assert_rel("u_im", f.u_im, f.gum.u_im, 0.01);
        assert!((f.r_re_im - f.gum.r_re_im).abs() < 0.02);
        let total: f64 = f.gum.lines.iter().map(|l| l.share).sum();
        assert!((total - 1.0).abs() < 1e-12);
        // The correlation changes the answer: without it the GUM differs.
        let (a, b) = (f.gum.u_re, f0.gum.u_re);
        assert!((a - b).abs() > 0.05 * b, "{a} {b}");
    }
    assert_eq!(r.correlations.len(), 1);
}

#[test]
fn an_allocation_indexes_a_correlated_group_as_one() {
    let dir = scratch("correlation-allocate");
    let text = format!("{SMALL_ALLOCATE}[correlation]\n\"phi, alpha1\" = 0.5\n");
    let path = study_file(&dir, "a.toml", &text);
    let out = dir.join("out");
    let o = gyrotol(&["run", &path, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let t = read_parquet(&out.join("tolerance_table.parquet"));
    assert_eq!(
        str_column(&t, "sobol_input"),
        ["phi + alpha1".to_string(), "phi + alpha1".to_string()]
    );
    assert!(o.stdout.contains("indexed as one input"), "{}", o.stdout);
}
