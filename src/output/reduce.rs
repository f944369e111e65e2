//! The files of a reduced record: measured.parquet, the measured value per
//! frequency with its uncertainty (docs/record.md).

use super::table::{Column, Table};
use crate::analysis::reduce::Reduced;

pub const MEASURED: &str = "measured.parquet";
/// The probability that the test's error meets each spec (a study with specs).
pub const CONFORMITY: &str = "conformity.json";

#[derive(serde::Serialize)]
struct ConformityJson<'a> {
    /// What the probabilities are of.
    statement: &'static str,
    specs: &'a [crate::analysis::reduce::Conformity],
    /// The specs whose band holds none of the record's frequencies.
    unassessed: &'a [String],
}

/// conformity.json's value.
pub fn conformity(r: &Reduced) -> impl serde::Serialize + '_ {
    ConformityJson {
        statement: "P(the band-worst metric of the error left in the stated value meets \
                    max_error): for error_of = corrected_value, the residual e − E[e] of the \
                    certificate's value Ŵ − E[e], over the uncertainty pass's samples of the \
                    study's installation factors and noise at the record's frequencies; for \
                    error_of = installation_drift (a drift spec), the drift the installation \
                    adds during the test, which no correction undoes, from a Monte Carlo pass \
                    as run evaluates it (JCGM 106 §7.3); conforms: its 95 % lower bound \
                    reaches the spec's probability",
        specs: &r.conformity,
        unassessed: &r.unassessed,
    }
}

/// One row per frequency: the measured estimate, the correction, the value
/// with its covariance, and its magnitude and phase with their intervals.
pub fn table(r: &Reduced) -> Table {
    let f = &r.frequencies;
    let col = |g: &dyn Fn(&crate::analysis::reduce::ReducedFrequency) -> f64| {
        Column::F64(f.iter().map(g).collect())
    };
    let mut t = Table::new();
    t.push("freq_hz", "Hz", col(&|x| x.freq_hz))
        .push("w_re", "1", col(&|x| x.value.re))
        .push("w_im", "1", col(&|x| x.value.im))
        .push("u_re", "1", col(&|x| x.u_re))
        .push("u_im", "1", col(&|x| x.u_im))
        .push("r_re_im", "1", col(&|x| x.r_re_im))
        .push("region_k", "1", col(&|x| x.region_k))
        .push("magnitude", "1", col(&|x| x.magnitude))
        .push("magnitude_lo", "1", col(&|x| x.magnitude_interval.0))
        .push("magnitude_hi", "1", col(&|x| x.magnitude_interval.1))
        .push("phase_deg", "deg", col(&|x| x.phase_deg))
        .push("phase_lo_deg", "deg", col(&|x| x.phase_interval_deg.0))
        .push("phase_hi_deg", "deg", col(&|x| x.phase_interval_deg.1))
        .push("measured_re", "1", col(&|x| x.measured.re))
        .push("measured_im", "1", col(&|x| x.measured.im))
        .push("correction_re", "1", col(&|x| x.correction.re))
        .push("correction_im", "1", col(&|x| x.correction.im));
    t
}
