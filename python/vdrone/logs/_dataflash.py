"""The self-describing FMT layout (``0xA3 0x95 <type>`` messages described by ``FMT`` messages)
through pymavlink's ``DFReader_binary``: PX4 sdlog2 (``.px4log``) and ArduPilot DataFlash
(``.bin``).

PX4 sdlog2 (firmware 1.0–1.5, before ULog): one ``TIME`` (``StartTime``, µs since boot) starts each
logging frame and times the messages after it; ``ATT`` (Roll/Pitch/Yaw rad, rates rad/s; ``qw…qz``
when filled in), ``ATTC`` (normalised torque and thrust set-points), ``IMU`` (m/s², rad/s),
``LPOS`` (NED m, m/s), ``LPSP`` (set-point), ``BATT`` (``V`` volts, ``C`` amperes), ``OUT0``
(PWM µs).

ArduPilot (ArduCopter 3.2 → 4.x): every message carries ``TimeUS`` (3.3+) or ``TimeMS``
(3.2).
``ATT`` Roll/Pitch/Yaw in degrees (centidegree ``c``/``C`` fields are scaled by pymavlink);
``IMU`` instance 0 (``I`` field in 4.x); ``CTUN`` ``ThO`` (0–1 float, 3.3+) or ``ThrOut``
(0–1000 integer, 3.2), ``ThH`` hover throttle (4.x); ``BAT`` ``Volt``/``Curr`` (floats, 3.5+;
instance 0) or ``CURR`` ``Volt``/``Curr`` (centivolts/centiamperes as int16 in 3.2–3.4, floats in
later ``CURR``); ``XKF1`` (EKF3, 4.x) or ``NKF1`` (EKF2, 3.5–4.0) or ``EKF1`` (EKF1, 3.2–3.4) core 0
for NED velocity/position, ``POS`` (lat/lon/alt, flat-earth around the first fix) as the position
fall-back; ``RATE`` ``ROut``/``POut``/``YOut`` (normalised); ``RCOU`` ``C1…`` (4.x) or
``Chan1…`` (3.x) PWM µs; ``PARM`` parameters; airframe ``FRAME_CLASS`` (4.x) or ``FRAME`` (3.x).

Generations covered by the tests (logs written there through the FMT layout, since no ArduPilot
log ships with vdrone): 4.x (instance fields ``I``/``Inst``/``C``, ``XKF1``, ``CTUN`` ``ThH``),
3.5–4.0 (``TimeUS``, ``BAT`` floats, ``NKF1``, ``RCOU`` ``C1…``) and 3.2 (``TimeMS``, ``CURR``
centivolts/centiamperes, ``CTUN`` ``ThrOut`` 0–1000, ``EKF1``, ``RCOU`` ``Chan1…``). Not read:
``POS`` altitude frames other than AMSL, ``BAT`` instances other than 0, EKF cores other than 0.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import struct
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np

from .._optional import require
from .._vdrone import LogError
from ._flightlog import (
    FlightLog,
    Stream,
    assemble,
    euler_to_quat,
    numeric_params,
    sorted_stream,
)

DATAFLASH_MAGIC = b"\xa3\x95"

_INSTANCE_FIELDS = ("I", "Inst", "Instance", "C", "Core")
_EARTH_RADIUS = 6378137.0  # m, WGS-84 equatorial


def _instance(m: Any) -> int:
    for f in _INSTANCE_FIELDS:
        v = getattr(m, f, None)
        if isinstance(v, int | float):
            return int(v)
    return 0


def _fmt_char(reader: Any, msg: str, column: str) -> str:
    """The FMT format character of ``msg.column`` (``""`` if unknown)."""
    for f in reader.formats.values():
        if f.name == msg and column in f.columns:
            return str(f.format[f.columns.index(column)])
    return ""


def read_dataflash(path: str, progress: bool = False, need: str = "flight") -> FlightLog:
    """Read a PX4 sdlog2 or ArduPilot DataFlash log (see the module doc); ``progress``: a tqdm
    bar over the file (pymavlink's indexing, then the messages read); ``need``: see
    :func:`vdrone.logs.read_log`."""
    require("pymavlink", "logs", "reading a DataFlash or px4log file")
    from pymavlink import DFReader

    bar = None
    bar_file = None
    if progress:  # on a duplicate of fd 2, which is silenced while pymavlink runs
        require("tqdm", "logs", "a progress bar (progress=True)")
        from tqdm.auto import tqdm

        sys.stderr.flush()
        bar_file = os.fdopen(os.dup(2), "w")
        bar = tqdm(total=200, desc=os.path.basename(path), unit="%", leave=False,
                   file=bar_file)

    def advance(pct: int) -> None:
        if bar is not None:
            bar.update(max(0, pct - bar.n))

    warnings = _scan(path)
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out), quiet_stderr():
            reader = DFReader.DFReader_binary(path, zero_time_base=False,
                                              progress_callback=advance if bar else None)
            reader.vdrone_progress = (lambda f: advance(100 + int(100 * f))) if bar else None
            try:
                names = {f.name for f in reader.formats.values()}
                if {"ATTC", "LPOS"} & names or ("TIME" in names and "StartTime" in _columns(
                        reader, "TIME")):
                    return _px4(path, reader, warnings, need)
                return _ardupilot(path, reader, warnings, need)
            finally:
                reader.close()
                if bar is not None and bar_file is not None:
                    bar.close()
                    bar_file.close()
    except LogError:
        raise
    except Exception as e:  # pymavlink raises bare Exceptions for damaged files
        raise LogError(f"{path}: not a readable DataFlash/sdlog2 log (pymavlink: "
                       f"{type(e).__name__}: {e})") from e


def _columns(reader: Any, msg: str) -> list[str]:
    for f in reader.formats.values():
        if f.name == msg:
            return list(f.columns)
    return []


def _scan(path: str) -> list[str]:
    """Walk the message framing (``a3 95 <type>``, lengths from the FMT messages) and report
    the bytes that are not part of a valid message and a truncated last message.

    Run before pymavlink sees the file: an ``FMT`` that declares a length shorter than the
    3-byte header (pymavlink and a naive scanner then never advance) or a format character
    pymavlink does not know (its bare ``Exception``) is a :class:`vdrone.LogError` here."""
    from pymavlink.DFReader import FORMAT_TO_STRUCT

    with open(path, "rb") as f:
        data = f.read()
    lengths = {0x80: 89}
    pos, n, bad = 0, len(data), 0
    while pos + 3 <= n:
        if data[pos] == 0xA3 and data[pos + 1] == 0x95 and data[pos + 2] in lengths:
            size = lengths[data[pos + 2]]
            if pos + size > n:
                break
            if data[pos + 2] == 0x80:
                _check_fmt(path, data[pos:pos + size], FORMAT_TO_STRUCT, pos)
                lengths[data[pos + 3]] = data[pos + 4]
            pos += size
        else:
            bad += 1
            pos += 1
    warnings = []
    if bad:
        warnings.append(f"corrupt data: {bad} bytes that are not a valid message were skipped")
    if n - pos:
        warnings.append(f"truncated: {n - pos} bytes after the last complete message were ignored")
    return warnings


def _check_fmt(path: str, msg: bytes, known: Any, offset: int) -> None:
    """An ``FMT`` message (``a3 95 80 type length name[4] format[16] columns[64]``) that
    pymavlink can use: length at least the header, known format characters whose sizes add up
    to the declared length; else :class:`vdrone.LogError` naming the offset."""
    type_id, length = msg[3], msg[4]
    name = msg[5:9].split(b"\0")[0].decode("ascii", "replace")
    fmt = msg[9:25].split(b"\0")[0].decode("ascii", "replace")
    where = f"{path}: FMT at byte {offset} (message type {type_id}, `{name}`)"
    if length < 3:
        raise LogError(f"{where} declares a length of {length} bytes, shorter than the 3-byte "
                       "message header")
    unknown = sorted({c for c in fmt if c not in known})
    if unknown:
        raise LogError(f"{where} has unknown format character(s) {', '.join(unknown)!s} in "
                       f"{fmt!r}")
    size = 3 + sum(struct.calcsize("<" + known[c][0]) for c in fmt)
    if type_id != 0x80 and size != length:
        raise LogError(f"{where}: format {fmt!r} is {size} bytes, the FMT declares {length}")


@contextlib.contextmanager
def quiet_stderr() -> Iterator[None]:
    """pymavlink's C indexer prints every bad header to file descriptor 2; the reader reports
    them once as a warning instead (:func:`_scan`)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _collect(reader: Any, types: list[str], clock: str) -> dict[str, list[tuple[float, Any]]]:
    """``type → [(time s, message)]``; ``clock`` ``"px4"`` (times from ``TIME.StartTime``) or
    ``"ardupilot"`` (``TimeUS``/``TimeMS``)."""
    rows: dict[str, list[tuple[float, Any]]] = {t: [] for t in types}
    want = [*types, "TIME"] if clock == "px4" else types
    now = math.nan
    report = getattr(reader, "vdrone_progress", None)
    count = 0
    while True:
        m = reader.recv_match(type=want)
        if m is None:
            break
        count += 1
        if report is not None and count % 20000 == 0:
            report(reader.offset / max(1, reader.data_len))
        name = m.get_type()
        if clock == "px4":
            if name == "TIME":
                now = float(m.StartTime) * 1e-6
                if name not in rows:
                    continue
            if math.isfinite(now) and name in rows:
                rows[name].append((now, m))
        else:
            t_us = getattr(m, "TimeUS", None)
            t = float(t_us) * 1e-6 if t_us is not None else float(getattr(m, "TimeMS", math.nan)) \
                * 1e-3
            if math.isfinite(t) and _instance(m) == 0:
                rows[name].append((t, m))
    return rows


def _stream(rows: list[tuple[float, Any]], fields: list[str], path: str, name: str,
            scale: float | list[float] = 1.0, flat: bool = False) -> Stream:
    t = [r[0] for r in rows]
    v = np.array([[float(getattr(r[1], f)) for f in fields] for r in rows], dtype=np.float64)
    v = v.reshape(len(rows), len(fields)) * np.asarray(scale)
    return sorted_stream(t, v[:, 0] if flat else v, name, path)


def _throttle(s: Stream, lo: float, hi: float) -> Stream:
    return Stream(s.t, np.clip((s.values - lo) / (hi - lo), 0.0, 1.0))


def _px4(path: str, reader: Any, warnings: list[str], need: str = "flight") -> FlightLog:
    types = ["ATT", "ATTC", "IMU", "LPOS", "LPSP", "BATT", "OUT0"]
    rows = _collect(reader, types, "px4")
    params = numeric_params(path, reader.params)
    streams: dict[str, Stream | None] = {}
    sources = {
        "thrust_command": "`ATTC` Thrust", "torque_command": "`ATTC` Roll, Pitch, Yaw",
        "attitude": "`ATT` qw…qz (Roll, Pitch, Yaw when the quaternion is zero)",
        "body_rate": "`ATT` RollRate, PitchRate, YawRate", "specific_force": "`IMU` AccX…",
        "velocity": "`LPOS` VX, VY, VZ", "position": "`LPOS` X, Y, Z",
        "position_ref": "`LPSP` X, Y, Z", "battery_voltage": "`BATT` V",
        "battery_current": "`BATT` C", "actuator_outputs": "`OUT0` Out0…Out7 (PWM µs)",
        "hover_thrust_estimate": "no sdlog2 message (parameter MPC_THR_HOVER only)",
    }
    if rows["ATTC"]:
        streams["thrust_command"] = _stream(rows["ATTC"], ["Thrust"], path, "thrust", flat=True)
        streams["torque_command"] = _stream(rows["ATTC"], ["Roll", "Pitch", "Yaw"], path,
                                            "torque")
    if rows["ATT"]:
        att = rows["ATT"]
        q = _stream(att, ["qw", "qx", "qy", "qz"], path, "attitude")
        if np.all(np.linalg.norm(q.values, axis=1) < 0.5):
            e = _stream(att, ["Roll", "Pitch", "Yaw"], path, "euler")
            q = Stream(e.t, euler_to_quat(e.values[:, 0], e.values[:, 1], e.values[:, 2]))
        streams["attitude"] = q
        streams["body_rate"] = _stream(att, ["RollRate", "PitchRate", "YawRate"], path, "rate")
    if rows["IMU"]:
        streams["specific_force"] = _stream(rows["IMU"], ["AccX", "AccY", "AccZ"], path, "acc")
    if rows["LPOS"]:
        streams["velocity"] = _stream(rows["LPOS"], ["VX", "VY", "VZ"], path, "velocity")
        streams["position"] = _stream(rows["LPOS"], ["X", "Y", "Z"], path, "position")
    if rows["LPSP"]:
        streams["position_ref"] = _stream(rows["LPSP"], ["X", "Y", "Z"], path, "position_ref")
    if rows["BATT"]:
        streams["battery_voltage"] = _stream(rows["BATT"], ["V"], path, "voltage", flat=True)
        streams["battery_current"] = _stream(rows["BATT"], ["C"], path, "current", flat=True)
    unit = ""
    if rows["OUT0"]:
        cols = [c for c in _columns(reader, "OUT0") if c.startswith("Out")]
        s = _stream(rows["OUT0"], cols, path, "outputs")
        streams["actuator_outputs"] = s
        lo, hi = params.get("PWM_MIN", 1000.0), params.get("PWM_MAX", 2000.0)
        streams["throttle"] = _throttle(s, lo, hi)
        sources["throttle"] = f"`OUT0` (PWM − {lo:g}) / ({hi:g} − {lo:g}) µs"
        unit = "µs PWM (OUT0)"
    airframe = int(params["SYS_AUTOSTART"]) if "SYS_AUTOSTART" in params else None
    return assemble(path, "PX4 sdlog2", streams, sources, params, airframe, unit, warnings,
                    need=need, firmware="PX4 (sdlog2)")


def _ardupilot(path: str, reader: Any, warnings: list[str], need: str = "flight",
               fmt_name: str = "ArduPilot DataFlash") -> FlightLog:
    types = ["ATT", "IMU", "CTUN", "BAT", "CURR", "RCOU", "RATE", "XKF1", "NKF1", "EKF1", "POS",
             "MSG"]
    rows = _collect(reader, types, "ardupilot")
    firmware = getattr(reader, "vdrone_firmware", "") or next(
        (str(m.Message) for _t, m in rows["MSG"] if firmware_name(str(m.Message))), "")
    params = numeric_params(path, reader.params)
    streams: dict[str, Stream | None] = {}
    sources = {
        "thrust_command": "`CTUN` ThO (or ThrOut/1000)", "attitude": "`ATT` Roll, Pitch, Yaw",
        "body_rate": "`IMU` GyrX…", "specific_force": "`IMU` AccX…",
        "velocity": "`XKF1`/`NKF1`/`EKF1` VN, VE, VD", "position": "`XKF1`/`NKF1`/`EKF1` PN, "
        "PE, PD or `POS`", "battery_voltage": "`BAT` Volt or `CURR` Volt",
        "battery_current": "`BAT` Curr or `CURR` Curr", "torque_command": "`RATE` ROut…",
        "actuator_outputs": "`RCOU` C1… or Chan1… (PWM µs)",
        "hover_thrust_estimate": "`CTUN` ThH", "position_ref": "no DataFlash message read",
    }
    ctun = _columns(reader, "CTUN")
    if rows["CTUN"]:
        if "ThO" in ctun:
            streams["thrust_command"] = _stream(rows["CTUN"], ["ThO"], path, "thrust", flat=True)
            sources["thrust_command"] = "`CTUN` ThO"
        elif "ThrOut" in ctun:
            scale = 1.0 if _fmt_char(reader, "CTUN", "ThrOut") == "f" else 1e-3
            streams["thrust_command"] = _stream(rows["CTUN"], ["ThrOut"], path, "thrust",
                                                scale, flat=True)
            sources["thrust_command"] = f"`CTUN` ThrOut × {scale:g}"
        if "ThH" in ctun:
            streams["hover_thrust_estimate"] = _stream(rows["CTUN"], ["ThH"], path, "hover",
                                                       flat=True)
    if rows["ATT"]:
        e = _stream(rows["ATT"], ["Roll", "Pitch", "Yaw"], path, "euler", math.pi / 180)
        streams["attitude"] = Stream(e.t, euler_to_quat(e.values[:, 0], e.values[:, 1],
                                                        e.values[:, 2]))
    imu = _columns(reader, "IMU")
    if rows["IMU"] and "AccX" in imu:
        streams["specific_force"] = _stream(rows["IMU"], ["AccX", "AccY", "AccZ"], path, "acc")
        streams["body_rate"] = _stream(rows["IMU"], ["GyrX", "GyrY", "GyrZ"], path, "gyro")
    for ekf in ("XKF1", "NKF1", "EKF1"):
        if rows[ekf]:
            streams["velocity"] = _stream(rows[ekf], ["VN", "VE", "VD"], path, "velocity")
            streams["position"] = _stream(rows[ekf], ["PN", "PE", "PD"], path, "position")
            sources["velocity"] = f"`{ekf}` VN, VE, VD (core 0)"
            sources["position"] = f"`{ekf}` PN, PE, PD (core 0)"
            break
    if "position" not in streams and rows["POS"]:
        p = _stream(rows["POS"], ["Lat", "Lng", "Alt"], path, "pos")
        lat0, lon0, alt0 = p.values[0]
        ned = np.stack([
            np.radians(p.values[:, 0] - lat0) * _EARTH_RADIUS,
            np.radians(p.values[:, 1] - lon0) * _EARTH_RADIUS * math.cos(math.radians(lat0)),
            -(p.values[:, 2] - alt0)], axis=1)
        streams["position"] = Stream(p.t, ned)
        sources["position"] = "`POS` Lat, Lng, Alt (flat earth around the first fix)"
    for msg in ("BAT", "CURR"):
        cols = _columns(reader, msg)
        if rows[msg] and "Volt" in cols and "Curr" in cols:
            scales = [1.0 if _fmt_char(reader, msg, c) in ("f", "d", "c", "C", "e", "E") else 0.01
                      for c in ("Volt", "Curr")]
            v = _stream(rows[msg], ["Volt", "Curr"], path, "battery", scales)
            streams["battery_voltage"] = Stream(v.t, v.values[:, 0])
            streams["battery_current"] = Stream(v.t, v.values[:, 1])
            sources["battery_voltage"] = f"`{msg}` Volt × {scales[0]:g}"
            sources["battery_current"] = f"`{msg}` Curr × {scales[1]:g}"
            if "CurrTot" in cols:  # mA h in every generation
                q = _stream(rows[msg], ["CurrTot"], path, "charge", 1e-3, flat=True)
                streams["battery_charge"] = q
                sources["battery_charge"] = f"`{msg}` CurrTot (mA h) / 1000"
            break
    if rows["RATE"] and "ROut" in _columns(reader, "RATE"):
        streams["torque_command"] = _stream(rows["RATE"], ["ROut", "POut", "YOut"], path,
                                            "torque")
    unit = ""
    if rows["RCOU"]:
        rc = _columns(reader, "RCOU")
        cols = [c for c in rc if c.startswith("C") and c[1:].isdigit()] or \
            [c for c in rc if c.startswith("Chan")]
        nmot = _motor_count(params, len(cols))
        s = _stream(rows["RCOU"], cols[:nmot], path, "outputs")
        streams["actuator_outputs"] = s
        lo = params.get("MOT_PWM_MIN", 0.0) or params.get("RC3_MIN", 1000.0)
        hi = params.get("MOT_PWM_MAX", 0.0) or params.get("RC3_MAX", 2000.0)
        streams["throttle"] = _throttle(s, lo, hi)
        sources["throttle"] = f"`RCOU` (PWM − {lo:g}) / ({hi:g} − {lo:g}) µs"
        unit = "µs PWM (RCOU)"
    airframe = None
    for name in ("FRAME_CLASS", "FRAME"):
        if name in params:
            airframe = int(params[name])
            break
    return assemble(path, fmt_name, streams, sources, params, airframe, unit, warnings,
                    need=need, firmware=firmware)


def firmware_name(text: str) -> bool:
    """Whether ``text`` (a MSG or a text log's header line) names the firmware and version."""
    words = text.split()
    return len(words) >= 2 and words[0].startswith(("ArduCopter", "APM:Copter", "ArduPlane",
                                                     "ArduRover", "ArduSub", "PX4")) \
        and words[1].lstrip("Vv")[:1].isdigit()


# ArduCopter FRAME_CLASS → motors: 1 quad, 2 hexa, 3 octa, 4 octaquad (X8), 5 Y6, 7 tri
_MOTORS = {1: 4, 2: 6, 3: 8, 4: 8, 5: 6, 7: 3, 10: 6, 12: 4, 14: 10}


def _motor_count(params: dict[str, float], available: int) -> int:
    fc = params.get("FRAME_CLASS")
    n = _MOTORS.get(int(fc), available) if fc is not None else available
    return max(1, min(n, available))
