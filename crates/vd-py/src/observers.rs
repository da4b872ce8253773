//! The VDO, NDO and SMO of vd-core and the PX4-style hover-thrust estimator, usable alone:
//! per-tick `update` and a vectorised `run` (a loop of the core's update, committed only if every
//! sample succeeds).

use nalgebra::{Matrix3, Vector3};
use numpy::PyArray1;
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vd_core::Estimator;
use vd_core::allocation::ROTOR_COUNT;
use vd_core::compensation::{HoverThrustEstimator, HoverThrustInput};
use vd_core::{
    ForceObserverInput, NdoParams, NonlinearDisturbanceObserver, SlidingModeObserver, SmoInput,
    SmoParams, VdoParams, VdoVariant, VoltageDropObserver,
};
use vd_sim::{ControllerKind, SimConfig};

use crate::config;
use crate::convert::{
    array, check_dt, core_err, finite, py_dict, py_rows, py_vec, quaternion, rows, same_len,
    series, time_steps, vec3, vector, with_context,
};
use crate::errors::ErrorClass;

fn vehicle_mass_gravity(mass: Option<f64>, gravity: Option<f64>) -> PyResult<(f64, f64)> {
    let v = SimConfig::paper().vehicle;
    Ok((
        finite(mass.unwrap_or(v.mass), "mass")?,
        finite(gravity.unwrap_or(v.gravity), "gravity")?,
    ))
}

/// A scalar (every axis) or a `(3,)` array.
fn vec3_or_scalar(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: Vector3<f64>,
) -> PyResult<Vector3<f64>> {
    match obj {
        None => Ok(default),
        Some(o) => {
            let a = array(py, o, name)?;
            if a.ndim() == 0 {
                Ok(Vector3::repeat(
                    a.iter().copied().next().unwrap_or(f64::NAN),
                ))
            } else {
                vec3(py, o, name)
            }
        }
    }
}

/// One update per input, committed only if every sample succeeds (the error names the sample);
/// `pick` keeps what the binding returns of each output.
fn run_all<E, T>(
    py: Python<'_>,
    estimator: &mut E,
    inputs: impl ExactSizeIterator<Item = E::Input>,
    pick: impl Fn(&E::Output) -> T,
) -> PyResult<Vec<T>>
where
    E: Estimator + Copy,
{
    let mut est = *estimator;
    let mut out = Vec::with_capacity(inputs.len());
    for (i, input) in inputs.enumerate() {
        let o = est
            .update(&input)
            .map_err(|e| with_context(py, core_err(e), &format!("sample {i}")))?;
        out.push(pick(&o));
    }
    *estimator = est;
    Ok(out)
}

fn force_input(
    py: Python<'_>,
    velocity: &Bound<'_, PyAny>,
    attitude: &Bound<'_, PyAny>,
    body_rate: &Bound<'_, PyAny>,
    applied_thrust: f64,
    dt: f64,
) -> PyResult<ForceObserverInput<f64>> {
    check_dt(dt)?;
    Ok(ForceObserverInput {
        velocity: vec3(py, velocity, "velocity")?,
        attitude: quaternion(vector::<4>(py, attitude, "attitude")?, "attitude")?,
        body_rate: vec3(py, body_rate, "body_rate")?,
        applied_thrust: finite(applied_thrust, "applied_thrust")?,
        dt,
    })
}

/// Per-sample inputs of a force observer's `run`, checked.
fn force_inputs(
    py: Python<'_>,
    velocity: &Bound<'_, PyAny>,
    attitude: &Bound<'_, PyAny>,
    body_rate: &Bound<'_, PyAny>,
    applied_thrust: &Bound<'_, PyAny>,
    dt: &Bound<'_, PyAny>,
) -> PyResult<Vec<ForceObserverInput<f64>>> {
    let v = rows::<3>(py, velocity, "velocity")?;
    let n = v.len();
    let q = rows::<4>(py, attitude, "attitude")?;
    let w = rows::<3>(py, body_rate, "body_rate")?;
    let f = series(py, applied_thrust, "applied_thrust")?;
    same_len(n, "attitude", q.len(), "velocity")?;
    same_len(n, "body_rate", w.len(), "velocity")?;
    same_len(n, "applied_thrust", f.len(), "velocity")?;
    let dts = time_steps(py, dt, n)?;
    (0..n)
        .map(|i| {
            Ok(ForceObserverInput {
                velocity: Vector3::from(v[i]),
                attitude: quaternion(q[i], &format!("attitude[{i}]"))?,
                body_rate: Vector3::from(w[i]),
                applied_thrust: f[i],
                dt: dts[i],
            })
        })
        .collect()
}

