"""The analyses' flights start at rest at p_d(0), as they were measured (docs/VDO_AXIS_COUPLING.md,
docs/PX4_HOVER_THRUST.md), whatever the config's default start is."""

from __future__ import annotations

import numpy as np

import vdrone
from vdrone.analysis import hover_thrust
from vdrone.analysis.axis_coupling import cfg_for


def test_the_analysis_configs_start_at_rest() -> None:
    c = cfg_for(0.5, 5.0, 3.0, **{"battery.capacity_ah": 1.0})
    assert (c["battery.soc0"], c["scenario.period"], c["scenario.duration"],
            c["battery.capacity_ah"]) == (0.5, 5.0, 3.0, 1.0)
    h = hover_thrust.base(3.0)
    assert h["scenario.duration"] == 3.0
    has_start = "scenario.start" in vdrone.preset()
    for cfg in (c, h):
        assert ("scenario.start" in cfg) == has_start
        if has_start:
            assert cfg["scenario.start"] == "rest"
    # flown: the vehicle is at rest at the first sample while the circle's reference moves
    for cfg in (c, h):
        f = vdrone.simulate(cfg, controller="ndo")
        np.testing.assert_array_equal(f.velocity[0], 0.0)
        np.testing.assert_allclose(f.position[0], f.position_ref[0], atol=1e-12)
        assert np.linalg.norm(f.velocity_ref[0]) > 1.0
