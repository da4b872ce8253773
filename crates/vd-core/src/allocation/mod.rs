//! Control allocation for the coaxial X8 (docs/DESIGN.md §4.8): `[f, τ]` → 8 rotor thrusts → rotor
//! speeds →
//! normalised open-loop ESC commands.
//!
//! # Geometry
//! Four arms at `β = 45°, 135°, 225°, 315°` from the body x axis towards the body y axis (FRD),
//! each of
//! length `l`; every arm carries an upper and a lower rotor at the same
//! `(x, y) = l (cos β, sin β)`.
//! Rotors `0..4` are the upper rotors of arms `0..4`, rotors `4..8` the lower rotors of the same
//! arms.
//! `s_i = ±1` is the sign of the rotor's reaction torque about `z_B`; upper and lower rotors on one
//! arm
//! spin in opposite directions, and diagonal arms share a direction
//! (`s = [+1, −1, +1, −1, −1, +1, −1, +1]`).
//!
//! # Effectiveness
//! Thrust acts along `−z_B`, so with rotor thrusts `T_i` (N):
//! `f = Σ T_i`, `τx = Σ −y_i T_i`, `τy = Σ x_i T_i`, `τz = Σ s_i (k_Q/k_T) T_i`, i.e.
//! `[f, τ] = B T` with
//! `B ∈ ℝ^{4×8}`. The allocator uses the *nominal* model (all rotors equal, no coaxial loss, the
//! ESC map
//! calibrated at `V_ref`): the lower rotors' loss and the battery sag are the disturbance the
//! observers
//! must find.
//!
//! # Saturation priority
//! With the minimum-norm solution `T = B⁺ [f, τ]` split into its roll/pitch, collective and yaw
//! parts:
//! 1. **roll/pitch** first: if their differential alone does not fit in `[T_min, T_max]`, it is
//!    scaled down;
//! 2. **collective** next: the common thrust is clamped to what fits beside roll/pitch (it may be
//!    raised
//!    above the request to keep roll/pitch authority at low thrust);
//! 3. **yaw** last: the yaw part is scaled by the largest factor in `[0, 1]` that keeps every rotor
//!    in range.
//!
//! The wrench actually allocated, `B T`, is reported so the observers can be fed what was really
//! asked of
//! the rotors.
//!
//! # ESC map
//! `ω_i = √(T_i / k_T)` (rad/s), `u_i = ω_i / (K_v V)` with `V = V_ref` by default (the voltage the
//! map was
//! calibrated at), clamped to `[u_min, u_max]`. `T_min, T_max` follow from `u_min, u_max` at
//! `V_ref`.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::check::{self, Named};
use crate::error::{Error, Expected, Result};
use crate::input;
use crate::scalar::{Real, lit, max, min};

/// Number of rotors of the coaxial X8.
pub const ROTOR_COUNT: usize = 8;

/// Per-rotor vector (N, rad/s or normalised command, by context).
pub type RotorVector<T> = SVector<T, ROTOR_COUNT>;

/// Geometry of one rotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorGeometry<T> {
    /// Position along body x (forward) of the rotor hub (m).
    pub x: T,
    /// Position along body y (right) of the rotor hub (m).
    pub y: T,
    /// Sign of the rotor's reaction torque about body z (`+1` or `−1`, dimensionless).
    pub spin: T,
    /// `true` for a lower rotor of a coaxial pair (it works in the upper rotor's wake).
    pub lower: bool,
}

/// The coaxial X8 rotor layout for arm length `arm_length` (m), in the order documented in the
/// module.
pub fn coaxial_x8_geometry<T: Real>(arm_length: T) -> [RotorGeometry<T>; ROTOR_COUNT] {
    let h = arm_length * lit::<T>(core::f64::consts::FRAC_1_SQRT_2);
    let one = T::one();
    // arms: front-right, back-right, back-left, front-left
    let arms = [(h, h), (-h, h), (-h, -h), (h, -h)];
    let upper_spin = [one, -one, one, -one];
    core::array::from_fn(|i| {
        let arm = i % 4;
        let (x, y) = arms.get(arm).copied().unwrap_or((h, h));
        let s = upper_spin.get(arm).copied().unwrap_or(one);
        let lower = i >= 4;
        RotorGeometry {
            x,
            y,
            spin: if lower { -s } else { s },
            lower,
        }
    })
}

