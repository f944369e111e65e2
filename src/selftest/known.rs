//! The sampling the CPU shares with the f64 model, against published values:
//! Philox4x32-10's known-answer vectors (Random123), the first 32 unscrambled
//! Sobol' points in 10 dimensions (Joe–Kuo directions) and the standard
//! normal quantile in both tails. The CPU backend and the model draw through
//! the same functions, so their parity cannot see a fault here; these can.
//! The files are the test suite's (`tests/data`), built in.

use crate::sampling::distributions::normal::inverse_cdf;
use crate::sampling::{philox, sobol};

const PHILOX: &str = include_str!("../../tests/data/philox4x32_10_kat.txt");
const SOBOL: &str = include_str!("../../tests/data/sobol_unscrambled_32x10.txt");
const NORMAL: &str = include_str!("../../tests/data/normal_quantiles.txt");

/// The quantiles' relative tolerance (the suite's).
pub const QUANTILE_REL: f64 = 1e-12;

/// What the comparison found: values compared, the quantiles' largest
/// relative deviation, and each mismatch.
pub struct Known {
    pub values: u64,
    pub quantile_rel: f64,
    pub failures: Vec<String>,
}

fn rows(text: &str) -> impl Iterator<Item = Vec<&str>> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split_whitespace().collect())
}

pub fn check() -> Known {
    let mut k = Known {
        values: 0,
        quantile_rel: 0.0,
        failures: Vec::new(),
    };
    for row in rows(PHILOX) {
        let hex: Vec<u32> = row
            .iter()
            .map(|h| u32::from_str_radix(h, 16).expect("the built-in vectors are hex"))
            .collect();
        let (ctr, key) = ([hex[0], hex[1], hex[2], hex[3]], [hex[4], hex[5]]);
        let got = philox::block(ctr, key);
        k.values += 4;
        if got[..] != hex[6..10] {
            k.failures.push(format!(
                "Philox4x32-10 at counter {ctr:08x?} key {key:08x?}: {got:08x?}, published {:08x?}",
                &hex[6..10]
            ));
        }
    }
    for (i, row) in rows(SOBOL).enumerate() {
        for (dim, cell) in row.iter().enumerate() {
            let published: f64 = cell.parse().expect("the built-in points are numbers");
            let x = sobol::point(i as u32, dim) as f64 / 4_294_967_296.0;
            k.values += 1;
            if (x - published).abs() >= 1e-10 {
                k.failures.push(format!(
                    "Sobol' point {i}, dimension {dim}: {x}, published {published}"
                ));
            }
        }
    }
    for row in rows(NORMAL) {
        let p: f64 = row[0].parse().expect("the built-in quantiles are numbers");
        let published: f64 = row[1].parse().expect("the built-in quantiles are numbers");
        let z = inverse_cdf(p);
        k.values += 1;
        let rel = (z - published).abs() / published.abs().max(1e-300);
        if published != 0.0 {
            k.quantile_rel = k.quantile_rel.max(rel);
        }
        if (z - published).abs() > (QUANTILE_REL * published.abs()).max(1e-15) {
            k.failures.push(format!(
                "normal quantile at p = {p:e}: {z:.17}, published {published:.17}"
            ));
        }
    }
    k
}
