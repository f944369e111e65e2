//! `sweep.parquet`: one row per sweep line and frequency.

use super::table::{Column, Table};
use crate::analysis::sweep::SweepLine;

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
