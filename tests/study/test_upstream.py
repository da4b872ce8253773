"""The ports against independent replays of the upstream equations (issue 13 §1), on short
open-loop inputs, and the replays against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vdrone
from vdrone.study import upstream


@pytest.mark.parametrize("settle_s", [20.0, 60.0])
def test_hover_thrust_step_63_percent_time_matches_the_replay(settle_s: float) -> None:
    c = upstream.hte_check(settle_s=settle_s, after_s=40.0)
    assert c["passed"], c
    assert abs(c["port"] - c["replay"]) <= 0.2 * c["replay"]
    # upstream adapts in seconds, not in one: the old port (P += q dt) took about 1 s
    assert c["replay"] > 3.0
    # both end near the new hover thrust (10 % above the start)
    h0 = vdrone.HoverThrustEstimator().estimate
    assert c["replay_final"] == pytest.approx(1.1 * h0, rel=0.01)


def test_hover_thrust_replay_holds_a_correct_estimate_and_respects_its_bounds() -> None:
    n = 500
    est = upstream.hte_replay(np.full(n, 0.3), np.zeros(n), 0.01, 0.3)
    assert np.allclose(est, 0.3)
    # an impossible acceleration for ever: the estimate stops at the upper bound 0.9
    est = upstream.hte_replay(np.full(20000, 0.3), np.full(20000, -9.0), 0.01, 0.3)
    assert est.max() <= 0.9 + 1e-12


@pytest.mark.parametrize("fac", [0.0, 1.0])
def test_px4_scaling_port_matches_the_replay_and_the_closed_form(fac: float) -> None:
    checks = {c["thrust_model_factor"]: c for c in upstream.px4_scaling_checks()
              if "thrust_model_factor" in c}
    c = checks[fac]
    assert c["passed"], c
    s = 1 / 0.89  # V_charged / V_cell at 0.89 V_ref, within [1, 1.3] and above V_empty
    assert c["port_scale"] == pytest.approx(s, rel=1e-6)
    # THR_MDL_FAC = 0: the command is multiplied by s; 1: by √s (thrust ∝ u²)
    assert c["port"] == pytest.approx(s if fac == 0 else math.sqrt(s), rel=1e-3)


def test_px4_scale_floors_the_cell_voltage_at_v_empty() -> None:
    floor = next(c for c in upstream.px4_scaling_checks() if "V_empty" in c["check"])
    assert floor["passed"]
    assert floor["port"] == pytest.approx(4.2 / 3.6, rel=1e-6)
    assert upstream.px4_scale_replay(3.0) == pytest.approx(4.2 / 3.6)
    assert upstream.px4_scale_replay(4.3) == 1.0


def test_ardupilot_holds_the_rotor_speed_across_a_resting_voltage_drop() -> None:
    speed, command = upstream.ardupilot_lift_check()
    assert speed["passed"] and abs(speed["port"] - 1.0) <= 1e-3
    assert command["passed"]
    assert command["port"] == pytest.approx(1 / 0.89, rel=1e-3)
    # the replay's net command is curve⁻¹(t)/v = u/v for any expo
    for expo in (0.0, 0.3, 0.65, 1.0):
        assert upstream.ardupilot_output_replay(0.4, 0.8, expo) == pytest.approx(0.5)


def test_throttle_hover_learning_replay_is_a_first_order_lag() -> None:
    dt, n = 0.01, 3000
    th = upstream.throttle_hover_replay(np.full(n, 0.5), dt, hover0=0.35)
    alpha = dt / (dt + 10.0)
    k = np.arange(1, n + 1)
    assert np.allclose(th, 0.5 + (0.35 - 0.5) * (1 - alpha) ** k)
    assert upstream.throttle_hover_replay([1.0] * 100000, dt)[-1] == pytest.approx(0.6875)


def test_every_check_has_the_results_json_shape() -> None:
    for c in upstream.checks():
        assert {"check", "port", "replay", "tolerance", "passed"} <= set(c)
        assert isinstance(c["passed"], bool)
