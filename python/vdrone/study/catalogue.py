"""The study's catalogue: the controllers and what each is, the paper's own Table II, the sensor
noise and faults of the sections, and the Monte Carlo draws (one seeded sequence, so that any
analysis can fly the study's first draws)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _vdrone
from ..config import preset

__all__ = [
    "CONTROLLERS", "DESCRIPTIONS", "FAULTS", "PAPER_TABLE_II", "SENSOR_NOISE", "monte_carlo_draws",
]

#: The paper's Table II (e_z, real flight, > 280 s): controller → ``{"rmse": m, "mae": m}``,
#: from ``vd_sim::report::PAPER_TABLE_II`` (the numbers ``vd-sim compare`` prints).
PAPER_TABLE_II: dict[str, dict[str, float]] = _vdrone.PAPER_TABLE_II

#: Every controller of the study, in table order.
CONTROLLERS: tuple[str, ...] = (
    "baseline", "pid", "ndo", "vdo", "vdo-literal",
    "px4-battery", "px4-hover", "px4", "ardupilot-battery", "ardupilot", "vdo-vff", "vdo-torque",
)

#: What each controller is, for the tables (``ControllerKind::description`` in vd-sim).
DESCRIPTIONS: dict[str, str] = _vdrone.controller_descriptions()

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


def monte_carlo_draws(count: int, seed: int = 2026) -> list[dict[str, Any]]:
    """The Monte Carlo's config overrides: mismatch/noise seed, R0 × U(1, 3), capacity × U(0.7, 1),
    start SoC U(0.6, 1), ambient U(0, 40) °C. The first ``count`` of one seeded sequence, so any
    analysis can fly the study's first draws (:mod:`vdrone.analysis` does)."""
    rng = np.random.default_rng(seed)
    base = preset("paper")
    return [{
        "seed": int(rng.integers(1, 2**31)),
        "battery.r0_per_cell": float(base["battery.r0_per_cell"]) * float(rng.uniform(1, 3)),
        "battery.capacity_ah": float(base["battery.capacity_ah"]) * float(rng.uniform(0.7, 1)),
        "battery.soc0": float(rng.uniform(0.6, 1.0)),
        "battery.ambient_temperature_c": float(rng.uniform(0.0, 40.0)),
    } for _ in range(count)]