/// Parameters of the allocator and the nominal propulsion model it assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AllocationParams<T> {
    /// Arm length `l`, hub to rotor axis (m).
    pub arm_length: T,
    /// Rotor thrust coefficient `k_T`: `T = k_T ω²` (N s²).
    pub thrust_coefficient: T,
    /// Rotor drag-torque coefficient `k_Q`: `Q = k_Q ω²` (N m s²).
    pub torque_coefficient: T,
    /// ESC/motor speed constant `K_v`: steady rotor speed per command per volt (rad/s/V).
    pub speed_constant: T,
    /// Bus voltage `V_ref` at which the ESC map was calibrated (V).
    pub reference_voltage: T,
    /// Lowest normalised ESC command `u_min` (idle, dimensionless, in `[0, 1)`).
    pub command_min: T,
    /// Highest normalised ESC command `u_max` (dimensionless, in `(u_min, 1]`).
    pub command_max: T,
}

impl<T: Real> Default for AllocationParams<T> {
    fn default() -> Self {
        Self {
            arm_length: lit(0.30),
            thrust_coefficient: lit(1.2e-5),
            torque_coefficient: lit(2.4e-7),
            speed_constant: lit(43.6),
            reference_voltage: lit(25.2),
            command_min: lit(0.05),
            command_max: lit(1.0),
        }
    }
}

impl<T: Real> AllocationParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.arm_length).named("allocation.arm_length")?;
        check::positive(self.thrust_coefficient).named("allocation.thrust_coefficient")?;
        check::positive(self.torque_coefficient).named("allocation.torque_coefficient")?;
        check::positive(self.speed_constant).named("allocation.speed_constant")?;
        check::positive(self.reference_voltage).named("allocation.reference_voltage")?;
        check::non_negative(self.command_min).named("allocation.command_min")?;
        check::positive(self.command_max).named("allocation.command_max")?;
        check::at_most(self.command_max, 1.0).named("allocation.command_max")?;
        check::that(
            self.command_min,
            self.command_min < self.command_max,
            "< allocation.command_max",
        )
        .named("allocation.command_min")?;
        Ok(())
    }

    /// Rotor thrust (N) produced by command `u` at the reference voltage in the nominal model:
    /// `k_T (K_v V_ref u)²`.
    pub fn thrust_at_command(&self, u: T) -> T {
        let w = self.speed_constant * self.reference_voltage * u;
        self.thrust_coefficient * w * w
    }
}

/// Which priorities had to give way in one allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SaturationFlags {
    /// The roll/pitch torque had to be scaled down.
    pub roll_pitch: bool,
    /// The collective thrust differs from the request.
    pub collective: bool,
    /// The yaw torque had to be scaled down.
    pub yaw: bool,
}

impl SaturationFlags {
    /// `true` if anything saturated.
    pub fn any(&self) -> bool {
        self.roll_pitch || self.collective || self.yaw
    }
}

/// Result of one allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllocationOutput<T: Real> {
    /// Rotor thrusts `T_i` after saturation (N).
    pub thrusts: RotorVector<T>,
    /// Rotor speeds `ω_i = √(T_i/k_T)` (rad/s).
    pub rotor_speeds: RotorVector<T>,
    /// Normalised ESC commands `u_i` in `[u_min, u_max]` (dimensionless).
    pub commands: RotorVector<T>,
    /// Collective thrust actually allocated, `Σ T_i` (N).
    pub collective: T,
    /// Body torque actually allocated (N m).
    pub torque: Vector3<T>,
    /// What saturated.
    pub saturation: SaturationFlags,
}

