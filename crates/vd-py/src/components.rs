//! The cascade controller, the battery and the plant, usable alone.

use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vd_core::{CascadeController, TrajectoryPoint, VehicleState};
use vd_sim::battery::Battery as SimBattery;
use vd_sim::plant::{Plant as SimPlant, PlantStep, PowerStatus};
use vd_sim::rigid_body::RigidBodyState;
use vd_sim::{ControllerKind, SimConfig};

use crate::config;
use crate::convert::{
    check_dt, core_err, finite, py_rows, py_vec, quat_array, quaternion, rows, series, sim_err,
    vec3, vector, with_context,
};

/// The vd-core cascade (translational tick at 100 Hz, rotational tick at 500 Hz in the paper), with
/// the gains and nominal airframe of a simulation config.
#[pyclass(module = "vdrone._vdrone", name = "CascadeController")]
pub struct Controller {
    inner: CascadeController<f64>,
    kind: ControllerKind,
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (config=None, *, controller="vdo"))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>, controller: &str) -> PyResult<Self> {
        let cfg = config::resolve(py, config)?;
        let kind = ControllerKind::from_name(controller).map_err(sim_err)?;
        Ok(Self {
            inner: CascadeController::new(cfg.cascade_params(kind)).map_err(core_err)?,
            kind,
        })
    }

    /// The controller name (`baseline`, `ndo`, `vdo` or `vdo-literal`).
    #[getter]
    fn controller(&self) -> &'static str {
        self.kind.name()
    }

    /// Translational tick: force observer, PD + feed-forward, Hopf attitude reference.
    ///
    /// State in NED (m, m/s), attitude `[w, x, y, z]` body FRD → NED, body rate (rad/s); the
    /// reference position (m) and optional velocity (m/s), acceleration (m/s²), jerk (m/s³), yaw
    /// (rad) and yaw rate (rad/s); `dt` (s) since the previous translational tick. Returns a dict.
    #[pyo3(signature = (position, velocity, attitude, body_rate, position_ref, dt, *, velocity_ref=None, acceleration_ref=None, jerk_ref=None, yaw_ref=0.0, yaw_rate_ref=0.0))]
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
        let o = self
            .inner
            .translational_tick(&reference, &state, dt)
            .map_err(core_err)?;
        let d = PyDict::new(py);
        d.set_item("thrust", o.terms.thrust)?;
        d.set_item("lift_loss", o.lift_loss)?;
        d.set_item("applied_thrust", o.applied_thrust)?;
        d.set_item("force", py_vec(py, o.terms.force.as_slice()))?;
        d.set_item("disturbance", py_vec(py, o.terms.disturbance.as_slice()))?;
        d.set_item("acceleration", py_vec(py, o.terms.acceleration.as_slice()))?;
        d.set_item(
            "position_error",
            py_vec(py, o.terms.position_error.as_slice()),
        )?;
        d.set_item(
            "velocity_error",
            py_vec(py, o.terms.velocity_error.as_slice()),
        )?;
        d.set_item("euler_ref", py_vec(py, o.reference.euler.as_slice()))?;
        d.set_item(
            "body_rate_ref",
            py_vec(py, o.reference.body_rate.as_slice()),
        )?;
        d.set_item(
            "attitude_ref",
            py_vec(py, &quat_array(&o.reference.attitude)),
        )?;
        Ok(d)
    }

    /// Rotational tick: SMO, PI rate loop, coaxial X8 allocation.
    ///
    /// Attitude `[w, x, y, z]`, body rate (rad/s), `dt` (s) since the previous rotational tick,
    /// optional measured bus voltage (V) for voltage feed-forward. Returns a dict with the 8 ESC
    /// commands (dimensionless), rotor speeds (rad/s), thrusts (N), the allocated collective (N)
    /// and torque (N m), the requested torque (N m), `τ̂_dis` (N m) and `saturated`.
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
        if let Some(v) = bus_voltage
            && !(v.is_finite() && v > 0.0)
        {
            return Err(PyValueError::new_err(format!(
                "`bus_voltage` = {v} V (expected finite and > 0)"
            )));
        }
        let o = self
            .inner
            .rotational_tick_with(
                &q,
                &w,
                &vd_core::AuxiliaryMeasurements {
                    bus_voltage,
                    ..Default::default()
                },
                dt,
            )
            .map_err(core_err)?;
        let a = &o.allocation;
        let d = PyDict::new(py);
        d.set_item("commands", py_vec(py, a.commands.as_slice()))?;
        d.set_item("rotor_speeds", py_vec(py, a.rotor_speeds.as_slice()))?;
        d.set_item("thrusts", py_vec(py, a.thrusts.as_slice()))?;
        d.set_item("collective", a.collective)?;
        d.set_item("torque", py_vec(py, a.torque.as_slice()))?;
        d.set_item("thrust_command", o.thrust_command)?;
        d.set_item("torque_command", py_vec(py, o.control.torque.as_slice()))?;
        d.set_item(
            "torque_disturbance_estimate",
            py_vec(py, o.control.disturbance.as_slice()),
        )?;
        d.set_item("saturated", a.saturation.any())?;
        Ok(d)
    }

    /// The set-point of the rotational ticks: `euler` (rad), `body_rate` (rad/s), `thrust` (N).
    #[getter]
    fn setpoint<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.setpoint();
        let d = PyDict::new(py);
        d.set_item("euler", py_vec(py, s.euler.as_slice()))?;
        d.set_item("body_rate", py_vec(py, s.body_rate.as_slice()))?;
        d.set_item("thrust", s.thrust)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("CascadeController(controller={:?})", self.kind.name())
    }
}

