//! The comparison report of `vd_sim::report` for Python: the same table text and JSON document
//! as `vd-sim compare`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vd_sim::ControllerKind;
use vd_sim::report::{self, ReportRun};

use crate::flight::flight_from_dict;

/// `(table_text, json_text)` of flight dicts (as `simulate_many` returns them) flown on one config:
/// the table of `vd-sim compare` (`with_paper`: with the paper's Table II and VDO's improvements;
/// `label` names the config in its header) and the document of `vd-sim compare --json`.
#[pyfunction]
#[pyo3(signature = (flights, label="paper", with_paper=true))]
pub fn comparison_report(
    py: Python<'_>,
    flights: Vec<Bound<'_, PyDict>>,
    label: &str,
    with_paper: bool,
) -> PyResult<(String, String)> {
    let runs: Vec<ReportRun> = flights
        .iter()
        .map(|d| Ok((flight_from_dict(py, d)?, None)))
        .collect::<PyResult<_>>()?;
    let Some((first, _)) = runs.first() else {
        return Err(PyValueError::new_err(
            "`flights` is empty (expected at least one flight)",
        ));
    };
    let table = report::table(&first.config, label, &runs, with_paper);
    Ok((table, report::json_document(&runs)))
}

/// The controllers whose flights the rows of `vd_sim::report::PAPER_TABLE_II` report, in its order.
const PAPER_CONTROLLERS: [ControllerKind; 3] = [
    ControllerKind::Baseline,
    ControllerKind::Ndo,
    ControllerKind::Vdo,
];

/// `vd_sim::report::PAPER_TABLE_II` as a dict controller name → `{"rmse": m, "mae": m}` (e_z).
pub fn paper_table_ii(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for (kind, (_scheme, rmse, mae)) in PAPER_CONTROLLERS.iter().zip(report::PAPER_TABLE_II) {
        let row = PyDict::new(py);
        row.set_item("rmse", rmse)?;
        row.set_item("mae", mae)?;
        out.set_item(kind.name(), row)?;
    }
    Ok(out)
}

/// Relative improvement (%) of `value` over `reference` (`vd_sim::report::improvement`):
/// `(reference − value) / reference · 100`, positive when `value` is smaller.
#[pyfunction]
pub fn improvement(reference: f64, value: f64) -> f64 {
    report::improvement(reference, value)
}