/// The coaxial X8 allocator.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocator<T: Real> {
    params: AllocationParams<T>,
    geometry: [RotorGeometry<T>; ROTOR_COUNT],
    effectiveness: SMatrix<T, 4, ROTOR_COUNT>,
    pseudo_inverse: SMatrix<T, ROTOR_COUNT, 4>,
    thrust_min: T,
    thrust_max: T,
    /// Largest roll/pitch and yaw torque the rotors can produce, with a 2× margin (N m).
    torque_bound: (T, T),
    gains: RotorGains<T>,
}

impl<T: Real> Allocator<T> {
    /// Builds the allocator; fails if a parameter is invalid.
    pub fn new(params: AllocationParams<T>) -> Result<Self> {
        params.validate()?;
        let geometry = coaxial_x8_geometry(params.arm_length);
        let ratio = params.torque_coefficient / params.thrust_coefficient;
        let effectiveness = SMatrix::<T, 4, ROTOR_COUNT>::from_fn(|r, c| {
            let g = geometry.get(c).copied().unwrap_or(RotorGeometry {
                x: T::zero(),
                y: T::zero(),
                spin: T::zero(),
                lower: false,
            });
            match r {
                0 => T::one(),
                1 => -g.y,
                2 => g.x,
                _ => g.spin * ratio,
            }
        });
        let gram = effectiveness * effectiveness.transpose();
        let gram_inv = gram.try_inverse().ok_or(Error::InvalidParameter {
            field: "allocation.arm_length",
            value: crate::scalar::to_f64(params.arm_length),
            expected: Expected::Described("a geometry with full-rank effectiveness"),
        })?;
        let pseudo_inverse = effectiveness.transpose() * gram_inv;
        let entry = |m: &SMatrix<T, ROTOR_COUNT, 4>, c: usize| -> [T; ROTOR_COUNT] {
            core::array::from_fn(|r| m.get((r, c)).copied().unwrap_or(T::zero()))
        };
        // per rotor, its column of B: [1, −y, x, s k_Q/k_T]
        let column = |c: usize| -> [T; 4] {
            core::array::from_fn(|r| effectiveness.get((r, c)).copied().unwrap_or(T::zero()))
        };
        let thrust_min = params.thrust_at_command(params.command_min);
        let thrust_max = params.thrust_at_command(params.command_max);
        // upper bounds (2×) of the roll/pitch and of the yaw torque the rotors can produce (N m):
        // requests beyond them are scaled down (direction kept) before allocation, which saturates
        // them anyway; per group, so that B⁺ times a bounded request cannot overflow
        let row_max = |r: usize| {
            effectiveness
                .row(r)
                .iter()
                .fold(T::zero(), |m, x| m.max(x.abs()))
        };
        let bound = thrust_max * lit::<T>(2.0 * ROTOR_COUNT as f64);
        let torque_bound = (bound * row_max(1).max(row_max(2)), bound * row_max(3));
        // extreme (finite) parameters can overflow the derived model: reject them here, so that an
        // allocation never computes with a non-finite gain or limit
        let derived_finite = pseudo_inverse.iter().all(|x| x.is_finite())
            && effectiveness.iter().all(|x| x.is_finite())
            && thrust_max.is_finite()
            && thrust_max > thrust_min
            && torque_bound.0.is_finite()
            && torque_bound.1.is_finite()
            // ω = √(T · (1/k_T)) as allocation computes it
            && (T::one() / params.thrust_coefficient).is_finite()
            && (thrust_max * (T::one() / params.thrust_coefficient)).is_finite()
            && (T::one() / (params.speed_constant * params.reference_voltage)).is_finite();
        if !derived_finite {
            return Err(Error::InvalidParameter {
                field: "allocation",
                value: crate::scalar::to_f64(thrust_max),
                expected: Expected::Described(
                    "a finite rotor model (B, B⁺, T_max, 1/k_T, T_max/k_T, 1/(K_v V_ref)) with T_max > T_min",
                ),
            });
        }
        let yaw = entry(&pseudo_inverse, 3);
        let gains = RotorGains {
            roll: entry(&pseudo_inverse, 1),
            pitch: entry(&pseudo_inverse, 2),
            yaw,
            uniform_yaw: UniformYaw::new(&yaw, thrust_min, thrust_max),
            wrench: core::array::from_fn(column),
        };
        Ok(Self {
            gains,
            thrust_min,
            thrust_max,
            torque_bound,
            params,
            geometry,
            effectiveness,
            pseudo_inverse,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &AllocationParams<T> {
        &self.params
    }

    /// The rotor layout.
    pub fn geometry(&self) -> &[RotorGeometry<T>; ROTOR_COUNT] {
        &self.geometry
    }

    /// The effectiveness matrix `B` (`[f, τx, τy, τz] = B T`).
    pub fn effectiveness(&self) -> &SMatrix<T, 4, ROTOR_COUNT> {
        &self.effectiveness
    }

    /// Per-rotor thrust range `[T_min, T_max]` (N) of the nominal model.
    pub fn thrust_limits(&self) -> (T, T) {
        (self.thrust_min, self.thrust_max)
    }

    /// Allocates collective thrust `f` (N) and body torque `τ` (N m) with the ESC map at `V_ref`.
    pub fn allocate(&self, collective: T, torque: &Vector3<T>) -> Result<AllocationOutput<T>> {
        self.allocate_at_voltage(collective, torque, self.params.reference_voltage)
    }

    /// As [`Allocator::allocate`], but maps rotor speeds to commands at bus voltage `voltage` (V)
    /// instead of `V_ref` (voltage feed-forward). The thrust limits stay those of `V_ref`.
    #[inline]
    pub fn allocate_at_voltage(
        &self,
        collective: T,
        torque: &Vector3<T>,
        voltage: T,
    ) -> Result<AllocationOutput<T>> {
        input::finite("collective", collective)?;
        input::finite_vec("torque", torque)?;
        check::positive(voltage).named("voltage")?;
        if !(T::one() / (self.params.speed_constant * voltage)).is_finite() {
            return Err(Error::InvalidParameter {
                field: "voltage",
                value: crate::scalar::to_f64(voltage),
                expected: Expected::Described("a voltage whose command scale 1/(K_v V) is finite"),
            });
        }
        Ok(self.allocate_unchecked(collective, torque, voltage))
    }

    /// The allocation for inputs the caller has validated (finite, `1/(K_v voltage)` finite).
    ///
    /// Always inlined, so that the output is built in the caller's memory (no copy of the ~230
    /// bytes). Branch-free over the fixed rotor arrays, so that it vectorises.
    #[inline(always)]
    pub(crate) fn allocate_unchecked(
        &self,
        collective: T,
        torque: &Vector3<T>,
        voltage: T,
    ) -> AllocationOutput<T> {
        // a request far beyond what the rotors can produce is scaled down first (direction kept),
        // so that no intermediate overflows; the saturation below scales it further
        let (b, b_yaw) = self.torque_bound;
        let largest = max(torque.x.abs(), torque.y.abs());
        let (tx, ty) = if largest > b {
            (torque.x * (b / largest), torque.y * (b / largest))
        } else {
            (torque.x, torque.y)
        };
        let tz = clamp(torque.z, -b_yaw, b_yaw);
        let (t_min, t_max) = (self.thrust_min, self.thrust_max);
        let (zero, one) = (T::zero(), T::one());
        let mut saturation = SaturationFlags::default();

        // 1. roll/pitch: T_rp = B⁺[0, τx, τy, 0]
        let g = &self.gains;
        let mut rp = [zero; ROTOR_COUNT];
        for ((t, cx), cy) in rp.iter_mut().zip(&g.roll).zip(&g.pitch) {
            *t = *cx * tx + *cy * ty;
        }
        // the range of the differential, 0 included
        let mut rp_min = min(reduce(&rp, min), zero);
        let mut rp_max = max(reduce(&rp, max), zero);
        let room = t_max - t_min;
        if rp_max - rp_min > room {
            let scale = room / (rp_max - rp_min);
            for t in rp.iter_mut() {
                *t *= scale;
            }
            rp_min *= scale;
            rp_max *= scale;
            saturation.roll_pitch = true;
        }
        // 2. collective (the collective column of B⁺ is uniform, 1/8, for this symmetric layout)
        let per_rotor = collective / lit(ROTOR_COUNT as f64);
        let (lo, hi) = (t_min - rp_min, t_max - rp_max);
        let common = clamp(per_rotor, lo, hi);
        saturation.collective = common != per_rotor;
        // 3. yaw: the largest k in [0, 1] keeping every rotor in range, i.e. k = min(1, l_i)
        //    (floored at 0) over the rotors with y_i ≠ 0, l_i = (T_max − T_i)/y_i for y_i > 0 and
        //    (T_min − T_i)/y_i = (T_i − T_min)/|y_i| for y_i < 0 (the same rounding either way)
        let mut base = [zero; ROTOR_COUNT];
        let mut yaw = [zero; ROTOR_COUNT];
        for ((t, y), (r, cz)) in base
            .iter_mut()
            .zip(yaw.iter_mut())
            .zip(rp.iter().zip(&g.yaw))
        {
            *t = *r + common;
            *y = *cz * tz;
        }
        let mut headroom = [zero; ROTOR_COUNT];
        let k = match &g.uniform_yaw {
            // |y_i| = a = c |τz| for every rotor, so min_i (h_i / a) = (min_i h_i) / a (division by
            // a > 0 is monotonic): one division gives the same k. a = 0 means every y_i = 0.
            Some(u) => {
                let a = u.magnitude * tz.abs();
                if a > zero {
                    let side = if tz > zero { &u.positive } else { &u.negative };
                    for (h, (t, (b, s))) in headroom
                        .iter_mut()
                        .zip(base.iter().zip(side.bound.iter().zip(&side.sign)))
                    {
                        *h = *s * (*b - *t);
                    }
                    min(reduce(&headroom, min) / a, one)
                } else {
                    one
                }
            }
            None => {
                let mut limits = [one; ROTOR_COUNT];
                for (l, (t, y)) in limits.iter_mut().zip(base.iter().zip(&yaw)) {
                    if *y != zero {
                        let h = if *y > zero { t_max - *t } else { *t - t_min };
                        *l = h / y.abs();
                    }
                }
                min(reduce(&limits, min), one)
            }
        };
        let k = if k > zero { k } else { zero };
        saturation.yaw = k < one;
        // thrusts (clamped against rounding), allocated wrench B T, speeds and commands
        let speed_scale = one / self.params.thrust_coefficient;
        let command_scale = one / (self.params.speed_constant * voltage);
        let (u_min, u_max) = (self.params.command_min, self.params.command_max);
        let mut thrusts = [zero; ROTOR_COUNT];
        let mut rotor_speeds = [zero; ROTOR_COUNT];
        let mut commands = [zero; ROTOR_COUNT];
        for ((t, (w, u)), (base, y)) in thrusts
            .iter_mut()
            .zip(rotor_speeds.iter_mut().zip(commands.iter_mut()))
            .zip(base.iter().zip(&yaw))
        {
            *t = clamp_ordered(*base + *y * k, t_min, t_max);
            *w = (*t * speed_scale).sqrt();
            *u = clamp_ordered(*w * command_scale, u_min, u_max);
        }
        let [f, ax, ay, az] = wrench(&thrusts, &g.wrench);
        AllocationOutput {
            thrusts: thrusts.into(),
            rotor_speeds: rotor_speeds.into(),
            commands: commands.into(),
            collective: f,
            torque: Vector3::new(ax, ay, az),
            saturation,
        }
    }
}

mod kernels;
mod output_map;

use kernels::{RotorGains, UniformYaw, clamp, clamp_ordered, reduce, wrench};

#[cfg(test)]
mod tests;