/// The Thevenin battery pack of a simulation config (DESIGN §5).
#[pyclass(module = "vdrone._vdrone", name = "Battery")]
pub struct Battery {
    inner: SimBattery,
}

#[pymethods]
impl Battery {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg = config::resolve(py, config)?;
        Ok(Self {
            inner: SimBattery::new(&cfg.battery).map_err(sim_err)?,
        })
    }

    /// State of charge (dimensionless, 1 = full).
    #[getter]
    fn soc(&self) -> f64 {
        self.inner.soc()
    }

    /// Pack temperature (°C).
    #[getter]
    fn temperature(&self) -> f64 {
        self.inner.temperature()
    }

    /// Bus (terminal) voltage at the last step's current (V).
    #[getter]
    fn voltage(&self) -> f64 {
        self.inner.terminal_voltage()
    }

    /// Cell terminal voltage at the last step's current (V).
    #[getter]
    fn cell_voltage(&self) -> f64 {
        self.inner.cell_voltage()
    }

    /// Pack open-circuit voltage `N OCV(SoC)` (V).
    #[getter]
    fn ocv(&self) -> f64 {
        self.inner.ocv() * self.inner.cells()
    }

    /// Internal EMF `N (OCV − Σ v_k)` (V).
    #[getter]
    fn emf(&self) -> f64 {
        self.inner.emf()
    }

    /// Discharge current of the last step (A).
    #[getter]
    fn current(&self) -> f64 {
        self.inner.current()
    }

    /// Capacity (A h).
    #[getter]
    fn capacity_ah(&self) -> f64 {
        self.inner.config().capacity_ah
    }

    /// `True` if a cell is below the cut-off voltage at the last step's current.
    #[getter]
    fn cut_off(&self) -> bool {
        self.inner.is_cut_off()
    }

    /// Sets the state of charge (dimensionless).
    #[setter]
    fn set_soc(&mut self, soc: f64) -> PyResult<()> {
        self.inner.set_soc(soc).map_err(sim_err)
    }

    /// Sets the pack temperature (°C).
    #[setter]
    fn set_temperature(&mut self, temperature: f64) -> PyResult<()> {
        self.inner.set_temperature(temperature).map_err(sim_err)
    }

    /// One step of `dt` (s) at constant discharge current `current` (A, positive = discharge);
    /// returns the bus voltage after the step (V).
    fn step(&mut self, current: f64, dt: f64) -> PyResult<f64> {
        check_dt(dt)?;
        finite(current, "current")?;
        self.inner.step(current, dt).map_err(sim_err)?;
        Ok(self.inner.terminal_voltage())
    }

    /// Steps through a current profile (A, one value per step of `dt` s). Returns a dict of
    /// `(N,)` arrays sampled after each step: `t` (s), `current` (A), `voltage` (bus, V),
    /// `cell_voltage` (V), `soc`, `temperature` (°C).
    fn discharge<'py>(
        &mut self,
        py: Python<'py>,
        currents: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let c = series(py, currents, "currents")?.to_vec();
        let samples = self.inner.discharge(&c, dt).map_err(sim_err)?;
        discharge_dict(py, &samples)
    }

    /// Steps through a bus-power profile (W, one value per step of `dt` s); stops early (shorter
    /// arrays) when the pack cannot deliver or a cell falls below the cut-off. Same dict as
    /// `discharge`.
    fn discharge_power<'py>(
        &mut self,
        py: Python<'py>,
        powers: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let p = series(py, powers, "powers")?.to_vec();
        let samples = self.inner.discharge_power(&p, dt).map_err(sim_err)?;
        discharge_dict(py, &samples)
    }

    fn __repr__(&self) -> String {
        format!(
            "Battery(soc={:.4}, voltage={:.3} V, temperature={:.2} °C)",
            self.inner.soc(),
            self.inner.terminal_voltage(),
            self.inner.temperature()
        )
    }
}

