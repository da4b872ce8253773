"""vdrone.logs, vdrone.replay, vdrone.fit_battery and ``python -m vdrone replay``.

The provided logs (tests/data, see its README) are read and their values checked against the raw
messages read independently with pyulog/pymavlink; ArduPilot DataFlash logs of two ArduCopter
generations are written here through the FMT layout; the replay and the battery fit are checked
on synthetic flights with closed-form answers and against the simulator's own battery."""

from __future__ import annotations

import math
import shutil
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pyulog")
pytest.importorskip("pymavlink")
pytest.importorskip("scipy")

import vdrone
from vdrone import logs
from vdrone.logs import FlightLog, LogWarning, MissingSignalError, TruncatedLogWarning
from vdrone.replay import hover_window

DATA = Path(__file__).parent / "data"
X8 = DATA / "px4-octo-coaxial-01_07_59.px4log"
ULG_OLD = DATA / "pyulog-sample.ulg"
ULG_NEW = DATA / "pyulog-sample_px4_events.ulg"


@pytest.fixture(scope="module")
def x8() -> FlightLog:
    return logs.read_log(X8)


# --- the provided logs ---

def test_x8_units_and_frames(x8: FlightLog) -> None:
    assert x8.format == "PX4 sdlog2"
    assert x8.airframe == 12001  # coaxial octocopter X8
    assert x8.cells == 6
    assert 65 < x8.duration < 75
    assert np.all(np.diff(x8.t) > 0)
    np.testing.assert_allclose(np.linalg.norm(x8.attitude, axis=1), 1.0, atol=1e-9)
    a, b = hover_window(x8)
    hover = (x8.t >= a) & (x8.t <= b)
    f = np.median(x8.specific_force[hover], axis=0)
    assert -10.3 < f[2] < -9.3 and abs(f[0]) < 1.0 and abs(f[1]) < 1.0  # ≈ g along −z_B
    assert np.nanmedian(x8.position[hover, 2]) < -3.0  # NED: up is −z, ~5 m above take-off
    v = x8.battery_voltage
    assert v is not None and 17.0 < np.nanmin(v) and np.nanmax(v) < 25.2  # V, 6S: ≤ 4.2 V/cell
    i = x8.battery_current
    assert i is not None and 15.0 < np.nanmedian(i[hover]) < 40.0  # amperes
    assert 0.3 < np.median(x8.thrust_command[hover]) < 0.6
    assert x8.throttle is not None and x8.throttle.shape[1] == 8


def test_x8_matches_raw_messages(x8: FlightLog) -> None:
    """ATT and ATTC share the sdlog2 frames, so the time base samples ATT exactly: the reader's
    attitude, rates and thrust equal the raw messages (pymavlink read here directly)."""
    from pymavlink import DFReader

    r = DFReader.DFReader_binary(str(X8))
    raw: list[tuple[float, float, float, float, float]] = []
    thrust: list[float] = []
    while True:
        m = r.recv_match(type=["ATT", "ATTC"])
        if m is None:
            break
        if m.get_type() == "ATT":
            raw.append((m.Roll, m.Pitch, m.Yaw, m.RollRate, m.YawRate))
        else:
            thrust.append(m.Thrust)
    r.close()
    raw_a = np.array(raw)
    n = len(x8)
    k = len(raw_a) - n  # the time base drops the leading samples before every stream runs
    assert 0 <= k < 50
    e = x8.euler()
    np.testing.assert_allclose(e[:, 0], raw_a[k:, 0], atol=1e-6)
    np.testing.assert_allclose(e[:, 1], raw_a[k:, 1], atol=1e-6)
    dyaw = np.angle(np.exp(1j * (e[:, 2] - raw_a[k:, 2])))
    np.testing.assert_allclose(dyaw, 0.0, atol=1e-6)
    np.testing.assert_allclose(x8.body_rate[:, 0], raw_a[k:, 3], atol=1e-6)
    np.testing.assert_allclose(x8.body_rate[:, 2], raw_a[k:, 4], atol=1e-6)
    np.testing.assert_allclose(x8.thrust_command, np.array(thrust)[k:], atol=1e-7)


