//! The scripted input sequence that the Cortex-M7 firmware (`src/main.rs`, in QEMU), the host
//! replay (`examples/host_replay.rs`) and the C example of vd-ffi (`examples/c/cascade.c`) all run
//! through the f32 [`CascadeController`] (corrected VDO at 100 Hz, SMO at 500 Hz, the paper's
//! default gains), printing every output as the hex bit pattern of its `f32`, so that the runs can
//! be compared bit for bit.
//!
//! # The sequence
//! `k = 0 … ROTATIONAL_TICKS − 1` counts rotational ticks (`dt = 2 ms`); before each rotational
//! tick with `k % 5 == 0` comes a translational tick (`dt = 10 ms`) on the same state estimate.
//! The loop is closed on a toy rigid body ([`Plant`]: point mass plus attitude, explicit Euler,
//! the vehicle's nominal `m`, `g`, `J`, and a 10 % lift loss for the VDO to find), written with
//! IEEE-754 `+ − × ÷ √` of `f32` only, in a fixed order, so a C program computes the same bits:
//!
//! * nominal phase, `k < NOMINAL_TICKS` (2 s): start at rest at `(0.3, −0.2, −1.8)` m, reference
//!   hold `(0, 0, −2)` m at yaw 0.1 rad;
//! * aggressive phase, the last `AGGRESSIVE_TICKS` (0.2 s), built to reach the costly branches:
//!   the reference jumps to `(25, −25, −12)` m moving at `(3, −3, 0)` m/s with yaw 2.5 rad, and a
//!   disturbance torque `(0.8, −0.6, 0.3)` N m acts on the body: the allocation saturates in
//!   roll/pitch, collective and yaw.
//!
//! # Output lines
//! * `T kkkk f Δf̂ f_applied φ_d θ_d ψ_d ω_d,x ω_d,y ω_d,z` after a translational tick;
//! * `R kkkk u1 … u8 f_alloc τx τy τz τ̂x τ̂y τ̂z sat` after a rotational tick (ESC commands,
//!   allocated collective (N) and torque (N m), SMO estimate (N m), saturation bits
//!   roll/pitch = 1, collective = 2, yaw = 4);
//! * `T kkkk error N` / `R kkkk error N` for a rejected tick, `N` the vd-ffi status code.
//!
//! Every float is printed as the 8 hex digits of its bits.
#![no_std]

use core::fmt::{self, Write};

use vd_core::nalgebra::{ComplexField, Quaternion, UnitQuaternion, Vector3};
use vd_core::{
    CascadeController, CascadeParams, Error, ForceObserver, TrajectoryPoint, VdoVariant,
    VehicleState,
};

/// Rotational ticks of the nominal phase (2 s at 500 Hz).
pub const NOMINAL_TICKS: u32 = 1000;
/// Rotational ticks of the aggressive phase (0.2 s at 500 Hz).
pub const AGGRESSIVE_TICKS: u32 = 100;
/// All rotational ticks.
pub const ROTATIONAL_TICKS: u32 = NOMINAL_TICKS + AGGRESSIVE_TICKS;
/// Translational ticks (one every fifth rotational tick).
pub const TRANSLATIONAL_TICKS: u32 = ROTATIONAL_TICKS / 5;
/// First rotational tick of the steady window over which the median cost is taken (1 s: after
/// the rotational integrator's 0.5 s delay and the observers' start-up).
pub const STEADY_FROM: u32 = 500;
/// Rotational time step (s).
pub const DT_ROTATIONAL: f32 = 0.002;
/// Translational time step (s).
pub const DT_TRANSLATIONAL: f32 = 0.01;

/// The controller of the sequence: the paper's defaults with the corrected VDO and the SMO.
pub fn params() -> CascadeParams<f32> {
    CascadeParams {
        force_observer: ForceObserver::vdo(VdoVariant::Corrected),
        ..Default::default()
    }
}

