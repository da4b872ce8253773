//! The cascade controller and the allocator of vd-core, usable alone (`vdrone.CascadeController`,
//! `vdrone.Allocator`), with the gains and nominal airframe of a simulation config.
//!
//! The constructors take the config as JSON text (`config_json`, `None` = the `paper` preset):
//! the Python subclasses in `vdrone.components` turn any `config` argument into it.

use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vd_core::allocation::ROTOR_COUNT;
use vd_core::{AuxiliaryMeasurements, CascadeController, TrajectoryPoint, VehicleState};
use vd_sim::ControllerKind;

use crate::config;
use crate::convert::{
    check_dt, core_err, finite, input_err, py_dict, py_rows, py_vec, quat_array, quaternion,
    sim_err, vec3, vector,
};

/// The vd-core cascade (translational tick at 100 Hz, rotational tick at 500 Hz in the paper), with
/// the gains and nominal airframe of a simulation config.
#[pyclass(module = "vdrone._vdrone", name = "CascadeController", subclass)]
pub struct Controller {
    inner: CascadeController<f64>,
    kind: ControllerKind,
}

/// A measured bus voltage (V) must be finite and positive.
fn bus_voltage_arg(v: Option<f64>) -> PyResult<Option<f64>> {
    match v {
        Some(v) if !(v.is_finite() && v > 0.0) => Err(input_err(format!(
            "`bus_voltage` = {v} V (expected finite and > 0)"
        ))),
        other => Ok(other),
    }
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (config_json=None, *, controller="vdo"))]
    fn new(config_json: Option<&str>, controller: &str) -> PyResult<Self> {
        let cfg = config::resolve(config_json)?;
        let kind = ControllerKind::from_name(controller).map_err(sim_err)?;
        Ok(Self {
            inner: CascadeController::new(cfg.cascade_params(kind)).map_err(core_err)?,
            kind,
        })
    }

    /// The controller name (one of `vdrone.CONTROLLERS`).
    #[getter]
    fn controller(&self) -> &'static str {
        self.kind.name()
    }

    /// Translational tick: force observer, compensations, PD + feed-forward, Hopf attitude
    /// reference.
    ///
    /// State in NED (m, m/s), attitude `[w, x, y, z]` body FRD → NED, body rate (rad/s); the
    /// reference position (m) and optional velocity (m/s), acceleration (m/s²), jerk (m/s³), yaw
    /// (rad) and yaw rate (rad/s); `dt` (s) since the previous translational tick. The
    /// measurements the flight-stack comparators need: `acceleration` (m/s², NED, kinematic —
    /// the hover-thrust estimator), `bus_voltage` (V) and `current` (A, the battery
    /// compensations). Returns a dict.
    #[pyo3(signature = (position, velocity, attitude, body_rate, position_ref, dt, *, velocity_ref=None, acceleration_ref=None, jerk_ref=None, yaw_ref=0.0, yaw_rate_ref=0.0, acceleration=None, bus_voltage=None, current=None))]
    #[allow(clippy::too_many_arguments)]
    fn translational_tick<'py>(
        &mut self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        velocity: &Bound<'py, PyAny>,
        attitude: &Bound<'py, PyAny>,
        body_rate: &Bound<'py, PyAny>,
        position_ref: &Bound<'py, PyAny>,
        dt: f64,
        velocity_ref: Option<&Bound<'py, PyAny>>,
        acceleration_ref: Option<&Bound<'py, PyAny>>,
        jerk_ref: Option<&Bound<'py, PyAny>>,
        yaw_ref: f64,
        yaw_rate_ref: f64,
        acceleration: Option<&Bound<'py, PyAny>>,
        bus_voltage: Option<f64>,
        current: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let opt = |o: Option<&Bound<'py, PyAny>>, name: &str| -> PyResult<Vector3<f64>> {
            o.map_or(Ok(Vector3::zeros()), |o| vec3(py, o, name))
        };
        let state = VehicleState {
            position: vec3(py, position, "position")?,
            velocity: vec3(py, velocity, "velocity")?,
            attitude: quaternion(vector::<4>(py, attitude, "attitude")?, "attitude")?,
            body_rate: vec3(py, body_rate, "body_rate")?,
        };
        let reference = TrajectoryPoint {
            position: vec3(py, position_ref, "position_ref")?,
            velocity: opt(velocity_ref, "velocity_ref")?,
            acceleration: opt(acceleration_ref, "acceleration_ref")?,
            jerk: opt(jerk_ref, "jerk_ref")?,
            yaw: finite(yaw_ref, "yaw_ref")?,
            yaw_rate: finite(yaw_rate_ref, "yaw_rate_ref")?,
        };
        let aux = AuxiliaryMeasurements {
            bus_voltage: bus_voltage_arg(bus_voltage)?,
            current: current.map(|i| finite(i, "current")).transpose()?,
            acceleration: acceleration
                .map(|a| vec3(py, a, "acceleration"))
                .transpose()?,
        };
        let o = self
            .inner
            .translational_tick_with(&reference, &state, &aux, dt)
            .map_err(core_err)?;
        let t = &o.terms;
        let compensation = o
            .compensation
            .map(|c| {
                Ok::<_, PyErr>(py_dict!(py, {
                    "scale" => c.scale,
                    "resistance" => c.resistance,
                    "filtered" => c.filtered,
                }))
            })
            .transpose()?;
        let hover_thrust = o
            .hover_thrust
            .map(|h| {
                Ok::<_, PyErr>(py_dict!(py, {
                    "estimate" => h.estimate,
                    "std" => h.std,
                    "innovation" => h.innovation,
                    "accepted" => h.accepted,
                }))
            })
            .transpose()?;
        Ok(py_dict!(py, {
            "thrust" => t.thrust,
            "lift_loss" => o.lift_loss,
            "applied_thrust" => o.applied_thrust,
            "force" => py_vec(py, t.force.as_slice()),
            "disturbance" => py_vec(py, t.disturbance.as_slice()),
            "acceleration" => py_vec(py, t.acceleration.as_slice()),
            "position_error" => py_vec(py, t.position_error.as_slice()),
            "velocity_error" => py_vec(py, t.velocity_error.as_slice()),
            "force_rate" => py_vec(py, o.force_rate.as_slice()),
            "position_integral" => py_vec(py, o.position_integral.as_slice()),
            "euler_ref" => py_vec(py, o.reference.euler.as_slice()),
            "body_rate_ref" => py_vec(py, o.reference.body_rate.as_slice()),
            "attitude_ref" => py_vec(py, &quat_array(&o.reference.attitude)),
            "effective_mass" => o.effective_mass,
            "authority_gain" => o.authority_gain,
            "compensation" => compensation,
            "hover_thrust" => hover_thrust,
        }))
    }

    /// Rotational tick: SMO, PI rate loop, coaxial X8 allocation.
    ///
    /// Attitude `[w, x, y, z]`, body rate (rad/s), `dt` (s) since the previous rotational tick,
    /// optional measured bus voltage (V) for voltage feed-forward. Returns a dict with the 8 ESC
    /// commands (dimensionless), rotor speeds (rad/s), thrusts (N), the allocated collective (N)
    /// and torque (N m), the requested thrust (N) and torque (N m), `τ̂_dis` (N m), the battery
    /// compensation's `thrust_scale`, the `esc_voltage` (V) of the ESC map and `saturated`.
    #[pyo3(signature = (attitude, body_rate, dt, *, bus_voltage=None))]
    fn rotational_tick<'py>(
        &mut self,
        py: Python<'py>,
        attitude: &Bound<'py, PyAny>,
        body_rate: &Bound<'py, PyAny>,
        dt: f64,
        bus_voltage: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let q = quaternion(vector::<4>(py, attitude, "attitude")?, "attitude")?;
        let w = vec3(py, body_rate, "body_rate")?;
        let aux = AuxiliaryMeasurements {
            bus_voltage: bus_voltage_arg(bus_voltage)?,
            ..Default::default()
        };
        let o = self
            .inner
            .rotational_tick_with(&q, &w, &aux, dt)
            .map_err(core_err)?;
        let a = &o.allocation;
        Ok(py_dict!(py, {
            "commands" => py_vec(py, a.commands.as_slice()),
            "rotor_speeds" => py_vec(py, a.rotor_speeds.as_slice()),
            "thrusts" => py_vec(py, a.thrusts.as_slice()),
            "collective" => a.collective,
            "torque" => py_vec(py, a.torque.as_slice()),
            "thrust_command" => o.thrust_command,
            "torque_command" => py_vec(py, o.control.torque.as_slice()),
            "torque_disturbance_estimate" => py_vec(py, o.control.disturbance.as_slice()),
            "thrust_scale" => o.thrust_scale,
            "esc_voltage" => o.esc_voltage,
            "saturated" => a.saturation.any(),
        }))
    }

    /// The set-point of the rotational ticks: `euler` (rad), `body_rate` (rad/s), `thrust` (N),
    /// the battery-compensation `scale` and the torque-authority gain `authority_gain`
    /// (dimensionless).
    #[getter]
    fn setpoint<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.setpoint();
        Ok(py_dict!(py, {
            "euler" => py_vec(py, s.euler.as_slice()),
            "body_rate" => py_vec(py, s.body_rate.as_slice()),
            "thrust" => s.thrust,
            "scale" => s.scale,
            "authority_gain" => s.authority_gain,
        }))
    }

    fn __repr__(&self) -> String {
        format!("CascadeController(controller={:?})", self.kind.name())
    }
}

