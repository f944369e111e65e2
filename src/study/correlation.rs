//! `[correlation]`: pairs of random factors with a correlation coefficient,
//! `"alpha1, alpha2" = 0.6` (one fixture), `"angular_momentum, inertia" = 0.8`
//! (one rotor). Checked here: two random factors a pair, each pair once, a
//! coefficient strictly inside (−1, 1), and a matrix that is positive
//! definite (else the pairs that make it not). docs/model.md §13.

use super::defects::Defects;
use super::source::Source;
use crate::error::Result;
use crate::model::factors::Factor;
use crate::sampling::copula::GaussianCopula;
use std::collections::BTreeMap;
use toml::Spanned;

/// The pairs as the study gives them, each factor by its key.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Correlations {
    pub pairs: Vec<(Factor, Factor, f64)>,
}

impl Correlations {
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// The correlation matrix over `factors` (in their order), row-major.
    pub fn matrix(&self, factors: &[Factor]) -> Vec<f64> {
        let n = factors.len();
        let mut r = vec![0.0; n * n];
        for i in 0..n {
            r[i * n + i] = 1.0;
        }
        let at = |f: Factor| factors.iter().position(|&g| g == f);
        for &(a, b, rho) in &self.pairs {
            if let (Some(i), Some(j)) = (at(a), at(b)) {
                r[i * n + j] = rho;
                r[j * n + i] = rho;
            }
        }
        r
    }

    /// The groups of factors the pairs join (connected, in `factors`' order):
    /// what the Sobol' indices index as one input. Every factor is in one group.
    pub fn groups(&self, factors: &[Factor]) -> Vec<usize> {
        let n = factors.len();
        let mut group: Vec<usize> = (0..n).collect();
        let r = self.matrix(factors);
        // Merge until nothing changes: n ≤ MAX_RANDOM_FACTORS.
        loop {
            let mut changed = false;
            for i in 0..n {
                for j in 0..n {
                    if r[i * n + j] != 0.0 && group[j] > group[i] {
                        group[j] = group[i];
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        // Number the groups 0, 1, … in order of their first factor.
        let mut seen: Vec<usize> = Vec::new();
        group
            .iter()
            .map(|g| match seen.iter().position(|s| s == g) {
                Some(k) => k,
                None => {
                    seen.push(*g);
                    seen.len() - 1
                }
            })
            .collect()
    }
}

/// Read and check `[correlation]` against the study's random factors.
pub fn correlations(
    raw: Option<&BTreeMap<String, Spanned<f64>>>,
    defects: &Defects,
    source: &Source,
) -> Result<Correlations> {
    let Some(raw) = raw else {
        return Ok(Correlations::default());
    };
    let random: Vec<Factor> = defects.random().iter().map(|d| d.factor).collect();
    let names = || {
        random
            .iter()
            .map(|f| f.key())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = Correlations::default();
    for (key, value) in raw {
        let span = Some(value.span());
        let rho = *value.get_ref();
        let full = format!("correlation.\"{key}\"");
        let refuse = |reason: String| source.invalid(span.clone(), &full, rho, reason);
        let parts: Vec<&str> = key.split(',').map(str::trim).collect();
        let [a, b] = parts[..] else {
            return Err(refuse(
                "name two random factors, as \"alpha1, alpha2\" = 0.6".into(),
            ));
        };
        let factor = |name: &str| -> Result<Factor> {
            // A lot's parameters are named by their keys in [gyro] (no `from_key`).
            if let Some(&f) = random.iter().find(|f| f.key() == name) {
                return Ok(f);
            }
            let f = Factor::from_key(name).ok_or_else(|| {
                refuse(format!(
                    "no random factor is named \"{name}\" (the random ones here: {})",
                    names()
                ))
            })?;
            if !random.contains(&f) {
                return Err(refuse(format!(
                    "{name} has no distribution in this study: a correlation joins two \
                     random factors (here: {})",
                    names()
                )));
            }
            Ok(f)
        };
        let (fa, fb) = (factor(a)?, factor(b)?);
        if fa == fb {
            return Err(refuse(format!(
                "a pair names two factors; this one names {a} twice"
            )));
        }
        if out
            .pairs
            .iter()
            .any(|&(x, y, _)| (x, y) == (fa, fb) || (x, y) == (fb, fa))
        {
            return Err(refuse(format!("the pair {a}, {b} is given twice")));
        }
        if rho.is_nan() || rho.abs() >= 1.0 {
            return Err(refuse(
                "a correlation coefficient lies strictly between −1 and 1".into(),
            ));
        }
        out.pairs.push((fa, fb, rho));
    }
    let n = random.len();
    if let Err(e) = GaussianCopula::new(n, &out.matrix(&random)) {
        let within: Vec<Factor> = random[..=e.order].to_vec();
        let culprits: Vec<String> = out
            .pairs
            .iter()
            .filter(|(a, b, _)| within.contains(a) && within.contains(b))
            .map(|(a, b, r)| format!("{}, {} = {r}", a.key(), b.key()))
            .collect();
        return Err(source.invalid(
            source.header("correlation"),
            "correlation",
            crate::units::count(out.pairs.len(), "pair", "pairs"),
            format!(
                "the correlation matrix is not positive definite: the pairs {} cannot \
                 hold at once (weaken one of them)",
                culprits.join("; ")
            ),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_join_the_factors_the_pairs_connect() {
        let f = [Factor::Phi, Factor::Alpha1, Factor::Alpha2, Factor::D];
        let c = Correlations {
            pairs: vec![(Factor::Alpha2, Factor::Alpha1, 0.6)],
        };
        assert_eq!(c.groups(&f), vec![0, 1, 1, 2]);
        let chain = Correlations {
            pairs: vec![
                (Factor::Phi, Factor::Alpha2, 0.3),
                (Factor::Alpha2, Factor::D, 0.3),
            ],
        };
        assert_eq!(chain.groups(&f), vec![0, 1, 0, 0]);
    }
}
