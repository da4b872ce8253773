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

impl<T: Real> Allocator<T> {
    /// `out` with every ESC command passed through a flight stack's output map `map` (its
    /// battery compensation, e.g. PX4's `THR_MDL_FAC` inverse) and clamped to `[u_min, u_max]`;
    /// the rotor speeds, thrusts and allocated wrench are those the nominal model gives for the
    /// new commands at bus voltage `voltage` (V): `ω = K_v V u`, `T = k_T ω²`, `[f, τ] = B T`.
    /// The saturation flags are the allocation's.
    #[inline]
    pub(crate) fn remap_commands(
        &self,
        out: &AllocationOutput<T>,
        voltage: T,
        map: impl Fn(T) -> T,
    ) -> AllocationOutput<T> {
        let p = &self.params;
        let mut next = *out;
        for (((u, w), t), u_nominal) in next
            .commands
            .iter_mut()
            .zip(next.rotor_speeds.iter_mut())
            .zip(next.thrusts.iter_mut())
            .zip(out.commands.iter())
        {
            *u = clamp_ordered(map(*u_nominal), p.command_min, p.command_max);
            *w = p.speed_constant * voltage * *u;
            *t = p.thrust_coefficient * *w * *w;
        }
        let [f, ax, ay, az] = wrench(&next.thrusts.into(), &self.gains.wrench);
        next.collective = f;
        next.torque = Vector3::new(ax, ay, az);
        next
    }
}

/// The allocated wrench `[f, τx, τy, τz] = B T` for rotor thrusts `T` (N) and the columns of `B`,
/// `[1, −y_i, x_i, s_i k_Q/k_T]`: each of the four sums accumulates in rotor order, as
/// `acc += B_ri T_i`. In the thrust row `1 · T_i = T_i` exactly, so `f` is `Σ T_i` bit for bit;
/// the four rows are summed side by side, so that the loop vectorises.
#[inline(always)]
fn wrench<T: Real>(thrusts: &[T; ROTOR_COUNT], columns: &[[T; 4]; ROTOR_COUNT]) -> [T; 4] {
    let mut acc = [T::zero(); 4];
    for (t, column) in thrusts.iter().zip(columns) {
        for (a, b) in acc.iter_mut().zip(column) {
            *a += *b * *t;
        }
    }
    acc
}

/// `op` (min or max) over the rotors as a pairwise tree, so that it vectorises.
#[inline(always)]
fn reduce<T: Real>(x: &[T; ROTOR_COUNT], op: fn(T, T) -> T) -> T {
    let [a0, a1, a2, a3, a4, a5, a6, a7] = *x;
    let (b0, b1, b2, b3) = (op(a0, a4), op(a1, a5), op(a2, a6), op(a3, a7));
    let (c0, c1) = (op(b0, b2), op(b1, b3));
    op(c0, c1)
}

/// `x` clamped to `[lo, hi]` with plain comparisons (no NaN handling: inputs are validated).
#[inline(always)]
fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// `x` clamped to `[lo, hi]` for `lo ≤ hi` as `min(max(x, lo), hi)`, which vectorises (the same
/// value as [`clamp`] but for the sign of a zero equal to `lo`).
#[inline(always)]
fn clamp_ordered<T: Real>(x: T, lo: T, hi: T) -> T {
    min(max(x, lo), hi)
}

/// The yaw column of `B⁺` when it has uniform magnitude (checked at construction, bit for bit).
#[derive(Debug, Clone, PartialEq)]
struct UniformYaw<T> {
    /// `c = |B⁺_{i,yaw}|` for every rotor (`k_T / (8 k_Q)` for the symmetric X8).
    magnitude: T,
    /// Per rotor for `τz > 0`: see [`YawSide`].
    positive: YawSide<T>,
    /// Per rotor for `τz < 0`.
    negative: YawSide<T>,
}

/// Per rotor for one sign of `τz`: the sign `s_i = ±1` of its yaw thrust `y_i` and the limit it
/// moves towards (`T_max` for `s_i = 1`, `T_min` for `s_i = −1`), so that its headroom is
/// `s_i (limit_i − T_i)`: `T_max − T_i` or `T_i − T_min`, exactly.
#[derive(Debug, Clone, PartialEq)]
struct YawSide<T> {
    sign: [T; ROTOR_COUNT],
    bound: [T; ROTOR_COUNT],
}

