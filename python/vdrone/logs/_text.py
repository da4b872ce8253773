"""ArduPilot DataFlash **text** logs (``.log``: what Mission Planner and MAVExplorer export): one
CSV line per message, the ``FMT`` lines (``FMT, type, length, name, format, columns…``) first.

Two readers, one result (the messages are then read by the binary reader's ArduPilot code,
:func:`vdrone.logs._dataflash._ardupilot`, so every generation's units are decided in one place,
from the ``FMT`` format characters):

* pymavlink's ``DFReader_text`` when every message the reader uses carries its own time
  (``TimeUS``, ArduCopter 3.3+, or ``TimeMS``, 3.1–3.2) and no line is damaged;
* otherwise this module's reader. It is needed for ArduCopter 3.0–3.1 logs, whose ``ATT``,
  ``CTUN`` and ``CURR`` carry no time at all (pymavlink then invents one from ``GPS`` and fails on
  a 3.0 ``GPS`` without ``Week``). Their time base is inferred and stated in
  ``FlightLog.sources["time"]``:

  1. from the messages that carry a time (``GPS`` ``Time``/``TimeMS`` in ms with a fix,
     ``IMU`` ``TimeMS``, any ``TimeUS``/``TimeMS``): every other line gets the time linearly
     interpolated between the timed lines around it, by its line number (messages are written
     in time order);
  2. with no timed message: from the charge counter. ``CURR`` ``CurrTot`` (mA h) integrates
     ``Curr``, so each ``CURR`` interval is ``Δt = 3.6 ΔCurrTot / I`` (s, ``I`` in A); the
     median over the intervals with ``I > 2 A`` gives the ``CURR`` period (≈ 1.00 s in the shipped
     3.0.1 log), the ``CURR`` lines are spaced by it and the other lines interpolated between.

The firmware is the header line before the ``FMT`` lines (``ArduCopter V3.0.1 (5c6503e2)``) or a
``MSG`` message. A damaged line (an unknown message, a wrong field count, a value that is not a
number) ends the log: it is read up to that line, with a warning naming the line.
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from .._optional import require
from .._vdrone import LogError
from ._dataflash import _ardupilot, firmware_name, quiet_stderr
from ._flightlog import FlightLog

__all__ = ["TEXT_TYPES", "TextReader", "looks_like_text_log", "read_text"]

#: Format characters whose text value is a string (``M``, the flight mode, is printed by name in
#: text exports: ``MODE, STABILIZE, 352``).
_STRINGS = frozenset("nNZaM")
#: Messages the ArduPilot reader uses (their time columns decide which reader reads the log).
TEXT_TYPES = ("ATT", "IMU", "CTUN", "BAT", "CURR", "RCOU", "RATE", "XKF1", "NKF1", "EKF1", "POS")


def looks_like_text_log(head: bytes) -> bool:
    """Whether a file starting with ``head`` is a DataFlash text log: an ``FMT,`` line within
    its first bytes (after the firmware's header lines)."""
    return b"FMT," in head or b"FMT ," in head


class _Format:
    """One ``FMT`` line: the attributes pymavlink's ``DFFormat`` has that the reader uses."""

    def __init__(self, type_id: int, name: str, fmt: str, columns: list[str]) -> None:
        self.type = type_id
        self.name = name
        self.format = fmt
        self.columns = columns


class _Message:
    """One message: its fields as attributes, ``get_type()`` as pymavlink's."""

    def __init__(self, name: str, fields: dict[str, Any]) -> None:
        self._name = name
        self.__dict__.update(fields)

    def get_type(self) -> str:
        return self._name


class TextReader:
    """The reader of text logs pymavlink's ``DFReader_text`` cannot time (see the module doc),
    with the interface :func:`vdrone.logs._dataflash._ardupilot` uses: ``formats``, ``params``,
    ``recv_match(type=[…])``, ``offset``/``data_len``, ``close()``; every message gets a
    ``TimeUS`` on the inferred time base."""

    def __init__(self, path: str, text: str) -> None:
        self.path = path
        self.formats: dict[int, _Format] = {}
        self.params: dict[str, float] = {}
        self.warnings: list[str] = []
        self.vdrone_firmware = ""
        self.time_source = ""
        by_name: dict[str, _Format] = {}
        names: list[str] = []
        values: list[dict[str, Any]] = []
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line:
                continue
            parts = [p.strip() for p in line.split(",")]
            name = parts[0]
            if name == "FMT":
                f = self._fmt(parts, number, line)
                if f is None:
                    break
                self.formats[f.type] = f
                by_name[f.name] = f
                continue
            if not by_name:  # the firmware's header lines before the FMT lines
                if not self.vdrone_firmware and _firmware(line):
                    self.vdrone_firmware = line
                continue
            fmt = by_name.get(name)
            fields = None if fmt is None else _fields(fmt, parts[1:])
            if fmt is None or fields is None:
                what = "an unknown message" if fmt is None else \
                    f"not a `{name}` message of format {fmt.format!r}"
                self.warnings.append(f"damaged line {number} ({what}: {line[:60]!r}); "
                                     "read up to it")
                break
            if name == "PARM":
                self.params[str(fields.get("Name"))] = float(fields.get("Value", math.nan))
            elif name == "MSG" and not self.vdrone_firmware and _firmware(
                    str(fields.get("Message", ""))):
                self.vdrone_firmware = str(fields["Message"])
            names.append(name)
            values.append(fields)
        if not names:
            raise LogError(f"{path}: no message could be read"
                           + (f" ({self.warnings[0]})" if self.warnings else ""))
        times = self._times(names, values)
        self._messages = [_Message(n, {**v, "TimeUS": t * 1e6})
                          for n, v, t in zip(names, values, times, strict=True)]
        self.data_len = max(1, len(self._messages))
        self.offset = 0

    def _fmt(self, parts: list[str], number: int, line: str) -> _Format | None:
        try:
            type_id, name, fmt = int(parts[1]), parts[3], parts[4]
            columns = [c for c in parts[5:] if c]
        except (IndexError, ValueError):
            self.warnings.append(f"damaged line {number} (an FMT line: {line[:60]!r}); read up "
                                 "to it")
            return None
        if name == "FMT":  # the FMT message's own definition (old exports omit `Columns`)
            return _Format(type_id, name, fmt, columns)
        if len(columns) != len(fmt):
            self.warnings.append(f"damaged line {number} (FMT `{name}` has {len(fmt)} format "
                                 f"characters for {len(columns)} columns); read up to it")
            return None
        return _Format(type_id, name, fmt, columns)

    def _times(self, names: list[str], values: list[dict[str, Any]]) -> Any:
        """Seconds for every message (see the module doc); ``time_source`` says how."""
        n = len(names)
        idx = np.arange(n, dtype=np.float64)
        boot: list[tuple[int, float]] = []  # TimeUS/TimeMS: the boot clock
        gps: list[tuple[int, float]] = []  # GPS time of week: another clock, used alone
        for i, (name, v) in enumerate(zip(names, values, strict=True)):
            t = _own_time(name, v)
            if t is not None:
                (gps if name == "GPS" and "TimeUS" not in v else boot).append((i, t))
        at = _monotone(boot) if len(boot) >= 2 else _monotone(gps)
        if len(at) >= 2:
            ii = np.array([a[0] for a in at], dtype=np.float64)
            tt = np.array([a[1] for a in at])
            rate = (tt[-1] - tt[0]) / (ii[-1] - ii[0])
            self.time_source = (f"interpolated by line number between the {len(at)} messages "
                                "that carry a time (GPS Time/TimeMS, TimeMS, TimeUS)")
            return _extrapolated(idx, ii, tt, rate)
        curr_fmt = next((f for f in self.formats.values() if f.name == "CURR"), None)
        amps_scale = 0.01 if curr_fmt is not None and "Curr" in curr_fmt.columns and \
            curr_fmt.format[curr_fmt.columns.index("Curr")] in "hHiI" else 1.0
        period = _curr_period([v for name, v in zip(names, values, strict=True)
                               if name == "CURR"], amps_scale)
        if period is None:
            raise LogError(f"{self.path}: the text log has no message with a time and no CURR "
                           "charge counter to time it by (no time base)")
        cur = np.array([i for i, name in enumerate(names) if name == "CURR"], dtype=np.float64)
        self.time_source = (f"no message carries a time: CURR spaced by {period:.3f} s, the "
                            "median of 3.6 ΔCurrTot/Curr over the intervals above 2 A; the other "
                            "lines interpolated by line number")
        per_line = period * (cur.size - 1) / max(1.0, float(cur[-1] - cur[0]))
        return _extrapolated(idx, cur, np.arange(cur.size) * period, per_line)

    def recv_match(self, type: list[str] | None = None) -> _Message | None:
        """The next message of one of the types ``type`` (all with ``None``), else ``None``."""
        while self.offset < len(self._messages):
            m = self._messages[self.offset]
            self.offset += 1
            if type is None or m.get_type() in type:
                return m
        return None

    def close(self) -> None:
        """Nothing to release (the messages are in memory)."""

    def __iter__(self) -> Iterator[_Message]:
        return iter(self._messages)


def _firmware(line: str) -> bool:
    return firmware_name(line)


def read_text(path: str, need: str = "flight") -> FlightLog:
    """Read a DataFlash text log (see the module doc) into a :class:`FlightLog`."""
    require("pymavlink", "logs", "reading a DataFlash text log")
    with open(path, "rb") as f:
        raw = f.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not a DataFlash text log (byte {e.start} is not UTF-8 text)") \
            from e
    own = TextReader(path, text)
    if not own.formats:
        raise LogError(f"{path}: a text file without FMT lines (not a DataFlash text log)")
    timed = all(any(c in ("TimeUS", "TimeMS") for c in f.columns)
                for f in own.formats.values() if f.name in TEXT_TYPES)
    reader: Any = own
    if timed and not own.warnings:
        from pymavlink import DFReader

        try:
            with contextlib.redirect_stdout(io.StringIO()), \
                    contextlib.redirect_stderr(io.StringIO()), quiet_stderr():
                reader = DFReader.DFReader_text(path, zero_time_base=False)
        except Exception:  # pymavlink's clock set-up fails on some logs: read it ourselves
            reader = own
    used = "pymavlink DFReader_text" if reader is not own else "vdrone's text reader"
    try:
        log = _ardupilot(path, reader, list(own.warnings), need, "ArduPilot DataFlash text")
    except LogError:
        raise
    except Exception as e:
        raise LogError(f"{path}: not a readable DataFlash text log ({used}: "
                       f"{type(e).__name__}: {e})") from e
    finally:
        with contextlib.suppress(Exception):
            reader.close()
    if not log.firmware and own.vdrone_firmware:
        log.firmware = own.vdrone_firmware
    log.sources["reader"] = used
    log.sources["time"] = own.time_source if reader is own else \
        "each message's own TimeUS/TimeMS (pymavlink)"
    return log


def _fields(fmt: _Format, values: list[str]) -> dict[str, Any] | None:
    if len(values) != len(fmt.columns):
        if not (len(values) == len(fmt.columns) + 1 and values[-1] == ""):
            return None
    out: dict[str, Any] = {}
    for c, kind, v in zip(fmt.columns, fmt.format, values, strict=False):
        if kind in _STRINGS:
            out[c] = v
            continue
        try:
            x = float(v)
        except ValueError:
            return None
        out[c] = x
    return out


def _own_time(name: str, v: dict[str, Any]) -> float | None:
    """A message's own time (s) if it carries one (``GPS`` only with a 3-D fix)."""
    if "TimeUS" in v:
        return float(v["TimeUS"]) * 1e-6
    if name == "GPS":
        if float(v.get("Status", 0)) < 3:
            return None
        ms = v.get("TimeMS", v.get("Time"))
        return None if ms is None or float(ms) <= 0 else float(ms) * 1e-3
    if "TimeMS" in v:
        return float(v["TimeMS"]) * 1e-3
    return None


def _monotone(at: list[tuple[int, float]]) -> list[tuple[int, float]]:
    """The timed messages whose times increase (a clock jump or a reset drops the later
    ones)."""
    out: list[tuple[int, float]] = []
    for i, t in at:
        if math.isfinite(t) and (not out or t > out[-1][1]):
            out.append((i, t))
    return out


def _extrapolated(idx: Any, ii: Any, tt: Any, rate: float) -> Any:
    """``tt`` at the line numbers ``ii`` interpolated at ``idx``, extended linearly beyond the
    ends at ``rate`` (s per line)."""
    t = np.interp(idx, ii, tt)
    t = np.where(idx < ii[0], tt[0] + (idx - ii[0]) * rate, t)
    return np.where(idx > ii[-1], tt[-1] + (idx - ii[-1]) * rate, t)


def _curr_period(curr: list[dict[str, Any]], amps_scale: float) -> float | None:
    """The ``CURR`` period (s) from its charge counter: median of ``3.6 ΔCurrTot / I``;
    ``amps_scale``: A per logged unit (0.01 for the integer centiamperes of old ``CURR``)."""
    if len(curr) < 3 or "CurrTot" not in curr[0] or "Curr" not in curr[0]:
        return None
    tot = np.array([float(c["CurrTot"]) for c in curr])
    amps = np.array([float(c["Curr"]) for c in curr]) * amps_scale
    dq = np.diff(tot)
    ok = (amps[1:] > 2.0) & (dq > 0)
    if np.count_nonzero(ok) < 3:
        return None
    return float(np.median(3.6 * dq[ok] / amps[1:][ok]))