/// The `#[pymethods]` of a force-observer class (`self.inner` a vd-core force observer): the
/// class's own methods, then `update` (one sample; returns `|py, o| …` of the observer's output
/// `o`) and `run` (every sample, committed only if all succeed; `|o| …` of each output, the
/// results collected into an array by the path after the comma).
macro_rules! force_observer_pymethods {
    (
        impl $ty:ident { $($methods:tt)* }
        #[doc = $update_doc:literal]
        fn update -> $update_ret:ty { |$py:ident, $o:ident| $update:expr }
        #[doc = $run_doc:literal]
        fn run -> $run_ret:ty { |$r:ident| $row:expr, $collect:path }
    ) => {
        #[pymethods]
        impl $ty {
            $($methods)*

            #[doc = $update_doc]
            #[pyo3(signature = (velocity, attitude, body_rate, applied_thrust, dt))]
            fn update<'py>(
                &mut self,
                py: Python<'py>,
                velocity: &Bound<'py, PyAny>,
                attitude: &Bound<'py, PyAny>,
                body_rate: &Bound<'py, PyAny>,
                applied_thrust: f64,
                dt: f64,
            ) -> PyResult<$update_ret> {
                let input = force_input(py, velocity, attitude, body_rate, applied_thrust, dt)?;
                let $o = self.inner.update(&input).map_err(core_err)?;
                let $py = py;
                Ok($update)
            }

            #[doc = $run_doc]
            #[pyo3(signature = (velocity, attitude, body_rate, applied_thrust, dt))]
            fn run<'py>(
                &mut self,
                py: Python<'py>,
                velocity: &Bound<'py, PyAny>,
                attitude: &Bound<'py, PyAny>,
                body_rate: &Bound<'py, PyAny>,
                applied_thrust: &Bound<'py, PyAny>,
                dt: &Bound<'py, PyAny>,
            ) -> PyResult<$run_ret> {
                let inputs = force_inputs(py, velocity, attitude, body_rate, applied_thrust, dt)?;
                let out = run_all(py, &mut self.inner, inputs.into_iter(), |$r| $row)?;
                Ok($collect(py, &out))
            }
        }
    };
}

/// The voltage drop observer (VDO, `docs/DESIGN.md`): estimates the lift loss `Δf` (N) along the
/// thrust axis.
#[pyclass(module = "vdrone._vdrone", name = "VDO")]
pub struct Vdo {
    inner: VoltageDropObserver<f64>,
}

force_observer_pymethods! {
    impl Vdo {
        #[new]
        #[pyo3(signature = (gain=None, initial_estimate=None, *, mass=None, gravity=None, variant="corrected"))]
        fn new(
            gain: Option<f64>,
            initial_estimate: Option<f64>,
            mass: Option<f64>,
            gravity: Option<f64>,
            variant: &str,
        ) -> PyResult<Self> {
            let d = VdoParams::<f64>::default();
            let variant = match variant {
                "corrected" => VdoVariant::Corrected,
                "literal" | "paper-literal" => VdoVariant::PaperLiteral,
                other => {
                    return Err(ErrorClass::Config.err(format!(
                        "`variant` = {other:?} (expected \"corrected\" or \"literal\")"
                    )));
                }
            };
            let (m, g) = vehicle_mass_gravity(mass, gravity)?;
            let params = VdoParams {
                gain: gain.unwrap_or(d.gain),
                initial_estimate: initial_estimate.unwrap_or(d.initial_estimate),
            };
            Ok(Self {
                inner: VoltageDropObserver::new(params, variant, m, g).map_err(core_err)?,
            })
        }

        /// Latest estimate `Δf̂` (N).
        #[getter]
        fn lift_loss(&self) -> f64 {
            self.inner.lift_loss()
        }

        /// Observer bandwidth `λ` (1/s).
        #[getter]
        fn gain(&self) -> f64 {
            self.inner.params().gain
        }

        /// Forget all history; the next update re-initialises.
        fn reset(&mut self) {
            self.inner.reset();
        }

        fn __repr__(&self) -> String {
            let p = self.inner.params();
            format!(
                "VDO(gain={}, initial_estimate={}, variant={:?})",
                p.gain,
                p.initial_estimate,
                self.inner.variant()
            )
        }
    }
    /// One update; returns `Δf̂` (N).
    fn update -> f64 { |_py, o| o.lift_loss }
    /// One update per sample; returns `Δf̂` per sample (N), shape `(N,)`.
    fn run -> Bound<'py, PyArray1<f64>> { |o| o.lift_loss, py_vec }
}

/// The nonlinear disturbance observer (NDO, `docs/DESIGN.md`): estimates the force disturbance
/// `ΔF` (N, NED 3-vector).
#[pyclass(module = "vdrone._vdrone", name = "NDO")]
pub struct Ndo {
    inner: NonlinearDisturbanceObserver<f64>,
}

