"""The study's v2 pieces on hand-built inputs: the limit onset of the gain sweep, the energy
budget, the conclusions and what changed between two versions."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import vdrone
from vdrone.flight import flatten_metrics
from vdrone.study import catalogue, flying, montecarlo, report, sections


def test_limit_onset_finds_the_start_of_an_oscillation() -> None:
    t = np.arange(0.0, 160.0, 0.05)
    rng = np.random.default_rng(1)
    ez = 0.001 * rng.standard_normal(t.size)
    ez[t >= 100.0] += 0.02 * np.sin(2 * np.pi * 1.5 * t[t >= 100.0])
    rho = 0.3 + 0.005 * t
    out = sections.limit_onset(t, ez, rho, transient=10.0)
    # the trailing 10 s RMS passes 3 mm (3× the 1 mm level) once 4 % of its window oscillates:
    # RMS² = 1e-6 + w · 2e-4 > 9e-6 ⇔ w > 0.04, i.e. 0.4 s after the oscillation starts
    assert out["onset_s"] == pytest.approx(100.4, abs=0.3)
    i = int(np.searchsorted(t, out["onset_s"]))
    assert out["rho"] == pytest.approx(rho[i])
    assert out["level"] == pytest.approx(0.001, rel=0.1)
    assert out["bound"] == pytest.approx(3 * out["level"])
    # the 20 s before the onset hold its first ~0.4 s of oscillation (mean square 2e-4)
    w = (out["onset_s"] - 100.0) / 20.0
    assert out["before_rmse"] == pytest.approx(math.sqrt(0.001**2 + w * 2e-4), rel=0.2)
    assert out["after_rmse"] == pytest.approx(math.sqrt(0.001**2 + 0.02**2 / 2), rel=0.1)
    assert out["rho_max"] == pytest.approx(rho[-1])
    quiet = sections.limit_onset(t, 0.001 * rng.standard_normal(t.size), rho, 10.0)
    assert quiet["onset_s"] is None and quiet["rho"] is None
    # an error that grows slowly (×4 over the flight, as with the sag) has no onset
    ramp = (0.001 + 0.003 * t / t[-1]) * rng.standard_normal(t.size)
    assert sections.limit_onset(t, ramp, rho, 10.0)["onset_s"] is None


def test_monte_carlo_ranges_and_the_worst_draw() -> None:
    base = vdrone.preset()
    draws = catalogue.monte_carlo_draws(100)
    worst = catalogue.worst_draw()
    r = catalogue.MONTE_CARLO_RANGES
    for d in draws:
        lo, hi = r["battery.soc0"]
        assert lo <= d["battery.soc0"] <= hi
        assert worst["battery.soc0"] <= d["battery.soc0"]
        assert worst["battery.r0_per_cell"] >= d["battery.r0_per_cell"]
        assert worst["battery.capacity_ah"] <= d["battery.capacity_ah"]
        assert worst["battery.ambient_temperature_c"] <= d["battery.ambient_temperature_c"]
    assert worst["battery.r0_per_cell"] == pytest.approx(
        base["battery.r0_per_cell"] * r["battery.r0_per_cell ×"][1])
    legacy = catalogue.monte_carlo_draws(3, ranges=catalogue.LEGACY_MONTE_CARLO_RANGES)
    assert [d["seed"] for d in legacy] == [d["seed"] for d in draws[:3]]


def test_energy_budget_arithmetic() -> None:
    st = flying.Settings(monte_carlo_duration=100.0)
    eb = montecarlo.energy_budget(st, {"a": 300.0, "b": 400.0})
    assert eb["power_w"] == 400.0 and eb["power_controller"] == "b"
    assert eb["needed_wh"] == pytest.approx(400.0 * 100.0 / 3600)
    assert eb["usable_wh"] == pytest.approx(400.0 * eb["time_to_cutoff_s"] / 3600)
    assert eb["margin"] == pytest.approx(eb["time_to_cutoff_s"] / 100.0)
    # the worst pack delivers less than the nominal one: capacity × SoC₀ bounds the charge
    cfg = vdrone.preset()
    q_worst = eb["worst_draw"]["battery.capacity_ah"] * eb["worst_draw"]["battery.soc0"]
    assert q_worst < cfg["battery.capacity_ah"] * cfg["battery.soc0"]
    # charge drawn ≤ charge available: mean current ≥ P / V_full, so t ≤ Q·3600 / (P / V_full)
    v_full = 4.2 * cfg["battery.cells"]
    assert eb["time_to_cutoff_s"] <= q_worst * 3600 / (400.0 / v_full)


def _results(vdo_z: float, ndo_z: float, vdo_fail: int) -> dict:
    def row(c: str, z: float, late: float) -> dict:
        w = {"z_rmse": z, "z_mae": z, "norm_rmse": z, "norm_mae": z}
        return {"controller": c, "end_reason": "completed", "whole": w, "after": w,
                "ez_early": -0.1, "ez_late": late}

    summary = {c: {"paired": {"n": 40, "mean_norm_rmse": z, "p95_norm_rmse": 2 * z},
                   "self_caused": {"count": k, "kinds": {"diverged": k} if k else {}}}
               for c, z, k in (("vdo", vdo_z, vdo_fail), ("ndo", ndo_z, 0), ("pid", 0.05, 0),
                               ("vdo-vff", vdo_z / 3, 0))}
    return {"table_ii": [row("baseline", 1.0, -0.2), row("ndo", ndo_z, 0.0),
                         row("vdo", vdo_z, 0.0)],
            "monte_carlo": {"summary": summary}}


def test_conclusions_follow_the_numbers() -> None:
    c = report.conclusions(_results(0.010, 0.020, 5))
    assert c["baseline_descends"]["verdict"] == "agrees"
    assert c["vdo_vs_ndo"]["verdict"] == "reproduces"
    assert c["vdo_vs_ndo"]["value"] == pytest.approx(50.0)
    assert c["mc_lowest"]["verdict"] == "vdo-vff"
    # vdo-vff's p95 (2·0.01/3) against the best reference, vdo's p95 (0.02): 3×
    assert c["vff_goal_2x"]["value"] == pytest.approx(3.0)
    assert c["vdo_self_caused_more_than_ndo"]["verdict"] == "yes"
    c2 = report.conclusions(_results(0.0199, 0.020, 0))
    assert c2["vdo_vs_ndo"]["verdict"] == "does not reproduce"
    assert c2["vdo_self_caused_more_than_ndo"]["verdict"] == "no"


def test_what_changed_lists_only_changed_verdicts_with_their_cause() -> None:
    old, new = _results(0.010, 0.020, 5), _results(0.0199, 0.020, 0)
    new["conclusions"] = report.conclusions(new)
    changes = report.what_changed(old, new)
    ids = {c["id"] for c in changes}
    assert ids == {"vdo_vs_ndo", "vdo_self_caused_more_than_ndo"}
    for c in changes:
        assert c["cause"] == report.CAUSES[c["id"]]
        assert c["old"] != c["new"]
    assert report.what_changed(None, new) == []
    assert report.what_changed(copy.deepcopy(new), new) == []


def test_questions_name_the_best_scheme_and_its_ratio() -> None:
    q = report.questions(_results(0.010, 0.020, 0))
    assert q["mc"]["best"] == "vdo-vff"
    assert q["mc"]["statistic"].startswith("paired p95")
    assert q["mc"]["reference"] == "vdo"
    assert q["mc"]["ratio"] == pytest.approx(3.0)


def test_the_ablation_switches_off_only_what_realistic_has() -> None:
    if "realistic" not in vdrone.config.PRESETS:
        pytest.skip("this build has no realistic preset")
    effects = sections.realistic_effects()
    real = flatten_metrics(vdrone.preset("realistic").to_dict())
    assert effects, "realistic differs from an effect-free plant somewhere"
    for name, off in effects.items():
        assert set(off) <= set(sections.EFFECTS[name])
        assert any(real[k] != v for k, v in off.items()), name
        cfg = vdrone.preset("realistic")
        for k, v in off.items():
            cfg[k] = v
        cfg.validate()
