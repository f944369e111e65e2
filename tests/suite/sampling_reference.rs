//! Sampling against reference data (`tests/data`, copied from the project's
//! shared reference set): Philox known answers, normal quantiles, Joe–Kuo Sobol'
//! points; and the stratification of the LHS and scrambled Sobol' designs.

use gyrotol::sampling::design::Design;
use gyrotol::sampling::distributions::normal::inverse_cdf;
use gyrotol::sampling::distributions::{Distribution, Normal};
use gyrotol::sampling::philox::{self, Philox4x32};
use gyrotol::sampling::{lhs, sobol};
use gyrotol::study::DesignName;
use rand::{RngCore, SeedableRng};

fn data(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn rows(name: &str) -> Vec<Vec<String>> {
    data(name)
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(String::from).collect())
        .collect()
}

#[test]
fn philox_known_answers() {
    let kat = rows("philox4x32_10_kat.txt");
    assert_eq!(kat.len(), 3);
    for row in kat {
        let hex: Vec<u32> = row
            .iter()
            .map(|h| u32::from_str_radix(h, 16).unwrap())
            .collect();
        let (ctr, key, expected) = (
            [hex[0], hex[1], hex[2], hex[3]],
            [hex[4], hex[5]],
            [hex[6], hex[7], hex[8], hex[9]],
        );
        assert_eq!(
            philox::block(ctr, key),
            expected,
            "counter {ctr:08x?} key {key:08x?}"
        );
        // The RngCore stream starts with the same block.
        let mut rng = Philox4x32::new(key, ctr);
        let words = [
            rng.next_u32(),
            rng.next_u32(),
            rng.next_u32(),
            rng.next_u32(),
        ];
        assert_eq!(words, expected);
    }
}

#[test]
fn philox_stream_advances_the_counter() {
    let mut rng = Philox4x32::seed_from_u64(7);
    let mut first = [0u32; 8];
    first.iter_mut().for_each(|w| *w = rng.next_u32());
    assert_eq!(&first[..4], &philox::block([0, 0, 0, 0], philox::key(7)));
    assert_eq!(&first[4..], &philox::block([1, 0, 0, 0], philox::key(7)));
    assert_eq!(
        philox::draw(philox::key(7), 5, 6, 2),
        philox::block([5, 0, 1, 2], philox::key(7))[2]
    );
    // A sample beyond 2^32 uses the high word of the counter.
    assert_eq!(
        philox::draw(philox::key(7), 1 << 32, 0, 0),
        philox::block([0, 1, 0, 0], philox::key(7))[0]
    );
}

#[test]
fn normal_quantiles_in_both_tails() {
    let table = rows("normal_quantiles.txt");
    assert!(table.len() >= 19);
    for row in table {
        let p: f64 = row[0].parse().unwrap();
        let expected: f64 = row[1].parse().unwrap();
        let z = inverse_cdf(p);
        let tol = 1e-12 * expected.abs().max(1e-300);
        assert!(
            (z - expected).abs() <= tol.max(1e-15),
            "Φ⁻¹({p:e}) = {z:.17}, reference {expected:.17}"
        );
    }
    // The value, to 1e-12.
    assert!((inverse_cdf(0.975) - 1.959_963_984_540_054).abs() < 1e-12);
}

#[test]
fn normal_cdf_inverts_the_quantile() {
    use gyrotol::sampling::distributions::normal::{cdf, survival};
    for row in rows("normal_quantiles.txt") {
        let p: f64 = row[0].parse().unwrap();
        let z: f64 = row[1].parse().unwrap();
        let back = if p < 0.5 { cdf(z) } else { survival(z) };
        let tail = if p < 0.5 { p } else { 1.0 - p };
        if tail > 1e-290 {
            assert!(
                ((back - tail) / tail).abs() < 1e-11,
                "p = {p:e}: {back:e} vs {tail:e}"
            );
        }
    }
}

