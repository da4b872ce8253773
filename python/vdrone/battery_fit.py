"""Battery identification from a real flight: :func:`fit_battery` fits the simulator's own pack
model (docs/DESIGN.md §5, ``vd_sim::battery``) to a log's battery voltage and current, so that
the ``[battery]`` section it exports flies as the fitted pack.

Model, per pack (``N`` cells in series), current ``I`` (A, discharge positive), at the log's
battery samples as they are (no resampling; the current of a sample is held over the interval
that ends at it, the convention of the simulator's ``Battery.discharge``):

* ``V = N OCV(SoC) − R₀ I − Σₖ vₖ`` (V): ``OCV`` the per-cell Li-ion (LiPo) open-circuit
  voltage table :data:`OCV_TABLE` (the simulator's ``LIPO_OCV_TABLE`` with its full-charge point
  at 4.20 V), piecewise linear in SoC, ``R₀`` the pack's ohmic resistance (Ω);
* ``SoC = SoC₀ − ∫ I dt / (3600 Q)``, ``Q`` the capacity (A h);
* one or two RC branches ``v̇ₖ = −vₖ / τₖ + I / Cₖ``, ``τₖ = Rₖ Cₖ`` (s), relaxed (``vₖ = 0``) at
  the first sample, integrated exactly per interval.

``SoC₀`` is **not fitted** when the log starts at rest: it is the SoC where ``N OCV`` equals the
resting voltage before take-off (median voltage of the samples before the current first rises
above the rest threshold, see :func:`rests`). A **rest** is a run of battery samples with the
current below ``max(0.5 A, 5 % of the 95th-percentile current)`` lasting at least
:data:`MIN_REST_S` seconds, or, starting within the first three samples, any run (the log may
start just before take-off, its first sample may still show the ESCs' arming current); its
resting voltage is the median voltage of its last half (the most relaxed samples). Fitted, by
``scipy.optimize.least_squares`` on the first ``1 − holdout`` of the samples: ``Q``, ``R₀``,
``(Rₖ, τₖ)`` (and ``SoC₀`` when the log starts in flight). When the log has a capacity parameter
(``BATT_CAPACITY``/``BAT_CAPACITY`` mA h), it is a weak prior on ``Q``: an extra residual
``σ_Q ln(Q / Q_param) / ln 2`` with ``σ_Q = 0.02 V`` per sample, so a factor 2 from the parameter
costs as much as 0.02 V of RMS error and a flight that identifies ``Q`` overrides it.

The naive reference of the report is the 3-parameter linear fit ``V = a − b q − R I``
(``q = ∫ I dt`` in A h) on the same samples (:class:`NaiveFit`).

:meth:`BatteryFit.battery_section` is the fitted pack as a ``[battery]`` section, with nothing
taken from a base config that the fit decided: ``cells``, ``capacity_ah = Q``, ``soc0``,
``ocv_table`` = :data:`OCV_TABLE`, ``r0_per_cell = R₀/N``, no wiring resistance, the RC branches
``r = Rₖ/N``, ``c = N τₖ/Rₖ`` per cell, no SoC or temperature dependence of ``R₀`` (the fit has
none). Flown in ``vdrone.Battery`` over the log's current it reproduces :attr:`BatteryFit.model`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._optional import require
from ._vdrone import InputError
from .config import Config, resolve
from .logs import FlightLog, read_log

__all__ = ["MIN_REST_S", "OCV_TABLE", "BatteryFit", "NaiveFit", "fit_battery", "ocv",
           "pack_voltage", "rest_threshold", "rests", "soc_at_rest", "thevenin_voltage"]

F64 = npt.NDArray[np.float64]

#: Per-cell OCV table ``[SoC, V]`` of the fit and of the exported section: the simulator's LiPo
#: table (``vd_sim::config::LIPO_OCV_TABLE``) with the full-charge point at 4.20 V, the
#: resting voltage of a charged LiPo cell.
OCV_TABLE: F64 = np.array([
    [0.0385, 3.091], [0.077, 3.165], [0.115, 3.218], [0.192, 3.379], [0.269, 3.503],
    [0.346, 3.588], [0.423, 3.679], [0.500, 3.742], [0.577, 3.801], [0.654, 3.854],
    [0.769, 3.943], [0.846, 4.039], [1.000, 4.200]])

#: Bounds of the fitted quantities.
_Q_BOUNDS = (0.05, 200.0)  # A h
_R_BOUNDS = (0.0, 2.0)  # Ω, pack
_TAU_BOUNDS = ((0.5, 40.0), (40.0, 2000.0))  # s, first and second branch
_PRIOR_SIGMA = 0.02  # V


def ocv(soc: F64, table: F64 = OCV_TABLE) -> F64:
    """Per-cell OCV (V) at ``soc`` (clamped to the table's ends)."""
    return np.interp(soc, table[:, 0], table[:, 1])


def soc_at_rest(cell_voltage: float, table: F64 = OCV_TABLE) -> float:
    """The SoC whose OCV is ``cell_voltage`` (V), clamped to the table's range."""
    return float(np.interp(cell_voltage, table[:, 1], table[:, 0]))


def _rc(t: F64, current: F64, r: float, tau: float, v0: float = 0.0) -> F64:
    """Exact RC-branch voltage ``v̇ = −v/τ + I r/τ`` at the samples (current ``current[i]`` held
    over ``(t[i−1], t[i]]``), from ``v0`` at ``t[0]``; block-wise closed form (no underflow)."""
    dt = np.diff(t, prepend=t[0])
    log_decay = -dt / tau
    gain = -r * np.expm1(log_decay) * current
    out = np.empty_like(current)
    v = v0
    start = 0
    while start < current.size:
        span = np.cumsum(-log_decay[start:])
        end = start + max(1, int(np.searchsorted(span, 50.0, side="right")))
        p = np.exp(np.cumsum(log_decay[start:end]))
        block = p * (v + np.cumsum(gain[start:end] / p))
        out[start:end] = block
        v = float(block[-1])
        start = end
    return out


def thevenin_voltage(t: F64, current: F64, e0: float, k: float, r0: float, r1: float,
                     tau: float) -> F64:
    """A linear-OCV Thevenin pack ``V = E₀ − k q − R₀ I − v₁`` (``q`` A h drawn since ``t[0]``,
    one RC branch from its steady state ``R₁ I(0)``): the model of round 1, kept for
    comparison."""
    dt = np.diff(t, prepend=t[0])
    q = np.cumsum(current * dt) / 3600.0
    v1 = _rc(t, current, r1, tau, r1 * float(current[0]))
    return np.asarray(e0 - k * q - r0 * current - v1, dtype=np.float64)


def pack_voltage(t: F64, current: F64, *, cells: int, capacity_ah: float, soc0: float,
                 r0: float, branches: list[tuple[float, float]],
                 table: F64 = OCV_TABLE) -> tuple[F64, F64]:
    """The model's bus voltage (V) and SoC at the samples ``t`` (s) for ``current`` (A) (see the
    module doc); ``branches``: ``[(Rₖ Ω, τₖ s)]`` pack-level, relaxed at ``t[0]``."""
    dt = np.diff(t, prepend=t[0])
    soc = soc0 - np.cumsum(current * dt) / (3600.0 * capacity_ah)
    v = cells * ocv(soc, table) - r0 * current
    for r, tau in branches:
        v = v - _rc(t, current, r, tau)
    return np.asarray(v, dtype=np.float64), np.asarray(soc, dtype=np.float64)


@dataclass
class NaiveFit:
    """The naive reference ``V = a − b q − R I`` (V; ``q`` A h drawn, ``I`` A), fitted by linear
    least squares."""

    a: float
    """Voltage at no load and no charge drawn (V)."""
    b: float
    """Voltage per A h drawn (V/A h)."""
    r: float
    """Resistance (Ω)."""

    @staticmethod
    def fit(q: F64, current: F64, volt: F64) -> NaiveFit:
        """Least squares on the samples given."""
        a = np.stack([np.ones_like(q), -q, -current], axis=1)
        x, *_ = np.linalg.lstsq(a, volt, rcond=None)
        return NaiveFit(float(x[0]), float(x[1]), float(x[2]))

    def voltage(self, q: F64, current: F64) -> F64:
        """The reference's voltage (V)."""
        return np.asarray(self.a - self.b * q - self.r * current, dtype=np.float64)


@dataclass
class BatteryFit:
    """A fitted pack (pack-level values; see the module doc)."""

    cells: int
    """Series cells ``N``."""
    capacity_ah: float
    """Capacity ``Q`` (A h)."""
    soc0: float
    """SoC at the first sample (from the resting voltage, or fitted: see ``soc0_source``)."""
    r0: float
    """Ohmic resistance ``R₀`` (Ω, pack)."""
    branches: list[tuple[float, float]]
    """RC branches ``[(Rₖ Ω, τₖ s)]`` (pack)."""
    t: F64
    """Battery sample times (s, on the log's time base)."""
    voltage: F64
    """Measured voltage (V)."""
    current: F64
    """Measured current (A)."""
    model: F64
    """The fitted model's voltage (V) over the whole log."""
    split: float
    """Time (s) where the held-out tail starts."""
    rms_fit: float
    """RMS residual on the fitted part (V)."""
    rms_holdout: float
    """RMS residual on the held-out tail (V; NaN without one)."""
    naive: NaiveFit
    """The naive reference fitted on the same part."""
    rms_naive_fit: float
    """The naive reference's RMS on the fitted part (V)."""
    rms_naive_holdout: float
    """The naive reference's RMS on the held-out tail (V)."""
    charge_ah: float
    """Charge drawn over the log (A h)."""
    rest_voltage: float | None
    """Resting voltage before take-off (V), ``None`` if the log starts in flight."""
    soc0_source: str
    """How ``soc0`` was found."""
    capacity_param_ah: float | None = None
    """The pack capacity the log's parameters give (mA h → A h), if set."""
    table: F64 = field(default_factory=lambda: OCV_TABLE.copy())
    """The per-cell OCV table ``[SoC, V]``."""
    notes: list[str] = field(default_factory=list)

    @property
    def resistance(self) -> float:
        """Total DC resistance ``R₀ + Σ Rₖ`` (Ω): the sag per ampere of a steady load."""
        return self.r0 + sum(r for r, _ in self.branches)

    @property
    def r1(self) -> float:
        """First RC branch's resistance (Ω)."""
        return self.branches[0][0]

    @property
    def tau(self) -> float:
        """First RC branch's time constant (s)."""
        return self.branches[0][1]

    @property
    def noise_floor(self) -> float:
        """The voltage scatter the logged samples carry at a steady load (V): RMS of the
        successive voltage differences where the current changed by less than 1 A, over √2 (the
        RMS error no model of the current can go below)."""
        dv, di = np.diff(self.voltage), np.diff(self.current)
        steady = np.abs(di) < 1.0
        return float(np.sqrt(np.mean(dv[steady] ** 2) / 2)) if np.any(steady) else math.nan

    @property
    def capacity_identified(self) -> bool:
        """Whether ``Q`` is inside its bounds (a flight that draws too little charge for the OCV
        to move leaves it at a bound)."""
        return not any(n.startswith("capacity_ah =") for n in self.notes)

    @property
    def soc_end(self) -> float:
        """Model SoC at the last sample."""
        return float(self.soc0 - self.charge_ah / self.capacity_ah)

    def battery_section(self, base: Any = None) -> dict[str, Any]:
        """The fitted pack as a ``[battery]`` section (dict): ``base``'s battery (a config-like,
        default the ``paper`` preset) for the thermal and cut-off keys, every electrical value
        from the fit (see the module doc)."""
        bat = dict(resolve(base)["battery"])
        n = self.cells
        bat.update(
            cells=n, soc0=min(max(self.soc0, 1e-3), 1.0), capacity_ah=float(self.capacity_ah),
            r0_per_cell=self.r0 / n, wire_resistance=0.0, r0_rise_at_empty=0.0,
            r0_temperature_coefficient=0.0,
            ocv_table=[[float(s), float(v)] for s, v in self.table],
            rc_branches=[{"r": max(r / n, 1e-6), "c": n * tau / max(r, n * 1e-6)}
                         for r, tau in self.branches],
        )
        bat["cutoff_cell_voltage"] = min(float(bat["cutoff_cell_voltage"]),
                                         float(self.table[0, 1]) - 0.05)
        return bat

    def config(self, base: Any = None) -> Config:
        """``base`` (default the ``paper`` preset) with :meth:`battery_section`, validated."""
        cfg = resolve(base).copy()
        cfg["battery"] = self.battery_section(cfg)
        return cfg.validate()

    def to_dict(self) -> dict[str, Any]:
        """The fitted values and residuals (plain floats)."""
        return {
            "cells": self.cells, "capacity_ah": self.capacity_ah, "soc0": self.soc0,
            "soc0_source": self.soc0_source, "soc_end": self.soc_end,
            "rest_voltage_v": self.rest_voltage, "r0_ohm": self.r0,
            "branches": [{"r_ohm": r, "tau_s": tau} for r, tau in self.branches],
            "resistance_ohm": self.resistance, "rms_fit_v": self.rms_fit,
            "rms_holdout_v": self.rms_holdout, "holdout_from_s": self.split,
            "naive": {"a_v": self.naive.a, "b_v_per_ah": self.naive.b, "r_ohm": self.naive.r,
                      "rms_fit_v": self.rms_naive_fit, "rms_holdout_v": self.rms_naive_holdout},
            "charge_ah": self.charge_ah, "capacity_param_ah": self.capacity_param_ah,
            "noise_floor_v": self.noise_floor,
            "notes": list(self.notes),
        }


def _rms(x: F64) -> float:
    return float(np.sqrt(np.mean(x ** 2))) if x.size else math.nan


def battery_samples(log: FlightLog, analysis: str = "fit_battery") -> tuple[F64, F64, F64]:
    """``(t, voltage, current)`` at the voltage samples where both are finite (the current
    interpolated onto them only when its samples differ). Raises
    :class:`vdrone.logs.MissingSignalError` naming what the battery fit needs."""
    from .logs import MissingSignalError

    v_s = log.require_stream("battery_voltage", analysis)
    i_s = log.require_stream("battery_current", analysis)
    if not np.any(np.isfinite(i_s.values)):
        raise MissingSignalError(
            f"{log.path}: {analysis} needs `battery_current` (A, from "
            f"{log.sources.get('battery_current', 'the battery current')}), which this log has "
            "no valid sample of (the current is not measured)")
    t = v_s.t
    if i_s.t.shape == t.shape and np.array_equal(i_s.t, t):
        current = np.asarray(i_s.values, dtype=np.float64)
    else:
        current = np.interp(t, i_s.t, i_s.values, left=np.nan, right=np.nan)
    ok = np.isfinite(current) & np.isfinite(v_s.values)
    t, volt, current = t[ok], v_s.values[ok], current[ok]
    if t.size < 20 or np.ptp(current) < 1.0:
        spread = float(np.ptp(current)) if t.size else 0.0
        raise MissingSignalError(
            f"{log.path}: {analysis} needs at least 20 samples of battery voltage and current "
            f"with a varying current ({log.sources.get('battery_current', 'battery current')}): "
            f"got {t.size} samples, current range {spread:.2f} A")
    return t, volt, current


def infer_cells(log: FlightLog, rest_voltage: float) -> tuple[int, str]:
    """Series cells: the log's parameter, else the smallest ``N`` with resting voltage / ``N``
    at most 4.3 V (above any LiPo cell's full charge, 4.2 V)."""
    if log.cells is not None:
        return log.cells, "the log's BAT_N_CELLS parameter"
    n = max(1, math.ceil(rest_voltage / 4.3))
    return n, f"inferred from the resting voltage {rest_voltage:.2f} V (smallest N with V/N ≤ 4.3)"


def capacity_param(log: FlightLog) -> float | None:
    """The capacity parameter of the log (A h), if set and positive."""
    for p in ("BAT1_CAPACITY", "BAT_CAPACITY", "BATT_CAPACITY"):
        if log.params.get(p, -1.0) > 0:
            return log.params[p] / 1000.0
    return None


def fit_battery(log: FlightLog | str | os.PathLike[str], *, holdout: float = 0.25,
                cells: int | None = None, branches: int = 1,
                until: float | None = None) -> BatteryFit:
    """Fit the pack to ``log``'s battery voltage and current (see the module doc).

    ``holdout``: fraction (0–0.5) of the log's battery time span kept out of the fit, at its end;
    ``until``: fit only the samples before this time (s; then the held-out part is everything
    after it, and ``holdout`` is ignored); ``cells``: series cells (default the log's
    ``BAT_N_CELLS``/``BAT1_N_CELLS``, else inferred from the resting voltage); ``branches``: RC
    branches (1 or 2). Raises :class:`vdrone.logs.MissingSignalError` without battery voltage and
    current, :class:`vdrone.InputError` for a bad argument."""
    require("scipy", "logs", "vdrone.fit_battery")
    from scipy.optimize import least_squares

    if not isinstance(log, FlightLog):
        log = read_log(log, need="battery")
    if not (isinstance(holdout, int | float) and 0.0 <= holdout <= 0.5):
        raise InputError(f"`holdout` = {holdout!r} (expected a fraction in [0, 0.5])")
    if branches not in (1, 2):
        raise InputError(f"`branches` = {branches!r} (expected 1 or 2)")
    t, volt, current = battery_samples(log)
    rest = rest_voltage_at_start(t, volt, current)
    if cells is None:
        n, cells_source = infer_cells(log, rest if rest is not None else float(np.max(volt)))
    elif isinstance(cells, int) and not isinstance(cells, bool) and cells >= 1:
        n, cells_source = cells, "given"
    else:
        raise InputError(f"`cells` = {cells!r} (expected an integer >= 1)")
    if until is not None:
        if not (isinstance(until, int | float) and t[0] < until <= t[-1]):
            raise InputError(f"`until` = {until!r} (expected a time inside the battery samples "
                             f"{t[0]:.1f}–{t[-1]:.1f} s)")
        split = float(until)
    else:
        split = float(t[0] + (1.0 - holdout) * (t[-1] - t[0])) if holdout > 0 else math.inf
    train = t < split
    if np.count_nonzero(train) < 10:
        raise InputError(f"{log.path}: only {np.count_nonzero(train)} battery samples to fit")
    cap = capacity_param(log)
    notes = [f"cells {n}: {cells_source}"]
    if rest is not None:
        soc0 = soc_at_rest(rest / n)
        soc0_source = f"resting voltage {rest:.3f} V before take-off ({rest / n:.3f} V/cell)"
        if rest / n > OCV_TABLE[-1, 1]:
            notes.append(f"the resting voltage {rest / n:.3f} V/cell is above the table's full "
                         f"charge {OCV_TABLE[-1, 1]:.2f} V: SoC₀ = 1")
    else:
        soc0 = math.nan
        soc0_source = "fitted (the log starts in flight: no resting voltage)"
    free_soc = rest is None
    tt, ii, vv = t[train], current[train], volt[train]
    m = tt.size

    def unpack(p: F64) -> tuple[float, float, float, list[tuple[float, float]]]:
        q, r0 = float(p[0]), float(p[1])
        br = [(float(p[2 + 2 * k]), float(p[3 + 2 * k])) for k in range(branches)]
        s0 = float(p[-1]) if free_soc else soc0
        return q, s0, r0, br

    def residual(p: F64) -> F64:
        q, s0, r0, br = unpack(p)
        v, _ = pack_voltage(tt, ii, cells=n, capacity_ah=q, soc0=s0, r0=r0, branches=br)
        err = v - vv
        if cap is not None:
            prior = _PRIOR_SIGMA * math.sqrt(m) * math.log(q / cap) / math.log(2.0)
            err = np.append(err, prior)
        return np.asarray(err, dtype=np.float64)

    x0 = [cap if cap else 5.0, 0.02 * n / 4]
    lo, hi = [_Q_BOUNDS[0], _R_BOUNDS[0]], [_Q_BOUNDS[1], _R_BOUNDS[1]]
    for k in range(branches):
        x0 += [0.01 * n / 4, 10.0 if k == 0 else 200.0]
        lo += [1e-6, _TAU_BOUNDS[k][0]]
        hi += [_R_BOUNDS[1], _TAU_BOUNDS[k][1]]
    if free_soc:
        x0.append(soc_at_rest(float(np.max(vv)) / n + 0.1))
        lo.append(0.0)
        hi.append(1.0)
    x0 = [min(max(x, a + 1e-9), b - 1e-9) for x, a, b in zip(x0, lo, hi, strict=True)]
    res = least_squares(residual, np.array(x0), bounds=(lo, hi), x_scale="jac")
    q, s0, r0, br = unpack(res.x)
    model, _ = pack_voltage(t, current, cells=n, capacity_ah=q, soc0=s0, r0=r0, branches=br)
    dq = np.cumsum(current * np.diff(t, prepend=t[0])) / 3600.0
    naive = NaiveFit.fit(dq[train], current[train], volt[train])
    nv = naive.voltage(dq, current)
    if not res.success:
        notes.append(f"least_squares did not converge: {res.message}")
    names = ["capacity_ah", "r0", *[f"{w}{k + 1}" for k in range(branches) for w in ("r", "tau")]]
    for name, val, a, b in zip(names, res.x, lo, hi, strict=False):
        if math.isclose(val, a, rel_tol=1e-3, abs_tol=1e-6) or math.isclose(val, b, rel_tol=1e-3):
            notes.append(f"{name} = {val:.4g} is at its bound [{a:g}, {b:g}]: not identified "
                         "by this flight")
    if cap is not None:
        notes.append(f"the log's capacity parameter ({cap:g} A h) is a weak prior on Q")
    return BatteryFit(
        cells=n, capacity_ah=q, soc0=s0, r0=r0, branches=br, t=t, voltage=volt,
        current=current, model=model, split=split, rms_fit=_rms((model - volt)[train]),
        rms_holdout=_rms((model - volt)[~train]), naive=naive,
        rms_naive_fit=_rms((nv - volt)[train]), rms_naive_holdout=_rms((nv - volt)[~train]),
        charge_ah=float(dq[-1]), rest_voltage=rest, soc0_source=soc0_source,
        capacity_param_ah=cap, notes=notes)


#: The shortest rest (s) inside a log.
MIN_REST_S = 5.0


def rest_threshold(current: F64) -> float:
    """The current (A) below which the pack is at rest (see the module doc)."""
    return max(0.5, 0.05 * float(np.percentile(current, 95)))


def rests(t: F64, current: F64) -> list[tuple[int, int]]:
    """The rests as sample index ranges ``[a, b)`` (see the module doc)."""
    low = current < rest_threshold(current)
    out = []
    i = 0
    while i < t.size:
        if not low[i]:
            i += 1
            continue
        j = i
        while j < t.size and low[j]:
            j += 1
        if i <= 2 or t[j - 1] - t[i] >= MIN_REST_S:
            out.append((i, j))
        i = j
    return out


def resting_voltage(volt: F64, span: tuple[int, int]) -> float:
    """Median voltage of the last half of the rest ``span``."""
    a, b = span
    return float(np.median(volt[a + (b - a) // 2:b]))


def rest_voltage_at_start(t: F64, volt: F64, current: F64) -> float | None:
    """The resting voltage before take-off, ``None`` if the log starts in flight."""
    r = rests(t, current)
    return resting_voltage(volt, r[0]) if r and r[0][0] <= 2 else None


def check_log(log: Any) -> FlightLog:
    """``log`` as a :class:`FlightLog` (a path is read with ``need="battery"``)."""
    if isinstance(log, FlightLog):
        return log
    if isinstance(log, str | os.PathLike):
        return read_log(log, need="battery")
    raise TypeError(f"`log` = {log!r}: expected a FlightLog or a path")
