"""The log readers on real and hostile files: DataFlash text logs of three ArduCopter generations,
the shipped GPL ArduPilot logs (tests/data/ardupilot-gpl), the hostile reproducers
(tests/data/hostile) and random mutations of every shipped log."""

from __future__ import annotations

import contextlib
import signal
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyulog")
pytest.importorskip("pymavlink")
hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import vdrone  # noqa: E402
from vdrone import logs  # noqa: E402
from vdrone.logs import FlightLog, LogWarning, MissingSignalError  # noqa: E402

DATA = Path(__file__).parent / "data"
GPL = DATA / "ardupilot-gpl"
HOSTILE = DATA / "hostile"
#: name → (cells, firmware, time source word)
SHIPPED = {
    "underpowered.log": (3, "ArduCopter V3.0.1", "CurrTot"),
    "robert_lefebvre_octo_PM.log": (4, "ArduCopter V3.0.1 (5c6503e2)", "carry a time"),
    "mechanical_fail.log": (4, "ArduCopter V3.1 (5c6503e2)", "carry a time"),
}
ALL_LOGS = [GPL / n for n in SHIPPED] + [DATA / "px4-octo-coaxial-01_07_59.px4log",
                                         DATA / "pyulog-sample.ulg",
                                         DATA / "pyulog-sample_px4_events.ulg"]
SECONDS = 20  # a reader that takes longer than this on a file of < 1.1 MB is taken as hung