/// Lift the toy plant gets of the allocated collective thrust (a 10 % lift loss).
pub const LIFT_FACTOR: f32 = 0.9;

/// The toy rigid body the sequence flies (NED earth frame, FRD body frame, SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant {
    /// Position (m).
    pub p: [f32; 3],
    /// Velocity (m/s).
    pub v: [f32; 3],
    /// Attitude quaternion body → earth `(w, x, y, z)`.
    pub q: [f32; 4],
    /// Body rate (rad/s).
    pub w: [f32; 3],
}

impl Plant {
    /// At rest, level, at the sequence's start `(0.3, −0.2, −1.8)` m.
    pub fn start() -> Self {
        Self {
            p: [0.3, -0.2, -1.8],
            v: [0.0; 3],
            q: [1.0, 0.0, 0.0, 0.0],
            w: [0.0; 3],
        }
    }

    /// The state estimate the controller gets (the true state).
    pub fn state(&self) -> VehicleState<f32> {
        let [w, x, y, z] = self.q;
        VehicleState {
            position: Vector3::from(self.p),
            velocity: Vector3::from(self.v),
            attitude: UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z)),
            body_rate: Vector3::from(self.w),
        }
    }

    /// One explicit-Euler step of `dt` (s) under collective thrust `f` (N) and body torque `tau`
    /// (N m), with `m`, `g` and the principal inertia `j` (kg m²). Every operation in the order
    /// written (C: examples/c/cascade.c does the same).
    pub fn step(&mut self, f: f32, tau: [f32; 3], m: f32, g: f32, j: [f32; 3], dt: f32) {
        let [qw, qx, qy, qz] = self.q;
        let [wx, wy, wz] = self.w;
        // thrust axis R e3 (earth), acceleration −(LIFT f / m) R e3 + g e3
        let ax = 2.0 * (qx * qz + qw * qy);
        let ay = 2.0 * (qy * qz - qw * qx);
        let az = 1.0 - 2.0 * (qx * qx + qy * qy);
        let s = LIFT_FACTOR * f / m;
        let acc = [-ax * s, -ay * s, -az * s + g];
        // ω̇ = J⁻¹ (τ − ω × J ω)
        let (hx, hy, hz) = (j[0] * wx, j[1] * wy, j[2] * wz);
        let dwx = (tau[0] - (wy * hz - wz * hy)) / j[0];
        let dwy = (tau[1] - (wz * hx - wx * hz)) / j[1];
        let dwz = (tau[2] - (wx * hy - wy * hx)) / j[2];
        // q̇ = ½ q ⊗ (0, ω)
        let dqw = -0.5 * (qx * wx + qy * wy + qz * wz);
        let dqx = 0.5 * (qw * wx + qy * wz - qz * wy);
        let dqy = 0.5 * (qw * wy - qx * wz + qz * wx);
        let dqz = 0.5 * (qw * wz + qx * wy - qy * wx);
        for ((p, v), a) in self.p.iter_mut().zip(self.v.iter_mut()).zip(acc) {
            *p += *v * dt;
            *v += a * dt;
        }
        let (nw, nx, ny, nz) = (qw + dqw * dt, qx + dqx * dt, qy + dqy * dt, qz + dqz * dt);
        let n = ComplexField::sqrt(nw * nw + nx * nx + ny * ny + nz * nz);
        self.q = [nw / n, nx / n, ny / n, nz / n];
        self.w = [wx + dwx * dt, wy + dwy * dt, wz + dwz * dt];
    }
}

/// The reference of rotational tick `k`.
pub fn reference(k: u32) -> TrajectoryPoint<f32> {
    if k < NOMINAL_TICKS {
        TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.1)
    } else {
        let mut r = TrajectoryPoint::hold(Vector3::new(25.0, -25.0, -12.0), 2.5);
        r.velocity = Vector3::new(3.0, -3.0, 0.0);
        r
    }
}

