"""The linear model of the cascade: gains from the preset, closed forms, stability at ρ = 0."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vdrone
from vdrone.analysis import axis_coupling_model as model


def test_gains_are_the_paper_presets() -> None:
    """Table I of the paper (x axis) and the paper preset's loop rates and rotor lag."""
    g = model.PAPER
    assert (g.kp, g.kv, g.keta, g.kpp, g.kii) == (31.36, 11.2, 12.0, 32.0, 5.0)
    assert (g.tau, g.lam, g.period, g.nrot) == (0.03, 1.0, 0.01, 5)
    cfg = vdrone.preset()
    cfg["controller.rotational.kpp"] = [40.0, 40.0, 24.0]
    cfg["run.rotational_hz"] = 1000
    other = model.Gains.from_config(cfg)
    assert other.kpp == 40.0 and other.nrot == 10


def test_without_lift_loss_the_axis_choice_does_not_matter_and_the_loop_is_damped() -> None:
    np.testing.assert_array_equal(model.monodromy(0.0, "vdo"), model.monodromy(0.0, "desired"))
    for mode in ("vdo", "desired", "ndo"):
        growth, zeta, omega = model.dominant(0.0, mode)
        assert growth < 0 and zeta > 0 and omega > 0
        x = model.free_response(0.0, mode, 0.1, 500)
        assert abs(x[-1]) < 1e-3


def test_the_routh_scan_matches_its_closed_forms() -> None:
    g = model.PAPER
    u_vdo = g.keta * g.kv * g.kpp / (g.kpp * g.kp + g.keta * g.kv**2)
    u_desired = g.kpp * (g.keta * g.kv - g.kp) / (g.keta * g.kv**2)
    assert model.routh_rho_critical("vdo") == pytest.approx(u_vdo - 1, abs=2e-4)
    assert model.routh_rho_critical("desired") == pytest.approx(u_desired - 1, abs=2e-4)
    assert g.keta * g.kv * (g.kpp - g.kv) > g.kpp * g.kp
    assert math.isinf(model.routh_rho_critical("ndo"))


def test_the_vdo_loses_its_damping_before_the_ndo() -> None:
    """docs/VDO_AXIS_COUPLING.md: onset predicted at ρ ≈ 0.59 (η = 1/(1+ρ))."""
    vdo = model.rho_critical("vdo (current axis)", "none")
    assert 0.5 < vdo < 0.7
    assert model.dominant(vdo + 0.05, "vdo", eta=model.eta_of(vdo + 0.05, "none"))[1] < 0
    assert model.rho_critical("ndo", "none") > vdo
