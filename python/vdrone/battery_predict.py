"""Fly a fitted pack over another flight: :func:`predict_voltage` and the rests it starts from.

The rests of a log and their resting voltages are those of :mod:`vdrone.battery_fit`
(:func:`~vdrone.battery_fit.rests`).

:func:`predict_voltage` starts the fitted pack (:mod:`vdrone.battery_fit`) at a rest of the
other flight — SoC₀ where ``N OCV`` equals that resting voltage, RC branches relaxed — and flies
it over that flight's logged current with nothing else taken from it. The naive reference
``V = a − b q − R I`` is predicted the same way: ``a`` is set so that it starts at the resting
voltage, ``b`` and ``R`` as fitted.

:func:`cross_segment` does this within one log that lands and takes off again: fit everything
before the last rest that is followed by a flight, predict from that rest on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._vdrone import InputError
from .battery_fit import (
    MIN_REST_S,
    BatteryFit,
    battery_samples,
    check_log,
    fit_battery,
    pack_voltage,
    rest_threshold,
    resting_voltage,
    rests,
    soc_at_rest,
)

__all__ = ["MIN_REST_S", "CrossSegment", "Prediction", "cross_segment", "predict_voltage",
           "rest_threshold", "rests"]

F64 = npt.NDArray[np.float64]

@dataclass
class Prediction:
    """A fitted pack flown over another flight's current (see the module doc)."""

    t: F64
    """Sample times (s, on that log's time base)."""
    measured: F64
    """Measured voltage (V)."""
    current: F64
    """Logged current (A)."""
    predicted: F64
    """The fitted pack's voltage (V)."""
    naive: F64
    """The naive reference's voltage (V)."""
    rest_voltage: float
    """The resting voltage it starts from (V)."""
    soc0: float
    """The SoC that resting voltage gives."""

    @property
    def rms(self) -> float:
        """RMS error of the prediction (V)."""
        return float(np.sqrt(np.mean((self.predicted - self.measured) ** 2)))

    @property
    def rms_naive(self) -> float:
        """RMS error of the naive reference's prediction (V)."""
        return float(np.sqrt(np.mean((self.naive - self.measured) ** 2)))

    def to_dict(self) -> dict[str, Any]:
        """Plain figures."""
        return {"from_s": float(self.t[0]), "to_s": float(self.t[-1]),
                "rest_voltage_v": self.rest_voltage, "soc0": self.soc0, "rms_v": self.rms,
                "rms_naive_v": self.rms_naive, "samples": int(self.t.size)}


def predict_voltage(fit: BatteryFit, log: Any, *, start: float | None = None) -> Prediction:
    """Fly ``fit``'s pack over ``log``'s logged current (a :class:`vdrone.logs.FlightLog` or a
    path), from a rest of that log: the first sample at or after ``start`` (s, default the
    log's first sample) must begin a rest (:func:`rests`), whose resting voltage gives SoC₀.
    Returns the predicted voltage with its RMS error and the naive reference's (see the module
    doc). Raises :class:`vdrone.InputError` when ``start`` is not at a rest."""
    log = check_log(log)
    t, volt, current = battery_samples(log, "predict_voltage")
    return _predict(fit, t, volt, current, start, log.path)


def _predict(fit: BatteryFit, t: F64, volt: F64, current: F64, start: float | None,
             where: str) -> Prediction:
    i0 = 0 if start is None else int(np.searchsorted(t, start))
    spans = [s for s in rests(t, current) if s[0] <= i0 < s[1]]
    if not spans:
        raise InputError(f"{where}: `start` = {start!r}: no rest begins there (current below "
                         f"{rest_threshold(current):.2f} A); predict_voltage starts from a rest")
    v_rest = resting_voltage(volt, (i0, spans[0][1]))
    tt, ii, vv = t[i0:], current[i0:], volt[i0:]
    soc0 = soc_at_rest(v_rest / fit.cells, fit.table)
    pred, _ = pack_voltage(tt, ii, cells=fit.cells, capacity_ah=fit.capacity_ah, soc0=soc0,
                           r0=fit.r0, branches=fit.branches, table=fit.table)
    q = np.cumsum(ii * np.diff(tt, prepend=tt[0])) / 3600.0
    naive = v_rest - fit.naive.b * q - fit.naive.r * ii
    return Prediction(t=tt, measured=vv, current=ii, predicted=pred, naive=naive,
                      rest_voltage=v_rest, soc0=soc0)


@dataclass
class CrossSegment:
    """:func:`cross_segment`'s result."""

    fit: BatteryFit
    """The fit on the part before the rest."""
    prediction: Prediction
    """The prediction from the rest on."""


def cross_segment(log: Any, *, branches: int = 1) -> CrossSegment | None:
    """Fit the part of ``log`` before its last rest that is followed by a flight and predict
    the rest of the log from that rest (see the module doc); ``None`` when the log has no such
    rest after a first flight."""
    log = check_log(log)
    t, volt, current = battery_samples(log, "cross_segment")
    thr = rest_threshold(current)
    candidates = [(a, b) for a, b in rests(t, current)
                  if a > 0 and np.any(current[:a] > thr) and b < t.size
                  and t[-1] - t[b] > 10.0 and np.count_nonzero(current[:a] > thr) >= 5]
    if not candidates:
        return None
    a = candidates[-1][0]
    fit = fit_battery(log, until=float(t[a]), branches=branches)
    return CrossSegment(fit=fit, prediction=_predict(fit, t, volt, current, float(t[a]),
                                                     log.path))


def rms_or_nan(x: float | None) -> float:
    """``x`` or NaN."""
    return math.nan if x is None else float(x)