@contextlib.contextmanager
def _bounded(seconds: int = SECONDS) -> Iterator[None]:
    """Fail (not wait) if the block takes longer than ``seconds``: a hang is a failure."""
    def fire(_sig: int, _frame: object) -> None:
        raise TimeoutError(f"the reader did not finish within {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _raw_curr(path: Path) -> np.ndarray:
    """``CURR`` Volt, Curr, CurrTot straight from the text (centivolts, centiamperes, mA h)."""
    rows = [line.split(",") for line in path.read_text().splitlines()
            if line.startswith("CURR,")]
    return np.array([[float(r[3]), float(r[4]), float(r[6])] for r in rows])


# --- the shipped ArduPilot text logs (ArduCopter 3.0.1 and 3.1) ---

@pytest.mark.parametrize("name", list(SHIPPED))
def test_shipped_ardupilot_logs_units(name: str) -> None:
    cells, firmware, time_word = SHIPPED[name]
    path = GPL / name
    with pytest.raises(MissingSignalError, match=r"`body_rate`.*`IMU`"):
        logs.read_log(path)  # no IMU messages: not a flight log for the observers
    with _bounded():
        log = logs.read_log(path, need="battery")
    assert log.format == "ArduPilot DataFlash text"
    assert log.firmware == firmware
    assert time_word in log.sources["time"]
    assert log.sources["reader"] == "vdrone's text reader"  # pymavlink cannot time 3.0/3.1
    assert "specific_force" in log.missing and np.all(np.isnan(log.specific_force))
    v = log.streams["battery_voltage"]
    i = log.streams["battery_current"]
    raw = _raw_curr(path)
    # CURR Volt/Curr are int16 centivolts/centiamperes (FMT `h`), CurrTot mA h
    np.testing.assert_allclose(v.values, raw[:, 0] / 100)
    np.testing.assert_allclose(i.values, raw[:, 1] / 100)
    assert 2.8 * cells < v.values.min() and v.values.max() < 4.25 * cells  # loaded … at rest
    assert np.all(i.values >= 0) and i.values.max() > 20.0
    assert np.all(np.diff(v.t) > 0)
    # the time base against the charge counter: ∫ I dt = ΔCurrTot within 15 % (the current is
    # sampled every 1–2 s and held: the octocopter's, sampled every 2 s, is 12 % off)
    dt = np.diff(i.t)
    drawn = np.sum(i.values[1:] * dt) / 3.6  # mA h
    assert drawn == pytest.approx(raw[-1, 2] - raw[0, 2], rel=0.15)


def test_underpowered_curr_period_from_the_charge_counter() -> None:
    log = logs.read_log(GPL / "underpowered.log", need="battery")
    dt = np.diff(log.streams["battery_voltage"].t)
    assert np.allclose(dt, dt[0]) and 0.95 < dt[0] < 1.05  # ≈ 1 Hz CURR of ArduCopter 3.0


# --- text logs of the timed generations, written here ---

def _text_log(path: Path, generation: str, *, damage_at: int | None = None) -> None:
    """A 20-s ArduCopter text log at 50 Hz: 4.x (TimeUS, BAT floats, XKF1) or 3.2 (TimeMS,
    CURR centivolts/centiamperes, EKF1); hover at 5 m, 22.6 V, 27.3 A."""
    lines = ["ArduCopter V4.3.0" if generation == "4.x" else "ArduCopter V3.2.1"]
    if generation == "4.x":
        fmts = [("PARM", "QNf", "TimeUS,Name,Value"), ("ATT", "QccccCCCC",
                 "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw"),
                ("IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"),
                ("CTUN", "Qfff", "TimeUS,ThI,ThO,ThH"), ("BAT", "QBfff",
                 "TimeUS,Inst,Volt,Curr,CurrTot"),
                ("XKF1", "QBffffff", "TimeUS,C,VN,VE,VD,PN,PE,PD")]
    else:
        fmts = [("PARM", "Nf", "Name,Value"), ("ATT", "IccccCC",
                 "TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw"),
                ("IMU", "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"),
                ("CTUN", "Ihh", "TimeMS,ThrIn,ThrOut"), ("CURR", "Ihhhf",
                 "TimeMS,Volt,Curr,Vcc,CurrTot"),
                ("EKF1", "Iffffff", "TimeMS,VN,VE,VD,PN,PE,PD")]
    lines.append("FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns")
    for k, (name, fmt, cols) in enumerate(fmts):
        lines.append(f"FMT, {129 + k}, 0, {name}, {fmt}, {cols}")
    new = generation == "4.x"
    lines.append("PARM, 0, FRAME_CLASS, 1" if new else "PARM, FRAME, 1")
    for k in range(1000):
        t = 1.0 + 0.02 * k
        ts = f"{int(t * 1e6)}" if new else f"{int(t * 1e3)}"
        lines.append(f"ATT, {ts}, 0, 1.5, 0, -2.0, 90, 90" + (", 0, 0" if new else ""))
        lines.append(f"IMU, {ts}, " + ("0, " if new else "") + "0.01, 0, 0, 0.1, 0, -9.81")
        lines.append(f"CTUN, {ts}, 0.45, 0.45, 0.44" if new else f"CTUN, {ts}, 450, 450")
        if new:
            lines.append(f"BAT, {ts}, 0, 22.6, 27.3, {27.3 * t / 3.6:.3f}")
            lines.append(f"XKF1, {ts}, 0, 0.2, 0, 0, 1, 2, -5")
        else:
            lines.append(f"CURR, {ts}, 2260, 2730, 5000, {27.3 * t / 3.6:.3f}")
            lines.append(f"EKF1, {ts}, 0.2, 0, 0, 1, 2, -5")
    if damage_at is not None:
        lines.insert(damage_at, "ATT, 12x, 0, garbage")
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("generation", ["4.x", "3.2"])
def test_text_log_generations(tmp_path: Path, generation: str) -> None:
    p = tmp_path / "flight.log"
    _text_log(p, generation)
    log = logs.read_log(p)
    assert log.format == "ArduPilot DataFlash text"
    assert log.sources["reader"] == "pymavlink DFReader_text"
    assert log.firmware.startswith("ArduCopter V4" if generation == "4.x" else "ArduCopter V3.2")
    assert log.battery_voltage is not None and log.battery_current is not None
    np.testing.assert_allclose(log.battery_voltage, 22.6, rtol=1e-6)  # V from V or cV
    np.testing.assert_allclose(log.battery_current, 27.3, rtol=1e-6)  # A from A or cA
    np.testing.assert_allclose(log.thrust_command, 0.45, rtol=1e-6)  # ThO or ThrOut/1000
    np.testing.assert_allclose(np.degrees(log.euler()[:, 0]), 1.5, atol=1e-6)
    np.testing.assert_allclose(log.position[:, 2], -5.0)
    np.testing.assert_allclose(log.duration, 19.98, atol=1e-6)
    assert log.params["FRAME_CLASS" if generation == "4.x" else "FRAME"] == 1.0


def test_text_log_with_a_damaged_line_reads_up_to_it(tmp_path: Path) -> None:
    p = tmp_path / "flight.log"
    _text_log(p, "4.x", damage_at=2000)
    with pytest.warns(LogWarning, match="damaged line 2001"):
        log = logs.read_log(p)
    assert log.sources["reader"] == "vdrone's text reader"
    assert 5.0 < log.duration < 8.5  # the first ~2000 lines of 6000 (5 messages per 20 ms)
    np.testing.assert_allclose(log.battery_voltage, 22.6)


# --- hostile files (issue 26) ---

@pytest.mark.parametrize("name", ["fmt_len0.bin", "ulog_hang_min.ulg", "param.ulg",
                                  "badchar.bin"])
def test_hostile_reproducers_give_one_log_error(name: str) -> None:
    path = HOSTILE / name
    with _bounded(), pytest.raises(vdrone.LogError) as e:
        logs.read_log(path)
    assert type(e.value) in (vdrone.LogError, MissingSignalError)
    assert str(path) in str(e.value)


def test_text_file_that_is_not_a_log(tmp_path: Path) -> None:
    p = tmp_path / "notes.log"
    p.write_text("FMT, this is not, a log\nhello\n")
    with pytest.raises(vdrone.LogError, match=str(p)):
        logs.read_log(p)
    q = tmp_path / "binary.log"
    q.write_bytes(b"FMT, " + bytes(range(256)) * 4)
    with pytest.raises(vdrone.LogError, match=str(q)):
        logs.read_log(q)


def _mutate(data: bytes, kind: str, where: float, value: int) -> bytes:
    i = int(where * (len(data) - 1))
    if kind == "truncate":
        return data[:i]
    if kind == "flip":
        return data[:i] + bytes([data[i] ^ (1 << (value % 8))]) + data[i + 1:]
    return data[:i] + bytes([value % 256]) * (1 + value % 7) + data[i:]


@pytest.mark.parametrize("src", ALL_LOGS, ids=lambda p: p.name)
@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture,
                                 HealthCheck.too_slow])
