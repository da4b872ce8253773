//! Flights: running the closed loop (one, or many in parallel through `vd_sim::run_batch` with the
//! GIL released), converting a [`Flight`] to a dict of numpy arrays and back through the record
//! schema (`vd_sim::record::FIELDS`, also exported as `FLIGHT_ARRAYS`), the paper metrics.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::exceptions::{PyKeyError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use vd_sim::record::metrics::TrackingMetrics;
use vd_sim::record::{FIELD_COUNT, FIELDS, FieldKind, OwnedColumn};
use vd_sim::{
    BatchOptions, ControllerKind, EndReason, Flight, FlightRecord, Job, JobProgress, run_batch,
};

use crate::config;
use crate::convert::{input_err, rows, same_len, series, sim_err, to_py};

fn parse_job(item: &Bound<'_, PyAny>, index: usize) -> PyResult<Job> {
    let (json, controller, mcap): (String, String, Option<String>) = item.extract()?;
    let cfg = config::from_json(&json)
        .map_err(|e| crate::convert::with_context(item.py(), e, &format!("configs[{index}]")))?;
    let controller = ControllerKind::from_name(&controller).map_err(sim_err)?;
    Ok(Job {
        log: mcap.map(PathBuf::from),
        ..Job::new(cfg, controller)
    })
}

/// Runs `jobs` through the batch runner on `workers` threads (default: one per core) while the
/// calling thread, holding the GIL only between 50 ms waits, reports progress and checks for
/// Ctrl-C.
fn run_jobs(
    py: Python<'_>,
    jobs: Vec<Job>,
    workers: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Flight>> {
    if workers == Some(0) {
        return Err(input_err(
            "`workers` = 0 (expected >= 1, or None for one per core)",
        ));
    }
    let cancel = AtomicBool::new(false);
    let times: Vec<AtomicU64> = jobs.iter().map(|_| AtomicU64::new(0)).collect();
    let report = |py: Python<'_>| -> PyResult<()> {
        if let Some(cb) = progress {
            let t: Vec<f64> = times
                .iter()
                .map(|a| f64::from_bits(a.load(Ordering::Relaxed)))
                .collect();
            cb.call1((PyList::new(py, t)?,))?;
        }
        Ok(())
    };
    let set = |p: JobProgress| {
        if let Some(a) = times.get(p.index) {
            a.store(p.time.to_bits(), Ordering::Relaxed);
        }
    };
    std::thread::scope(|s| {
        let handle = s.spawn(|| {
            let options = BatchOptions {
                workers,
                cancel: Some(&cancel),
                progress: Some(&set),
            };
            run_batch(&jobs, &options)
        });
        let mut failure: Option<PyErr> = None;
        loop {
            let done = py.detach(|| {
                // wake every 50 ms (progress, Ctrl-C) or as soon as the work is done
                for _ in 0..25 {
                    if handle.is_finished() {
                        return true;
                    }
                    std::thread::sleep(Duration::from_millis(2));
                }
                handle.is_finished()
            });
            if failure.is_none()
                && let Err(e) = report(py).and_then(|()| py.check_signals())
            {
                cancel.store(true, Ordering::Relaxed);
                failure = Some(e);
            }
            if done {
                break;
            }
        }
        let results = py.detach(|| handle.join());
        if let Some(e) = failure {
            return Err(e);
        }
        let results = results.map_err(|_| {
            PyRuntimeError::new_err("internal error: a simulation thread panicked (please report)")
        })?;
        results
            .map_err(sim_err)?
            .into_iter()
            .map(|r| r.map_err(sim_err))
            .collect()
    })
}

/// Runs the jobs `(config_json, controller, mcap_path | None)` in parallel; one dict per job.
#[pyfunction]
#[pyo3(signature = (jobs, workers=None, progress=None))]
pub fn simulate_many<'py>(
    py: Python<'py>,
    jobs: &Bound<'py, PyAny>,
    workers: Option<&Bound<'py, PyAny>>,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let workers = workers
        .filter(|w| !w.is_none())
        .map(|w| crate::convert::int_in(w, "workers", 1, vd_sim::MAX_WORKERS as u64))
        .transpose()?
        .map(|w| w as usize);
    let jobs: Vec<Job> = jobs
        .try_iter()?
        .enumerate()
        .map(|(i, item)| parse_job(&item?, i))
        .collect::<PyResult<_>>()?;
    let progress = progress.filter(|p| !p.is_none());
    let flights = run_jobs(py, jobs, workers, progress)?;
    flights
        .into_iter()
        .map(|f| flight_into_dict(py, f))
        .collect()
}

