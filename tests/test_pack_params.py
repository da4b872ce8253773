"""The parameters to set from a fitted pack and the flight stack's own compensation
(``vdrone.pack_params``): values derived by hand from the fit, never outside the documented
range, and the compensation read from the log's parameters."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("pymavlink")

from vdrone import logs
from vdrone.battery_fit import fit_battery, ocv
from vdrone.pack_params import (
    compensated_share,
    parameters_to_set,
    stack_compensation,
)

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def x8() -> tuple[logs.FlightLog, object]:
    log = logs.read_log(DATA / "px4-octo-coaxial-01_07_59.px4log")
    return log, fit_battery(log)


def test_values_follow_from_the_fit(x8: tuple[logs.FlightLog, object]) -> None:
    log, fit = x8
    s = {p.name: p for p in parameters_to_set(fit, log)}  # type: ignore[arg-type]
    n, r = fit.cells, fit.resistance  # type: ignore[attr-defined]
    assert s["BAT1_N_CELLS"].value == 6 and s["BAT1_N_CELLS"].logged == 6
    assert s["BAT1_R_INTERNAL"].value == pytest.approx(r / n, abs=1e-4)
    i_max = float(np.percentile(fit.current, 99))  # type: ignore[attr-defined]
    assert s["BAT1_V_LOAD_DROP"].value == pytest.approx(min(max(r * i_max / n, 0.07), 0.5))
    assert s["BAT1_V_LOAD_DROP"].logged == pytest.approx(0.07)  # BAT_V_LOAD_DROP of the log
    assert s["MOT_BAT_VOLT_MAX"].value == pytest.approx(25.2)
    assert s["MOT_BAT_VOLT_MIN"].value == pytest.approx(19.8)
    fly = fit.current > max(0.5, 0.05 * np.percentile(fit.current, 95))  # type: ignore
    i_hover = float(np.median(fit.current[fly]))  # type: ignore[attr-defined]
    assert s["BATT_LOW_VOLT"].value == pytest.approx(
        n * float(ocv(np.array([0.25]))[0]) - r * i_hover, abs=1e-4)
    assert not fit.capacity_identified  # type: ignore[attr-defined]  # 0.5 A h of a flat OCV
    assert s["BATT_ARM_VOLT"].value is None and "not identify" in s["BATT_ARM_VOLT"].derivation
    for p in s.values():
        assert p.value is None or p.low <= p.value <= p.high, p.name
        assert p.doc.startswith(("PX4 src/", "ArduPilot libraries/"))


def test_values_outside_the_range_are_clipped(x8: tuple[logs.FlightLog, object]) -> None:
    log, fit = x8
    huge = dataclasses.replace(fit, r0=5.0)  # type: ignore[type-var]
    s = {p.name: p for p in parameters_to_set(huge, log)}
    assert s["BAT1_R_INTERNAL"].value == 0.2 and "clipped" in s["BAT1_R_INTERNAL"].derivation
    assert s["BAT1_V_LOAD_DROP"].value == 0.5
    with pytest.raises(ValueError, match="reserve"):
        parameters_to_set(fit, log, reserve=1.5)  # type: ignore[arg-type]


def test_stack_compensation_from_the_parameters(x8: tuple[logs.FlightLog, object]) -> None:
    log, _fit = x8
    assert stack_compensation(log)["active"] is None  # this PX4 1.x log has no MC_BAT_SCALE_EN
    px4 = dataclasses.replace(log, params={**log.params, "MC_BAT_SCALE_EN": 1.0})
    assert stack_compensation(px4)["active"] is True
    assert compensated_share(px4, 24.0, 22.0) == 1.0
    ap = dataclasses.replace(log, format="ArduPilot DataFlash",
                             params={"MOT_BAT_VOLT_MAX": 25.2, "MOT_BAT_VOLT_MIN": 19.8})
    c = stack_compensation(ap)
    assert c["active"] is True and c["stack"] == "ArduPilot"
    # a drop 24 → 19 V: the band [19.8, 25.2] covers 24 → 19.8, i.e. 4.2 of 5 V
    assert compensated_share(ap, 24.0, 19.0) == pytest.approx(0.84)
    off = dataclasses.replace(ap, params={"MOT_BAT_VOLT_MAX": 0.0, "MOT_BAT_VOLT_MIN": 0.0})
    assert stack_compensation(off)["active"] is False
    assert compensated_share(off, 24.0, 19.0) is None
