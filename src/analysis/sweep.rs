//! The paper's method: each case varies one factor over a list of values, the
//! others held at their `[defects]` values (and the case's `set`).

use super::point::{evaluate, PointRow};
use crate::model::factors::Factors;
use crate::output::table::{Column, Table};
use crate::study::{Study, SweepCase};

/// One line of a sweep: a case at one value of its factor.
#[derive(Debug, Clone)]
pub struct SweepLine {
    pub case: String,
    pub factor: &'static str,
    pub value: f64,
    pub value_unit: String,
    pub rows: Vec<PointRow>,
}

pub fn case_factors(study: &Study, case: &SweepCase, value_si: f64) -> Factors {
    let mut f = study.defects.nominal(&study.gyro);
    for &(factor, v) in &case.set {
        factor.apply(&mut f, v, &study.gyro);
    }
    case.factor.apply(&mut f, value_si, &study.gyro);
    f
}

pub fn run(study: &Study) -> Vec<SweepLine> {
    let mut lines = Vec::new();
    for case in &study.sweeps {
        for v in &case.values {
            let factors = case_factors(study, case, v.si);
            lines.push(SweepLine {
                case: case.name.clone(),
                factor: case.factor.key(),
                value: v.number,
                value_unit: v.unit.clone(),
                rows: evaluate(&study.gyro, &study.bench, &factors, &study.grid),
            });
        }
    }
    lines
}

/// `sweep.parquet`: case, factor, value, value_unit, then the point columns.
pub fn table(lines: &[SweepLine]) -> Table {
    let mut rows = Vec::new();
    let (mut case, mut factor, mut value, mut unit) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for line in lines {
        for r in &line.rows {
            case.push(line.case.clone());
            factor.push(line.factor.to_string());
            value.push(line.value);
            unit.push(line.value_unit.clone());
            rows.push(*r);
        }
    }
    let mut t = Table::new();
    t.push("case", "", Column::Str(case))
        .push("factor", "", Column::Str(factor))
        .push("value", "value_unit", Column::F64(value))
        .push("value_unit", "", Column::Str(unit));
    super::point::push_columns(&mut t, &rows);
    t
}