/// The record schema for Python: one `(name, shape, dtype, unit, mcap_topic, mcap_field)` per
/// field in record order; `shape` is the per-sample shape (`()` or `(width,)`), `dtype` `"float64"`
/// or `"bool"`.
pub fn flight_arrays(py: Python<'_>) -> PyResult<Bound<'_, PyTuple>> {
    let rows: Vec<Bound<'_, PyTuple>> = FIELDS
        .iter()
        .map(|f| {
            let shape = if f.width == 1 {
                PyTuple::empty(py)
            } else {
                PyTuple::new(py, [f.width])?
            };
            let dtype = match f.kind {
                FieldKind::Float => "float64",
                FieldKind::Bool => "bool",
            };
            (
                f.name,
                shape,
                dtype,
                f.unit,
                f.mcap.topic.name(),
                f.mcap.key,
            )
                .into_pyobject(py)
        })
        .collect::<PyResult<_>>()?;
    PyTuple::new(py, rows)
}

/// A flight as a dict: every record field (`FIELDS`) as a numpy array (float64 `(N,)` or
/// `(N, width)`; `saturated` bool) plus `controller`, `end_reason`, `duration`,
/// `controller_faults`, `wall_time`, `config_json` and `metrics` (the metrics accumulated while
/// flying, [`crate::metrics::to_py`]). The float arrays take over the record's buffers (no copy).
pub fn flight_into_dict(py: Python<'_>, f: Flight) -> PyResult<Bound<'_, PyDict>> {
    // the summary fields through serde (`Flight` skips config, record and metrics)
    let d = to_py(py, &f)?.cast_into::<PyDict>()?;
    d.set_item("config_json", config::to_json(&f.config)?)?;
    d.set_item("metrics", crate::metrics::to_py(py, &f.metrics)?)?;
    for (spec, column) in FIELDS.iter().zip(f.record.into_columns()) {
        match column {
            OwnedColumn::Float { flat, width: 1 } => {
                d.set_item(spec.name, flat.into_pyarray(py))?
            }
            OwnedColumn::Float { flat, width } => {
                let n = flat.len() / width;
                let a = Array2::from_shape_vec((n, width), flat)
                    .map_err(|e| PyRuntimeError::new_err(format!("`{}`: {e}", spec.name)))?;
                d.set_item(spec.name, a.into_pyarray(py))?
            }
            OwnedColumn::Bool(b) => d.set_item(spec.name, b.into_pyarray(py))?,
        }
    }
    Ok(d)
}

fn end_reason_from_name(name: &str) -> PyResult<EndReason> {
    EndReason::from_name(name).map_err(sim_err)
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| PyKeyError::new_err(format!("flight dict has no `{key}`")))
}

/// One record field of a flight dict, checked (shape, dtype, finiteness) by the schema.
fn column(py: Python<'_>, d: &Bound<'_, PyDict>, index: usize) -> PyResult<OwnedColumn> {
    let spec = &FIELDS[index];
    let value = item(d, spec.name)?;
    Ok(match (spec.kind, spec.width) {
        (FieldKind::Bool, _) => {
            let np = py.import("numpy")?;
            OwnedColumn::Bool(
                np.call_method1("asarray", (value, "bool"))?
                    .call_method0("tolist")?
                    .extract()?,
            )
        }
        (FieldKind::Float, 1) => OwnedColumn::Float {
            flat: series(py, &value, spec.name)?.to_vec(),
            width: 1,
        },
        (FieldKind::Float, 3) => float_rows::<3>(py, &value, spec.name)?,
        (FieldKind::Float, 4) => float_rows::<4>(py, &value, spec.name)?,
        (FieldKind::Float, vd_sim::plant::propulsion::ROTORS) => {
            float_rows::<{ vd_sim::plant::propulsion::ROTORS }>(py, &value, spec.name)?
        }
        (FieldKind::Float, w) => {
            return Err(PyRuntimeError::new_err(format!(
                "internal error: no conversion for a field of width {w} (`{}`)",
                spec.name
            )));
        }
    })
}

fn float_rows<const C: usize>(
    py: Python<'_>,
    value: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<OwnedColumn> {
    Ok(OwnedColumn::Float {
        flat: rows::<C>(py, value, name)?.into_flattened(),
        width: C,
    })
}

/// The inverse of [`flight_into_dict`] (arrays checked: shapes, dtypes, finiteness, equal lengths;
/// without `metrics`, the metrics are computed from the arrays).
pub fn flight_from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Flight> {
    let mut record = FlightRecord::default();
    let mut lengths = [0usize; FIELD_COUNT];
    for (i, len) in lengths.iter_mut().enumerate() {
        let c = column(py, d, i)?;
        *len = match &c {
            OwnedColumn::Float { flat, width } => flat.len() / width,
            OwnedColumn::Bool(b) => b.len(),
        };
        if !record.set_column(i, c) {
            return Err(PyRuntimeError::new_err(format!(
                "internal error: `{}` does not fit the record",
                FIELDS[i].name
            )));
        }
    }
    for (spec, len) in FIELDS.iter().zip(lengths) {
        same_len(record.len(), spec.name, len, "t")?;
    }
    let controller: String = item(d, "controller")?.extract()?;
    let end_reason: String = item(d, "end_reason")?.extract()?;
    let json: String = item(d, "config_json")?.extract()?;
    let mut flight = Flight::from_record(
        ControllerKind::from_name(&controller).map_err(sim_err)?,
        config::from_json(&json)?,
        end_reason_from_name(&end_reason)?,
        crate::convert::finite(item(d, "duration")?.extract()?, "duration")?,
        item(d, "controller_faults")?.extract()?,
        crate::convert::finite(item(d, "wall_time")?.extract()?, "wall_time")?,
        record,
    );
    if let Some(m) = d.get_item("metrics")?.filter(|m| !m.is_none()) {
        flight.metrics = crate::metrics::from_py(&m)?;
    }
    Ok(flight)
}

/// The metrics of a flight dict's arrays (`vd_sim::record::metrics::FlightMetrics::of_record`; any
/// `metrics` entry of the dict is ignored), as [`crate::metrics::to_py`].
#[pyfunction]
pub fn record_metrics<'py>(
    py: Python<'py>,
    flight: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = flight.copy()?;
    d.del_item("metrics").ok();
    let f = flight_from_dict(py, &d)?;
    crate::metrics::to_py(py, &f.metrics)
}

/// Writes a flight dict (as returned by `simulate_many`) to an MCAP file at `path`.
#[pyfunction]
pub fn write_mcap(py: Python<'_>, path: &str, flight: &Bound<'_, PyDict>) -> PyResult<()> {
    let f = flight_from_dict(py, flight)?;
    py.detach(|| vd_sim::mcap_log::write_flight(std::path::Path::new(path), &f))
        .map_err(sim_err)
}

/// The paper's tracking metrics over `[start, end]` (s): RMSE, MAE and max per axis, of the 3-D
/// norm and of the lift-loss estimate error, computed by `vd_sim::record::metrics::TrackingMetrics` (NaN
/// for an empty window, `samples` = 0).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn metrics<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    position: &Bound<'py, PyAny>,
    position_ref: &Bound<'py, PyAny>,
    lift_loss: &Bound<'py, PyAny>,
    lift_loss_estimate: &Bound<'py, PyAny>,
    start: f64,
    end: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let t = series(py, t, "t")?.to_vec();
    let p = rows::<3>(py, position, "position")?;
    let pr = rows::<3>(py, position_ref, "position_ref")?;
    let ll = series(py, lift_loss, "lift_loss")?.to_vec();
    let lle = series(py, lift_loss_estimate, "lift_loss_estimate")?.to_vec();
    same_len(t.len(), "position", p.len(), "t")?;
    same_len(t.len(), "position_ref", pr.len(), "t")?;
    same_len(t.len(), "lift_loss", ll.len(), "t")?;
    same_len(t.len(), "lift_loss_estimate", lle.len(), "t")?;
    if start.is_nan() || end.is_nan() || end < start {
        return Err(input_err(format!(
            "`window` = ({start}, {end}) (expected start <= end)"
        )));
    }
    let m = TrackingMetrics::compute(&t, &p, &pr, &ll, &lle, start, end);
    Ok(crate::metrics::tracking_to_py(py, &m)?.into_any())
}

/// The tuple `(name, ...)` of every controller name, in table order.
#[pyfunction]
pub fn controllers<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, ControllerKind::ALL.iter().map(|k| k.name()))
}

/// The tuple of every flight end reason (`completed`, `interrupted`, ...).
#[pyfunction]
pub fn end_reasons<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, EndReason::ALL.iter().map(|r| r.name()))
}

/// The dict controller name → what it is (`ControllerKind::description`), in table order.
#[pyfunction]
pub fn controller_descriptions(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for k in ControllerKind::ALL {
        out.set_item(k.name(), k.description())?;
    }
    Ok(out)
}
