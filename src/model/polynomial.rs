//! Real polynomials in ascending powers, evaluated at complex points, with roots
//! from the eigenvalues of the companion matrix.

use super::C64;
use nalgebra::DMatrix;

/// p(x) = c[0] + c[1] x + c[2] x² + …
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    coefficients: Vec<f64>,
}

impl Polynomial {
    /// Trailing zero coefficients are dropped so that the degree is honest.
    pub fn new(mut coefficients: Vec<f64>) -> Self {
        while coefficients.len() > 1 && coefficients[coefficients.len() - 1] == 0.0 {
            coefficients.pop();
        }
        if coefficients.is_empty() {
            coefficients.push(0.0);
        }
        Polynomial { coefficients }
    }

    pub fn constant(c: f64) -> Self {
        Polynomial::new(vec![c])
    }

    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    pub fn degree(&self) -> usize {
        self.coefficients.len() - 1
    }

    pub fn is_zero(&self) -> bool {
        self.coefficients.iter().all(|&c| c == 0.0)
    }

    /// Horner's rule at a complex point.
    pub fn eval(&self, x: C64) -> C64 {
        self.coefficients
            .iter()
            .rev()
            .fold(C64::new(0.0, 0.0), |acc, &c| acc * x + c)
    }

    /// q(y) = p(k·y): the same polynomial in a scaled variable.
    pub fn in_scaled_variable(&self, k: f64) -> Self {
        let mut power = 1.0;
        let scaled = self
            .coefficients
            .iter()
            .map(|&c| {
                let v = c * power;
                power *= k;
                v
            })
            .collect();
        Polynomial::new(scaled)
    }

    pub fn scale(&self, k: f64) -> Self {
        Polynomial::new(self.coefficients.iter().map(|&c| c * k).collect())
    }

    pub fn add(&self, other: &Polynomial) -> Self {
        let n = self.coefficients.len().max(other.coefficients.len());
        let at = |p: &Polynomial, i: usize| p.coefficients.get(i).copied().unwrap_or(0.0);
        Polynomial::new((0..n).map(|i| at(self, i) + at(other, i)).collect())
    }

    pub fn mul(&self, other: &Polynomial) -> Self {
        let mut out = vec![0.0; self.coefficients.len() + other.coefficients.len() - 1];
        for (i, &a) in self.coefficients.iter().enumerate() {
            for (j, &b) in other.coefficients.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Polynomial::new(out)
    }

    /// All complex roots: eigenvalues of the companion matrix of the monic form.
    pub fn roots(&self) -> Vec<C64> {
        let n = self.degree();
        if n == 0 {
            return Vec::new();
        }
        let lead = self.coefficients[n];
        let mut companion = DMatrix::<f64>::zeros(n, n);
        for i in 1..n {
            companion[(i, i - 1)] = 1.0;
        }
        for i in 0..n {
            companion[(i, n - 1)] = -self.coefficients[i] / lead;
        }
        companion.complex_eigenvalues().iter().copied().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_a_known_polynomial() {
        // (x − 1)(x + 2)(x² + 2x + 5): roots 1, −2, −1 ± 2j.
        let p = Polynomial::new(vec![-1.0, 1.0])
            .mul(&Polynomial::new(vec![2.0, 1.0]))
            .mul(&Polynomial::new(vec![5.0, 2.0, 1.0]));
        let mut roots = p.roots();
        roots.sort_by(|a, b| (a.re, a.im).partial_cmp(&(b.re, b.im)).unwrap());
        let expected = [
            C64::new(-2.0, 0.0),
            C64::new(-1.0, -2.0),
            C64::new(-1.0, 2.0),
            C64::new(1.0, 0.0),
        ];
        for (r, e) in roots.iter().zip(expected) {
            assert!((r - e).norm() < 1e-12, "{r} vs {e}");
        }
    }

    #[test]
    fn scaled_variable() {
        let p = Polynomial::new(vec![1.0, 2.0, 3.0]);
        let q = p.in_scaled_variable(10.0);
        let x = C64::new(0.3, -0.2);
        assert!((q.eval(x) - p.eval(x * 10.0)).norm() < 1e-12);
    }
}
