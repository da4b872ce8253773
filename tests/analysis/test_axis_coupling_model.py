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


def test_the_series_exponential_is_scipys() -> None:
    """The model's own matrix exponential against scipy's Padé, over the norms it sees (the
    rotor pole 1/τ_m times the 2 ms sub-step is ~0.07) and far beyond."""
    from scipy.linalg import expm

    rng = np.random.default_rng(7)
    for scale in (1e-3, 0.07, 1.0, 20.0):
        a = rng.normal(size=(9, 9)) * scale
        ref = expm(a)
        np.testing.assert_allclose(model._expm(a), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_critical_rho_for_any_gains() -> None:
    """critical_rho (any pole with Re s > 0) agrees with rho_critical (ζ < 0 of a named
    variant) on the paper gains, reports 0 for a loop unstable without lift loss and ∞ for
    the NDO."""
    assert model.critical_rho("vdo") == pytest.approx(
        model.rho_critical("vdo (current axis)", "none"), abs=1e-6)
    assert model.critical_rho("vdo", rate_gain_cap=1e9) == pytest.approx(
        model.rho_critical("vdo, K_pp,K_ii·(1+ρ)", "none"), abs=1e-6)
    assert math.isinf(model.critical_rho("ndo"))
    # an attitude gain twice the preset over a 50 ms motor: unstable at hover already
    from dataclasses import replace
    stiff = replace(model.PAPER, keta=24.0, tau=0.05)
    assert model.dominant(0.0, "vdo", gains=stiff)[0] > 0
    assert model.critical_rho("vdo", stiff) == 0.0
