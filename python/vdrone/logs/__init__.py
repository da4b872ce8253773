"""Real flight logs: one reader, three formats, into one :class:`FlightLog`.

* PX4 ULog (``.ulg``) through pyulog: the current topic set (``vehicle_thrust_setpoint``,
  ``vehicle_torque_setpoint``, ``vehicle_angular_velocity``, ``actuator_motors``,
  ``battery_status``, ``hover_thrust_estimate``) and the older one (``actuator_controls_0``,
  ``vehicle_attitude`` rates, ``actuator_outputs``);
* PX4 sdlog2 (``.px4log``) and ArduPilot DataFlash (``.bin``) through pymavlink's
  ``DFReader_binary`` (both use the self-describing FMT layout; see
  :mod:`vdrone.logs._dataflash` for the messages and the ArduCopter generations covered);
* ArduPilot DataFlash text logs (``.log``, Mission Planner / MAVExplorer exports) through
  pymavlink's ``DFReader_text`` or, for the ArduCopter 3.0–3.1 generation whose messages carry
  no time, vdrone's own text reader (:mod:`vdrone.logs._text`).

The format is recognised by the file's first bytes, not its name. ``need="battery"`` reads a log
that has a battery voltage but not every flight signal (an old ArduCopter log without IMU
messages): the flight signals it lacks are NaN and listed in :attr:`FlightLog.missing`.
Units SI, NED/FRD, one time base (see :class:`FlightLog`). A missing signal is a
:class:`MissingSignalError` naming the topic or message and the analysis that needs it; an
unreadable or unknown file a :class:`vdrone.LogError` naming the file; a log truncated
mid-message is read up to the last complete message with a :class:`TruncatedLogWarning` (also
listed in :attr:`FlightLog.warnings`).

Needs the ``logs`` extra: ``pip install vdrone[logs]`` (pyulog, pymavlink, scipy).
"""

from __future__ import annotations

import os
import warnings as _warnings
from typing import TYPE_CHECKING, Any

from .._vdrone import LogError
from ._flightlog import NEEDS, SIGNALS, FlightLog, MissingSignalError, Stream

if TYPE_CHECKING:
    from ._mcap import Estimates

__all__ = [
    "MAX_LOG_BYTES", "NEEDS", "SIGNALS", "FlightLog", "LogWarning", "MissingSignalError", "Stream",
    "TruncatedLogWarning", "read_log", "to_mcap",
]


#: The largest log :func:`read_log` accepts (bytes): the readers hold the file in memory.
MAX_LOG_BYTES = 2 * 1024**3


class LogWarning(UserWarning):
    """Something a reader noticed in a log that it could read (corrupt bytes skipped, an
    instance ignored)."""


class TruncatedLogWarning(LogWarning):
    """The log ends mid-message; it was read up to the last complete message."""


def to_mcap(log: FlightLog, path: str | os.PathLike[str], estimates: Estimates | None = None,
            *, config: Any = None) -> None:
    """Write ``log`` as a vdrone MCAP log (see :func:`vdrone.logs._mcap.to_mcap`)."""
    from ._mcap import to_mcap as write

    write(log, path, estimates, config=config)


def read_log(path: str | os.PathLike[str], *, progress: bool = False,
             need: str = "flight") -> FlightLog:
    """Read a PX4 ULog, PX4 sdlog2 or ArduPilot DataFlash (binary or text) log into a
    :class:`FlightLog`.

    Raises :class:`vdrone.LogError` for a file that is not one of these formats or cannot be
    parsed, :class:`MissingSignalError` (a ``LogError``) when a signal every analysis needs
    (thrust set-point, attitude, body rate, specific force, velocity, position) is absent —
    with ``need="battery"`` only when the battery voltage is absent too —, ``OSError`` when the
    file cannot be opened. ``progress``: a progress bar (tqdm) while a binary DataFlash/sdlog2
    log is read (pyulog reads a ULog in one call)."""
    p = os.fspath(path)
    if not isinstance(p, str):
        raise TypeError(f"`path` must be a str or os.PathLike[str], got {type(path).__name__}")
    if need not in NEEDS:
        raise ValueError(f"`need` = {need!r} (expected one of {', '.join(NEEDS)})")
    if os.path.exists(p) and not os.path.isfile(p):
        raise LogError(f"{p}: not a regular file")
    size = os.path.getsize(p)
    if size > MAX_LOG_BYTES:
        raise LogError(f"{p}: {size} bytes, larger than the {MAX_LOG_BYTES} bytes a log may have "
                       "(it is read into memory)")
    with open(p, "rb") as f:
        head = f.read(4096)
    if not head:
        raise LogError(f"{p}: empty file (not a flight log)")
    from ._text import looks_like_text_log

    try:
        if head.startswith(b"ULog"):
            from ._ulog import read_ulog

            log = read_ulog(p, need)
        elif head.startswith(b"\xa3\x95"):
            from ._dataflash import read_dataflash

            log = read_dataflash(p, progress, need)
        elif looks_like_text_log(head):
            from ._text import read_text

            log = read_text(p, need)
        else:
            raise LogError(
                f"{p}: unknown log format (first bytes {head[:4].hex(' ')}; expected a PX4 ULog "
                "`ULog…`, a PX4 sdlog2 / ArduPilot DataFlash log `a3 95 …` or a DataFlash text "
                "log with `FMT,` lines)")
    except ImportError as e:
        raise ImportError(f"reading flight logs needs the `logs` extra "
                          f"(pip install 'vdrone[logs]'): {e}") from e
    for w in log.warnings:
        cls = TruncatedLogWarning if w.startswith("truncated") else LogWarning
        _warnings.warn(f"{p}: {w}", cls, stacklevel=2)
    return log
