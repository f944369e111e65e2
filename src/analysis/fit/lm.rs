//! Levenberg–Marquardt for a weighted least-squares problem min Σ r_i(x)²
//! (Marquardt 1963, with Moré's scaling of the damping by diag JᵀJ), the
//! Jacobian by central differences in scaled variables z = x/scale.
//!
//! The residual function may refuse a point (None: outside the model's
//! domain); a step there is rejected as one that does not lower χ².

use nalgebra::{DMatrix, DVector};

/// A step of the differences, in scaled units (x/scale): central differences
/// then carry an error of about h² ≈ 1e-12 of the curvature, below any
/// record's noise.
const DIFFERENCE_STEP: f64 = 1e-6;
/// Converged when no parameter's gradient is more than this cosine of the
/// residual (MINPACK's gtol) ...
const GRADIENT_TOLERANCE: f64 = 1e-10;
/// ... or a step lowers χ² by less than this fraction and moves no scaled
/// parameter by more than `STEP_TOLERANCE`.
const CHI2_TOLERANCE: f64 = 1e-13;
const STEP_TOLERANCE: f64 = 1e-9;
/// The damping beyond which no step lowers χ²: the point is a minimum to
/// the precision of the arithmetic, or the fit is stuck.
const MAX_DAMPING: f64 = 1e16;

#[derive(Debug, Clone)]
pub struct Solution {
    pub x: Vec<f64>,
    pub residuals: Vec<f64>,
    /// ∂r/∂x at `x` (rows: residuals; columns: parameters, unscaled).
    pub jacobian: DMatrix<f64>,
    pub chi2: f64,
    pub iterations: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The start is outside the model's domain.
    Start,
    /// `iterations` steps without meeting the tolerances; the last χ² and
    /// the largest gradient cosine.
    NotConverged {
        iterations: usize,
        chi2: f64,
        gradient: f64,
    },
    /// No step lowers χ² though the point is no minimum: the residuals'
    /// differences are rounding along some parameter.
    Stuck {
        iterations: usize,
        chi2: f64,
        gradient: f64,
    },
}

/// The residuals' Jacobian at x by central differences (one-sided where a
/// neighbour is outside the domain); None where both are.
pub fn jacobian(
    f: &dyn Fn(&[f64]) -> Option<Vec<f64>>,
    x: &[f64],
    scale: &[f64],
    at_x: &[f64],
) -> Option<DMatrix<f64>> {
    let n = at_x.len();
    let mut j = DMatrix::zeros(n, x.len());
    for k in 0..x.len() {
        let h = DIFFERENCE_STEP * scale[k];
        let moved = |by: f64| {
            let mut y = x.to_vec();
            y[k] += by;
            f(&y)
        };
        let column: Vec<f64> = match (moved(h), moved(-h)) {
            (Some(p), Some(m)) => p.iter().zip(&m).map(|(p, m)| (p - m) / (2.0 * h)).collect(),
            (Some(p), None) => p.iter().zip(at_x).map(|(p, c)| (p - c) / h).collect(),
            (None, Some(m)) => at_x.iter().zip(&m).map(|(c, m)| (c - m) / h).collect(),
            (None, None) => return None,
        };
        j.set_column(k, &DVector::from_vec(column));
    }
    Some(j)
}

/// The largest |gradient| cosine: max_k |J_kᵀ r| / (‖J_k‖ ‖r‖).
fn gradient_cosine(j: &DMatrix<f64>, r: &DVector<f64>) -> f64 {
    let g = j.transpose() * r;
    let rn = r.norm();
    if rn == 0.0 {
        return 0.0;
    }
    (0..j.ncols())
        .map(|k| {
            let c = j.column(k).norm();
            if c == 0.0 {
                0.0
            } else {
                g[k].abs() / (c * rn)
            }
        })
        .fold(0.0, f64::max)
}

