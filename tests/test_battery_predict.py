"""The battery model predicts, not only fits: ``vdrone.fit_battery`` on one flight,
``vdrone.predict_voltage`` on another. Simulated flights of a known pack (the simulator's own
``Battery``, an independent implementation of the same equations in Rust), the shipped real logs
(fit one part, predict a later part from a rest), and the exported ``[battery]`` section flown in
the simulator's pack against the fit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("pymavlink")

import vdrone
from vdrone import logs
from vdrone.battery_fit import OCV_TABLE, fit_battery
from vdrone.battery_predict import cross_segment, predict_voltage, rests
from vdrone.logs import FlightLog, MissingSignalError
from vdrone.realflight import section_flight

DATA = Path(__file__).parent / "data"
X8 = DATA / "px4-octo-coaxial-01_07_59.px4log"
GPL = DATA / "ardupilot-gpl"
#: Tolerance of a prediction of a simulated flight (V RMS, 6S): the pack is the model's own, so
#: what remains is the fit's parameter error carried into another SoC range and current profile.
SIM_TOLERANCE = 0.02


def _pack() -> vdrone.Config:
    cfg = vdrone.preset()
    b = cfg["battery"]
    b.update(cells=6, capacity_ah=4.0, r0_per_cell=0.006, wire_resistance=0.0,
             r0_rise_at_empty=0.0, r0_temperature_coefficient=0.0,
             ocv_table=[list(map(float, p)) for p in OCV_TABLE],
             rc_branches=[{"r": 0.004, "c": 3000.0}], cutoff_cell_voltage=2.9)
    cfg["battery"] = b
    return cfg.validate()


def _flight(cfg: vdrone.Config, soc0: float, current: np.ndarray, dt: float) -> FlightLog:
    cfg = cfg.copy()
    cfg["battery.soc0"] = soc0
    d = vdrone.Battery(cfg).discharge(current, dt)
    t = np.asarray(d["t"])
    log = FlightLog(path=f"sim-{soc0}", format="synthetic", t=t, attitude=np.zeros((1, 4)),
                    body_rate=np.zeros((1, 3)), specific_force=np.zeros((1, 3)),
                    velocity=np.zeros((1, 3)), position=np.zeros((1, 3)),
                    thrust_command=np.zeros(1), params={"BAT_N_CELLS": 6})
    log.streams["battery_voltage"] = logs.Stream(t, np.asarray(d["voltage"]))
    log.streams["battery_current"] = logs.Stream(t, np.asarray(d["current"]))
    return log


def _profiles(dt: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    rest = np.zeros(int(10 / dt))
    a = np.concatenate([rest, np.repeat(rng.uniform(10, 45, 120), int(3.0 / dt))])  # steps
    t = np.arange(int(400 / dt)) * dt  # B: a slow sine and bursts, another SoC range
    b = np.concatenate([rest, 25 + 12 * np.sin(2 * np.pi * t / 37)
                        + 15 * (np.sin(2 * np.pi * t / 11) > 0.8)])
    return a, b


def test_predicts_another_simulated_flight() -> None:
    """Fit flight A (steps, from SoC 0.95), predict flight B (a sine with bursts, from SoC 0.6):
    within SIM_TOLERANCE; a model with R₀ × 1.5 or Q × 0.7 — wrong by what a flight too short
    to identify them leaves — fails the same tolerance, and so does the naive reference."""
    cfg = _pack()
    dt = 0.1
    ia, ib = _profiles(dt)
    a = _flight(cfg, 0.95, ia, dt)
    b = _flight(cfg, 0.60, ib, dt)
    fit = fit_battery(a, holdout=0.0)
    assert fit.soc0 == pytest.approx(0.95, abs=0.01)  # from the resting voltage, not fitted
    assert fit.capacity_ah == pytest.approx(4.0, rel=0.05)
    assert fit.r0 == pytest.approx(6 * 0.006, rel=0.05)
    p = predict_voltage(fit, b)
    assert p.soc0 == pytest.approx(0.60, abs=0.01)
    assert p.rms < SIM_TOLERANCE
    assert p.rms_naive > 3 * SIM_TOLERANCE
    for wrong in ({"r0": fit.r0 * 1.5}, {"capacity_ah": fit.capacity_ah * 0.7}):
        bad = dataclasses.replace(fit, **wrong)
        assert predict_voltage(bad, b).rms > SIM_TOLERANCE


def test_section_flies_as_the_fit_simulated_and_x8() -> None:
    """The exported [battery] section, flown in the simulator's pack over the logged current,
    reproduces the fitted model's voltage (the issue: the old section drifted to 0.53 V RMS)."""
    cfg = _pack()
    a = _flight(cfg, 0.9, _profiles(0.1)[0], 0.1)
    fit = fit_battery(a)
    assert float(np.sqrt(np.mean((section_flight(fit) - fit.model) ** 2))) < 1e-3
    x8 = fit_battery(logs.read_log(X8))
    err = section_flight(x8) - x8.model
    assert float(np.sqrt(np.mean(err ** 2))) < 0.01
    assert float(np.max(np.abs(err))) < 0.03


def test_x8_fit_and_its_naive_reference() -> None:
    fit = fit_battery(logs.read_log(X8))
    assert fit.cells == 6 and fit.rest_voltage is not None
    assert 23.5 < fit.rest_voltage < 25.3  # 6S at rest before take-off
    assert 0.01 < fit.resistance < 0.3
    assert fit.rms_holdout < fit.rms_naive_holdout  # beats the naive reference on the tail


@pytest.mark.parametrize("name", ["underpowered.log"])
def test_real_log_predicts_a_later_part_from_a_rest(name: str) -> None:
    """Fit the flights before the last rest, predict the rest of the log from that rest's
    resting voltage: five times better than the naive reference started at the same voltage,
    and within 0.2 V per cell (measured: 0.47 V on 3S; the two hops it is fitted on draw 0.1 A h
    of the 2.3 A h, so the capacity comes from the log's BATT_CAPACITY prior)."""
    log = logs.read_log(GPL / name, need="battery")
    cs = cross_segment(log)
    assert cs is not None
    p = cs.prediction
    assert p.t[0] >= cs.fit.split
    assert p.rms < p.rms_naive / 5
    assert p.rms < 0.2 * cs.fit.cells


def test_rests_and_the_start_must_be_a_rest() -> None:
    t = np.arange(100.0)
    i = np.r_[np.zeros(10), np.full(30, 20.0), np.zeros(20), np.full(40, 20.0)]
    assert rests(t, i) == [(0, 10), (40, 60)]
    cfg = _pack()
    fit = fit_battery(_flight(cfg, 0.9, _profiles(0.1)[0], 0.1))
    with pytest.raises(vdrone.InputError, match="no rest"):
        predict_voltage(fit, _flight(cfg, 0.9, _profiles(0.1)[0], 0.1), start=50.0)


def test_missing_current_is_a_missing_signal_error() -> None:
    with pytest.raises(MissingSignalError, match="battery_current"):
        fit_battery(logs.read_log(DATA / "pyulog-sample_px4_events.ulg"))  # current_a = −1
    with pytest.raises(MissingSignalError, match="battery_voltage"):
        fit_battery(logs.read_log(DATA / "pyulog-sample.ulg"))  # no battery_status
    log = logs.read_log(X8)
    few = logs.Stream(log.streams["battery_voltage"].t[:5], log.streams["battery_voltage"]
                      .values[:5])
    log.streams["battery_voltage"] = few
    with pytest.raises(MissingSignalError, match="at least 20 samples"):
        fit_battery(log)