/// The coaxial X8 allocator (`[f, τ]` → 8 rotor thrusts → speeds → ESC commands, with the
/// roll/pitch > collective > yaw saturation priority) with the nominal rotor model of a config.
#[pyclass(module = "vdrone._vdrone", name = "Allocator", subclass)]
pub struct Allocator {
    inner: vd_core::Allocator<f64>,
}

#[pymethods]
impl Allocator {
    #[new]
    #[pyo3(signature = (config_json=None))]
    fn new(config_json: Option<&str>) -> PyResult<Self> {
        let cfg = config::resolve(config_json)?;
        let params = cfg.cascade_params(ControllerKind::Vdo).allocation;
        Ok(Self {
            inner: vd_core::Allocator::new(params).map_err(core_err)?,
        })
    }

    /// Per-rotor thrust range `(T_min, T_max)` of the nominal model (N).
    #[getter]
    fn thrust_limits(&self) -> (f64, f64) {
        self.inner.thrust_limits()
    }

    /// The effectiveness matrix `B` (4×8): `[f, τx, τy, τz] = B T` (N, N m).
    #[getter]
    fn effectiveness<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        let b = self.inner.effectiveness();
        let rows: Vec<[f64; ROTOR_COUNT]> = (0..4)
            .map(|r| core::array::from_fn(|c| b[(r, c)]))
            .collect();
        py_rows(py, &rows)
    }

    /// Allocates collective thrust `collective` (N) and body torque `torque` (N m, FRD); the ESC
    /// map
    /// at `voltage` (V, default `V_ref`). Returns a dict: `thrusts`, `rotor_speeds`, `commands`,
    /// `collective`, `torque` (what was actually allocated) and `saturation`
    /// (`roll_pitch`, `collective`, `yaw`).
    #[pyo3(signature = (collective, torque, *, voltage=None))]
    fn allocate<'py>(
        &self,
        py: Python<'py>,
        collective: f64,
        torque: &Bound<'py, PyAny>,
        voltage: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let tau = vec3(py, torque, "torque")?;
        let v = voltage.unwrap_or(self.inner.params().reference_voltage);
        let a = self
            .inner
            .allocate_at_voltage(collective, &tau, v)
            .map_err(core_err)?;
        let s = &a.saturation;
        Ok(py_dict!(py, {
            "thrusts" => py_vec(py, a.thrusts.as_slice()),
            "rotor_speeds" => py_vec(py, a.rotor_speeds.as_slice()),
            "commands" => py_vec(py, a.commands.as_slice()),
            "collective" => a.collective,
            "torque" => py_vec(py, a.torque.as_slice()),
            "saturation" => py_dict!(py, {
                "roll_pitch" => s.roll_pitch,
                "collective" => s.collective,
                "yaw" => s.yaw,
            }),
        }))
    }

    fn __repr__(&self) -> String {
        let (lo, hi) = self.inner.thrust_limits();
        format!("Allocator(thrust_limits=({lo:.4}, {hi:.4}) N)")
    }
}