@given(kind=st.sampled_from(["truncate", "flip", "insert"]),
       where=st.floats(0.0, 1.0), value=st.integers(0, 2**16))
def test_mutated_logs_end_in_a_log_or_a_log_error(tmp_path: Path, src: Path, kind: str,
                                                  where: float, value: int) -> None:
    """Random truncations, bit flips and inserted bytes of every shipped log: each ends in a
    FlightLog or a LogError, within SECONDS. The 1-MB px4log is mutated in its first 256 kB (a
    log truncated there, 20 s of flight: the whole file takes ~10 s to read on a loaded host)."""
    p = tmp_path / f"mutated{src.suffix}"
    data = src.read_bytes()
    if src.suffix == ".px4log":
        data = data[:256 * 1024]
    p.write_bytes(_mutate(data, kind, where, value))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LogWarning)
        with _bounded():
            try:
                out = logs.read_log(p, need="battery")
            except vdrone.LogError as e:
                assert str(p) in str(e)
                return
    assert isinstance(out, FlightLog)


def test_multi_log_report(tmp_path: Path) -> None:
    """``python -m vdrone replay LOG1 LOG2``: one report, a table row per log, a section per log
    with its figures and [battery] file; the battery-only logs say why there is no lift loss."""
    import json

    from vdrone.__main__ import main

    out = tmp_path / "out"
    paths = [GPL / "underpowered.log", GPL / "mechanical_fail.log"]
    assert main(["replay", *map(str, paths), "--out", str(out), "--no-progress"]) == 0
    md = (out / "report.md").read_text()
    assert md.startswith("# Real flights")
    rows = [line for line in md.splitlines() if line.startswith("| `")]
    assert [r.split(" | ")[0] for r in rows] == ["| `underpowered.log`", "| `mechanical_fail.log`"]
    assert md.count("### Fitted pack") == 2 and "No lift-loss replay: the log has no" in md
    assert "RMS cross-segment (V): model / naive" in md  # underpowered lands and takes off again
    summary = json.loads((out / "figures" / "report.json").read_text())
    assert [s["log"] for s in summary["logs"]] == ["underpowered.log", "mechanical_fail.log"]
    assert summary["logs"][0]["cross_segment"]["rms_v"] < summary["logs"][0]["cross_segment"][
        "rms_naive_v"]
    for name in ("underpowered", "mechanical_fail"):
        assert (out / "figures" / name / "battery_fit.png").stat().st_size > 1000
        cfg = vdrone.Config.from_file(out / "figures" / f"report_{name}_battery.toml")
        assert cfg["battery"]["cells"] in (3, 4)