force_observer_pymethods! {
    impl Ndo {
        #[new]
        #[pyo3(signature = (gain=None, initial_estimate=None, *, mass=None, gravity=None))]
        fn new(
            py: Python<'_>,
            gain: Option<&Bound<'_, PyAny>>,
            initial_estimate: Option<&Bound<'_, PyAny>>,
            mass: Option<f64>,
            gravity: Option<f64>,
        ) -> PyResult<Self> {
            let d = NdoParams::<f64>::default();
            let (m, g) = vehicle_mass_gravity(mass, gravity)?;
            let params = NdoParams {
                gain: vec3_or_scalar(py, gain, "gain", d.gain)?,
                initial_estimate: vec3_or_scalar(
                    py,
                    initial_estimate,
                    "initial_estimate",
                    d.initial_estimate,
                )?,
            };
            Ok(Self {
                inner: NonlinearDisturbanceObserver::new(params, m, g).map_err(core_err)?,
            })
        }

        /// Latest estimate `ΔF̂` (N, NED), shape `(3,)`.
        #[getter]
        fn force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
            py_vec(py, self.inner.force().as_slice())
        }

        /// Forget all history; the next update re-initialises.
        fn reset(&mut self) {
            self.inner.reset();
        }

        fn __repr__(&self) -> String {
            let p = self.inner.params();
            format!(
                "NDO(gain={:?}, initial_estimate={:?})",
                p.gain.as_slice(),
                p.initial_estimate.as_slice()
            )
        }
    }
    /// One update; returns `ΔF̂` (N, NED), shape `(3,)`.
    fn update -> Bound<'py, PyArray1<f64>> { |py, o| py_vec(py, o.force.as_slice()) }
    /// One update per sample; returns `ΔF̂` per sample (N, NED), shape `(N, 3)`.
    fn run -> Bound<'py, PyArray2<f64>> { |o| o.force.into(), py_rows }
}

/// The fixed-time sliding mode observer (SMO, `docs/DESIGN.md`): estimates the torque disturbance
/// `τ_dis` (N m, body FRD).
#[pyclass(module = "vdrone._vdrone", name = "SMO")]
pub struct Smo {
    inner: SlidingModeObserver<f64>,
}

#[pymethods]
impl Smo {
    #[new]
    #[pyo3(signature = (l1=None, l2=None, l3=None, *, inertia=None))]
    fn new(
        py: Python<'_>,
        l1: Option<f64>,
        l2: Option<f64>,
        l3: Option<f64>,
        inertia: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let d = SmoParams::<f64>::default();
        let j = match inertia {
            None => SimConfig::paper().vehicle.inertia_matrix(),
            Some(o) => {
                let r = rows::<3>(py, o, "inertia")?;
                if r.len() != 3 {
                    return Err(ErrorClass::Config.err(format!(
                        "`inertia` must have shape (3, 3), got ({}, 3)",
                        r.len()
                    )));
                }
                Matrix3::from_fn(|i, k| r[i][k])
            }
        };
        let params = SmoParams {
            l1: l1.unwrap_or(d.l1),
            l2: l2.unwrap_or(d.l2),
            l3: l3.unwrap_or(d.l3),
        };
        Ok(Self {
            inner: SlidingModeObserver::new(params, j).map_err(|e| match e {
                vd_core::Error::InvalidParameter { field, .. } if field.starts_with("vehicle") => {
                    ErrorClass::Config.err(format!("`inertia`: {e}"))
                }
                other => core_err(other),
            })?,
        })
    }

    /// Latest `τ̂_dis` (N m, body FRD), shape `(3,)`.
    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        py_vec(py, self.inner.torque().as_slice())
    }

    /// Forget all history; the next update re-initialises.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// One update; returns `τ̂_dis` (N m), shape `(3,)`.
    #[pyo3(signature = (body_rate, applied_torque, dt))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        body_rate: &Bound<'py, PyAny>,
        applied_torque: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        check_dt(dt)?;
        let input = SmoInput {
            body_rate: vec3(py, body_rate, "body_rate")?,
            applied_torque: vec3(py, applied_torque, "applied_torque")?,
            dt,
        };
        let o = self.inner.update(&input).map_err(core_err)?;
        Ok(py_vec(py, o.torque.as_slice()))
    }

    /// One update per sample; returns `τ̂_dis` per sample (N m), shape `(N, 3)`.
    #[pyo3(signature = (body_rate, applied_torque, dt))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        body_rate: &Bound<'py, PyAny>,
        applied_torque: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let w = rows::<3>(py, body_rate, "body_rate")?;
        let tau = rows::<3>(py, applied_torque, "applied_torque")?;
        same_len(w.len(), "applied_torque", tau.len(), "body_rate")?;
        let dts = time_steps(py, dt, w.len())?;
        let inputs = (0..w.len()).map(|i| SmoInput {
            body_rate: Vector3::from(w[i]),
            applied_torque: Vector3::from(tau[i]),
            dt: dts[i],
        });
        let out = run_all(py, &mut self.inner, inputs, |o| o.torque.into())?;
        Ok(py_rows(py, &out))
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!("SMO(l1={}, l2={}, l3={})", p.l1, p.l2, p.l3)
    }
}

