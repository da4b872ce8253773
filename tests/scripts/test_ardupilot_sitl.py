"""scripts/ardupilot_sitl.py: its scenario references, its table, and (optional) a real flight.

The real-firmware hover needs ArduCopter SITL: set ``VDRONE_ARDUCOPTER`` to the ``arducopter``
binary and ``VDRONE_ARDUPILOT`` to its source tree (docs/ARDUPILOT_SITL.md §3); otherwise that
test is skipped with a message.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess
import sys
import types

import pytest
import script_loader

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "ardupilot_sitl.py"


def load() -> types.ModuleType:
    return script_loader.load("ardupilot_sitl")


def test_the_circle_reference_is_consistent_and_matches_the_paper_scenario() -> None:
    s = load()
    period = 5.0
    h = 1e-5
    for t in (0.0, 0.7, 3.1):
        p0, v0, _a0 = s.reference("paper", period, t - h)
        p1, v1, _a1 = s.reference("paper", period, t + h)
        _p, v, a = s.reference("paper", period, t)
        for i in range(3):
            assert math.isclose((p1[i] - p0[i]) / (2 * h), v[i], abs_tol=1e-6)
            assert math.isclose((v1[i] - v0[i]) / (2 * h), a[i], abs_tol=1e-6)
    # vd-sim's paper circle (scenario.rs): starts at (0, r, -h), radius 2 m, height 2 m
    assert s.reference("paper", period, 0.0)[0] == [0.0, 2.0, -2.0]
    assert s.reference("hover", period, 9.0)[0] == [0.0, 0.0, -2.0]


def test_the_table_gives_a_verdict_per_metric() -> None:
    s = load()
    doc = {
        "flights": [{"name": "hover", "compensation": True, "rmse_m": {"z": 0.10, "3d": 0.20},
                     "descent_m": {"max": 0.05}}],
        "port": [{"name": "hover", "compensation": True, "rmse_m": {"z": 0.11, "3d": 0.30},
                  "descent_m": {"max": 0.03}}],
    }
    text = s.table(doc)
    lines = [ln for ln in text.splitlines() if ln.startswith("| hover")]
    assert len(lines) == 5
    assert "+10.0 %" in lines[0] and "within 20 %" in lines[0]
    assert "+50.0 %" in lines[1] and "more than 20 %" in lines[1]
    assert "-40.0 %" in lines[2] and "more than 20 %" in lines[2]
    # a firmware flight without its port flight has no verdict, not a made-up one
    doc["port"] = []
    judged = [ln for ln in s.table(doc).splitlines() if ln.startswith("| hover")]
    assert len(judged) == 5 and all("no port figure" in ln for ln in judged)


def test_the_clock_offset_is_recovered_from_the_positions() -> None:
    np = pytest.importorskip("numpy")
    s = load()
    # the plant's log at 100 Hz of physics time, a T = 5 s circle; ArduCopter's estimate at
    # 50 Hz of SITL time, which runs 0.137 s behind the physics
    t = np.arange(0.0, 80.0, 0.01)
    pos = np.asarray([s.reference("paper", 5.0, float(x))[0] for x in t])
    log = {"t": t, "measured_position": pos}
    shift = 0.137
    boot = np.arange(20.0, 70.0, 0.02)
    track = [(float(b), *s.reference("paper", 5.0, float(b + shift))[0]) for b in boot]
    assert abs(s.clock_offset(log, track, 20.0, 45.0) - shift) <= 0.0015


def test_window_metrics_match_the_closed_form() -> None:
    np = pytest.importorskip("numpy")
    s = load()
    # e = (0.3, -0.4, 0) everywhere: RMSE 0.3/0.4/0, norm 0.5
    t = np.linspace(0.0, 1.0, 11)
    ref = np.zeros((11, 3))
    pos = ref + np.asarray([0.3, -0.4, 0.0])
    m = s.window_metrics(t, pos, ref)
    assert m["samples"] == 11
    assert math.isclose(m["x"]["rmse"], 0.3) and math.isclose(m["y"]["mae"], 0.4)
    assert m["z"]["max"] == 0.0 and math.isclose(m["norm"]["rmse"], 0.5)


def test_the_parameters_follow_the_pack() -> None:
    s = load()
    config = {"battery": {"cells": 4, "capacity_ah": 5.0}}
    on = dict(line.split() for line in s.vdrone_params(config, True, {}).splitlines())
    off = dict(line.split() for line in s.vdrone_params(config, False, {"ATC_RAT_RLL_P": 0.2})
               .splitlines())
    assert float(on["MOT_BAT_VOLT_MAX"]) == pytest.approx(16.8)
    assert float(on["MOT_BAT_VOLT_MIN"]) == pytest.approx(13.2)
    assert on["BATT_CAPACITY"] == "5000" and on["FRAME_CLASS"] == "4" and on["FRAME_TYPE"] == "1"
    assert float(off["MOT_BAT_VOLT_MAX"]) == 0.0  # compensation off, as upstream
    assert off["ATC_RAT_RLL_P"] == "0.2"


def test_the_stored_results_regenerate_the_table() -> None:
    results = ROOT / "docs" / "sitl" / "results.json"
    if not results.exists():
        pytest.skip("docs/sitl/results.json not stored yet")
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "table", str(results)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    assert out.startswith("| scenario |")
    doc = json.loads(results.read_text())
    assert doc["flights"], "no firmware flight stored"
    # docs/ARDUPILOT_SITL.md carries exactly the table of the stored runs
    docs = (ROOT / "docs" / "ARDUPILOT_SITL.md").read_text(encoding="utf-8")
    assert load().docs_with_table(docs, doc) == docs, "regenerate: ardupilot_sitl.py table --docs"


def test_a_short_hover_on_the_real_arducopter(tmp_path: pathlib.Path) -> None:
    arducopter = os.environ.get("VDRONE_ARDUCOPTER")
    ardupilot = os.environ.get("VDRONE_ARDUPILOT")
    if not arducopter or not ardupilot:
        pytest.skip(
            "ArduCopter SITL not configured: set VDRONE_ARDUCOPTER (the arducopter binary) and "
            "VDRONE_ARDUPILOT (its source tree) to fly a real-firmware hover "
            "(docs/ARDUPILOT_SITL.md)"
        )
    pytest.importorskip("pymavlink")
    vd_sim = ROOT / "target" / "release" / "vd-sim"
    if not vd_sim.exists():
        pytest.skip("build vd-sim first: cargo build --release -p vd-sim")
    results = tmp_path / "results.json"
    subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "fly",
            str(results),
            "--arducopter",
            arducopter,
            "--ardupilot",
            ardupilot,
            "--vd-sim",
            str(vd_sim),
            "--scenarios",
            "hover",
            "--settle",
            "15",
            "--duration",
            "20",
            "--out",
            str(tmp_path / "runs"),
        ],
        check=True,
        timeout=900,
    )
    flight = json.loads(results.read_text())["flights"][0]
    # ArduCopter holds 2 m on the plant within 0.15 m RMS of the true position (the study's ports
    # hold it within a few mm on this noiseless plant; the firmware flies on its EKF's estimate)
    assert flight["rmse_m"]["z"] < 0.15, flight["rmse_m"]
    assert flight["rmse_m"]["3d"] < 0.3, flight["rmse_m"]
