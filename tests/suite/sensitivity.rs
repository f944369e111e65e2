//! The Sobol' estimators, through the same pick-and-freeze driver as the gyro
//! model, on functions with analytic indices: Ishigami (a = 7, b = 0.1) and a
//! linear model with known variance shares. The gyro model's indices, on every
//! backend, are in tests/backends/sensitivity.rs.

use gyrotol::engine::sensitivity::{from_b, matrices, pick_and_freeze};
use gyrotol::sampling::design::Design;
use gyrotol::sampling::distributions::{Distribution, Uniform};
use gyrotol::stats::sobol_indices::{batches_for, SobolEstimate, SobolSums};
use gyrotol::study::DesignName;
use std::f64::consts::PI;

/// Run `f` over k inputs uniform on `ranges` through the pick-and-freeze driver.
fn indices(
    design: DesignName,
    n: u64,
    ranges: &[(f64, f64)],
    f: &(dyn Fn(&[f64]) -> f64 + Sync),
) -> Vec<SobolEstimate> {
    let k = ranges.len();
    let d = Design::new(design, 99, n, 2 * k).unwrap();
    let dists: Vec<Distribution> = ranges
        .iter()
        .map(|&(a, b)| Distribution::Uniform(Uniform::new(a, b).unwrap()))
        .collect();
    let mut sums = SobolSums::new(k, 1, batches_for(n));
    let model = |j: u64, values: &mut [Vec<f64>]| {
        for (m, out) in values.iter_mut().enumerate() {
            let x: Vec<f64> = (0..k)
                .map(|i| dists[i].quantile(&d.draw(j, if from_b(m, i) { k + i } else { i })))
                .collect();
            out[0] = f(&x);
        }
    };
    assert_eq!(matrices(k), k + 2);
    pick_and_freeze(k, 1, 0..n, &mut sums, &model);
    sums.estimate(0, 300, 5)
}

fn ishigami(x: &[f64]) -> f64 {
    let (a, b) = (7.0, 0.1);
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}

/// Analytic Ishigami indices (Homma & Saltelli 1996).
fn ishigami_truth() -> ([f64; 3], [f64; 3]) {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}

fn check(name: &str, est: &[SobolEstimate], s1: &[f64], st: &[f64]) {
    for (i, e) in est.iter().enumerate() {
        assert!(
            e.s1_lo <= s1[i] && s1[i] <= e.s1_hi,
            "{name}: S1[{i}] = {} not in [{}, {}] (estimate {})",
            s1[i],
            e.s1_lo,
            e.s1_hi,
            e.s1
        );
        assert!(
            e.st_lo <= st[i] && st[i] <= e.st_hi,
            "{name}: ST[{i}] = {} not in [{}, {}] (estimate {})",
            st[i],
            e.st_lo,
            e.st_hi,
            e.st
        );
        // The intervals are informative, not the whole unit interval.
        assert!(e.st_hi - e.st_lo < 0.2, "{name}: ST[{i}] interval too wide");
    }
}

#[test]
fn ishigami_indices_are_recovered_within_their_intervals() {
    let (s1, st) = ishigami_truth();
    assert!((s1[0] - 0.3139).abs() < 1e-3 && (st[2] - 0.2437).abs() < 1e-3);
    let box3 = [(-PI, PI); 3];
    for design in [DesignName::Sobol, DesignName::Mc] {
        let est = indices(design, 1 << 14, &box3, &ishigami);
        check(&format!("Ishigami {design:?}"), &est, &s1, &st);
    }
}

#[test]
fn a_linear_model_recovers_its_variance_shares() {
    let c = [3.0, 2.0, 1.0, 0.0];
    // X_i uniform on [−1, 1]: var c_i² / 3, shares c_i² / Σ c_j², first order = total.
    let total: f64 = c.iter().map(|x| x * x).sum();
    let shares: Vec<f64> = c.iter().map(|x| x * x / total).collect();
    let est = indices(
        DesignName::Sobol,
        1 << 13,
        &[(-1.0, 1.0); 4],
        &|x: &[f64]| (0..4).map(|i| c[i] * x[i]).sum(),
    );
    check("linear", &est, &shares, &shares);
    assert!(
        est[3].st.abs() < 1e-12,
        "a factor with no effect has ST = 0"
    );
}