def test_ulog_older_topic_set() -> None:
    log = logs.read_log(ULG_OLD)
    assert log.format == "PX4 ULog (older topic set)"
    assert log.battery_voltage is None and log.hover_thrust_estimate is None
    assert log.torque_command is not None and log.actuator_unit.startswith("µs PWM")
    f = np.median(np.linalg.norm(log.specific_force, axis=1))
    assert 9.3 < f < 10.3  # on the ground: |f| = g
    with pytest.raises(MissingSignalError, match="battery_status") as e:
        vdrone.fit_battery(log)
    assert "fit_battery" in str(e.value)


def test_ulog_current_topic_set_matches_pyulog() -> None:
    from pyulog import ULog

    log = logs.read_log(ULG_NEW)
    assert log.format == "PX4 ULog (current topic set)"
    assert log.airframe == 10017
    assert log.hover_thrust_estimate is not None and log.position_ref is not None
    assert log.battery_voltage is not None and 14.0 < np.nanmedian(log.battery_voltage) < 17.5
    assert log.battery_current is not None and np.all(np.isnan(log.battery_current))  # SITL: −1
    assert log.actuator_unit.startswith("normalised")
    u = ULog(str(ULG_NEW), ["vehicle_thrust_setpoint", "vehicle_attitude"])
    ts = u.get_dataset("vehicle_thrust_setpoint").data
    t0 = log.time_origin
    k = np.searchsorted(ts["timestamp"] * 1e-6, log.t + t0 - 1e-9)
    np.testing.assert_allclose(log.t + t0, ts["timestamp"][k] * 1e-6, atol=1e-9)
    np.testing.assert_allclose(log.thrust_command, -ts["xyz[2]"][k], atol=1e-7)
    att = u.get_dataset("vehicle_attitude").data
    i = len(log) // 2
    qw = np.interp(log.t[i] + t0, att["timestamp"] * 1e-6, att["q[0]"])
    assert abs(log.attitude[i, 0] - qw) < 1e-3


# --- ArduPilot DataFlash written through the FMT layout ---

def _fmt(type_id: int, name: str, fmt: str, columns: str) -> bytes:
    length = 3 + struct.calcsize("<" + "".join(_PY[c] for c in fmt))
    return b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", type_id, length, name.encode(),
                                         fmt.encode(), columns.encode())


# DataFlash format characters → struct codes (pymavlink's table)
_PY = {"Q": "Q", "I": "I", "f": "f", "h": "h", "H": "H", "c": "h", "C": "H", "B": "B",
       "N": "16s", "n": "4s", "Z": "64s", "e": "i", "L": "i"}


class _DataFlash:
    def __init__(self) -> None:
        self.buf = bytearray(b"\xa3\x95\x80" + struct.pack(
            "<BB4s16s64s", 128, 89, b"FMT", b"BBnNZ", b"Type,Length,Name,Format,Columns"))
        self.types: dict[str, tuple[int, str]] = {}

    def define(self, name: str, fmt: str, columns: str) -> None:
        tid = 129 + len(self.types)
        self.types[name] = (tid, fmt)
        self.buf += _fmt(tid, name, fmt, columns)

    def write(self, name: str, *values: Any) -> None:
        tid, fmt = self.types[name]
        vals = [v.encode() if isinstance(v, str) else v for v in values]
        self.buf += bytes([0xA3, 0x95, tid]) + struct.pack(
            "<" + "".join(_PY[c] for c in fmt), *vals)


