//! The paper's method: each case varies one factor over a list of values, the
//! others held at their `[defects]` values (and the case's `set`).

use super::point::{evaluate_reduced, PointRow};
use crate::model::factors::Factors;
use crate::study::{Study, SweepCase, Swept};

/// One line of a sweep: a case at one value of its factor.
#[derive(Debug, Clone)]
pub struct SweepLine {
    pub case: String,
    pub factor: &'static str,
    pub value: f64,
    pub value_unit: String,
    pub rows: Vec<PointRow>,
}

impl SweepLine {
    /// `phi = 5 deg`, the number printed compactly (1e-300, not 300 digits).
    pub fn value_label(&self) -> String {
        format!(
            "{} = {} {}",
            self.factor,
            crate::units::Compact(self.value),
            self.value_unit
        )
    }
}

pub fn case_factors(study: &Study, case: &SweepCase, value_si: f64) -> Factors {
    let mut f = study.defects.nominal(&study.gyro);
    for &(factor, v) in &case.set {
        factor.apply(&mut f, v, &study.gyro);
    }
    if let Swept::Factor(factor) = case.factor {
        factor.apply(&mut f, value_si, &study.gyro);
    }
    f
}

pub fn run(study: &Study) -> Vec<SweepLine> {
    let mut lines = Vec::new();
    for case in &study.sweeps {
        for v in &case.values {
            let factors = case_factors(study, case, v.si);
            // A calibration sweep reduces each line with its own frequency.
            let calibration = match case.factor {
                Swept::Calibration => vec![v.si],
                Swept::Factor(_) | Swept::Dwell => study.reduction.calibration().to_vec(),
            };
            let mut rows = evaluate_reduced(
                &study.gyro,
                &study.bench,
                &factors,
                &study.grid,
                &calibration,
            );
            // The noise's σ at each frequency over the study's dwell, or the
            // line's own (whole periods) in a dwell sweep.
            let m = &study.measurement;
            super::point::with_noise(&mut rows, study, &|f| match case.factor {
                Swept::Dwell => crate::model::noise::whole_periods(v.si, f),
                _ => m.dwell_at(f),
            });
            lines.push(SweepLine {
                case: case.name.clone(),
                factor: case.factor.key(),
                value: v.number,
                value_unit: v.unit.clone(),
                rows,
            });
        }
    }
    lines
}
