//! The pieces of the allocation's hot loop: the per-rotor gains of `B⁺` and `B` unpacked
//! ([`RotorGains`]), the uniform-yaw shortcut ([`UniformYaw`]), the wrench `B T` of eight thrusts
//! and the clamps that never produce a NaN.

use super::ROTOR_COUNT;
use crate::scalar::{Real, max, min};

/// The allocated wrench `[f, τx, τy, τz] = B T` for rotor thrusts `T` (N) and the columns of `B`,
/// `[1, −y_i, x_i, s_i k_Q/k_T]`: each of the four sums accumulates in rotor order, as
/// `acc += B_ri T_i`. In the thrust row `1 · T_i = T_i` exactly, so `f` is `Σ T_i` bit for bit;
/// the four rows are summed side by side, so that the loop vectorises.
#[inline(always)]
pub(super) fn wrench<T: Real>(
    thrusts: &[T; ROTOR_COUNT],
    columns: &[[T; 4]; ROTOR_COUNT],
) -> [T; 4] {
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
pub(super) fn reduce<T: Real>(x: &[T; ROTOR_COUNT], op: fn(T, T) -> T) -> T {
    let [a0, a1, a2, a3, a4, a5, a6, a7] = *x;
    let (b0, b1, b2, b3) = (op(a0, a4), op(a1, a5), op(a2, a6), op(a3, a7));
    let (c0, c1) = (op(b0, b2), op(b1, b3));
    op(c0, c1)
}

/// `x` clamped to `[lo, hi]` with plain comparisons (no NaN handling: inputs are validated).
#[inline(always)]
pub(super) fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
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
pub(super) fn clamp_ordered<T: Real>(x: T, lo: T, hi: T) -> T {
    min(max(x, lo), hi)
}

/// The yaw column of `B⁺` when it has uniform magnitude (checked at construction, bit for bit).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct UniformYaw<T> {
    /// `c = |B⁺_{i,yaw}|` for every rotor (`k_T / (8 k_Q)` for the symmetric X8).
    pub(super) magnitude: T,
    /// Per rotor for `τz > 0`: see [`YawSide`].
    pub(super) positive: YawSide<T>,
    /// Per rotor for `τz < 0`.
    pub(super) negative: YawSide<T>,
}

/// Per rotor for one sign of `τz`: the sign `s_i = ±1` of its yaw thrust `y_i` and the limit it
/// moves towards (`T_max` for `s_i = 1`, `T_min` for `s_i = −1`), so that its headroom is
/// `s_i (limit_i − T_i)`: `T_max − T_i` or `T_i − T_min`, exactly.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct YawSide<T> {
    pub(super) sign: [T; ROTOR_COUNT],
    pub(super) bound: [T; ROTOR_COUNT],
}

impl<T: Real> UniformYaw<T> {
    /// `Some` if every entry of `yaw` has the same magnitude `c > 0`, bit for bit.
    pub(super) fn new(yaw: &[T; ROTOR_COUNT], thrust_min: T, thrust_max: T) -> Option<Self> {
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
pub(super) struct RotorGains<T> {
    pub(super) roll: [T; ROTOR_COUNT],
    pub(super) pitch: [T; ROTOR_COUNT],
    pub(super) yaw: [T; ROTOR_COUNT],
    /// Set if the yaw column of `B⁺` has uniform magnitude (the symmetric X8's does; checked, not
    /// assumed): the yaw factor then needs one division and no per-rotor branch.
    pub(super) uniform_yaw: Option<UniformYaw<T>>,
    /// Column `i` of `B`: `[1, −y_i, x_i, s_i k_Q/k_T]`.
    pub(super) wrench: [[T; 4]; ROTOR_COUNT],
}
