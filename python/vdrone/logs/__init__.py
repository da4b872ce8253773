"""Real flight logs: one reader, three formats, into one :class:`FlightLog`.

* PX4 ULog (``.ulg``) through pyulog: the current topic set (``vehicle_thrust_setpoint``,
  ``vehicle_torque_setpoint``, ``vehicle_angular_velocity``, ``actuator_motors``,
  ``battery_status``, ``hover_thrust_estimate``) and the older one (``actuator_controls_0``,
  ``vehicle_attitude`` rates, ``actuator_outputs``);
* PX4 sdlog2 (``.px4log``) and ArduPilot DataFlash (``.bin``) through pymavlink's
  ``DFReader_binary`` (both use the self-describing FMT layout; see
  :mod:`vdrone.logs._dataflash` for the messages and the ArduCopter generations covered).

The format is recognised by the file's first bytes, not its name. Units SI, NED/FRD, one time base
(see :class:`FlightLog`). A missing signal is a :class:`MissingSignalError` naming the topic or
message and the analysis that needs it; an unreadable or unknown file a :class:`vdrone.LogError`
naming the file; a log truncated mid-message is read up to the last complete message with a
:class:`TruncatedLogWarning` (also listed in :attr:`FlightLog.warnings`).

Needs the ``logs`` extra: ``pip install vdrone[logs]`` (pyulog, pymavlink, scipy).
"""

from __future__ import annotations

import os
import warnings as _warnings

from .._vdrone import LogError
from ._flightlog import SIGNALS, FlightLog, MissingSignalError, Stream
from ._mcap import to_mcap

__all__ = [
    "MAX_LOG_BYTES", "SIGNALS", "FlightLog", "LogWarning", "MissingSignalError", "Stream",
    "TruncatedLogWarning", "read_log", "to_mcap",
]


#: The largest log :func:`read_log` accepts (bytes): the readers hold the file in memory.
MAX_LOG_BYTES = 2 * 1024**3


class LogWarning(UserWarning):
    """Something a reader noticed in a log that it could read (corrupt bytes skipped, an
    instance ignored)."""


class TruncatedLogWarning(LogWarning):
    """The log ends mid-message; it was read up to the last complete message."""


def read_log(path: str | os.PathLike[str], *, progress: bool = False) -> FlightLog:
    """Read a PX4 ULog, PX4 sdlog2 or ArduPilot DataFlash log into a :class:`FlightLog`.

    Raises :class:`vdrone.LogError` for a file that is not one of these formats or cannot be
    parsed, :class:`MissingSignalError` (a ``LogError``) when a signal every analysis needs
    (thrust set-point, attitude, body rate, specific force, velocity, position) is absent,
    ``OSError`` when the file cannot be opened. ``progress``: a progress bar (tqdm) while a
    DataFlash/sdlog2 log is read (pyulog reads a ULog in one call)."""
    p = os.fspath(path)
    if not isinstance(p, str):
        raise TypeError(f"`path` must be a str or os.PathLike[str], got {type(path).__name__}")
    if os.path.exists(p) and not os.path.isfile(p):
        raise LogError(f"{p}: not a regular file")
    size = os.path.getsize(p)
    if size > MAX_LOG_BYTES:
        raise LogError(f"{p}: {size} bytes, larger than the {MAX_LOG_BYTES} bytes a log may have "
                       "(it is read into memory)")
    with open(p, "rb") as f:
        head = f.read(16)
    if not head:
        raise LogError(f"{p}: empty file (not a flight log)")
    try:
        if head.startswith(b"ULog"):
            from ._ulog import read_ulog

            log = read_ulog(p)
        elif head.startswith(b"\xa3\x95"):
            from ._dataflash import read_dataflash

            log = read_dataflash(p, progress)
        else:
            raise LogError(
                f"{p}: unknown log format (first bytes {head[:4].hex(' ')}; expected a PX4 ULog "
                "`ULog…`, or a PX4 sdlog2 / ArduPilot DataFlash log `a3 95 …`)")
    except ImportError as e:
        raise ImportError(f"reading flight logs needs the `logs` extra "
                          f"(pip install 'vdrone[logs]'): {e}") from e
    for w in log.warnings:
        cls = TruncatedLogWarning if w.startswith("truncated") else LogWarning
        _warnings.warn(f"{p}: {w}", cls, stacklevel=2)
    return log
