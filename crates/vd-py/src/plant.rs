//! The battery and the plant of vd-sim, usable alone (`vdrone.Battery`, `vdrone.Plant`).
//!
//! The constructors take the config as JSON text (`config_json`, `None` = the `paper` preset):
//! the Python subclasses in `vdrone.components` turn any `config` argument into it.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vd_core::allocation::ROTOR_COUNT;
use vd_sim::plant::battery::Battery as SimBattery;
use vd_sim::plant::rigid_body::RigidBodyState;
use vd_sim::plant::{Plant as SimPlant, PlantStep, PowerStatus, RigidBodyInput};

use crate::config;
use crate::convert::{
    check_dt, finite, input_err, py_dict, py_rows, py_vec, quat_array, quaternion, rows, series,
    sim_err, vec3, vector, with_context,
};

/// The Thevenin battery pack of a simulation config (`docs/DESIGN.md`, plant model).
#[pyclass(module = "vdrone._vdrone", name = "Battery", subclass)]
pub struct Battery {
    inner: SimBattery,
}

#[pymethods]
impl Battery {
    #[new]
    #[pyo3(signature = (config_json=None))]
    fn new(config_json: Option<&str>) -> PyResult<Self> {
        let cfg = config::resolve(config_json)?;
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

    /// One step of `dt` (s) at constant discharge current `current` (A, positive = discharge,
    /// `|I| <= 1e4`); returns the bus voltage after the step (V). A step that would take the SoC
    /// outside [0, 1] or the temperature outside (-273.15, 1000] °C is an `InputError` naming
    /// `current`, the state unchanged (the domain of `discharge`).
    fn step(&mut self, current: f64, dt: f64) -> PyResult<f64> {
        check_dt(dt)?;
        finite(current, "current")?;
        self.inner.step(current, dt).map_err(sim_err)?;
        Ok(self.inner.terminal_voltage())
    }

    /// Steps through a current profile (A, one value per step of `dt` s, `|I| <= 1e4`). Returns a
    /// dict of `(N,)` arrays sampled after each step: `t` (s), `current` (A), `voltage` (bus, V),
    /// `cell_voltage` (V), `soc`, `temperature` (°C), and `end_reason`: `"completed"`, or why it
    /// stopped before a step (`"cutoff"`: a cell below the cut-off; `"soc-limit"`: the SoC would
    /// leave [0, 1]; `"temperature-limit"`: the temperature would leave (-273.15, 1000] °C).
    fn discharge<'py>(
        &mut self,
        py: Python<'py>,
        currents: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let c = series(py, currents, "currents")?.to_vec();
        let d = self.inner.discharge(&c, dt).map_err(sim_err)?;
        discharge_dict(py, &d)
    }

    /// Steps through a bus-power profile (W, one value per step of `dt` s); stops early (shorter
    /// arrays) when the pack cannot deliver (`end_reason` `"power-limit"`), a cell is below the
    /// cut-off (`"cutoff"`), the SoC would leave [0, 1] (`"soc-limit"`) or the temperature its
    /// range (`"temperature-limit"`). Same dict as
    /// `discharge`.
    fn discharge_power<'py>(
        &mut self,
        py: Python<'py>,
        powers: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let p = series(py, powers, "powers")?.to_vec();
        let d = self.inner.discharge_power(&p, dt).map_err(sim_err)?;
        discharge_dict(py, &d)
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
    d: &vd_sim::plant::battery::Discharge,
) -> PyResult<Bound<'py, PyDict>> {
    let s = &d.samples;
    let col = |f: fn(&vd_sim::plant::battery::DischargeSample) -> f64| {
        py_vec(py, &s.iter().map(f).collect::<Vec<_>>())
    };
    Ok(py_dict!(py, {
        "t" => col(|x| x.time),
        "current" => col(|x| x.current),
        "voltage" => col(|x| x.bus_voltage),
        "cell_voltage" => col(|x| x.cell_voltage),
        "soc" => col(|x| x.soc),
        "temperature" => col(|x| x.temperature),
        "end_reason" => d.end.name(),
    }))
}

/// The simulated vehicle of a simulation config: rigid body, 8 rotors, battery, sensors, power
/// module and pack protector (vd-sim's `plant::Plant`).
#[pyclass(module = "vdrone._vdrone", name = "Plant", subclass)]
pub struct Plant {
    inner: SimPlant,
}

