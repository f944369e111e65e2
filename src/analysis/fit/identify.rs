//! Whether a record identifies the parameters of a fit: each must move the
//! weighted residuals at first order, and no combination of them may move
//! them much less than its parts (the column-scaled Jacobian's condition
//! number, Belsley's collinearity diagnostic).

use super::parameters::FitParameter;
use nalgebra::DMatrix;

/// A condition number beyond this: some combination is determined 10⁸
/// times worse than the parameters one at a time, so its uncertainty is
/// the Jacobian's rounding, not the record's information.
pub const MAX_CONDITION: f64 = 1e8;

/// The condition number of the column-scaled weighted Jacobian `j`, or why
/// the record does not identify the parameters (naming them).
pub fn condition(
    j: &DMatrix<f64>,
    parameters: &[FitParameter],
    values: &[f64],
) -> Result<f64, String> {
    let norms: Vec<f64> = (0..j.ncols()).map(|k| j.column(k).norm()).collect();
    let largest = norms.iter().copied().fold(0.0, f64::max);
    for (k, &c) in norms.iter().enumerate() {
        if c == 0.0 || c <= 1e-12 * largest || !c.is_finite() {
            let p = parameters[k];
            return Err(format!(
                "{} is not identified: the record's outputs do not move with it at first \
                 order about {} {} (it enters at second order, or through a coefficient \
                 that is zero here); leave it out and it stays at the study's value",
                p.key(),
                crate::units::plain(values[k]),
                p.unit()
            ));
        }
    }
    let mut scaled = j.clone();
    for (k, c) in norms.iter().enumerate() {
        scaled.column_mut(k).scale_mut(1.0 / c);
    }
    let svd = scaled.svd(false, true);
    let s = &svd.singular_values;
    let (hi, lo) = (s.max(), s.min());
    let cond = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    if cond > MAX_CONDITION {
        let v_t = svd.v_t.expect("the SVD was asked for V");
        let smallest = (0..s.len())
            .min_by(|&a, &b| s[a].total_cmp(&s[b]))
            .expect("a fit has a parameter");
        let row = v_t.row(smallest);
        let mut involved: Vec<(f64, &str)> = (0..row.len())
            .filter(|&k| row[k].abs() >= 0.2)
            .map(|k| (row[k].abs(), parameters[k].key()))
            .collect();
        involved.sort_by(|a, b| b.0.total_cmp(&a.0));
        let names: Vec<&str> = involved.iter().map(|(_, n)| *n).collect();
        return Err(format!(
            "{} are not identified apart: a combination of them moves the record's outputs \
             {:.1e} times less than they move them one at a time (condition number, above \
             {:.0e}); fit fewer of them",
            names.join(" and "),
            cond,
            MAX_CONDITION
        ));
    }
    Ok(cond)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::factors::Factor;
    use crate::model::lot::LotParameter;

    fn ps() -> Vec<FitParameter> {
        vec![
            FitParameter(Factor::Phi),
            FitParameter(Factor::Lot(LotParameter::Inertia)),
        ]
    }

    #[test]
    fn a_zero_column_is_named() {
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 2.0, 0.0, 3.0, 0.0]);
        let e = condition(&j, &ps(), &[0.0, 1.4e-6]).unwrap_err();
        assert!(e.starts_with("inertia is not identified"), "{e}");
    }

    #[test]
    fn collinear_columns_are_named_and_independent_ones_pass() {
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
        let e = condition(&j, &ps(), &[0.0, 1.4e-6]).unwrap_err();
        assert!(
            e.contains("phi and inertia") || e.contains("inertia and phi"),
            "{e}"
        );
        // Orthogonal columns of any lengths: condition 1.
        let j = DMatrix::from_row_slice(2, 2, &[5.0, 0.0, 0.0, 1e-3]);
        assert!((condition(&j, &ps(), &[0.0, 1.0]).unwrap() - 1.0).abs() < 1e-12);
    }
}