/// The disturbance torque on the plant at rotational tick `k` (N m).
pub fn disturbance(k: u32) -> [f32; 3] {
    if k < NOMINAL_TICKS {
        [0.0; 3]
    } else {
        [0.8, -0.6, 0.3]
    }
}

/// The vd-ffi status code of an error (`VD_STATUS_*` in vdrone.h): 1 non-finite input, 2 time
/// step, 3 missing measurement, 4 not a unit quaternion, 5 singular attitude reference, 6 stale
/// state, 7 invalid parameter.
pub fn status_code(e: &Error) -> u32 {
    match e {
        Error::NonFinite { .. } => 1,
        Error::InvalidTimeStep { .. } => 2,
        Error::MissingMeasurement { .. } => 3,
        Error::NotUnitQuaternion { .. } => 4,
        Error::SingularAttitudeReference { .. } => 5,
        Error::StaleState { .. } => 6,
        Error::InvalidParameter { .. } => 7,
    }
}

/// Counts what a closure costs: instructions on the target, nothing on the host.
pub trait Meter {
    /// Runs `f` and returns its result with its cost (0 if this meter measures nothing).
    fn measure<R>(&mut self, f: impl FnOnce() -> R) -> (R, u32);
}

/// A meter that measures nothing (the host replay).
pub struct NoMeter;

impl Meter for NoMeter {
    #[inline(always)]
    fn measure<R>(&mut self, f: impl FnOnce() -> R) -> (R, u32) {
        (f(), 0)
    }
}

/// Cost statistics of one tick kind over the sequence.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CostSummary {
    /// Median over the accepted ticks of the steady window (`k ≥ STEADY_FROM`, nominal phase).
    pub steady_median: u32,
    /// Smallest and largest accepted tick of the steady window.
    pub steady_min: u32,
    /// Largest accepted tick of the steady window.
    pub steady_max: u32,
    /// Largest accepted tick of the whole sequence (both phases).
    pub worst: u32,
    /// The rotational index `k` of that tick.
    pub worst_k: u32,
    /// Ticks rejected with an error (expected: none).
    pub rejected: u32,
}

/// What [`run`] found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Summary {
    /// The rotational tick.
    pub rotational: CostSummary,
    /// The translational tick.
    pub translational: CostSummary,
    /// Rotational ticks of the aggressive phase whose allocation saturated (any axis).
    pub saturated: u32,
}

struct Costs<const N: usize> {
    steady: [u32; N],
    steady_len: usize,
    summary: CostSummary,
}

impl<const N: usize> Costs<N> {
    fn new() -> Self {
        Self {
            steady: [0; N],
            steady_len: 0,
            summary: CostSummary::default(),
        }
    }

    fn record(&mut self, k: u32, cost: u32, accepted: bool) {
        if !accepted {
            self.summary.rejected += 1;
            return;
        }
        if cost > self.summary.worst {
            self.summary.worst = cost;
            self.summary.worst_k = k;
        }
        if (STEADY_FROM..NOMINAL_TICKS).contains(&k)
            && let Some(slot) = self.steady.get_mut(self.steady_len)
        {
            *slot = cost;
            self.steady_len += 1;
        }
    }

    fn finish(mut self) -> CostSummary {
        let window = self.steady.get_mut(..self.steady_len).unwrap_or(&mut []);
        window.sort_unstable();
        let s = &mut self.summary;
        s.steady_median = window.get(window.len() / 2).copied().unwrap_or(0);
        s.steady_min = window.first().copied().unwrap_or(0);
        s.steady_max = window.last().copied().unwrap_or(0);
        self.summary
    }
}

/// `T` as the hex digits of its bits.
struct Hex(f32);

impl fmt::Display for Hex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, " {:08x}", self.0.to_bits())
    }
}