def _ardupilot_log(path: Path, generation: str) -> dict[str, float]:
    """A 20-s hover at 50 Hz; returns the values it was written with (SI)."""
    rng = np.random.default_rng(3)
    d = _DataFlash()
    truth = {"roll": 1.5, "pitch": -2.0, "yaw": 90.0, "volt": 22.6, "curr": 27.3, "thr": 0.45,
             "pd": -5.0, "vn": 0.2, "pwm": 1450.0, "frame": 1}
    if generation in ("4.x", "3.6"):  # TimeUS; 3.6: no instance fields, NKF1 (EKF2)
        new = generation == "4.x"
        layouts = {  # message → (4.x format, columns), (3.6 format, columns)
            "IMU": (("QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"),
                    ("Qffffff", "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")),
            "CTUN": (("Qfff", "TimeUS,ThI,ThO,ThH"), ("Qff", "TimeUS,ThI,ThO")),
            "BAT": (("QBff", "TimeUS,Inst,Volt,Curr"), ("Qfff", "TimeUS,Volt,VoltR,Curr")),
        }
        d.define("PARM", "QNf", "TimeUS,Name,Value")
        d.define("ATT", "QccccCCCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw")
        for name, pair in layouts.items():
            d.define(name, *pair[0 if new else 1])
        d.define("RCOU", "QHHHH", "TimeUS,C1,C2,C3,C4")
        if new:
            d.define("XKF1", "QBffffff", "TimeUS,C,VN,VE,VD,PN,PE,PD")
        else:
            d.define("NKF1", "Qccfffffff", "TimeUS,Roll,Pitch,VN,VE,VD,dPD,PN,PE,PD")
        for name, value in (("FRAME_CLASS", 1.0), ("MOT_PWM_MIN", 1000.0),
                            ("MOT_PWM_MAX", 2000.0)):
            d.write("PARM", 0, name, value)
    else:  # ArduCopter 3.2: TimeMS, CURR in centivolts/centiamperes, CTUN ThrOut 0–1000, EKF1
        d.define("PARM", "Nf", "Name,Value")
        d.define("ATT", "IccccCC", "TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
        d.define("IMU", "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
        d.define("CTUN", "Ihh", "TimeMS,ThrIn,ThrOut")
        d.define("CURR", "Ihhh", "TimeMS,Volt,Curr,Vcc")
        d.define("RCOU", "IHHHH", "TimeMS,Chan1,Chan2,Chan3,Chan4")
        d.define("EKF1", "Iffffff", "TimeMS,VN,VE,VD,PN,PE,PD")
        d.write("PARM", "FRAME", 1.0)
        d.write("PARM", "RC3_MIN", 1000.0)
        d.write("PARM", "RC3_MAX", 2000.0)
    for k in range(1000):
        t = 5.0 + 0.02 * k
        acc = np.array([0.0, 0.0, -9.81]) + 0.05 * rng.standard_normal(3)
        gyr = 0.01 * rng.standard_normal(3)
        cd = [round(100 * truth["roll"]), round(100 * truth["pitch"]), round(100 * truth["yaw"])]
        if generation == "4.x":
            ts = round(t * 1e6)
            d.write("ATT", ts, cd[0], cd[0], cd[1], cd[1], cd[2], cd[2], 0, 0)
            d.write("IMU", ts, 0, *gyr, *acc)
            d.write("IMU", ts, 1, 9.0, 9.0, 9.0, 0.0, 0.0, 0.0)  # second IMU: ignored
            d.write("CTUN", ts, 0.45, truth["thr"], 0.44)
            d.write("BAT", ts, 0, truth["volt"], truth["curr"])
            d.write("RCOU", ts, *[int(truth["pwm"])] * 4)
            d.write("XKF1", ts, 0, truth["vn"], 0.0, 0.0, 0.0, 0.0, truth["pd"])
            d.write("XKF1", ts, 1, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0)  # second EKF core: ignored
        elif generation == "3.6":
            ts = round(t * 1e6)
            d.write("ATT", ts, cd[0], cd[0], cd[1], cd[1], cd[2], cd[2], 0, 0)
            d.write("IMU", ts, *gyr, *acc)
            d.write("CTUN", ts, 0.45, truth["thr"])
            d.write("BAT", ts, truth["volt"], truth["volt"] + 0.5, truth["curr"])
            d.write("RCOU", ts, *[int(truth["pwm"])] * 4)
            d.write("NKF1", ts, cd[0], cd[1], truth["vn"], 0.0, 0.0, 0.0, 0.0, 0.0, truth["pd"])
        else:
            ts = round(t * 1e3)
            d.write("ATT", ts, cd[0], cd[0], cd[1], cd[1], cd[2], cd[2])
            d.write("IMU", ts, *gyr, *acc)
            d.write("CTUN", ts, 450, round(1000 * truth["thr"]))
            d.write("CURR", ts, round(100 * truth["volt"]), round(100 * truth["curr"]), 5000)
            d.write("RCOU", ts, *[int(truth["pwm"])] * 4)
            d.write("EKF1", ts, truth["vn"], 0.0, 0.0, 0.0, 0.0, truth["pd"])
    path.write_bytes(bytes(d.buf))
    return truth


@pytest.mark.parametrize("generation", ["4.x", "3.6", "3.2"])
def test_ardupilot_dataflash(tmp_path: Path, generation: str) -> None:
    path = tmp_path / f"copter-{generation}.bin"
    truth = _ardupilot_log(path, generation)
    log = logs.read_log(path)
    assert log.format == "ArduPilot DataFlash"
    assert log.airframe == truth["frame"]
    assert len(log) > 900 and abs(log.duration - 19.98) < 0.05
    np.testing.assert_allclose(np.median(log.specific_force, axis=0), [0, 0, -9.81], atol=0.02)
    e = log.euler()
    np.testing.assert_allclose(np.degrees(e[len(log) // 2]),
                               [truth["roll"], truth["pitch"], truth["yaw"]], atol=1e-6)
    assert log.battery_voltage is not None and log.battery_current is not None
    np.testing.assert_allclose(log.battery_voltage, truth["volt"], atol=1e-5)  # volts
    np.testing.assert_allclose(log.battery_current, truth["curr"], atol=1e-5)  # amperes
    np.testing.assert_allclose(log.thrust_command, truth["thr"], atol=1e-6)
    np.testing.assert_allclose(log.velocity[:, 0], truth["vn"], atol=1e-6)  # EKF core 0 only
    np.testing.assert_allclose(log.position[:, 2], truth["pd"], atol=1e-6)  # NED down
    assert np.max(np.abs(log.body_rate)) < 0.1  # instance 0 of IMU only
    assert log.throttle is not None and log.throttle.shape[1] == 4  # FRAME_CLASS 1: quad
    np.testing.assert_allclose(log.throttle, 0.45, atol=1e-9)
    if generation == "4.x":
        assert log.hover_thrust_estimate is not None
        np.testing.assert_allclose(log.hover_thrust_estimate, 0.44, atol=1e-6)


def test_ardupilot_missing_velocity(tmp_path: Path) -> None:
    d = _DataFlash()
    d.define("ATT", "QccccCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    d.define("CTUN", "Qf", "TimeUS,ThO")
    for k in range(10):
        d.write("ATT", k * 1000, 0, 0, 0, 0, 0, 0)
        d.write("CTUN", k * 1000, 0.4)
    path = tmp_path / "no-ekf.bin"
    path.write_bytes(bytes(d.buf))
    with pytest.raises(MissingSignalError, match=r"XKF1.*NKF1|IMU"):
        logs.read_log(path)


# --- bad files ---

def test_unknown_and_empty_files(tmp_path: Path) -> None:
    p = tmp_path / "notes.txt"
    p.write_text("not a flight log\n")
    with pytest.raises(vdrone.LogError, match="unknown log format") as e:
        logs.read_log(p)
    assert str(p) in str(e.value)
    empty = tmp_path / "empty.ulg"
    empty.write_bytes(b"")
    with pytest.raises(vdrone.LogError, match="empty file"):
        logs.read_log(empty)
    with pytest.raises(FileNotFoundError):
        logs.read_log(tmp_path / "missing.bin")
    with pytest.raises(vdrone.LogError, match="not a regular file"):
        logs.read_log(tmp_path)


def test_broken_ulog_header(tmp_path: Path) -> None:
    p = tmp_path / "head.ulg"
    p.write_bytes(ULG_NEW.read_bytes()[:12])
    with pytest.raises(vdrone.LogError, match="not a readable ULog"):
        logs.read_log(p)


@pytest.mark.parametrize("src", [X8, ULG_NEW])
def test_truncated_mid_message(tmp_path: Path, src: Path) -> None:
    data = src.read_bytes()
    p = tmp_path / ("cut" + src.suffix)
    p.write_bytes(data[: int(len(data) * 0.7) + 1])
    with pytest.warns(TruncatedLogWarning, match="truncated"):
        log = logs.read_log(p)
    full = logs.read_log(src)
    assert 0.4 * full.duration < log.duration < 0.9 * full.duration
    n = len(log)
    np.testing.assert_array_equal(log.thrust_command[: n - 5], full.thrust_command[: n - 5])


def test_corrupt_bytes_are_skipped_with_a_warning(tmp_path: Path) -> None:
    data = bytearray(X8.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 500] = b"\xff" * 500
    p = tmp_path / "corrupt.px4log"
    p.write_bytes(bytes(data))
    with pytest.warns(LogWarning, match="corrupt data"):
        log = logs.read_log(p)
    assert log.duration > 60


# --- replay: a synthetic hover with a known loss ---

def _synthetic_hover(n: int = 6000, dt: float = 0.01) -> tuple[FlightLog, np.ndarray]:
    """Hover at constant attitude: the effectiveness falls linearly by 6 % over 60 s, the
    controller raises the command to hold m g, the voltage sags as √ε (so (V/V₀)² = ε)."""
    t = np.arange(n) * dt
    eps = 1.0 - 0.06 * t / t[-1]
    thrust = 0.4 / eps
    yaw = 0.3
    q = np.tile([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)], (n, 1))
    spec = np.tile([0.0, 0.0, -9.81], (n, 1))
    z = np.zeros((n, 3))
    pos = np.tile([0.0, 0.0, -5.0], (n, 1))
    pos[:100, 2] = 0.0  # the first second on the ground (the take-off reference)
    volt = 24.0 * np.sqrt(eps)
    log = FlightLog(path="synthetic", format="synthetic", t=t, attitude=q, body_rate=z.copy(),
                    specific_force=spec, velocity=z.copy(), position=pos,
                    thrust_command=thrust, battery_voltage=volt, battery_current=np.full(n, 20.0))
    return log, eps


def test_replay_recovers_a_known_effectiveness_loss() -> None:
    log, eps = _synthetic_hover()
    r = vdrone.replay(log, window=(5.0, 59.0))
    end = r.t >= r.t[-1] - r.reference
    ref = r.t <= r.t[0] + r.reference
    truth = eps[r.indices] / np.mean(eps[r.indices][ref])
    np.testing.assert_allclose(r.effectiveness_measured, truth, rtol=1e-12)
    assert r.effectiveness_voltage is not None
    np.testing.assert_allclose(r.effectiveness_voltage, eps[r.indices] / np.mean(
        eps[r.indices][ref]), rtol=2e-3)  # (V/V₀)² with V₀ the mean voltage, not (mean V)²
    # the observers follow a ramp with the first-order lag of λ = 1/s: error ≤ ramp rate / λ
    lag = 0.06 / 60 * 1.0 + 1e-3
    for e in (r.effectiveness_vdo, r.effectiveness_ndo):
        np.testing.assert_allclose(np.mean(e[end]), np.mean(truth[end]), atol=lag)
    assert r.summary["correlation_vdo_voltage"] > 0.99
    assert abs(r.summary["slope_vdo_voltage"] - 1.0) < 0.05


def test_replay_in_newtons_with_a_vehicle(tmp_path: Path) -> None:
    log, _ = _synthetic_hover()
    toml = tmp_path / "vehicle.toml"
    toml.write_text("[vehicle]\nmass = 3.5\n")
    r = vdrone.replay(log, vehicle=toml, window=(5.0, 59.0))
    tmax = vdrone.HoverThrustEstimator(vdrone.Config.from_file(toml)).thrust_max
    assert r.unit == "N" and r.mass == 3.5 and r.thrust_max == tmax
    # produced thrust is m g, so the lift loss is f − m g with f = T T_max (lagged by 1/λ)
    truth = log.thrust_command[r.indices] * tmax - 3.5 * 9.81
    end = r.t >= r.t[-1] - 1.0
    np.testing.assert_allclose(np.mean(r.lift_loss_vdo[end]), np.mean(truth[end]),
                               atol=0.06 / 60 * 0.4 / 0.94**2 * tmax * 1.2 + 0.01)
    with pytest.raises(vdrone.InputError, match="no such TOML"):
        vdrone.replay(log, vehicle=tmp_path / "nope.toml", window=(5.0, 59.0))


def test_replay_uses_vd_core_observers(x8: FlightLog) -> None:
    r = vdrone.replay(x8)
    a, b = r.window
    assert b - a > 20 and 5 < a and b < 70
    idx = r.indices
    dt = np.diff(r.t, prepend=r.t[0] - (r.t[1] - r.t[0]))
    df0 = float(np.mean((r.applied_thrust - (-x8.specific_force[idx, 2]))[r.t <= a + 5.0]))
    own = vdrone.VDO(None, df0, mass=1.0, gravity=9.81).run(
        x8.velocity[idx], x8.attitude[idx], x8.body_rate[idx], r.applied_thrust, dt)
    np.testing.assert_array_equal(r.lift_loss_vdo, own)


def test_hover_window_needs_a_hover(x8: FlightLog) -> None:
    with pytest.raises(vdrone.LogError, match="no hover of at least"):
        hover_window(x8, min_duration=200.0)


# --- battery fit ---

def test_fit_recovers_the_simulators_pack() -> None:
    """Discharge the simulator's own pack (vd-sim through the wheel, with the fit's OCV table
    and no SoC/temperature dependence of R₀) with a stepped current from rest, then fit: the
    pack's parameters come back, SoC₀ from the resting voltage."""
    from vdrone.battery_fit import OCV_TABLE

    cfg = vdrone.preset()
    cfg["battery.r0_temperature_coefficient"] = 0.0
    cfg["battery.r0_rise_at_empty"] = 0.0
    cfg["battery.ocv_table"] = [list(map(float, p)) for p in OCV_TABLE]
    cfg["battery.soc0"] = 0.9
    cfg["battery.capacity_ah"] = 3.0
    bat = vdrone.Battery(cfg)
    dt = 0.05
    rng = np.random.default_rng(1)
    levels = np.concatenate([[0.0] * 5, rng.uniform(10, 45, 100)])
    current = np.repeat(levels, int(2.0 / dt))
    d = bat.discharge(current, dt)
    log = FlightLog(path="sim", format="synthetic", t=d["t"], attitude=np.zeros((1, 4)),
                    body_rate=np.zeros((1, 3)), specific_force=np.zeros((1, 3)),
                    velocity=np.zeros((1, 3)), position=np.zeros((1, 3)),
                    thrust_command=np.zeros(1), params={"BAT_N_CELLS": 6})
    log.streams["battery_voltage"] = logs.Stream(d["t"], d["voltage"])
    log.streams["battery_current"] = logs.Stream(d["t"], d["current"])
    fit = vdrone.fit_battery(log, holdout=0.25)
    b = cfg["battery"]
    n = b["cells"]
    assert fit.soc0 == pytest.approx(0.9, abs=0.005)
    assert fit.r0 == pytest.approx(n * b["r0_per_cell"] + b["wire_resistance"], rel=0.02)
    rc = b["rc_branches"][0]
    assert fit.r1 == pytest.approx(n * rc["r"], rel=0.05)
    assert fit.tau == pytest.approx(rc["r"] * rc["c"], rel=0.05)
    assert fit.capacity_ah == pytest.approx(3.0, rel=0.03)
    assert fit.rms_holdout < 0.01
    section = fit.battery_section(cfg)
    assert section["capacity_ah"] == pytest.approx(3.0, rel=0.03)
    assert section["soc0"] == pytest.approx(0.9, abs=0.005)
    # the section flies: the simulator's pack with it reproduces the fitted model's voltage
    again = vdrone.Battery(fit.config(cfg)).discharge(current, dt)
    np.testing.assert_allclose(again["voltage"], fit.model, atol=0.02)


def test_fit_on_the_x8(x8: FlightLog) -> None:
    fit = vdrone.fit_battery(x8)
    assert fit.cells == 6
    assert 0.01 < fit.resistance < 0.3  # Ω, a 6S pack at ~27 A sagging ~1.5 V
    assert fit.rms_holdout < 0.3
    assert fit.split > 45
    cfg = fit.config()
    assert cfg["battery"]["cells"] == 6
    with pytest.raises(vdrone.InputError, match="holdout"):
        vdrone.fit_battery(x8, holdout=0.9)


# --- MCAP ---

def _layout(path: Path) -> set[tuple[str, str, str, str]]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
    assert s is not None
    return {(c.topic, c.message_encoding, s.schemas[c.schema_id].name,
             s.schemas[c.schema_id].encoding) for c in s.channels.values()}


def test_to_mcap_has_the_simulators_layout(tmp_path: Path, x8: FlightLog) -> None:
    sim = tmp_path / "sim.mcap"
    vdrone.simulate("paper", controller="vdo", duration=0.5, mcap=sim)
    r = vdrone.replay(x8, vehicle="paper")
    real = tmp_path / "real.mcap"
    logs.to_mcap(x8, real, r)
    assert _layout(real) == _layout(sim)
    f = vdrone.read_mcap(real)
    assert f.controller == "real-flight" and len(f) == len(x8)
    np.testing.assert_array_equal(f.t, x8.t)
    np.testing.assert_array_equal(f.attitude, x8.attitude)
    assert x8.battery_voltage is not None
    np.testing.assert_array_equal(f.battery_voltage, x8.battery_voltage)
    np.testing.assert_array_equal(f.lift_loss_estimate[r.indices], r.lift_loss_vdo)
    assert np.all(np.isnan(f.lift_loss))  # the true lift loss is not measurable
    assert not any(p.name.startswith(".vdrone-") for p in tmp_path.iterdir())
    link = tmp_path / "link.mcap"
    link.symlink_to(sim)
    with pytest.raises(vdrone.InputError, match="a symlink is there"):
        logs.to_mcap(x8, link, r)


# --- CLI ---

def test_cli_replay(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from vdrone.__main__ import main

    log = tmp_path / "x8.px4log"
    shutil.copy(X8, log)
    out = tmp_path / "out"
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text("[vehicle]\nmass = 4.0\n")
    assert main(["replay", str(log), "--out", str(out), "--mcap", "--no-progress",
                 "--vehicle", str(vehicle), "--compare", "12"]) == 0
    md = (out / "report.md").read_text()
    assert "### Fitted pack" in md and "### Lift loss" in md and "unit N." in md
    assert "#### Parameters to set" in md and "BAT1_R_INTERNAL" in md
    assert "Table II with the fitted pack" in md and "vd-sim — report_battery" in md
    for name in ("battery", "thrust", "lift_loss", "battery_fit"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000
    cfg = vdrone.Config.from_file(out / "figures" / "report_battery.toml")
    assert cfg["battery"]["cells"] == 6
    assert (out / "figures" / "report.json").is_file()
    flown = vdrone.read_mcap(out / "report.mcap")
    assert len(flown) > 1000 and flown.config["vehicle"]["mass"] == 4.0
    assert np.count_nonzero(np.isfinite(flown.lift_loss_estimate)) > 1000  # newtons: written
    (out / "report.md").unlink()
    (out / "report.md").symlink_to(tmp_path / "elsewhere.md")
    assert main(["replay", str(log), "--out", str(out), "--no-progress"]) == 2
    assert not (tmp_path / "elsewhere.md").exists()
    assert "expected a path where nothing exists yet" in capsys.readouterr().err
    bad = tmp_path / "bad.bin"
    bad.write_bytes(b"\x00" * 100)
    assert main(["replay", str(bad), "--out", str(tmp_path / "out2"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "unknown log format" in err[0]


def test_thevenin_voltage_against_the_plain_recursion() -> None:
    """The block-wise closed form equals the sample-by-sample exact RC update, for time constants
    from well below to well above the sample step."""
    from vdrone.battery_fit import thevenin_voltage

    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.008, 0.016, 3000))
    current = rng.uniform(0.0, 40.0, t.size)
    dt = np.diff(t, prepend=t[0])
    for tau in (0.05, 1.0, 35.0, 300.0):
        v1, out = 0.03 * current[0], np.empty(t.size)
        for i in range(t.size):
            a = math.exp(-dt[i] / tau)
            v1 = a * v1 + 0.03 * (1 - a) * current[i]
            out[i] = 24.0 - 1.5 * np.sum(current[: i + 1] * dt[: i + 1]) / 3600 \
                - 0.05 * current[i] - v1
        np.testing.assert_allclose(thevenin_voltage(t, current, 24.0, 1.5, 0.05, 0.03, tau),
                                   out, atol=1e-9)
