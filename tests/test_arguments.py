"""Issue 26: Python arguments that raised IndexError, AttributeError, OverflowError or a ValueError
that did not name them are the typed error naming the argument (docs/RELIABILITY.md row 19)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vdrone
from vdrone.logs import FlightLog


def _hover() -> FlightLog:
    n = 3000
    t = np.arange(n) * 0.01
    z = np.zeros((n, 3))
    pos = np.tile([0.0, 0.0, -5.0], (n, 1))
    pos[:100, 2] = 0.0
    q = np.tile([math.cos(0.15), 0.0, 0.0, math.sin(0.15)], (n, 1))
    return FlightLog(path="synthetic", format="synthetic", t=t, attitude=q, body_rate=z.copy(),
                     specific_force=np.tile([0.0, 0.0, -9.81], (n, 1)), velocity=z.copy(),
                     position=pos, thrust_command=np.full(n, 0.4))


def test_replay_window_errors_name_the_window() -> None:
    log = _hover()
    with pytest.raises(TypeError, match=r"`window` = \(1,\): 1 values"):
        vdrone.replay(log, window=(1,))  # type: ignore[arg-type]  # before: IndexError
    with pytest.raises(TypeError, match="`window`: the start must be a number"):
        vdrone.replay(log, window=("a", "b"))  # type: ignore[arg-type]  # before: float("a")
    with pytest.raises(TypeError, match="`window` must be"):
        vdrone.replay(log, window=5)  # type: ignore[arg-type]  # before: TypeError, unnamed
    with pytest.raises(vdrone.InputError, match="`window`: the end"):
        vdrone.replay(log, window=(0, 10**400))
    assert vdrone.replay(log, window=(2, 25)).window[0] >= 2


def test_flight_metrics_window_errors_name_the_window(flight: vdrone.Flight) -> None:
    with pytest.raises(TypeError, match="`window`: the start must be a number"):
        flight.metrics(("a", "b"))  # before: ValueError: could not convert string to float
    with pytest.raises(TypeError, match=r"`window`.*3 values"):
        flight.metrics((1, 2, 3))
    with pytest.raises(vdrone.InputError, match="`window`: the start"):
        flight.metrics(10**400)  # before: OverflowError
    assert flight.metrics((1, 2))["samples"] > 0


def test_flight_metadata_out_of_range_is_a_typed_error(flight: vdrone.Flight) -> None:
    d = flight.to_dict()
    for key, value, cls in (("controller_faults", 2**70, vdrone.InputError),
                            ("controller_faults", -1, vdrone.InputError),
                            ("controller_faults", 1.5, TypeError),
                            ("duration", float("nan"), vdrone.InputError),
                            ("wall_time", -1.0, vdrone.InputError),
                            ("duration", "2", TypeError)):
        bad = dict(d, **{key: value})
        with pytest.raises(cls, match=f"`{key}`"):
            vdrone.Flight(bad)  # before: 2**70 was an OverflowError when the flight was used
    del d["end_reason"]
    with pytest.raises(vdrone.LogError, match="`end_reason`"):
        vdrone.Flight(d)
