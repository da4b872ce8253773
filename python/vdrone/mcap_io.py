"""Reading vdrone MCAP logs with the ``mcap`` Python package.

Layout (written by the Rust ``vd_sim::mcap_log``): JSON messages with ``jsonschema`` schemas, one
message per record sample on every topic, log time = simulation time (ns), sequence = sample
index. Topics ``/state``, ``/reference``, ``/control``, ``/battery``, ``/observers`` carry the
record; ``/tf``, ``/pose`` and ``/reference/pose`` are for Foxglove's 3-D view. Metadata
``vdrone`` (version, controller, seed, end_reason, duration_s, controller_faults, wall_time_s)
and ``config`` (toml).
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

_WIDTH = {
    "position": 3, "velocity": 3, "attitude": 4, "euler": 3, "body_rate": 3,
    "position_ref": 3, "velocity_ref": 3, "euler_ref": 3, "torque_command": 3, "throttle": 8,
    "rotor_speed": 8, "force_estimate": 3, "torque_disturbance": 3,
    "torque_disturbance_estimate": 3,
}


def read_mcap(path: str | os.PathLike[str]) -> Flight:
    """Read a vdrone MCAP log into a :class:`~vdrone.Flight` (the same arrays, metadata and
    config as the flight that was logged)."""
    from mcap.reader import make_reader

    path = os.fspath(path)
    columns: dict[str, list[tuple[int, dict[str, Any]]]] = {t: [] for t in _FIELDS}
    meta: dict[str, dict[str, str]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(topics=list(_FIELDS)):
            columns[channel.topic].append((message.sequence, json.loads(message.data)))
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
        for key, name in fields:
            if name == "saturated":
                data[name] = np.array([bool(m[key]) for m in msgs], dtype=np.bool_)
                continue
            arr = np.array([m[key] for m in msgs], dtype=np.float64)
            if name in _WIDTH:
                arr = arr.reshape(n, _WIDTH[name])
            data[name] = arr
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
