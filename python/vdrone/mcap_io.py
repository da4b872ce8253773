"""Reading vdrone MCAP logs with the ``mcap`` Python package.

Layout (written by the Rust ``vd_sim::mcap_log``): one message per record sample on every topic,
log time = simulation time (ns), sequence = sample index. Topics ``/state``, ``/reference``,
``/control``, ``/battery``, ``/observers`` carry the record; ``/tf``, ``/pose`` and
``/reference/pose`` are for Foxglove's 3-D view. Metadata ``vdrone`` (version, controller, seed,
end_reason, duration_s, controller_faults, wall_time_s) and ``config`` (toml).

Two message encodings (config key ``run.log_encoding``), both read here, per channel:

- ``cdr`` (default): ROS 2 CDR with ``ros2msg`` schemas ``vdrone_msgs/msg/*``. Those messages have
  a fixed layout (the 4-byte encapsulation header ``00 01 00 00``, then the ``float64`` fields in
  schema order, ``/control`` ending in a ``bool``), so a whole topic is decoded at once with one
  numpy structured dtype. ``tests/test_mcap_parallel_plot.py`` checks the bytes against the
  independent ``mcap-ros2-support`` decoder.
- ``json``: JSON with ``jsonschema`` schemas ``vdrone.*``.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from . import _vdrone
from .config import Config
from .flight import Flight

__all__ = ["read_mcap"]

# topic → [(message field, Flight array)]
_FIELDS: dict[str, list[tuple[str, str]]] = {
    "/state": [
        ("t", "t"), ("position", "position"), ("velocity", "velocity"),
        ("attitude", "attitude"), ("euler", "euler"), ("body_rate", "body_rate"),
    ],
    "/reference": [
        ("position", "position_ref"), ("velocity", "velocity_ref"), ("euler", "euler_ref"),
    ],
    "/control": [
        ("thrust", "thrust_command"), ("torque", "torque_command"), ("throttle", "throttle"),
        ("rotor_speed", "rotor_speed"), ("saturated", "saturated"),
    ],
    "/battery": [
        ("voltage", "battery_voltage"), ("current", "battery_current"), ("soc", "soc"),
        ("temperature", "battery_temperature"), ("ocv", "battery_ocv"),
    ],
    "/observers": [
        ("lift_loss", "lift_loss"), ("lift_loss_estimate", "lift_loss_estimate"),
        ("force_estimate", "force_estimate"), ("torque_disturbance", "torque_disturbance"),
        ("torque_disturbance_estimate", "torque_disturbance_estimate"),
    ],
}

_CDR_HEADER = b"\x00\x01\x00\x00"  # CDR, little-endian, no options

_WIDTH = {
    "position": 3, "velocity": 3, "attitude": 4, "euler": 3, "body_rate": 3,
    "position_ref": 3, "velocity_ref": 3, "euler_ref": 3, "torque_command": 3, "throttle": 8,
    "rotor_speed": 8, "force_estimate": 3, "torque_disturbance": 3,
    "torque_disturbance_estimate": 3,
}


def _cdr_dtype(topic: str) -> np.dtype[Any]:
    """The packed structured dtype of one CDR message of a ``vdrone_msgs`` topic."""
    fields: list[tuple[Any, ...]] = [("cdr_header", "V4")]
    if topic != "/state":
        fields.append(("t", "<f8"))
    for key, name in _FIELDS[topic]:
        if name == "saturated":
            fields.append((key, "?"))
        elif name in _WIDTH:
            fields.append((key, "<f8", (_WIDTH[name],)))
        else:
            fields.append((key, "<f8"))
    return np.dtype(fields)


def _decode_topic(path: str, topic: str, encoding: str, msgs: list[bytes]) -> dict[str, Any]:
    """The columns of ``topic`` (a dict message key → array), from its messages in order."""
    n = len(msgs)
    if encoding == "json":
        docs = [json.loads(m) for m in msgs]
        out: dict[str, Any] = {}
        for key, name in _FIELDS[topic]:
            kind: type[np.generic] = np.bool_ if name == "saturated" else np.float64
            arr: np.ndarray[Any, Any] = np.array([d[key] for d in docs], dtype=kind)
            out[key] = arr.reshape(n, _WIDTH[name]) if name in _WIDTH else arr
        return out
    if encoding != "cdr":
        raise ValueError(f"{path}: topic {topic} has message encoding {encoding!r}")
    dtype = _cdr_dtype(topic)
    if any(len(m) != dtype.itemsize for m in msgs):
        bad = next(len(m) for m in msgs if len(m) != dtype.itemsize)
        raise ValueError(
            f"{path}: topic {topic}: a {bad}-byte CDR message, expected {dtype.itemsize}")
    rows: np.ndarray[Any, Any] = np.frombuffer(b"".join(msgs), dtype=dtype)
    if n and not np.all(rows["cdr_header"] == np.void(_CDR_HEADER)):
        raise ValueError(f"{path}: topic {topic}: not little-endian CDR (header != 00 01 00 00)")
    return {key: np.array(rows[key]) for key in dtype.names or () if key != "cdr_header"}


def read_mcap(path: str | os.PathLike[str]) -> Flight:
    """Read a vdrone MCAP log (either encoding) into a :class:`~vdrone.Flight`: the same arrays,
    bit for bit, metadata and config as the flight that was logged."""
    from mcap.reader import make_reader

    path = os.fspath(path)
    columns: dict[str, list[tuple[int, bytes]]] = {t: [] for t in _FIELDS}
    encodings: dict[str, str] = {}
    meta: dict[str, dict[str, str]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(topics=list(_FIELDS)):
            columns[channel.topic].append((message.sequence, message.data))
            encodings[channel.topic] = channel.message_encoding
        f.seek(0)
        reader = make_reader(f)
        for m in reader.iter_metadata():
            meta[m.name] = dict(m.metadata)
    if "vdrone" not in meta or "config" not in meta:
        raise ValueError(f"{path}: not a vdrone flight log (no `vdrone`/`config` metadata)")
    n = len(columns["/state"])
    data: dict[str, Any] = {}
    for topic, fields in _FIELDS.items():
        msgs = [m for _, m in sorted(columns[topic], key=lambda x: x[0])]
        if len(msgs) != n:
            raise ValueError(f"{path}: topic {topic} has {len(msgs)} messages, /state has {n}")
        decoded = _decode_topic(path, topic, encodings.get(topic, "cdr"), msgs)
        for key, name in fields:
            arr = decoded[key]
            data[name] = arr.reshape(n, _WIDTH[name]) if name in _WIDTH else arr.reshape(n)
    v = meta["vdrone"]
    data.update(
        controller=v["controller"],
        end_reason=v["end_reason"],
        duration=float(v["duration_s"]),
        controller_faults=int(v["controller_faults"]),
        wall_time=float(v["wall_time_s"]),
    )
    config = Config(json.loads(_vdrone.toml_to_json(meta["config"]["toml"])))
    data["config"] = config
    return Flight(data)