#[test]
fn latin_hypercube_hits_each_stratum_once() {
    for n in [1u64, 10, 1000, 1024, 4097] {
        let design = Design::new(DesignName::Lhs, 99, n, 3).unwrap();
        for dim in 0..3 {
            let mut hit = vec![0u32; n as usize];
            for i in 0..n {
                let u = design.draw(i, dim).lower;
                assert!(u > 0.0 && u < 1.0);
                hit[(u * n as f64) as usize] += 1;
            }
            assert!(hit.iter().all(|&h| h == 1), "n = {n}, dim {dim}");
        }
    }
    assert!(Design::new(DesignName::Lhs, 1, lhs::MAX_SAMPLES + 1, 1).is_err());
}

#[test]
fn unscrambled_sobol_points_match_joe_kuo() {
    let table = rows("sobol_unscrambled_32x10.txt");
    assert_eq!(table.len(), 32);
    for (i, row) in table.iter().enumerate() {
        for (dim, cell) in row.iter().enumerate() {
            let expected: f64 = cell.parse().unwrap();
            let x = sobol::point(i as u32, dim) as f64 / 4_294_967_296.0;
            assert!(
                (x - expected).abs() < 1e-10,
                "point {i}, dim {dim}: {x} vs {expected}"
            );
        }
    }
}

#[test]
fn scrambled_sobol_keeps_the_net_stratification() {
    let m = 10;
    let n = 1u64 << m;
    let design = Design::new(DesignName::Sobol, 2022, n, 10).unwrap();
    let u: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..10).map(|d| design.draw(i, d).lower).collect())
        .collect();
    // Every dimension: each of the 2^m intervals holds one point.
    for dim in 0..10 {
        let mut hit = vec![0; n as usize];
        u.iter()
            .for_each(|p| hit[(p[dim] * n as f64) as usize] += 1);
        assert!(hit.iter().all(|&h| h == 1), "dim {dim}");
    }
    // The first two dimensions form a (0, m, 2)-net: every 2^a × 2^(m−a) box holds one point.
    for a in 0..=m {
        let (nx, ny) = (1usize << a, 1usize << (m - a));
        let mut hit = vec![0; nx * ny];
        u.iter()
            .for_each(|p| hit[(p[0] * nx as f64) as usize * ny + (p[1] * ny as f64) as usize] += 1);
        assert!(hit.iter().all(|&h| h == 1), "boxes 2^{a} × 2^{}", m - a);
    }
    // Scrambling changed the points.
    assert_ne!(design.bits(1, 0), sobol::point(1, 0));
}

#[test]
fn philox_drives_rand_distr_and_agrees_with_the_inverse_cdf() {
    use rand_distr::Distribution as _;
    // Two-sample Kolmogorov–Smirnov: rand_distr's normal (fed by Philox as an
    // RngCore) against our inverse-CDF normal on Philox draws. Fixed seeds.
    let n = 20_000;
    let mut rng = Philox4x32::seed_from_u64(11);
    let reference = rand_distr::Normal::new(0.0, 1.0).unwrap();
    let mut a: Vec<f64> = (0..n).map(|_| reference.sample(&mut rng)).collect();
    let ours = Distribution::Normal(Normal::new(0.0, 1.0).unwrap());
    let design = Design::new(DesignName::Mc, 12, n as u64, 1).unwrap();
    let mut b: Vec<f64> = (0..n as u64)
        .map(|i| ours.quantile(&design.draw(i, 0)))
        .collect();
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (mut i, mut j, mut d) = (0, 0, 0.0f64);
    while i < n && j < n {
        if a[i] <= b[j] {
            i += 1;
        } else {
            j += 1;
        }
        d = d.max((i as f64 - j as f64).abs() / n as f64);
    }
    // Critical value at α = 0.001: 1.95 √(2/n).
    assert!(d < 1.95 * (2.0 / n as f64).sqrt(), "KS distance {d}");
}
