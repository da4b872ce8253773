"""The hover-thrust analysis: the replay through the wheel tracks the truth on a hover."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

import vdrone
from vdrone.analysis import hover_thrust as ht


def test_replay_of_a_hover_flight_tracks_the_true_hover_thrust_with_px4s_lag() -> None:
    # PX4's ZeroOrderHoverThrustEkf is slow by design (process noise HTE_HT_NOISE = 0.0036 per
    # second: a time constant of about 10-17 s once settled). On a hover the true hover thrust
    # T_h = m g / (eta T_max) rises slowly as the pack sags, so once the start-up has decayed the
    # estimate follows it as a first-order lag: error = -tau * dT_h/dt with tau in that range.
    cfg = ht.base(40.0)
    cfg["scenario.kind"] = "hover"
    f = vdrone.simulate(cfg, controller="px4-hover")
    assert f.end_reason == "completed"
    r, tr = ht.replay(f, cfg), ht.truth(f, cfg)
    late = f.t > 30
    rate = np.gradient(tr["th"], f.t)
    assert (rate[late] > 0).all()
    lag = -(r["estimate"] - tr["th"])[late] / rate[late]
    assert 8.0 < lag.min() and lag.max() < 17.0, (lag.min(), lag.max())
    assert r["accepted"][f.t > 10].all()
    assert np.allclose(tr["rho"], 1 / tr["eta"] - 1)


def test_tilt_and_attitude_error_helpers() -> None:
    phi = math.radians(30.0)
    q = np.array([[1.0, 0.0, 0.0, 0.0], [math.cos(phi / 2), math.sin(phi / 2), 0.0, 0.0]])
    flight: vdrone.Flight = SimpleNamespace(  # type: ignore[assignment]
        attitude=q, euler=np.array([[0.0, 0.0, 0.0], [phi, 0.0, 0.0]]),
        euler_ref=np.zeros((2, 3)), t=np.array([0.0, 1.0]))
    np.testing.assert_allclose(ht.tilt_cos(flight), [1.0, math.cos(phi)], rtol=1e-12)
    np.testing.assert_allclose(ht.att_err_deg(flight), [0.0, 30.0], rtol=1e-12)
    assert ht.onset_time(flight, 0.5, thr=10.0) == 1.0
    assert math.isnan(ht.onset_time(flight, 0.5, thr=40.0))


def test_variants_are_valid_configs() -> None:
    cfg = ht.base(10.0)
    for v in ht.VARIANTS.values():
        cfg.with_values(ht.variant_values(cfg, v)).validate()
    rate = ht.variant_values(cfg, "rate×1.4")
    assert rate["controller.rotational.kpp"] == [k * 1.4 for k in cfg["controller.rotational.kpp"]]
