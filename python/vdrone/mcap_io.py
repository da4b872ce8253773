"""Reading vdrone MCAP logs with the ``mcap`` Python package.

Layout (written by the Rust ``vd_sim::mcap_log``; the topics and message fields come from the
record schema ``vdrone._vdrone.FLIGHT_ARRAYS``): one message per record sample on every topic,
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
import struct
from typing import Any

import numpy as np

from . import _vdrone
from ._vdrone import LogError
from .config import Config
from .flight import FIELDS, Flight

__all__ = ["read_mcap"]

# topic → [(message field, Flight array, per-sample shape, dtype)] in message order, from the
# record schema (`t` first on every topic; the Flight's `t` comes from /state)
_Field = tuple[str, str, tuple[int, ...], str]
_T: _Field = ("t", "t", (), "float64")
_FIELDS: dict[str, list[_Field]] = {}
for _name, _shape, _dtype, _unit, _topic, _key in FIELDS:
    if _name != "t":
        _FIELDS.setdefault(_topic, [_T]).append((_key, _name, _shape, _dtype))

_CDR_HEADER = b"\x00\x01\x00\x00"  # CDR, little-endian, no options


def _cdr_dtype(topic: str) -> np.dtype[Any]:
    """The packed structured dtype of one CDR message of a ``vdrone_msgs`` topic."""
    fields: list[tuple[Any, ...]] = [("cdr_header", "V4")]
    for key, _name, shape, dtype in _FIELDS[topic]:
        kind = "?" if dtype == "bool" else "<f8"
        fields.append((key, kind, shape) if shape else (key, kind))
    return np.dtype(fields)


def _decode_topic(path: str, topic: str, encoding: str, msgs: list[bytes]) -> dict[str, Any]:
    """The columns of ``topic`` (a dict message key → array), from its messages in order."""
    n = len(msgs)
    if encoding == "json":
        docs = [json.loads(m) for m in msgs]
        out: dict[str, Any] = {}
        for key, _name, shape, kind in _FIELDS[topic]:
            arr: np.ndarray[Any, Any] = np.array([d[key] for d in docs], dtype=kind)
            out[key] = arr.reshape((n, *shape))
        return out
    if encoding != "cdr":
        raise LogError(f"{path}: topic {topic} has message encoding {encoding!r}")
    dtype = _cdr_dtype(topic)
    if any(len(m) != dtype.itemsize for m in msgs):
        bad = next(len(m) for m in msgs if len(m) != dtype.itemsize)
        raise ValueError(
            f"{path}: topic {topic}: a {bad}-byte CDR message, expected {dtype.itemsize}")
    rows: np.ndarray[Any, Any] = np.frombuffer(b"".join(msgs), dtype=dtype)
    if n and not np.all(rows["cdr_header"] == np.void(_CDR_HEADER)):
        raise LogError(f"{path}: topic {topic}: not little-endian CDR (header != 00 01 00 00)")
    return {key: np.array(rows[key]) for key in dtype.names or () if key != "cdr_header"}


def read_mcap(path: str | os.PathLike[str]) -> Flight:
    """Read a vdrone MCAP log (either encoding) into a :class:`~vdrone.Flight`: the same arrays,
    bit for bit, metadata and config as the flight that was logged.

    Raises :class:`~vdrone.LogError` (a ``ValueError`` naming the file) for a file that is not a
    vdrone MCAP log or is malformed; ``OSError`` if it cannot be opened."""
    from mcap.exceptions import McapError

    path = os.fspath(path)
    try:
        return _read(path)
    except LogError:
        raise
    except (McapError, KeyError, IndexError, TypeError, ValueError, struct.error, EOFError) as e:
        raise LogError(f"{path}: not a readable vdrone MCAP log ({type(e).__name__}: {e})") from e


def _read(path: str) -> Flight:
    """:func:`read_mcap` without the error mapping."""
    from mcap.reader import make_reader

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
        raise LogError(f"{path}: not a vdrone flight log (no `vdrone`/`config` metadata)")
    n = len(columns["/state"])
    data: dict[str, Any] = {}
    for topic, fields in _FIELDS.items():
        msgs = [m for _, m in sorted(columns[topic], key=lambda x: x[0])]
        if len(msgs) != n:
            raise LogError(f"{path}: topic {topic} has {len(msgs)} messages, /state has {n}")
        decoded = _decode_topic(path, topic, encodings.get(topic, "cdr"), msgs)
        for key, name, shape, _dtype in fields:
            if name == "t" and topic != "/state":
                continue
            data[name] = decoded[key].reshape((n, *shape))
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
