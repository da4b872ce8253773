//! A flight stack's output map on the allocation: every ESC command passed through the stack's
//! battery compensation (e.g. PX4's `THR_MDL_FAC` inverse) and the nominal model re-evaluated.

use super::*;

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
