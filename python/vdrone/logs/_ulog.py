"""PX4 ULog (``.ulg``) through pyulog: the current topic set (``vehicle_thrust_setpoint``,
``vehicle_torque_setpoint``, ``vehicle_angular_velocity``, ``actuator_motors``) and the older one
(``actuator_controls_0``, ``vehicle_attitude`` rates, ``actuator_outputs`` only)."""

from __future__ import annotations

import contextlib
import io
import struct
from typing import Any

import numpy as np

from .._optional import require
from .._vdrone import LogError
from ._flightlog import FlightLog, Stream, assemble, numeric_params, sorted_stream

ULOG_MAGIC = b"ULog\x01\x12\x35"

_TOPICS = [
    "vehicle_thrust_setpoint", "vehicle_torque_setpoint", "actuator_controls_0",
    "vehicle_attitude", "vehicle_angular_velocity", "sensor_combined", "vehicle_local_position",
    "vehicle_local_position_setpoint", "actuator_motors", "actuator_outputs", "battery_status",
    "hover_thrust_estimate",
]


def _truncation(data: bytes) -> int:
    """Bytes after the last complete ULog message (0 for an intact file): walks the message
    framing (16-byte file header, then ``uint16 size, uint8 type, payload``)."""
    pos, n = 16, len(data)
    while pos + 3 <= n:
        (size,) = struct.unpack_from("<H", data, pos)
        if pos + 3 + size > n:
            break
        pos += 3 + size
    return n - pos


_DEFINITION_TYPES = frozenset(b"BIMFPQ")
_DATA_TYPES = frozenset(b"ALC")
_PARAM_TYPES = ("int32_t", "float")


def check_definitions(path: str, data: bytes) -> None:
    """Walk the definitions section (after the 16-byte header, up to the first ``A``/``L``/``C``
    message) before pyulog does: every message must be complete, of a definition type, not
    empty, and a parameter (``P``/``Q``) typed ``int32_t`` or ``float``. pyulog's own recovery
    from a damaged definitions section can seek backwards forever; here it is a
    :class:`vdrone.LogError` naming the offset."""
    if len(data) < 16 or not data.startswith(ULOG_MAGIC[:4]):
        raise LogError(f"{path}: not a readable ULog file (the 16-byte header is missing)")
    pos, n = 16, len(data)
    while True:
        if pos + 3 > n:
            raise LogError(f"{path}: the ULog ends in its definitions section (byte {pos}): no "
                           "data")
        size, kind = struct.unpack_from("<HB", data, pos)
        if kind in _DATA_TYPES:
            return
        where = f"{path}: ULog definitions, message at byte {pos}"
        if kind not in _DEFINITION_TYPES:
            raise LogError(f"{where} has the unknown type {kind} ({chr(kind)!r}): the "
                           "definitions are damaged")
        if size == 0 or pos + 3 + size > n:
            raise LogError(f"{where} (type {chr(kind)!r}) declares {size} bytes, "
                           f"{n - pos - 3} remain: the definitions are damaged")
        if kind in b"PQ":
            body = data[pos + 3 + (kind == ord("Q")):pos + 3 + size]
            key = body[1:1 + body[0]].decode("ascii", "replace") if body else ""
            typ = key.split(" ")[0]
            if typ not in _PARAM_TYPES:
                raise LogError(f"{where}: parameter `{key}` has the type {typ!r} (a ULog "
                               "parameter is int32_t or float)")
        pos += 3 + size