/// Writes each `f32` of `values` as ` xxxxxxxx`.
fn hex_all(out: &mut impl Write, values: &[f32]) -> fmt::Result {
    values.iter().try_for_each(|v| write!(out, "{}", Hex(*v)))
}

/// Runs the whole sequence, writing one line per tick to `out` (each ends with `\n`) and measuring
/// each tick with `meter`. Fails only if `out` fails or the parameters are rejected.
pub fn run(out: &mut impl Write, meter: &mut impl Meter) -> Result<Summary, RunError> {
    let mut c = CascadeController::new(params()).map_err(RunError::Controller)?;
    let mut rotational = Costs::<{ (NOMINAL_TICKS - STEADY_FROM) as usize }>::new();
    let mut translational = Costs::<{ ((NOMINAL_TICKS - STEADY_FROM) / 5) as usize }>::new();
    let mut saturated = 0;
    let vehicle = c.params().vehicle;
    let (m, g) = (vehicle.mass, vehicle.gravity);
    let j = [
        vehicle.inertia.m11,
        vehicle.inertia.m22,
        vehicle.inertia.m33,
    ];
    let mut plant = Plant::start();
    // before the first rotational tick: hover thrust, no torque
    let (mut f, mut tau) = (m * g, [0.0f32; 3]);
    for k in 0..ROTATIONAL_TICKS {
        let state = plant.state();
        let reference = reference(k);
        if k % 5 == 0 {
            let (result, cost) =
                meter.measure(|| c.translational_tick(&reference, &state, DT_TRANSLATIONAL));
            translational.record(k, cost, result.is_ok());
            write!(out, "T {k:04}")?;
            match result {
                Ok(o) => {
                    let e = &o.reference.euler;
                    let w = &o.reference.body_rate;
                    let values = [
                        o.terms.thrust,
                        o.lift_loss,
                        o.applied_thrust,
                        e.x,
                        e.y,
                        e.z,
                        w.x,
                        w.y,
                        w.z,
                    ];
                    hex_all(out, &values)?;
                }
                Err(e) => write!(out, " error {}", status_code(&e))?,
            }
            out.write_char('\n')?;
        }
        let (result, cost) =
            meter.measure(|| c.rotational_tick(&state.attitude, &state.body_rate, DT_ROTATIONAL));
        rotational.record(k, cost, result.is_ok());
        write!(out, "R {k:04}")?;
        match result {
            Ok(o) => {
                let a = &o.allocation;
                hex_all(out, a.commands.as_slice())?;
                hex_all(out, &[a.collective, a.torque.x, a.torque.y, a.torque.z])?;
                let smo = o.observer.map(|s| s.torque).unwrap_or_default();
                hex_all(out, smo.as_slice())?;
                let s = &a.saturation;
                let bits =
                    u32::from(s.roll_pitch) | u32::from(s.collective) << 1 | u32::from(s.yaw) << 2;
                if k >= NOMINAL_TICKS && bits != 0 {
                    saturated += 1;
                }
                write!(out, " {bits}")?;
                f = a.collective;
                tau = [a.torque.x, a.torque.y, a.torque.z];
            }
            Err(e) => write!(out, " error {}", status_code(&e))?,
        }
        out.write_char('\n')?;
        let d = disturbance(k);
        let torque = [tau[0] + d[0], tau[1] + d[1], tau[2] + d[2]];
        plant.step(f, torque, m, g, j, DT_ROTATIONAL);
    }
    Ok(Summary {
        rotational: rotational.finish(),
        translational: translational.finish(),
        saturated,
    })
}

/// Why [`run`] stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunError {
    /// The controller rejected the parameters.
    Controller(Error),
    /// The output could not be written.
    Output,
}

impl From<fmt::Error> for RunError {
    fn from(_: fmt::Error) -> Self {
        RunError::Output
    }
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Controller(e) => write!(f, "controller: {e}"),
            RunError::Output => f.write_str("output failed"),
        }
    }
}
