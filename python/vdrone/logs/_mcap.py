"""A real flight as a vdrone MCAP log: the simulator's topics, schemas and CDR encoding.

The Rust writer (``vd_sim::mcap_log``, as ``vdrone._vdrone.write_mcap``) first writes the flight
to a temporary file in the destination directory; its schemas, channels and the Foxglove
``/tf`` and ``/pose`` messages are copied as they are. The record topics (``/state``,
``/reference``, ``/control``, ``/battery``, ``/observers``) are then re-encoded here with the same
fixed CDR layout (``vdrone.mcap_io``) so that signals a real flight lacks are NaN instead of the
zeros the Rust writer needs (it refuses non-finite values). ``/reference/pose`` has no messages
(a real log has no attitude reference). Metadata ``vdrone`` names the source log and format
(``controller`` = ``real-flight``) and ``config`` holds the vehicle config given, or the
``paper`` preset.
"""

from __future__ import annotations

import os
import tempfile
from typing import IO, TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from .. import _vdrone
from .._optional import require
from .._vdrone import LogError
from ..config import Config, resolve
from ..record import FIELDS

if TYPE_CHECKING:
    from ._flightlog import FlightLog

__all__ = ["Estimates", "to_mcap"]


class Estimates(Protocol):
    """What :func:`to_mcap` reads of a :func:`vdrone.replay` result (:class:`vdrone.Replay`
    has it): the sample indices into the log, the observers' estimates, ``T_max`` and the
    vehicle config (this module does not import :mod:`vdrone.replay`, which imports
    :mod:`vdrone.logs`)."""

    @property
    def indices(self) -> npt.NDArray[np.intp]: ...
    @property
    def thrust_max(self) -> float | None: ...
    @property
    def lift_loss_vdo(self) -> npt.NDArray[np.float64]: ...
    @property
    def force_ndo(self) -> npt.NDArray[np.float64]: ...
    @property
    def config(self) -> Config | None: ...

_RECORD_TOPICS = ("/state", "/reference", "/control", "/battery", "/observers")


def _arrays(log: FlightLog, estimates: Estimates | None) -> dict[str, Any]:
    """The record arrays of ``FIELDS`` for ``log`` (NaN where the flight has no such signal)."""
    n = len(log)
    nan = np.full(n, np.nan)
    nan3 = np.full((n, 3), np.nan)
    throttle = np.full((n, 8), np.nan)
    if log.throttle is not None:
        k = min(8, log.throttle.shape[1])
        throttle[:, :k] = log.throttle[:, :k]
    a: dict[str, Any] = {
        "t": log.t, "position": log.position,
        "position_ref": log.position_ref if log.position_ref is not None else nan3,
        "velocity": log.velocity, "velocity_ref": nan3, "attitude": log.attitude,
        "euler": log.euler(), "euler_ref": nan3, "body_rate": log.body_rate,
        "thrust_command": nan, "torque_command": nan3, "throttle": throttle,
        "rotor_speed": np.full((n, 8), np.nan),
        "battery_voltage": log.battery_voltage if log.battery_voltage is not None else nan,
        "battery_current": log.battery_current if log.battery_current is not None else nan,
        "soc": nan, "battery_temperature": nan, "battery_ocv": nan, "lift_loss": nan,
        "lift_loss_estimate": nan, "force_estimate": nan3, "torque_disturbance": nan3,
        "torque_disturbance_estimate": nan3, "hover_throttle": nan, "battery_scale": nan,
        "saturated": np.zeros(n, dtype=bool),
    }
    if estimates is not None and estimates.thrust_max is not None:
        idx = estimates.indices
        a["thrust_command"] = log.thrust_command * estimates.thrust_max
        lle = np.full(n, np.nan)
        lle[idx] = estimates.lift_loss_vdo
        a["lift_loss_estimate"] = lle
        fe = np.full((n, 3), np.nan)
        fe[idx] = estimates.force_ndo
        a["force_estimate"] = fe
    return a


def to_mcap(log: FlightLog, path: str | os.PathLike[str], estimates: Estimates | None = None,
            *, config: Any = None) -> None:
    """Write ``log`` as a vdrone MCAP log at ``path`` (see the module doc): the simulator's
    topics and schemas, so that a real flight opens in Foxglove with a simulated flight's layout
    and reads back with :func:`vdrone.read_mcap`.

    ``estimates``: a :func:`vdrone.replay` result; with a vehicle (newtons) its VDO ``Δf̂`` goes to
    ``/observers`` ``lift_loss_estimate``, the NDO's ``ΔF̂`` to ``force_estimate`` and the thrust
    command in newtons to ``/control`` (without a vehicle they stay NaN: the record's units are
    newtons). ``config``: the config stored in the ``config`` metadata (default: the replay's
    vehicle config, else the ``paper`` preset).

    Never replaces anything: ``path`` must name a new file in an existing directory (anything
    there — a file, a symlink, a FIFO, a directory —, an empty path or one ending in a separator
    is an :class:`~vdrone.InputError` naming ``path``, before any work); the log is written to an
    exclusive temporary file beside it and linked to its name only when complete
    (:mod:`vdrone._files`)."""
    from .._files import NewFiles, check_new

    _check_arguments(log, estimates)
    check_new(path, "path")
    directory = os.path.dirname(os.path.abspath(os.fspath(path)))
    with NewFiles() as files:
        files.write_with(path, lambda f: write_mcap_to(log, f, estimates, config=config,
                                                       directory=directory), "path")
        files.commit()