fn discharge_dict<'py>(
    py: Python<'py>,
    s: &[vd_sim::battery::DischargeSample],
) -> PyResult<Bound<'py, PyDict>> {
    let col =
        |f: fn(&vd_sim::battery::DischargeSample) -> f64| -> Vec<f64> { s.iter().map(f).collect() };
    let d = PyDict::new(py);
    d.set_item("t", py_vec(py, &col(|x| x.time)))?;
    d.set_item("current", py_vec(py, &col(|x| x.current)))?;
    d.set_item("voltage", py_vec(py, &col(|x| x.bus_voltage)))?;
    d.set_item("cell_voltage", py_vec(py, &col(|x| x.cell_voltage)))?;
    d.set_item("soc", py_vec(py, &col(|x| x.soc)))?;
    d.set_item("temperature", py_vec(py, &col(|x| x.temperature)))?;
    Ok(d)
}

/// The simulated vehicle (rigid body + 8 rotors + battery) of a simulation config.
#[pyclass(module = "vdrone._vdrone", name = "Plant")]
pub struct Plant {
    inner: SimPlant,
}

fn step_dict<'py>(py: Python<'py>, s: &PlantStep) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time", s.time)?;
    d.set_item("bus_voltage", s.bus_voltage)?;
    d.set_item("current", s.current)?;
    d.set_item("power", s.power)?;
    d.set_item("demanded_power", s.demanded_power)?;
    d.set_item("cell_voltage", s.cell_voltage)?;
    d.set_item("collective_thrust", s.collective_thrust)?;
    d.set_item("torque", py_vec(py, s.torque.as_slice()))?;
    d.set_item("rotor_speeds", py_vec(py, &s.rotor_speeds))?;
    d.set_item("rotor_thrusts", py_vec(py, &s.rotor_thrusts))?;
    d.set_item(
        "status",
        match s.status {
            PowerStatus::Nominal => "nominal",
            PowerStatus::CutOff { .. } => "cut-off",
            PowerStatus::CannotDeliver(_) => "power-limit",
        },
    )?;
    Ok(d)
}