fn step_dict<'py>(py: Python<'py>, s: &PlantStep) -> PyResult<Bound<'py, PyDict>> {
    let status = match s.status {
        PowerStatus::Nominal => "nominal",
        PowerStatus::CutOff { .. } => "cut-off",
        PowerStatus::CannotDeliver(_) => "power-limit",
    };
    Ok(py_dict!(py, {
        "time" => s.time,
        "bus_voltage" => s.bus_voltage,
        "current" => s.current,
        "power" => s.power,
        "demanded_power" => s.demanded_power,
        "cell_voltage" => s.cell_voltage,
        "collective_thrust" => s.collective_thrust,
        "torque" => py_vec(py, s.torque.as_slice()),
        "rotor_speeds" => py_vec(py, &s.rotor_speeds),
        "rotor_thrusts" => py_vec(py, &s.rotor_thrusts),
        "status" => status,
        "power_reading" => py_vec(py, &[s.power_reading.voltage, s.power_reading.current]),
        "end" => s.end.map(|e| e.name()),
    }))
}

type PlantStepFn = fn(&mut SimPlant, &[f64; ROTOR_COUNT], f64) -> vd_sim::Result<PlantStep>;

/// [`SimPlant::step`] without an external wrench.
fn step_commands(p: &mut SimPlant, u: &[f64; ROTOR_COUNT], dt: f64) -> vd_sim::Result<PlantStep> {
    p.step(u, &RigidBodyInput::default(), dt)
}

impl Plant {
    /// `step` with the 8 per-rotor values of argument `name`, checked.
    fn step_by<'py>(
        &mut self,
        py: Python<'py>,
        values: &Bound<'py, PyAny>,
        name: &str,
        dt: f64,
        step: PlantStepFn,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let x = vector::<ROTOR_COUNT>(py, values, name)?;
        let s = step(&mut self.inner, &x, dt).map_err(sim_err)?;
        step_dict(py, &s)
    }
}

#[pymethods]
impl Plant {
    #[new]
    #[pyo3(signature = (config_json=None, *, seed=None))]
    fn new(config_json: Option<&str>, seed: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let seed = seed
            .filter(|s| !s.is_none())
            .map(|s| crate::convert::int_in(s, "seed", 0, u64::MAX))
            .transpose()?;
        let cfg = config::resolve(config_json)?;
        Ok(Self {
            inner: SimPlant::new(
                &cfg.plant(),
                f64::from(cfg.run.plant_hz),
                seed.unwrap_or(cfg.seed),
            )
            .map_err(sim_err)?,
        })
    }

    /// Position of the centre of mass, NED (m), shape `(3,)`.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.true_state().position.as_slice())
    }

    /// Velocity, NED (m/s), shape `(3,)`.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.true_state().velocity.as_slice())
    }

    /// Attitude quaternion `[w, x, y, z]` (body FRD → NED), shape `(4,)`.
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, &quat_array(&self.inner.true_state().attitude))
    }

    /// Body rate, FRD (rad/s), shape `(3,)`.
    #[getter]
    fn body_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.true_state().body_rate.as_slice())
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
        let mut s: RigidBodyState = *self.inner.true_state();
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
            .map(|r| vector::<ROTOR_COUNT>(py, r, "rotor_speeds"))
            .transpose()?;
        if let Some(sp) = &speeds
            && let Some((i, x)) = sp.iter().enumerate().find(|(_, x)| **x < 0.0)
        {
            return Err(input_err(format!(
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
        self.step_by(py, commands, "commands", dt, step_commands)
    }

    /// One step of `dt` (s) with the rotor speeds (rad/s, ≥ 0) set directly and held: bypasses
    /// ESCs, motor lag and battery. Returns the same dict as `step`.
    fn step_rotor_speeds<'py>(
        &mut self,
        py: Python<'py>,
        rotor_speeds: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.step_by(
            py,
            rotor_speeds,
            "rotor_speeds",
            dt,
            SimPlant::step_rotor_speeds,
        )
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
        let w = rows::<ROTOR_COUNT>(py, rotor_speeds, "rotor_speeds")?;
        if let Some((i, k)) = w
            .iter()
            .enumerate()
            .find_map(|(i, r)| r.iter().position(|x| *x < 0.0).map(|k| (i, k)))
        {
            return Err(input_err(format!(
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
            let st = plant.true_state();
            t.push(s.time);
            p.push([st.position.x, st.position.y, st.position.z]);
            v.push([st.velocity.x, st.velocity.y, st.velocity.z]);
            q.push(quat_array(&st.attitude));
            om.push([st.body_rate.x, st.body_rate.y, st.body_rate.z]);
            rs.push(s.rotor_speeds);
            f.push(s.collective_thrust);
        }
        self.inner = plant;
        Ok(py_dict!(py, {
            "t" => py_vec(py, &t),
            "position" => py_rows(py, &p),
            "velocity" => py_rows(py, &v),
            "attitude" => py_rows(py, &q),
            "body_rate" => py_rows(py, &om),
            "rotor_speed" => py_rows(py, &rs),
            "collective_thrust" => py_vec(py, &f),
        }))
    }

    fn __repr__(&self) -> String {
        let s = self.inner.true_state();
        format!(
            "Plant(time={} s, position={:?} m)",
            self.inner.time(),
            s.position.as_slice()
        )
    }
}