def _check_arguments(log: Any, estimates: Any) -> None:
    from ._flightlog import FlightLog

    if not isinstance(log, FlightLog):
        raise TypeError(f"`log` must be a vdrone.logs.FlightLog, got {type(log).__name__}")
    if estimates is not None and not all(hasattr(estimates, a) for a in (
            "indices", "thrust_max", "lift_loss_vdo", "force_ndo", "config")):
        raise TypeError(f"`estimates` must be a vdrone.Replay (from vdrone.replay) or None, got "
                        f"{type(estimates).__name__}")


def write_mcap_to(log: FlightLog, out: IO[bytes], estimates: Estimates | None = None, *,
                  config: Any = None, directory: str = ".") -> None:
    """:func:`to_mcap` into the open binary file ``out`` (the caller owns the file and its name;
    ``directory`` holds the Rust writer's private temporary directory meanwhile)."""
    require("mcap", "logs", "vdrone.logs.to_mcap")
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    from ..mcap_io import _cdr_dtype

    _check_arguments(log, estimates)
    if config is None and estimates is not None:
        config = estimates.config
    cfg: Config = resolve(config)
    arrays = _arrays(log, estimates)
    rust = {k: np.nan_to_num(np.asarray(v, dtype=np.float64), nan=0.0) if k != "saturated"
            else v for k, v in arrays.items()}
    rust.update(controller="baseline", end_reason="completed", duration=log.duration,
                controller_faults=0, wall_time=0.0, config_json=cfg.to_json())
    # the Rust writer never replaces a file: it gets a new name in a private temporary directory
    tmp_dir = tempfile.mkdtemp(prefix=".vdrone-rust-", dir=directory)
    tmp_rust = os.path.join(tmp_dir, "log.mcap")
    try:
        _vdrone.write_mcap(tmp_rust, rust)
        with open(tmp_rust, "rb") as src:
            reader = make_reader(src)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None:
                raise LogError(f"{tmp_rust}: the simulator's writer left no summary")
            w = Writer(out, compression=CompressionType.ZSTD)
            w.start(profile=header.profile, library=header.library)
            schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data)
                          for sid, s in summary.schemas.items()}
            channel_ids = {cid: w.register_channel(c.topic, c.message_encoding,
                                                   schema_ids[c.schema_id], dict(c.metadata))
                           for cid, c in summary.channels.items()}
            encoded = {topic: _encode(topic, arrays, _cdr_dtype) for topic in _RECORD_TOPICS}
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                if channel.topic == "/reference/pose":
                    continue
                data = message.data
                if channel.topic in encoded:
                    if channel.message_encoding != "cdr":
                        raise LogError(f"{tmp_rust}: {channel.topic} is not CDR")
                    data = encoded[channel.topic][message.sequence]
                w.add_message(channel_ids[channel.id], message.log_time, data,
                              message.publish_time, message.sequence)
            w.add_metadata("vdrone", {
                "version": _vdrone.__version__, "controller": "real-flight",
                "seed": str(cfg["seed"]), "end_reason": "completed",
                "duration_s": repr(log.duration), "controller_faults": "0", "wall_time_s": "0",
                "source_log": os.path.basename(log.path), "source_format": log.format,
                "airframe": "" if log.airframe is None else str(log.airframe),
                "estimates": "none" if estimates is None else (
                    "newtons" if estimates.thrust_max is not None else "dimensionless (not "
                    "written: the record is in newtons)"),
            })
            w.add_metadata("config", {"toml": cfg.to_toml()})
            w.finish()  # type: ignore[no-untyped-call]
    finally:
        if os.path.exists(tmp_rust):
            os.unlink(tmp_rust)
        os.rmdir(tmp_dir)


def _encode(topic: str, arrays: dict[str, Any], cdr_dtype: Any) -> list[bytes]:
    """One CDR message per sample of ``topic`` (the layout of ``vdrone.mcap_io``)."""
    dtype = cdr_dtype(topic)
    n = len(arrays["t"])
    rows = np.zeros(n, dtype=dtype)
    rows["cdr_header"] = np.void(b"\x00\x01\x00\x00")
    for _name, _shape, _dt, _unit, top, key in FIELDS:
        if top == topic or (key == "t" and topic in _RECORD_TOPICS):
            if key == "t":
                rows["t"] = arrays["t"]
            else:
                rows[key] = arrays[_name]
    raw = rows.tobytes()
    size = dtype.itemsize
    return [raw[i * size:(i + 1) * size] for i in range(n)]