#[pymethods]
impl Plant {
    #[new]
    #[pyo3(signature = (config=None, *, seed=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>, seed: Option<u64>) -> PyResult<Self> {
        let cfg: SimConfig = config::resolve(py, config)?;
        Ok(Self {
            inner: SimPlant::new(&cfg.plant(), seed.unwrap_or(cfg.seed)).map_err(sim_err)?,
        })
    }

    /// Position of the centre of mass, NED (m), shape `(3,)`.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.state().position.as_slice())
    }

    /// Velocity, NED (m/s), shape `(3,)`.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.state().velocity.as_slice())
    }

    /// Attitude quaternion `[w, x, y, z]` (body FRD → NED), shape `(4,)`.
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, &quat_array(&self.inner.state().attitude))
    }

    /// Body rate, FRD (rad/s), shape `(3,)`.
    #[getter]
    fn body_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.state().body_rate.as_slice())
    }

    /// Rotor speeds (rad/s), shape `(8,)`.
    #[getter]
    fn rotor_speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.rotor_speeds())
    }

    /// Simulation time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// State of charge of the battery (dimensionless).
    #[getter]
    fn soc(&self) -> f64 {
        self.inner.battery().soc()
    }

    /// Per-motor speed constants `K_v,i` (rad/s/V), shape `(8,)`.
    #[getter]
    fn speed_constants<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.speed_constants())
    }

    /// Sets any part of the state: position (m), velocity (m/s), attitude `[w, x, y, z]`, body
    /// rate (rad/s), rotor speeds (rad/s, ≥ 0), time (s).
    #[pyo3(signature = (*, position=None, velocity=None, attitude=None, body_rate=None, rotor_speeds=None, time=None))]
    #[allow(clippy::too_many_arguments)]
    fn set_state(
        &mut self,
        py: Python<'_>,
        position: Option<&Bound<'_, PyAny>>,
        velocity: Option<&Bound<'_, PyAny>>,
        attitude: Option<&Bound<'_, PyAny>>,
        body_rate: Option<&Bound<'_, PyAny>>,
        rotor_speeds: Option<&Bound<'_, PyAny>>,
        time: Option<f64>,
    ) -> PyResult<()> {
        let mut s: RigidBodyState = *self.inner.state();
        if let Some(p) = position {
            s.position = vec3(py, p, "position")?;
        }
        if let Some(v) = velocity {
            s.velocity = vec3(py, v, "velocity")?;
        }
        if let Some(q) = attitude {
            s.attitude = quaternion(vector::<4>(py, q, "attitude")?, "attitude")?;
        }
        if let Some(w) = body_rate {
            s.body_rate = vec3(py, w, "body_rate")?;
        }
        let speeds = rotor_speeds
            .map(|r| vector::<8>(py, r, "rotor_speeds"))
            .transpose()?;
        if let Some(sp) = &speeds
            && let Some((i, x)) = sp.iter().enumerate().find(|(_, x)| **x < 0.0)
        {
            return Err(PyValueError::new_err(format!(
                "`rotor_speeds[{i}]` = {x} rad/s (expected >= 0)"
            )));
        }
        let time = time.map(|t| finite(t, "time")).transpose()?;
        let mut next = self.inner.clone();
        next.set_state(s).map_err(sim_err)?;
        if let Some(sp) = speeds {
            next.set_rotor_speeds(sp).map_err(sim_err)?;
        }
        if let Some(t) = time {
            next.set_time(t).map_err(sim_err)?;
        }
        self.inner = next;
        Ok(())
    }

    /// Rotor speeds (rad/s) that produce thrust `m g` with zero torque, shape `(8,)`.
    fn hover_speeds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(py_vec(py, &self.inner.hover_speeds().map_err(sim_err)?))
    }

    /// Puts the vehicle level and at rest at `position` (m, NED) with the rotors at hover speed;
    /// returns the 8 ESC commands (dimensionless) that keep it there.
    fn set_hover<'py>(
        &mut self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = vec3(py, position, "position")?;
        Ok(py_vec(py, &self.inner.set_hover(p).map_err(sim_err)?))
    }

    /// One step of `dt` (s) with the 8 ESC commands (dimensionless, clamped to the ESC range):
    /// battery, motor lag and rigid body. Returns a dict of the step's electrical and rotor values.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        commands: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let u = vector::<8>(py, commands, "commands")?;
        let s = self.inner.step(&u, dt).map_err(sim_err)?;
        step_dict(py, &s)
    }

    /// One step of `dt` (s) with the rotor speeds (rad/s, ≥ 0) set directly and held: bypasses
    /// ESCs, motor lag and battery. Returns the same dict as `step`.
    fn step_rotor_speeds<'py>(
        &mut self,
        py: Python<'py>,
        rotor_speeds: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let w = vector::<8>(py, rotor_speeds, "rotor_speeds")?;
        let s = self.inner.step_rotor_speeds(&w, dt).map_err(sim_err)?;
        step_dict(py, &s)
    }

    /// One `step_rotor_speeds` per row of `rotor_speeds` (rad/s, shape `(N, 8)`), `dt` (s).
    /// Returns a dict of the state after each step: `t` (s, `(N,)`), `position` (m), `velocity`
    /// (m/s), `attitude` (`[w, x, y, z]`, `(N, 4)`), `body_rate` (rad/s), `rotor_speed` (rad/s,
    /// `(N, 8)`), `collective_thrust` (N).
    fn run_rotor_speeds<'py>(
        &mut self,
        py: Python<'py>,
        rotor_speeds: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let w = rows::<8>(py, rotor_speeds, "rotor_speeds")?;
        if let Some((i, k)) = w
            .iter()
            .enumerate()
            .find_map(|(i, r)| r.iter().position(|x| *x < 0.0).map(|k| (i, k)))
        {
            return Err(PyValueError::new_err(format!(
                "`rotor_speeds[{i}, {k}]` = {} rad/s (expected >= 0)",
                w[i][k]
            )));
        }
        let mut plant = self.inner.clone();
        let n = w.len();
        let (mut t, mut p, mut v, mut q, mut om, mut rs, mut f) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for (i, row) in w.iter().enumerate() {
            let s = plant
                .step_rotor_speeds(row, dt)
                .map_err(|e| with_context(py, sim_err(e), &format!("sample {i}")))?;
            let st = plant.state();
            t.push(s.time);
            p.push([st.position.x, st.position.y, st.position.z]);
            v.push([st.velocity.x, st.velocity.y, st.velocity.z]);
            q.push(quat_array(&st.attitude));
            om.push([st.body_rate.x, st.body_rate.y, st.body_rate.z]);
            rs.push(s.rotor_speeds);
            f.push(s.collective_thrust);
        }
        self.inner = plant;
        let d = PyDict::new(py);
        d.set_item("t", py_vec(py, &t))?;
        d.set_item("position", py_rows(py, &p))?;
        d.set_item("velocity", py_rows(py, &v))?;
        d.set_item("attitude", py_rows(py, &q))?;
        d.set_item("body_rate", py_rows(py, &om))?;
        d.set_item("rotor_speed", py_rows(py, &rs))?;
        d.set_item("collective_thrust", py_vec(py, &f))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let s = self.inner.state();
        format!(
            "Plant(time={} s, position={:?} m)",
            self.inner.time(),
            s.position.as_slice()
        )
    }
}

