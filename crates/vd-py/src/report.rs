//! The comparison report of `vd_sim::report` for Python: the same table text and JSON document
//! as `vd-sim compare`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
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