impl<T: Real> UniformYaw<T> {
    /// `Some` if every entry of `yaw` has the same magnitude `c > 0`, bit for bit.
    fn new(yaw: &[T; ROTOR_COUNT], thrust_min: T, thrust_max: T) -> Option<Self> {
        let c = yaw.first()?.abs();
        if !(c > T::zero() && yaw.iter().all(|v| v.abs() == c)) {
            return None;
        }
        let side = |torque_sign: T| {
            let sign = yaw.map(|v| {
                if v * torque_sign > T::zero() {
                    T::one()
                } else {
                    -T::one()
                }
            });
            YawSide {
                bound: sign.map(|s| {
                    if s > T::zero() {
                        thrust_max
                    } else {
                        thrust_min
                    }
                }),
                sign,
            }
        };
        Some(Self {
            magnitude: c,
            positive: side(T::one()),
            negative: side(-T::one()),
        })
    }
}

/// Per-rotor columns of `B⁺` and `B`, unpacked for the hot loop.
#[derive(Debug, Clone, PartialEq)]
struct RotorGains<T> {
    roll: [T; ROTOR_COUNT],
    pitch: [T; ROTOR_COUNT],
    yaw: [T; ROTOR_COUNT],
    /// Set if the yaw column of `B⁺` has uniform magnitude (the symmetric X8's does; checked, not
    /// assumed): the yaw factor then needs one division and no per-rotor branch.
    uniform_yaw: Option<UniformYaw<T>>,
    /// Column `i` of `B`: `[1, −y_i, x_i, s_i k_Q/k_T]`.
    wrench: [[T; 4]; ROTOR_COUNT],
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn alloc() -> Allocator<f64> {
        Allocator::new(AllocationParams::default()).unwrap()
    }

    #[test]
    fn geometry_is_symmetric_and_pairs_counter_rotate() {
        let g = coaxial_x8_geometry(0.3f64);
        for arm in 0..4 {
            let (u, l) = (g[arm], g[arm + 4]);
            assert_eq!((u.x, u.y), (l.x, l.y));
            assert_eq!(u.spin, -l.spin);
            assert!(!u.lower && l.lower);
            assert_relative_eq!((u.x * u.x + u.y * u.y).sqrt(), 0.3, epsilon = 1e-12);
        }
        let sum: f64 = g.iter().map(|r| r.spin).sum();
        assert_eq!(sum, 0.0);
    }

    #[test]
    fn hover_splits_evenly() {
        let a = alloc();
        let out = a.allocate(27.468, &Vector3::zeros()).unwrap();
        for t in out.thrusts.iter() {
            assert_relative_eq!(*t, 27.468 / 8.0, epsilon = 1e-12);
        }
        // ω = √(T/kT), u = ω/(Kv Vref): hand-computed golden value
        let w = (27.468f64 / 8.0 / 1.2e-5).sqrt();
        assert_relative_eq!(out.rotor_speeds[0], w, epsilon = 1e-9);
        assert_relative_eq!(out.commands[0], w / (43.6 * 25.2), epsilon = 1e-12);
        assert!(!out.saturation.any());
    }

    #[test]
    fn roll_torque_uses_right_minus_left() {
        let a = alloc();
        let out = a.allocate(27.0, &Vector3::new(0.5, 0.0, 0.0)).unwrap();
        // positive roll (right side down in FRD) needs more thrust on the left (y < 0)
        let g = a.geometry();
        for (r, t) in g.iter().zip(out.thrusts.iter()) {
            if r.y < 0.0 {
                assert!(*t > 27.0 / 8.0);
            } else {
                assert!(*t < 27.0 / 8.0);
            }
        }
    }

    proptest! {
        #[test]
        fn reproduces_any_feasible_wrench(f in 5.0f64..80.0, tx in -1.5f64..1.5, ty in -1.5f64..1.5, tz in -0.05f64..0.05) {
            let a = alloc();
            let tau = Vector3::new(tx, ty, tz);
            let out = a.allocate(f, &tau).unwrap();
            prop_assume!(!out.saturation.any());
            let w = a.effectiveness() * out.thrusts;
            prop_assert!((w.x - f).abs() < 1e-9);
            prop_assert!((Vector3::new(w.y, w.z, w.w) - tau).norm() < 1e-9);
            prop_assert!((out.collective - f).abs() < 1e-9);
        }

        #[test]
        fn thrusts_always_within_limits(f in -50.0f64..200.0, tx in -20.0f64..20.0, ty in -20.0f64..20.0, tz in -5.0f64..5.0) {
            let a = alloc();
            let (lo, hi) = a.thrust_limits();
            let out = a.allocate(f, &Vector3::new(tx, ty, tz)).unwrap();
            for t in out.thrusts.iter() {
                prop_assert!(*t >= lo - 1e-12 && *t <= hi + 1e-12);
            }
            for u in out.commands.iter() {
                prop_assert!(*u >= 0.05 - 1e-12 && *u <= 1.0 + 1e-12);
            }
        }

        #[test]
        fn yaw_gives_way_before_roll_pitch(tx in -1.0f64..1.0, tz in 1.0f64..5.0) {
            // a large yaw request at moderate thrust: roll must survive intact, yaw is cut
            let a = alloc();
            let out = a.allocate(30.0, &Vector3::new(tx, 0.0, tz)).unwrap();
            prop_assert!(out.saturation.yaw);
            prop_assert!(!out.saturation.roll_pitch);
            prop_assert!((out.torque.x - tx).abs() < 1e-9);
            prop_assert!((out.collective - 30.0).abs() < 1e-9);
            prop_assert!(out.torque.z < tz);
        }
    }

