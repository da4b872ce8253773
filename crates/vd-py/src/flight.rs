//! Flights: running the closed loop (one, or many in parallel on a rayon pool with the GIL
//! released), converting a [`Flight`] to a dict of numpy arrays and back, the paper metrics.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;
use vd_sim::metrics::TrackingMetrics;
use vd_sim::{ControllerKind, EndReason, Flight, FlightRecord, RunHooks, SimConfig};

use crate::config;
use crate::convert::{py_rows_owned, rows, same_len, series, sim_err, to_py};
use numpy::IntoPyArray;

/// One flight to run: config, controller, optional MCAP path.
struct Job {
    config: SimConfig,
    controller: ControllerKind,
    mcap: Option<String>,
}

fn parse_job(item: &Bound<'_, PyAny>, index: usize) -> PyResult<Job> {
    let (json, controller, mcap): (String, String, Option<String>) = item.extract()?;
    let cfg = config::from_json(&json)
        .map_err(|e| crate::convert::with_context(item.py(), e, &format!("configs[{index}]")))?;
    let controller = ControllerKind::from_name(&controller).map_err(sim_err)?;
    Ok(Job {
        config: cfg,
        controller,
        mcap,
    })
}

fn run_one(job: &Job, hooks: RunHooks<'_>) -> vd_sim::Result<Flight> {
    match &job.mcap {
        Some(path) => vd_sim::simulate_logged(&job.config, job.controller, hooks, Path::new(path)),
        None => vd_sim::simulate(&job.config, job.controller, hooks),
    }
}