/// The coaxial X8 allocator (`[f, τ]` → 8 rotor thrusts → speeds → ESC commands, with the
/// roll/pitch > collective > yaw saturation priority) with the nominal rotor model of a config.
#[pyclass(module = "vdrone._vdrone", name = "Allocator")]
pub struct Allocator {
    inner: vd_core::Allocator<f64>,
}

#[pymethods]
impl Allocator {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg = config::resolve(py, config)?;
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
        let rows: Vec<[f64; 8]> = (0..4)
            .map(|r| core::array::from_fn(|c| b[(r, c)]))
            .collect();
        py_rows(py, &rows)
    }

    /// Allocates collective thrust `collective` (N) and body torque `torque` (N m, FRD); the ESC map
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
        let d = PyDict::new(py);
        d.set_item("thrusts", py_vec(py, a.thrusts.as_slice()))?;
        d.set_item("rotor_speeds", py_vec(py, a.rotor_speeds.as_slice()))?;
        d.set_item("commands", py_vec(py, a.commands.as_slice()))?;
        d.set_item("collective", a.collective)?;
        d.set_item("torque", py_vec(py, a.torque.as_slice()))?;
        let s = PyDict::new(py);
        s.set_item("roll_pitch", a.saturation.roll_pitch)?;
        s.set_item("collective", a.saturation.collective)?;
        s.set_item("yaw", a.saturation.yaw)?;
        d.set_item("saturation", s)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let (lo, hi) = self.inner.thrust_limits();
        format!("Allocator(thrust_limits=({lo:.4}, {hi:.4}) N)")
    }
}
