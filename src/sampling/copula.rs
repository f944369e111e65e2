//! The Gaussian copula of correlated inputs (docs/model.md §13): each
//! correlated factor's unit draw becomes a normal score z = Φ⁻¹(u), the
//! scores are correlated through the Cholesky factor L of the correlation
//! matrix (z' = L z), and each z' becomes a unit draw again, Φ(z'), which the
//! factor's own inverse CDF takes as it takes any draw. A factor in no pair
//! keeps its draw, bit for bit.
//!
//! `shaders/designs.wgsl`'s `correlate` is the f32 twin.

use super::distributions::normal::{erfc, standard_quantile};
use super::unit_draw::UnitDraw;
use crate::limits::MAX_RANDOM_FACTORS;

/// The lower-triangular Cholesky factor of a correlation matrix over the
/// random factors (row-major, n × n), and which factors it mixes.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianCopula {
    n: usize,
    lower: Vec<f64>,
    correlated: Vec<bool>,
    /// Whose normal score a correlated factor's row reads.
    scored: Vec<bool>,
}

/// Why a matrix has no Cholesky factor: its leading minor of this order is
/// not positive (the factors 0..=order together).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotPositiveDefinite {
    pub order: usize,
}

impl GaussianCopula {
    /// The copula of the symmetric correlation matrix `r` (row-major, n × n,
    /// ones on the diagonal).
    pub fn new(n: usize, r: &[f64]) -> Result<GaussianCopula, NotPositiveDefinite> {
        assert_eq!(r.len(), n * n, "an n × n matrix");
        let mut l = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                let dot: f64 = (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum();
                if i == j {
                    let d = r[i * n + i] - dot;
                    // A pivot this small is a matrix at the edge of definiteness:
                    // its draws would not carry the correlations asked for.
                    if d.is_nan() || d <= 1e-12 {
                        return Err(NotPositiveDefinite { order: i });
                    }
                    l[i * n + i] = d.sqrt();
                } else {
                    l[i * n + j] = (r[i * n + j] - dot) / l[j * n + j];
                }
            }
        }
        // A factor's draw changes where its row of L reaches an earlier
        // factor; the first of a group has the row e_i and keeps its draw.
        let correlated: Vec<bool> = (0..n)
            .map(|i| (0..i).any(|j| l[i * n + j] != 0.0))
            .collect();
        let scored = (0..n)
            .map(|j| (j..n).any(|i| correlated[i] && l[i * n + j] != 0.0))
            .collect();
        Ok(GaussianCopula {
            n,
            lower: l,
            correlated,
            scored,
        })
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// L, row-major.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    pub fn is_correlated(&self, i: usize) -> bool {
        self.correlated[i]
    }

    /// The correlated draws of one sample, in place: `draws[i]` is factor i's.
    pub fn correlate(&self, draws: &mut [UnitDraw]) {
        let scores = self.correlated_scores(draws);
        for (i, draw) in draws.iter_mut().enumerate() {
            if self.correlated[i] {
                *draw = from_normal_score(scores[i]);
            }
        }
    }

    /// The correlated normal scores z' = L z of one sample's draws, at the
    /// correlated factors (the others' entries are not set): for a factor
    /// whose inverse CDF is a function of the score, its value directly
    /// (`Distribution::at_normal_score`).
    pub fn correlated_scores(&self, draws: &[UnitDraw]) -> [f64; MAX_RANDOM_FACTORS] {
        assert_eq!(draws.len(), self.n, "one draw per factor");
        let mut scores = [0.0; MAX_RANDOM_FACTORS];
        for ((z, u), &scored) in scores.iter_mut().zip(draws).zip(&self.scored) {
            if scored {
                *z = standard_quantile(0.5 * u.centered, u.lower, u.upper);
            }
        }
        let mut out = [0.0; MAX_RANDOM_FACTORS];
        for (i, o) in out.iter_mut().enumerate().take(self.n) {
            if self.correlated[i] {
                let row = &self.lower[i * self.n..i * self.n + i + 1];
                *o = row.iter().zip(&scores).map(|(l, z)| l * z).sum();
            }
        }
        out
    }
}

/// The unit draw whose normal score is z: the smaller of u = Φ(z) and
/// 1 − u = Φ(−z) from erfc (accurate in its tail), the larger as 1 less it
/// (at least ½, so it loses nothing), 2u − 1 from the smaller too.
pub fn from_normal_score(z: f64) -> UnitDraw {
    let tail = 0.5 * erfc(z.abs() / std::f64::consts::SQRT_2);
    let (lower, upper) = if z < 0.0 {
        (tail, 1.0 - tail)
    } else {
        (1.0 - tail, tail)
    };
    UnitDraw {
        lower,
        upper,
        centered: (1.0 - 2.0 * tail).copysign(z),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cholesky_factor_reproduces_the_matrix() {
        let r = [1.0, 0.6, 0.2, 0.6, 1.0, -0.3, 0.2, -0.3, 1.0];
        let c = GaussianCopula::new(3, &r).unwrap();
        let l = c.lower();
        for i in 0..3 {
            for j in 0..3 {
                let v: f64 = (0..3).map(|k| l[i * 3 + k] * l[j * 3 + k]).sum();
                assert!((v - r[i * 3 + j]).abs() < 1e-15, "{i} {j}");
            }
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_names_its_order() {
        // ρ12 = ρ23 = 0.9 and ρ13 = −0.9 cannot hold at once.
        let r = [1.0, 0.9, -0.9, 0.9, 1.0, 0.9, -0.9, 0.9, 1.0];
        assert_eq!(
            GaussianCopula::new(3, &r),
            Err(NotPositiveDefinite { order: 2 })
        );
    }

    #[test]
    fn a_normal_score_is_a_unit_draw_in_all_three_forms() {
        for z in [-8.0, -1.5, -1e-9, 0.0, 0.3, 2.0, 7.5] {
            let u = from_normal_score(z);
            let phi = super::super::distributions::normal::cdf(z);
            assert!(
                (u.lower - phi).abs() <= 1e-15 * phi.max(1e-300) + 1e-17,
                "{z}"
            );
            assert!((u.lower + u.upper - 1.0).abs() < 1e-15);
            assert!((u.centered - (u.lower - u.upper)).abs() < 1e-15);
        }
    }

    #[test]
    fn an_uncorrelated_factor_keeps_its_draw() {
        let r = [1.0, 0.5, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 1.0];
        let c = GaussianCopula::new(3, &r).unwrap();
        let mut d = [
            UnitDraw::from_bits(7),
            UnitDraw::from_bits(1 << 31),
            UnitDraw::from_bits(123_456_789),
        ];
        let third = d[2];
        c.correlate(&mut d);
        assert_eq!(d[2], third);
        // The first factor's row of L is (1, 0, 0): it keeps its draw too.
        assert_eq!(d[0], UnitDraw::from_bits(7));
        assert_ne!(d[1], UnitDraw::from_bits(1 << 31));
    }
}