    proptest! {
        #[test]
        fn uniform_yaw_path_matches_the_general_one(f in -50.0f64..200.0, tx in -20.0f64..20.0, ty in -20.0f64..20.0, tz in -5.0f64..5.0, small in proptest::bool::ANY) {
            let a = alloc();
            prop_assert!(a.gains.uniform_yaw.is_some());
            let mut general = a.clone();
            general.gains.uniform_yaw = None;
            let tau = if small { Vector3::new(tx, ty, tz) * 1e-3 } else { Vector3::new(tx, ty, tz) };
            let (x, y) = (a.allocate(f, &tau).unwrap(), general.allocate(f, &tau).unwrap());
            // bit for bit (`==` would also accept 0.0 for -0.0)
            let bits = |o: &AllocationOutput<f64>| -> ([u64; 28], SaturationFlags) {
                let mut b = [0; 28];
                let all = o.thrusts.iter().chain(&o.rotor_speeds).chain(&o.commands).chain(core::iter::once(&o.collective)).chain(&o.torque);
                for (d, v) in b.iter_mut().zip(all) {
                    *d = v.to_bits();
                }
                (b, o.saturation)
            };
            prop_assert_eq!(bits(&x), bits(&y));
        }
    }

    #[test]
    fn collective_gives_way_before_roll_pitch() {
        let a = alloc();
        let (_, hi) = a.thrust_limits();
        // request more than the rotors can give, plus a roll torque
        let out = a
            .allocate(ROTOR_COUNT as f64 * hi, &Vector3::new(1.0, 0.0, 0.0))
            .unwrap();
        assert!(out.saturation.collective);
        assert!(!out.saturation.roll_pitch);
        assert_relative_eq!(out.torque.x, 1.0, epsilon = 1e-9);
        assert!(out.collective < ROTOR_COUNT as f64 * hi);
    }

    #[test]
    fn roll_pitch_scaled_when_infeasible() {
        let a = alloc();
        let out = a.allocate(30.0, &Vector3::new(100.0, 50.0, 0.0)).unwrap();
        assert!(out.saturation.roll_pitch);
        // direction of the roll/pitch torque is preserved
        assert_relative_eq!(out.torque.x / out.torque.y, 2.0, epsilon = 1e-9);
    }

    #[test]
    fn voltage_feed_forward_scales_commands() {
        let a = alloc();
        let n = a.allocate(27.0, &Vector3::zeros()).unwrap();
        let v = a
            .allocate_at_voltage(27.0, &Vector3::zeros(), 22.0)
            .unwrap();
        assert_relative_eq!(v.commands[0], n.commands[0] * 25.2 / 22.0, epsilon = 1e-12);
    }

    #[test]
    fn bad_input_and_params_are_typed_errors() {
        let a = alloc();
        assert_eq!(
            a.allocate(f64::NAN, &Vector3::zeros()),
            Err(Error::NonFinite {
                field: "collective"
            })
        );
        assert!(matches!(
            a.allocate(1.0, &Vector3::new(0.0, f64::INFINITY, 0.0)),
            Err(Error::NonFinite { field: "torque" })
        ));
        let p = AllocationParams::<f64> {
            arm_length: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            Allocator::new(p),
            Err(Error::InvalidParameter {
                field: "allocation.arm_length",
                ..
            })
        ));
        let p = AllocationParams::<f64> {
            command_min: 0.9,
            command_max: 0.5,
            ..Default::default()
        };
        assert!(Allocator::new(p).is_err());
    }

    #[test]
    fn f32_matches_f64() {
        let a64 = alloc();
        let a32 = Allocator::<f32>::new(AllocationParams::default()).unwrap();
        let o64 = a64.allocate(28.0, &Vector3::new(0.2, -0.1, 0.02)).unwrap();
        let o32 = a32.allocate(28.0, &Vector3::new(0.2, -0.1, 0.02)).unwrap();
        for (a, b) in o64.commands.iter().zip(o32.commands.iter()) {
            assert!((a - *b as f64).abs() < 1e-5);
        }
    }
}
