"""The study's catalogue: the controllers and what each is, the paper's own Table II, the sensor
noise and faults of the sections, and the Monte Carlo draws (one seeded sequence, so that any
analysis can fly the study's first draws)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _vdrone
from ..config import preset

__all__ = [
    "BUILT_CONTROLLERS",
    "COMPOSITIONS",
    "CONTROLLERS",
    "DESCRIPTIONS",
    "FAULTS",
    "INDUSTRY",
    "LEGACY_MONTE_CARLO_RANGES",
    "MONTE_CARLO_RANGES",
    "PAPER_TABLE_II",
    "RECOMMENDED",
    "SENSOR_NOISE",
    "monte_carlo_draws",
    "worst_draw",
]

#: The paper's Table II (e_z, real flight, > 280 s): controller → ``{"rmse": m, "mae": m}``,
#: from ``vd_sim::report::PAPER_TABLE_II`` (the numbers ``vd-sim compare`` prints).
PAPER_TABLE_II: dict[str, dict[str, float]] = _vdrone.PAPER_TABLE_II

#: The controller vdrone recommends (issue 25; docs/RECOMMENDED_CONTROLLER.md).
RECOMMENDED = "vdrone"

#: The industry stacks the recommended controller is scored against (a stored real-ArduCopter
#: SITL result joins them when present: :mod:`vdrone.study.sitl`).
INDUSTRY: tuple[str, ...] = ("px4", "ardupilot")

#: Controllers built from another kind and config overrides, flown that way by a build without a
#: kind of that name (``vd-sim``'s ``ControllerKind::Vdrone`` composes the same parameters; its
#: unit test checks that they are the composition's): name → (kind, overrides; a value
#: ``"@key"`` is copied from that key of the flight's config).
COMPOSITIONS: dict[str, tuple[str, dict[str, Any]]] = {
    # chosen on the design set (docs/RECOMMENDED_CONTROLLER.md): the torque-authority gain and
    # the VDO at λ = 2 s⁻¹
    RECOMMENDED: ("vdo-vff", {"controller.torque_authority.compensation": "lift-loss-ratio",
                              "controller.vdo.gain": 2.0}),
}

#: The controller kinds of this build.
BUILT_CONTROLLERS: frozenset[str] = frozenset(_vdrone.controller_descriptions())

#: Every controller of the study, in table order (the recommended one first).
CONTROLLERS: tuple[str, ...] = (
    RECOMMENDED, "baseline", "pid", "ndo", "vdo", "vdo-literal",
    "px4-battery", "px4-hover", "px4", "ardupilot-battery", "ardupilot", "vdo-vff", "vdo-torque",
)

#: What each controller is, for the tables (``ControllerKind::description`` in vd-sim).
DESCRIPTIONS: dict[str, str] = {
    RECOMMENDED: ("vdrone's recommended controller: VDO (λ = 2 s⁻¹) + SMO + bus-voltage "
                  "feed-forward + torque-authority gain"),
    **_vdrone.controller_descriptions()}

#: Motion-capture-like sensor noise (1σ) for the sections that switch noise on.
SENSOR_NOISE: dict[str, Any] = {
    "sensors.enabled": True,
    "sensors.position_noise_std": 0.002,
    "sensors.velocity_noise_std": 0.02,
    "sensors.attitude_noise_std": 0.002,
    "sensors.rate_noise_std": 0.01,
}


FAULTS: dict[str, dict[str, Any]] = {
    "voltage step −10 %": {"faults.voltage_step_fraction": 0.10},
    "motor 0 at 70 % thrust": {"faults.motor_efficiency": [0.7] + [1.0] * 7},
    "sensor latency 10 ms": {"sensors.enabled": True, "sensors.latency_s": 0.010},
}


#: The Monte Carlo's ranges: ``key → (low, high)`` of a uniform draw, ``"×"`` keys relative to the
#: ``paper`` preset's value. Chosen so that with the nominal controllers a cut-off is the
#: exception: the worst corner (:func:`worst_draw`) must still fly the Monte Carlo duration at the
#: highest hover power of the study (checked and printed by
#: :func:`vdrone.study.montecarlo.energy_budget`).
MONTE_CARLO_RANGES: dict[str, tuple[float, float]] = {
    "battery.r0_per_cell ×": (1.0, 2.0),
    "battery.capacity_ah ×": (0.85, 1.0),
    "battery.soc0": (0.85, 1.0),
    "battery.ambient_temperature_c": (5.0, 40.0),
}

#: The ranges of the first version of the study (many draws ran the pack down within 300 s), for
#: the analyses that reproduce its draws:
#: ``monte_carlo_draws(n, ranges=LEGACY_MONTE_CARLO_RANGES)``.
LEGACY_MONTE_CARLO_RANGES: dict[str, tuple[float, float]] = {
    "battery.r0_per_cell ×": (1.0, 3.0),
    "battery.capacity_ah ×": (0.7, 1.0),
    "battery.soc0": (0.6, 1.0),
    "battery.ambient_temperature_c": (0.0, 40.0),
}


def _value(key: str, x: float, base: Any) -> tuple[str, float]:
    if key.endswith(" ×"):
        k = key[:-2]
        return k, float(base[k]) * x
    return key, x


def monte_carlo_draws(count: int, seed: int = 2026,
                      ranges: dict[str, tuple[float, float]] | None = None
                      ) -> list[dict[str, Any]]:
    """The Monte Carlo's config overrides: a mismatch/noise seed and one uniform draw per entry of
    ``ranges`` (default :data:`MONTE_CARLO_RANGES`), in that order. The first ``count`` of one
    seeded sequence, so any analysis can fly the study's first draws."""
    rng = np.random.default_rng(seed)
    base = preset("paper")
    r = MONTE_CARLO_RANGES if ranges is None else ranges
    out = []
    for _ in range(count):
        d: dict[str, Any] = {"seed": int(rng.integers(1, 2**31))}
        for key, (lo, hi) in r.items():
            k, v = _value(key, float(rng.uniform(lo, hi)), base)
            d[k] = v
        out.append(d)
    return out


def worst_draw(ranges: dict[str, tuple[float, float]] | None = None) -> dict[str, Any]:
    """The corner of ``ranges`` that ends a flight soonest: the highest resistance, the lowest
    capacity and start SoC and the coldest pack."""
    base = preset("paper")
    r = MONTE_CARLO_RANGES if ranges is None else ranges
    pick = {"battery.r0_per_cell ×": 1, "battery.capacity_ah ×": 0, "battery.soc0": 0,
            "battery.ambient_temperature_c": 0}
    return dict(_value(k, r[k][pick.get(k, 0)], base) for k in r)
