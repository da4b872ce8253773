"""Paired Monte Carlo statistics: over the draws every controller completed, with self-caused
failures counted per controller (hand-built flights, hand-computed expectations)."""

from __future__ import annotations

import numpy as np
import pytest

import vdrone
from vdrone.study.montecarlo import MIN_FLIGHTS_FOR_P95, paired_statistics


def _per(ends: dict[str, list[str]], z: dict[str, list[float]]) -> dict[str, dict[str, list]]:
    return {c: {"z": z[c], "norm": [2 * x for x in z[c]], "end": ends[c]} for c in ends}


def test_statistics_are_over_the_common_draws_only() -> None:
    ends = {
        "a": ["completed", "completed", "diverged", "completed"],
        "b": ["completed", "battery-cutoff", "completed", "completed"],
    }
    # a's own survivors would average (1 + 2 + 4)/3; over the common draws {0, 3}: (1 + 4)/2
    z = {"a": [1.0, 2.0, 9.0, 4.0], "b": [10.0, 20.0, 30.0, 40.0]}
    out = paired_statistics(_per(ends, z))
    assert out["common"] == [0, 3]
    assert out["paired"]["a"]["n"] == 2
    assert out["paired"]["a"]["mean_z_rmse"] == pytest.approx(2.5)
    assert out["paired"]["b"]["mean_z_rmse"] == pytest.approx(25.0)
    assert out["paired"]["b"]["mean_norm_rmse"] == pytest.approx(50.0)
    # fewer than 30 common flights: no p95
    assert out["paired"]["a"]["p95_z_rmse"] is None


def test_self_caused_failures_and_their_kinds() -> None:
    ends = {
        "a": ["diverged", "battery-cutoff", "battery-cutoff", "controller-fault", "interrupted"],
        "b": ["completed", "completed", "battery-cutoff", "completed", "completed"],
    }
    z = {c: [0.0] * 5 for c in ends}
    out = paired_statistics(_per(ends, z))
    # draw 1: b completed on the same pack, so a's cut-off is a's doing; draw 2: nobody finished
    assert out["self_caused"]["a"] == {
        "count": 3, "kinds": {"diverged": 1, "battery-cutoff": 1, "controller-fault": 1}}
    assert out["self_caused"]["b"] == {"count": 0, "kinds": {}}
    assert out["common"] == []
    assert out["paired"]["a"]["n"] == 0 and out["paired"]["a"]["mean_z_rmse"] is None


def test_p95_from_thirty_common_flights() -> None:
    n = MIN_FLIGHTS_FOR_P95
    assert n == 30
    z = list(np.linspace(0.0, 1.0, n))
    out = paired_statistics(_per({"a": ["completed"] * n}, {"a": z}))
    # numpy's linear percentile of 0, 1/29, …, 1 at 95 %: position 0.95·29 = 27.55 → 27.55/29
    assert out["paired"]["a"]["p95_z_rmse"] == pytest.approx(27.55 / 29)
    short = paired_statistics(_per({"a": ["completed"] * (n - 1)}, {"a": z[:-1]}))
    assert short["paired"]["a"]["p95_z_rmse"] is None


def test_controllers_must_fly_the_same_draws() -> None:
    with pytest.raises(vdrone.InputError, match="same draws"):
        paired_statistics(_per({"a": ["completed"], "b": ["completed", "completed"]},
                               {"a": [1.0], "b": [1.0, 2.0]}))
