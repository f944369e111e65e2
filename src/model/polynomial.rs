//! Real polynomials in ascending powers, evaluated at complex points, with roots
//! from the eigenvalues of the companion matrix.

use super::lanes::Lane;
use super::C64;
use nalgebra::Complex;
use nalgebra::{DMatrix, Schur};

/// Why the roots of a polynomial could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RootsError {
    #[error("a coefficient is not finite, or the monic form overflows")]
    NotFinite,
    #[error("the eigenvalue iteration did not converge within {0} QR steps")]
    NoConvergence(usize),
    #[error("the polynomial has degree {got} in f64, not {expected}: its leading terms under- or overflow")]
    LostDegree { expected: usize, got: usize },
}

/// p(x) by Horner's rule from coefficients lowest power first, in f64 or in
/// lanes of four samples (a lot's loops, `transfer::LoopsOf4`).
#[inline(always)]
pub fn horner<T: Lane>(coefficients: &[T], x: Complex<T>) -> Complex<T> {
    coefficients
        .iter()
        .rev()
        .fold(Complex::new(T::zero(), T::zero()), |acc, &c| acc * x + c)
}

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
        horner(&self.coefficients, x)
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

    /// All complex roots: eigenvalues of the companion matrix of the monic form,
    /// by a QR iteration bounded as LAPACK bounds it (30 steps per eigenvalue, at
    /// least 300), so that an ill-conditioned matrix gives an error, not a hang.
    pub fn roots(&self) -> Result<Vec<C64>, RootsError> {
        self.roots_within(30 * self.degree().max(10))
    }

    fn roots_within(&self, max_steps: usize) -> Result<Vec<C64>, RootsError> {
        let n = self.degree();
        if n == 0 {
            return Ok(Vec::new());
        }
        let lead = self.coefficients[n];
        let mut companion = DMatrix::<f64>::zeros(n, n);
        for i in 1..n {
            companion[(i, i - 1)] = 1.0;
        }
        for i in 0..n {
            companion[(i, n - 1)] = -self.coefficients[i] / lead;
        }
        if companion.iter().any(|c| !c.is_finite()) {
            return Err(RootsError::NotFinite);
        }
        let schur = Schur::try_new(companion, f64::EPSILON, max_steps)
            .ok_or(RootsError::NoConvergence(max_steps))?;
        let roots: Vec<C64> = schur.complex_eigenvalues().iter().copied().collect();
        if roots
            .iter()
            .any(|r| !(r.re.is_finite() && r.im.is_finite()))
        {
            return Err(RootsError::NotFinite);
        }
        Ok(roots)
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
        let mut roots = p.roots().unwrap();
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

    #[test]
    fn degree_twelve_roots_are_exact() {
        // Π (x − r_k) over the known roots −1, −2, …, −6 and −1 ± j·k, k = 1..3.
        let mut p = Polynomial::constant(1.0);
        let mut expected = Vec::new();
        for k in 1..=6 {
            p = p.mul(&Polynomial::new(vec![k as f64, 1.0]));
            expected.push(C64::new(-(k as f64), 0.0));
        }
        for k in 1..=3 {
            // (x + 1)² + k² = x² + 2x + 1 + k²
            let k = k as f64;
            p = p.mul(&Polynomial::new(vec![1.0 + k * k, 2.0, 1.0]));
            expected.push(C64::new(-1.0, k));
            expected.push(C64::new(-1.0, -k));
        }
        assert_eq!(p.degree(), 12);
        let roots = p.roots().unwrap();
        assert_eq!(roots.len(), 12);
        for e in expected {
            let nearest = roots
                .iter()
                .map(|r| (r - e).norm())
                .fold(f64::INFINITY, f64::min);
            // Clustered roots of a degree-12 polynomial: 1e-6 is ample and honest.
            assert!(nearest < 1e-6, "{e}: {nearest}");
        }
    }

    #[test]
    fn pathological_polynomials_return_an_error_promptly() {
        // Coefficients spanning 1e-300..1e300: the monic form overflows.
        let p = Polynomial::new(vec![1e300, 1.0, 1e-300]);
        assert_eq!(p.roots(), Err(RootsError::NotFinite));
        // x⁶ + 1: six roots on the unit circle, a companion matrix on which the
        // unshifted-start Francis iteration stalls; unbounded, it never returned.
        let started = std::time::Instant::now();
        let p = Polynomial::new(vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(p.roots(), Err(RootsError::NoConvergence(300)));
        assert!(started.elapsed().as_secs() < 5);
        // A well-behaved polynomial given too few steps stops the same way.
        let q = Polynomial::new(vec![6.0, 11.0, 6.0, 1.0]);
        assert_eq!(q.roots_within(1), Err(RootsError::NoConvergence(1)));
        assert_eq!(q.roots().map(|r| r.len()), Ok(3));
    }
}