/// Minimize Σ f(x)² from `start`; `scale` is each parameter's typical size
/// (its steps and differences are taken in units of it).
pub fn minimize(
    f: &dyn Fn(&[f64]) -> Option<Vec<f64>>,
    start: &[f64],
    scale: &[f64],
    max_iterations: usize,
) -> Result<Solution, Failure> {
    let p = start.len();
    let mut x = start.to_vec();
    let mut r = DVector::from_vec(f(&x).ok_or(Failure::Start)?);
    let mut chi2 = r.norm_squared();
    let mut lambda = 1e-3;
    let s = DVector::from_column_slice(scale);
    let mut last_gradient = f64::INFINITY;
    for iteration in 1..=max_iterations {
        let j = jacobian(f, &x, scale, r.as_slice()).ok_or(Failure::Start)?;
        last_gradient = gradient_cosine(&j, &r);
        if last_gradient < GRADIENT_TOLERANCE {
            return Ok(solution(x, r, j, chi2, iteration - 1));
        }
        // In scaled variables: J_z = J·diag(scale).
        let jz = &j * DMatrix::from_diagonal(&s);
        let a = jz.transpose() * &jz;
        let g = jz.transpose() * &r;
        let floor = a.diagonal().max() * 1e-30;
        loop {
            let mut damped = a.clone();
            for k in 0..p {
                damped[(k, k)] += lambda * a[(k, k)].max(floor);
            }
            let step = damped.cholesky().map(|c| c.solve(&(-&g)));
            let Some(dz) = step else {
                lambda *= 10.0;
                if lambda > MAX_DAMPING {
                    break;
                }
                continue;
            };
            let trial: Vec<f64> = (0..p).map(|k| x[k] + dz[k] * scale[k]).collect();
            let lowered = f(&trial)
                .map(DVector::from_vec)
                .filter(|rt| rt.norm_squared() < chi2);
            match lowered {
                Some(rt) => {
                    let chi2_trial = rt.norm_squared();
                    let z_size = (0..p).map(|k| (x[k] / scale[k]).abs()).fold(0.0, f64::max);
                    let small = (chi2 - chi2_trial) <= CHI2_TOLERANCE * chi2
                        && dz.amax() <= STEP_TOLERANCE * (1.0 + z_size);
                    x = trial;
                    r = rt;
                    chi2 = chi2_trial;
                    lambda = (lambda / 10.0).max(1e-12);
                    if small {
                        let j = jacobian(f, &x, scale, r.as_slice()).ok_or(Failure::Start)?;
                        return Ok(solution(x, r, j, chi2, iteration));
                    }
                    break;
                }
                None => {
                    lambda *= 10.0;
                    if lambda > MAX_DAMPING {
                        break;
                    }
                }
            }
        }
        if lambda > MAX_DAMPING {
            // No step lowers χ²: a minimum to the arithmetic's precision when
            // the Gauss–Newton step to it is below the step tolerance (the
            // residuals may be rounding alone, as a noiseless record's are,
            // and then their cosine with the gradient says nothing).
            let newton = a.clone().cholesky().map(|c| c.solve(&(-&g)));
            let z_size = (0..p).map(|k| (x[k] / scale[k]).abs()).fold(0.0, f64::max);
            // Or the gradient is nearly orthogonal to the residuals: χ² is
            // then within about cos² of it of the minimum.
            if last_gradient < 1e-6
                || newton.is_some_and(|dz| dz.amax() <= 10.0 * STEP_TOLERANCE * (1.0 + z_size))
            {
                return Ok(solution(x, r, j, chi2, iteration));
            }
            return Err(Failure::Stuck {
                iterations: iteration,
                chi2,
                gradient: last_gradient,
            });
        }
    }
    Err(Failure::NotConverged {
        iterations: max_iterations,
        chi2,
        gradient: last_gradient,
    })
}

fn solution(
    x: Vec<f64>,
    r: DVector<f64>,
    jacobian: DMatrix<f64>,
    chi2: f64,
    iterations: usize,
) -> Solution {
    Solution {
        x,
        residuals: r.as_slice().to_vec(),
        jacobian,
        chi2,
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: r = (10(y − x²), 1 − x), minimum at (1, 1).
    #[test]
    fn finds_the_rosenbrock_minimum_from_the_usual_start() {
        let f = |v: &[f64]| Some(vec![10.0 * (v[1] - v[0] * v[0]), 1.0 - v[0]]);
        let s = minimize(&f, &[-1.2, 1.0], &[1.0, 1.0], 200).expect("converges");
        assert!(
            (s.x[0] - 1.0).abs() < 1e-8 && (s.x[1] - 1.0).abs() < 1e-8,
            "{:?}",
            s.x
        );
        assert!(s.chi2 < 1e-16);
    }

    /// A straight line through noiseless points: the direct solve's answer.
    #[test]
    fn a_linear_problem_gives_the_normal_equations_answer() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, 2.9, 5.2, 7.1, 8.8];
        let f = |v: &[f64]| Some(t.iter().zip(&y).map(|(t, y)| v[0] + v[1] * t - y).collect());
        let s = minimize(&f, &[0.0, 0.0], &[1.0, 1.0], 100).expect("converges");
        // Normal equations for y = a + b t: b = Sxy/Sxx, a = ȳ − b t̄.
        let (tm, ym) = (2.0, y.iter().sum::<f64>() / 5.0);
        let sxy: f64 = t.iter().zip(&y).map(|(t, y)| (t - tm) * (y - ym)).sum();
        let sxx: f64 = t.iter().map(|t| (t - tm) * (t - tm)).sum();
        let b = sxy / sxx;
        // To the differences' rounding (about 1e-16/h = 1e-10).
        assert!(
            (s.x[1] - b).abs() < 1e-9 && (s.x[0] - (ym - b * tm)).abs() < 1e-9,
            "{:?} vs {b} {} after {}",
            s.x,
            ym - b * tm,
            s.iterations
        );
    }

    #[test]
    fn a_start_outside_the_domain_is_refused() {
        let f = |_: &[f64]| None;
        assert_eq!(
            minimize(&f, &[1.0], &[1.0], 10).unwrap_err(),
            Failure::Start
        );
    }
}