def read_ulog(path: str, need: str = "flight") -> FlightLog:
    """Read a ULog file (see the module doc for the topics)."""
    require("pyulog", "logs", "reading a ULog file")
    from pyulog import ULog

    with open(path, "rb") as f:
        data = f.read()
    check_definitions(path, data)
    warnings: list[str] = []
    tail = _truncation(data)
    if tail:
        warnings.append(f"truncated: {tail} bytes after the last complete message were ignored")
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            ulog = ULog(io.BytesIO(data), _TOPICS, True)
    except Exception as e:  # pyulog's own exceptions and whatever a damaged file provokes
        raise LogError(f"{path}: not a readable ULog file (pyulog: {type(e).__name__}: {e})") \
            from e
    if ulog.file_corruption:
        warnings.append("pyulog reported corrupt data (skipped to the next sync marker)")
    topics: dict[str, dict[str, Any]] = {}
    for d in ulog.data_list:
        if d.multi_id == 0:
            topics[d.name] = d.data
        else:
            warnings.append(f"ignored instance {d.multi_id} of `{d.name}`")
    params = numeric_params(path, ulog.initial_parameters)
    version = ulog.msg_info_dict.get("ver_sw_release")
    firmware = "PX4 " + str(ulog.msg_info_dict.get("ver_sw", "")) [:8] if version is None else \
        f"PX4 v{(int(version) >> 24) & 0xFF}.{(int(version) >> 16) & 0xFF}." \
        f"{(int(version) >> 8) & 0xFF}"

    def ts(topic: str) -> Any:
        return topics[topic]["timestamp"] * 1e-6

    def cols(topic: str, fields: list[str]) -> Any:
        return np.stack([np.asarray(topics[topic][f], dtype=np.float64) for f in fields], axis=1)

    def has(topic: str, *fields: str) -> bool:
        return topic in topics and all(f in topics[topic] for f in fields)

    streams: dict[str, Stream | None] = {}
    sources: dict[str, str] = {}

    def put(name: str, topic: str, fields: list[str], scale: float = 1.0,
            flat: bool = False) -> None:
        v = cols(topic, fields) * scale
        streams[name] = sorted_stream(ts(topic), v[:, 0] if flat else v, name, path)
        sources[name] = f"`{topic}` {', '.join(fields)}"

    xyz = [f"xyz[{i}]" for i in range(3)]
    if has("vehicle_thrust_setpoint", "xyz[2]"):
        put("thrust_command", "vehicle_thrust_setpoint", ["xyz[2]"], -1.0, flat=True)
        topic_set = "current"
    elif has("actuator_controls_0", "control[3]"):
        put("thrust_command", "actuator_controls_0", ["control[3]"], flat=True)
        topic_set = "older"
    else:
        topic_set = "unknown"
        sources["thrust_command"] = "`vehicle_thrust_setpoint` xyz[2] or `actuator_controls_0` " \
            "control[3]"
    if has("vehicle_torque_setpoint", *xyz):
        put("torque_command", "vehicle_torque_setpoint", xyz)
    elif has("actuator_controls_0", "control[0]", "control[1]", "control[2]"):
        put("torque_command", "actuator_controls_0", [f"control[{i}]" for i in range(3)])
    q = [f"q[{i}]" for i in range(4)]
    sources["attitude"] = "`vehicle_attitude` q[0..3]"
    if has("vehicle_attitude", *q):
        put("attitude", "vehicle_attitude", q)
    sources["body_rate"] = "`vehicle_angular_velocity` xyz or `vehicle_attitude` rollspeed…"
    if has("vehicle_angular_velocity", *xyz):
        put("body_rate", "vehicle_angular_velocity", xyz)
    elif has("vehicle_attitude", "rollspeed", "pitchspeed", "yawspeed"):
        put("body_rate", "vehicle_attitude", ["rollspeed", "pitchspeed", "yawspeed"])
    acc = [f"accelerometer_m_s2[{i}]" for i in range(3)]
    sources["specific_force"] = "`sensor_combined` accelerometer_m_s2"
    if has("sensor_combined", *acc):
        put("specific_force", "sensor_combined", acc)
    sources["velocity"] = "`vehicle_local_position` vx, vy, vz"
    sources["position"] = "`vehicle_local_position` x, y, z"
    if has("vehicle_local_position", "vx", "vy", "vz", "x", "y", "z"):
        put("velocity", "vehicle_local_position", ["vx", "vy", "vz"])
        put("position", "vehicle_local_position", ["x", "y", "z"])
    if has("vehicle_local_position_setpoint", "x", "y", "z"):
        put("position_ref", "vehicle_local_position_setpoint", ["x", "y", "z"])
    sources["battery_voltage"] = "`battery_status` voltage_v"
    sources["battery_current"] = "`battery_status` current_a"
    if has("battery_status", "voltage_v", "current_a"):
        put("battery_voltage", "battery_status", ["voltage_v"], flat=True)
        put("battery_current", "battery_status", ["current_a"], flat=True)
        cur = streams["battery_current"]
        assert cur is not None  # PX4 logs current_a = -1 when it is not measured
        cur.values[cur.values == -1.0] = np.nan
    sources["hover_thrust_estimate"] = "`hover_thrust_estimate` hover_thrust"
    if has("hover_thrust_estimate", "hover_thrust"):
        put("hover_thrust_estimate", "hover_thrust_estimate", ["hover_thrust"], flat=True)
    unit = ""
    sources["throttle"] = "`actuator_motors` control[i] or `actuator_outputs` output[i] (PWM)"
    if has("actuator_motors", "control[0]"):
        m = topics["actuator_motors"]
        n = sum(1 for i in range(16) if f"control[{i}]" in m
                and np.any(np.isfinite(m[f"control[{i}]"])))
        put("actuator_outputs", "actuator_motors", [f"control[{i}]" for i in range(n)])
        streams["throttle"] = streams["actuator_outputs"]
        sources["throttle"] = sources["actuator_outputs"]
        unit = "normalised 0–1 (actuator_motors)"
    elif has("actuator_outputs", "noutputs", "output[0]"):
        o = topics["actuator_outputs"]
        n = int(np.max(o["noutputs"])) if len(o["noutputs"]) else 0
        n = max(1, min(n, 16))
        put("actuator_outputs", "actuator_outputs", [f"output[{i}]" for i in range(n)])
        lo = params.get("PWM_MAIN_MIN", params.get("PWM_MIN", 1000.0))
        hi = params.get("PWM_MAIN_MAX", params.get("PWM_MAX", 2000.0))
        s = streams["actuator_outputs"]
        assert s is not None
        streams["throttle"] = Stream(s.t, np.clip((s.values - lo) / (hi - lo), 0.0, 1.0))
        sources["throttle"] = f"`actuator_outputs` (PWM − {lo:g}) / ({hi:g} − {lo:g}) µs"
        unit = "µs PWM (actuator_outputs)"
    airframe = int(params["SYS_AUTOSTART"]) if "SYS_AUTOSTART" in params else None
    fmt = f"PX4 ULog ({topic_set} topic set)"
    return assemble(path, fmt, streams, sources, params, airframe, unit, warnings, need=need,
                    firmware=firmware.strip())