/// Runs `jobs` on a rayon pool of `workers` threads (default: one per core) while the calling
/// thread, holding the GIL only between 50 ms waits, reports progress and checks for Ctrl-C.
fn run_jobs(
    py: Python<'_>,
    jobs: Vec<Job>,
    workers: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Flight>> {
    if workers == Some(0) {
        return Err(PyValueError::new_err(
            "`workers` = 0 (expected >= 1, or None for one per core)",
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start worker threads: {e}")))?;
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
    std::thread::scope(|s| {
        let handle = s.spawn(|| {
            let out: Vec<vd_sim::Result<Flight>> = pool.install(|| {
                jobs.par_iter()
                    .enumerate()
                    .map(|(i, job)| {
                        let set = |t: f64| {
                            if let Some(a) = times.get(i) {
                                a.store(t.to_bits(), Ordering::Relaxed);
                            }
                        };
                        let hooks = RunHooks {
                            progress: Some(&set),
                            cancel: Some(&cancel),
                            samples: None,
                        };
                        let r = run_one(job, hooks);
                        if let (Ok(f), Some(a)) = (&r, times.get(i)) {
                            a.store(f.duration.to_bits(), Ordering::Relaxed);
                        }
                        r
                    })
                    .collect()
            });
            out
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
        results.into_iter().map(|r| r.map_err(sim_err)).collect()
    })
}

/// Runs the jobs `(config_json, controller, mcap_path | None)` in parallel; one dict per job.
#[pyfunction]
#[pyo3(signature = (jobs, workers=None, progress=None))]
pub fn simulate_many<'py>(
    py: Python<'py>,
    jobs: &Bound<'py, PyAny>,
    workers: Option<usize>,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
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

/// The names of the per-sample arrays of a flight dict, in record order.
pub const ARRAYS: [&str; 24] = [
    "t",
    "position",
    "position_ref",
    "velocity",
    "velocity_ref",
    "attitude",
    "euler",
    "euler_ref",
    "body_rate",
    "thrust_command",
    "torque_command",
    "throttle",
    "rotor_speed",
    "battery_voltage",
    "battery_current",
    "soc",
    "battery_temperature",
    "battery_ocv",
    "lift_loss",
    "lift_loss_estimate",
    "force_estimate",
    "torque_disturbance",
    "torque_disturbance_estimate",
    "saturated",
];

/// A flight as a dict: every record field as a numpy array (float64; `saturated` bool) plus
/// `controller`, `end_reason`, `duration`, `controller_faults`, `wall_time`, `config_json`. The
/// arrays take over the record's buffers (no copy).
pub fn flight_into_dict(py: Python<'_>, f: Flight) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let config_json = config::to_json(&f.config)?;
    let r = f.record;
    d.set_item("t", r.t.into_pyarray(py))?;
    d.set_item("position", py_rows_owned(py, r.position))?;
    d.set_item("position_ref", py_rows_owned(py, r.position_ref))?;
    d.set_item("velocity", py_rows_owned(py, r.velocity))?;
    d.set_item("velocity_ref", py_rows_owned(py, r.velocity_ref))?;
    d.set_item("attitude", py_rows_owned(py, r.attitude))?;
    d.set_item("euler", py_rows_owned(py, r.euler))?;
    d.set_item("euler_ref", py_rows_owned(py, r.euler_ref))?;
    d.set_item("body_rate", py_rows_owned(py, r.body_rate))?;
    d.set_item("thrust_command", r.thrust_command.into_pyarray(py))?;
    d.set_item("torque_command", py_rows_owned(py, r.torque_command))?;
    d.set_item("throttle", py_rows_owned(py, r.throttle))?;
    d.set_item("rotor_speed", py_rows_owned(py, r.rotor_speed))?;
    d.set_item("battery_voltage", r.battery_voltage.into_pyarray(py))?;
    d.set_item("battery_current", r.battery_current.into_pyarray(py))?;
    d.set_item("soc", r.soc.into_pyarray(py))?;
    d.set_item(
        "battery_temperature",
        r.battery_temperature.into_pyarray(py),
    )?;
    d.set_item("battery_ocv", r.battery_ocv.into_pyarray(py))?;
    d.set_item("lift_loss", r.lift_loss.into_pyarray(py))?;
    d.set_item("lift_loss_estimate", r.lift_loss_estimate.into_pyarray(py))?;
    d.set_item("force_estimate", py_rows_owned(py, r.force_estimate))?;
    d.set_item(
        "torque_disturbance",
        py_rows_owned(py, r.torque_disturbance),
    )?;
    d.set_item(
        "torque_disturbance_estimate",
        py_rows_owned(py, r.torque_disturbance_estimate),
    )?;
    d.set_item("saturated", r.saturated.into_pyarray(py))?;
    d.set_item("controller", f.controller.name())?;
    d.set_item("end_reason", f.end_reason.name())?;
    d.set_item("duration", f.duration)?;
    d.set_item("controller_faults", f.controller_faults)?;
    d.set_item("wall_time", f.wall_time)?;
    d.set_item("config_json", config_json)?;
    Ok(d)
}

fn end_reason_from_name(name: &str) -> PyResult<EndReason> {
    [
        EndReason::Completed,
        EndReason::BatteryCutoff,
        EndReason::PowerLimit,
        EndReason::Diverged,
        EndReason::ControllerFault,
        EndReason::Interrupted,
    ]
    .into_iter()
    .find(|r| r.name() == name)
    .ok_or_else(|| {
        PyValueError::new_err(format!(
            "`end_reason` = {name:?} (expected one of completed, battery-cutoff, power-limit, \
             diverged, controller-fault, interrupted)"
        ))
    })
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| PyKeyError::new_err(format!("flight dict has no `{key}`")))
}

/// The inverse of [`flight_into_dict`] (arrays checked: shapes, dtypes, finiteness, equal lengths).
pub fn flight_from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Flight> {
    let s = |k: &str| -> PyResult<Vec<f64>> { Ok(series(py, &item(d, k)?, k)?.to_vec()) };
    let r3 = |k: &str| rows::<3>(py, &item(d, k)?, k);
    let r8 = |k: &str| rows::<8>(py, &item(d, k)?, k);
    let saturated: Vec<bool> = {
        let np = py.import("numpy")?;
        np.call_method1("asarray", (item(d, "saturated")?, "bool"))?
            .call_method0("tolist")?
            .extract()?
    };
    let record = FlightRecord {
        t: s("t")?,
        position: r3("position")?,
        position_ref: r3("position_ref")?,
        velocity: r3("velocity")?,
        velocity_ref: r3("velocity_ref")?,
        attitude: rows::<4>(py, &item(d, "attitude")?, "attitude")?,
        euler: r3("euler")?,
        euler_ref: r3("euler_ref")?,
        body_rate: r3("body_rate")?,
        thrust_command: s("thrust_command")?,
        torque_command: r3("torque_command")?,
        throttle: r8("throttle")?,
        rotor_speed: r8("rotor_speed")?,
        battery_voltage: s("battery_voltage")?,
        battery_current: s("battery_current")?,
        soc: s("soc")?,
        battery_temperature: s("battery_temperature")?,
        battery_ocv: s("battery_ocv")?,
        lift_loss: s("lift_loss")?,
        lift_loss_estimate: s("lift_loss_estimate")?,
        force_estimate: r3("force_estimate")?,
        torque_disturbance: r3("torque_disturbance")?,
        torque_disturbance_estimate: r3("torque_disturbance_estimate")?,
        saturated,
    };
    let n = record.t.len();
    let lens = [
        ("position", record.position.len()),
        ("position_ref", record.position_ref.len()),
        ("velocity", record.velocity.len()),
        ("velocity_ref", record.velocity_ref.len()),
        ("attitude", record.attitude.len()),
        ("euler", record.euler.len()),
        ("euler_ref", record.euler_ref.len()),
        ("body_rate", record.body_rate.len()),
        ("thrust_command", record.thrust_command.len()),
        ("torque_command", record.torque_command.len()),
        ("throttle", record.throttle.len()),
        ("rotor_speed", record.rotor_speed.len()),
        ("battery_voltage", record.battery_voltage.len()),
        ("battery_current", record.battery_current.len()),
        ("soc", record.soc.len()),
        ("battery_temperature", record.battery_temperature.len()),
        ("battery_ocv", record.battery_ocv.len()),
        ("lift_loss", record.lift_loss.len()),
        ("lift_loss_estimate", record.lift_loss_estimate.len()),
        ("force_estimate", record.force_estimate.len()),
        ("torque_disturbance", record.torque_disturbance.len()),
        (
            "torque_disturbance_estimate",
            record.torque_disturbance_estimate.len(),
        ),
        ("saturated", record.saturated.len()),
    ];
    for (k, len) in lens {
        same_len(n, k, len, "t")?;
    }
    let controller: String = item(d, "controller")?.extract()?;
    let end_reason: String = item(d, "end_reason")?.extract()?;
    let json: String = item(d, "config_json")?.extract()?;
    Ok(Flight {
        controller: ControllerKind::from_name(&controller).map_err(sim_err)?,
        config: config::from_json(&json)?,
        end_reason: end_reason_from_name(&end_reason)?,
        duration: crate::convert::finite(item(d, "duration")?.extract()?, "duration")?,
        controller_faults: item(d, "controller_faults")?.extract()?,
        wall_time: crate::convert::finite(item(d, "wall_time")?.extract()?, "wall_time")?,
        record,
    })
}

/// Writes a flight dict (as returned by `simulate_many`) to an MCAP file at `path`.
#[pyfunction]
pub fn write_mcap(py: Python<'_>, path: &str, flight: &Bound<'_, PyDict>) -> PyResult<()> {
    let f = flight_from_dict(py, flight)?;
    py.detach(|| vd_sim::mcap_log::write_flight(Path::new(path), &f))
        .map_err(sim_err)
}

/// The paper's tracking metrics over `[start, end]` (s): RMSE, MAE and max per axis, of the 3-D
/// norm and of the lift-loss estimate error, computed by `vd_sim::metrics::TrackingMetrics`.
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
        return Err(PyValueError::new_err(format!(
            "`window` = ({start}, {end}) (expected start <= end)"
        )));
    }
    let m = TrackingMetrics::compute(&t, &p, &pr, &ll, &lle, start, end);
    to_py(py, &m)
}

/// The tuple `(name, ...)` of every controller name, in table order.
#[pyfunction]
pub fn controllers<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, ControllerKind::ALL.iter().map(|k| k.name()))
}
