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
import math
import os
import stat
from typing import Any

import numpy as np

from . import _vdrone
from ._optional import require
from ._vdrone import LogError
from .config import Config
from .record import FIELDS, Flight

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

    Every chunk's and the data section's CRC is checked (a flipped bit is an error, never wrong
    numbers), and so are the metadata values (``end_reason`` a known name, ``duration_s`` and
    ``wall_time_s`` finite and >= 0, ``controller_faults`` an int >= 0; ``controller`` is free
    text: a converted real flight says ``real-flight``).

    Raises :class:`~vdrone.LogError` (a ``ValueError`` naming the file) for anything that is not a
    regular file (a FIFO, a device, a directory: refused before reading, never waited on) or is not
    a valid vdrone MCAP log, whatever is wrong inside it; ``OSError`` only if the file cannot be
    opened (missing, no permission); ``TypeError`` if ``path`` is not a path."""
    if not isinstance(path, str | os.PathLike):
        raise TypeError(f"`path` must be a path, got {type(path).__name__}")
    path = os.fspath(path)
    if not isinstance(path, str):
        raise TypeError(f"`path` must be a str path, got {type(path).__name__}")
    require("mcap", "mcap", "vdrone.read_mcap")
    # O_NONBLOCK: opening a FIFO must not wait for a writer; fstat then refuses it
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise LogError(f"{path}: not a regular file (a vdrone MCAP log is a file)")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        f = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with f:
        try:
            return _read(path, f)
        except LogError:
            raise
        except Exception as e:  # any failure inside the file is one LogError
            raise LogError(
                f"{path}: not a readable vdrone MCAP log ({type(e).__name__}: {e})") from e


def _meta_number(path: str, v: dict[str, str], key: str, kind: type[float] | type[int]) -> Any:
    """Metadata value ``key`` as a finite number >= 0 of type ``kind``."""
    text = v[key]
    try:
        x = kind(text)
    except ValueError as e:
        raise LogError(f"{path}: metadata `{key}` = {text!r} (expected a number >= 0)") from e
    if not (math.isfinite(x) and x >= 0):
        raise LogError(f"{path}: metadata `{key}` = {text!r} (expected a finite number >= 0)")
    return x


def _read(path: str, f: Any) -> Flight:
    """:func:`read_mcap` of the open file ``f``, without the error mapping: one pass over every
    record with the CRCs checked."""
    require("mcap", "mcap", "vdrone.read_mcap")
    from mcap.records import Channel, Message, Metadata
    from mcap.stream_reader import StreamReader

    size = os.fstat(f.fileno()).st_size
    columns: dict[str, list[tuple[int, bytes]]] = {t: [] for t in _FIELDS}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    meta: dict[str, dict[str, str]] = {}
    # no record can be larger than the file: a corrupt length is an error, not a huge read
    reader = StreamReader(f, validate_crcs=True, record_size_limit=max(size, 1))
    for record in reader.records:
        if isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            messages.append(record)
        elif isinstance(record, Metadata):
            if record.name in meta:
                raise LogError(f"{path}: metadata `{record.name}` appears twice")
            meta[record.name] = dict(record.metadata)
    encodings: dict[str, str] = {}
    for message in messages:
        channel = channels.get(message.channel_id)
        if channel is None:
            raise LogError(f"{path}: a message on unknown channel {message.channel_id}")
        if channel.topic in columns:
            columns[channel.topic].append((message.sequence, message.data))
            encodings[channel.topic] = channel.message_encoding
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
    if v["end_reason"] not in _vdrone.end_reasons():
        raise LogError(f"{path}: metadata `end_reason` = {v['end_reason']!r} (expected one of "
                       f"{', '.join(_vdrone.end_reasons())})")
    data.update(
        controller=v["controller"],
        end_reason=v["end_reason"],
        duration=_meta_number(path, v, "duration_s", float),
        controller_faults=_meta_number(path, v, "controller_faults", int),
        wall_time=_meta_number(path, v, "wall_time_s", float),
    )
    config = Config(json.loads(_vdrone.toml_to_json(meta["config"]["toml"])))
    data["config"] = config
    return Flight(data)