/// The PX4-style hover-thrust estimator of vd-core (`mc_hover_thrust_estimator`): a one-state
/// Kalman filter on the normalised hover thrust `T̂_h` (fed zero speeds here, so PX4's
/// speed-dependent noise scale is 1), with the parameters
/// (`controller.hover_thrust_estimator`), the vehicle and the rotor model of a simulation config,
/// started where the cascade starts it (`m g / T_max`).
#[pyclass(module = "vdrone._vdrone", name = "HoverThrustEstimator", subclass)]
pub struct HoverThrust {
    inner: HoverThrustEstimator<f64>,
    initial: HoverThrustEstimator<f64>,
    thrust_max: f64,
}

#[pymethods]
impl HoverThrust {
    #[new]
    #[pyo3(signature = (config_json=None))]
    fn new(config_json: Option<&str>) -> PyResult<Self> {
        let cfg = config::resolve(config_json)?;
        let params = cfg.cascade_params(ControllerKind::Px4Hover);
        let allocator = vd_core::Allocator::new(params.allocation).map_err(core_err)?;
        let thrust_max = allocator.thrust_limits().1 * ROTOR_COUNT as f64;
        let v = &params.vehicle;
        let inner = HoverThrustEstimator::new(
            cfg.controller.hover_thrust_estimator,
            v.weight() / thrust_max,
            v.gravity,
        )
        .map_err(core_err)?;
        Ok(Self {
            inner,
            initial: inner,
            thrust_max,
        })
    }

    /// The latest estimate `T̂_h` (dimensionless, collective thrust / `thrust_max`).
    #[getter]
    fn estimate(&self) -> f64 {
        self.inner.estimate()
    }

    /// The collective thrust `T_max` of all 8 rotors at `V_ref` (N) that normalises `T_h`.
    #[getter]
    fn thrust_max(&self) -> f64 {
        self.thrust_max
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.inner = self.initial;
    }

    /// One update with the normalised vertical thrust `thrust` (dimensionless) commanded over the
    /// last `dt` (s) and the measured upward acceleration `up_acceleration` (m/s², `−a_z` in
    /// NED). Returns a dict: `estimate`, `std` (dimensionless), `innovation` (m/s²), `accepted`.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        thrust: f64,
        up_acceleration: f64,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_dt(dt)?;
        let thrust = finite(thrust, "thrust")?;
        let (t, next) = self
            .inner
            .evaluate(&HoverThrustInput {
                thrust,
                up_acceleration,
                horizontal_speed: 0.0,
                vertical_speed: 0.0,
                dt,
            })
            .map_err(core_err)?;
        self.inner = next;
        Ok(py_dict!(py, {
            "estimate" => t.estimate,
            "std" => t.std,
            "innovation" => t.innovation,
            "accepted" => t.accepted,
        }))
    }

    /// One update per sample (`thrust`, `up_acceleration` of shape `(N,)`; `dt` a float or
    /// `(N,)`). Returns a dict of `(N,)` arrays: `estimate`, `std`, `innovation` (m/s²) and
    /// `accepted` (bool).
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        thrust: &Bound<'py, PyAny>,
        up_acceleration: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let f = series(py, thrust, "thrust")?;
        let a = series(py, up_acceleration, "up_acceleration")?;
        same_len(f.len(), "up_acceleration", a.len(), "thrust")?;
        let dts = time_steps(py, dt, f.len())?;
        let inputs = (0..f.len()).map(|i| HoverThrustInput {
            thrust: f[i],
            up_acceleration: a[i],
            horizontal_speed: 0.0,
            vertical_speed: 0.0,
            dt: dts[i],
        });
        let out = run_all(py, &mut self.inner, inputs, |t| *t)?;
        let x: Vec<f64> = out.iter().map(|t| t.estimate).collect();
        let std: Vec<f64> = out.iter().map(|t| t.std).collect();
        let nu: Vec<f64> = out.iter().map(|t| t.innovation).collect();
        let ok: Vec<bool> = out.iter().map(|t| t.accepted).collect();
        Ok(py_dict!(py, {
            "estimate" => py_vec(py, &x),
            "std" => py_vec(py, &std),
            "innovation" => py_vec(py, &nu),
            "accepted" => numpy::PyArray1::from_vec(py, ok),
        }))
    }

    fn __repr__(&self) -> String {
        format!(
            "HoverThrustEstimator(estimate={}, thrust_max={} N)",
            self.inner.estimate(),
            self.thrust_max
        )
    }
}
