"""Battery identification from a real flight: :func:`fit_battery` fits the simulator's Thevenin
pack (docs/DESIGN.md §5) to a log's battery voltage and current.

Model, per pack (``N`` cells in series), current ``I`` (A, discharge positive), charge drawn
``q(t) = ∫ I dt / 3600`` (A h) since the first battery sample:

* ``V(t) = E₀ − k q(t) − R₀ I(t) − v₁(t)`` (V): open-circuit voltage linear over the flight's SoC
  window (level ``E₀`` V, slope ``k`` V/A h), ohmic ``R₀`` (Ω), one RC branch
* ``v̇₁ = −v₁ / τ + I / C₁``, ``τ = R₁ C₁`` (s), integrated exactly for the current of each sample
  held over the interval that ends at it, starting at its steady state ``v₁(0) = R₁ I(0)``.

The five parameters ``(E₀, k, R₀, R₁, τ)`` are fitted by ``scipy.optimize.least_squares`` (bounded,
``R, k ≥ 0``) on the first ``1 − holdout`` of the log's battery samples (in time); the RMS
residual is reported on that part and on the held-out tail, which the fit never sees.

:meth:`BatteryFit.battery_section` turns the fit into a ``[battery]`` section the simulator
accepts: ``r0_per_cell = R₀/N``, no separate wiring resistance, one RC branch
``r = R₁/N``, ``c = N C₁`` per cell; the simulator's LiPo OCV table is kept, ``soc0`` is where the
table equals ``E₀/N`` and ``capacity_ah`` is the capacity that gives the table's slope there the
fitted slope (``Q = (dOCV/dSoC)(soc0) / (k/N)``). When that is outside [0.1, 100] A h (a flight too
short to identify the slope: ``k`` ≈ 0, the RC branch takes the sag) the capacity is the log's
``BAT_CAPACITY`` parameter if set, else the base config's (an assumption, put in ``notes``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._optional import require
from ._vdrone import InputError, LogError
from .config import Config, resolve
from .logs import FlightLog, Stream, read_log

__all__ = ["BatteryFit", "fit_battery", "thevenin_voltage"]

F64 = npt.NDArray[np.float64]


def thevenin_voltage(t: F64, current: F64, e0: float, k: float, r0: float, r1: float,
                     tau: float) -> F64:
    """The model's bus voltage (V) at the sample times ``t`` (s) for ``current`` (A) (see the
    module doc); ``current[i]`` flows from ``t[i-1]`` to ``t[i]`` (the convention of the
    simulator's ``Battery.discharge``)."""
    dt = np.diff(t, prepend=t[0])
    q = np.cumsum(current * dt) / 3600.0
    log_decay = -dt / tau
    gain = -r1 * np.expm1(log_decay) * current
    # v₁[i] = e^{−dt_i/τ} v₁[i−1] + gain[i], solved in blocks as v₁ = P (v₀ + Σ gain/P) with P the
    # running product of the decays; a block ends before P falls below e^{−50} (no underflow)
    v1 = np.empty_like(current)
    v = r1 * current[0]
    start = 0
    while start < current.size:
        span = np.cumsum(-log_decay[start:])
        end = start + max(1, int(np.searchsorted(span, 50.0, side="right")))
        p = np.exp(np.cumsum(log_decay[start:end]))
        block = p * (v + np.cumsum(gain[start:end] / p))
        v1[start:end] = block
        v = float(block[-1])
        start = end
    return np.asarray(e0 - k * q - r0 * current - v1, dtype=np.float64)


@dataclass
class BatteryFit:
    """A fitted Thevenin pack (pack-level values; see the module doc)."""

    e0: float
    """Open-circuit voltage at the first sample ``E₀`` (V)."""
    ocv_slope: float
    """OCV slope ``k`` (V per A h drawn)."""
    r0: float
    """Ohmic resistance ``R₀`` (Ω)."""
    r1: float
    """RC-branch resistance ``R₁`` (Ω)."""
    tau: float
    """RC time constant ``τ = R₁ C₁`` (s)."""
    cells: int
    """Series cells ``N``."""
    t: F64
    """Battery sample times (s, on the log's time base)."""
    voltage: F64
    """Measured voltage (V)."""
    current: F64
    """Measured current (A)."""
    model: F64
    """The fitted model's voltage (V)."""
    split: float
    """Time (s) where the held-out tail starts."""
    rms_fit: float
    """RMS residual on the fitted part (V)."""
    rms_holdout: float
    """RMS residual on the held-out tail (V)."""
    charge_ah: float
    """Charge drawn over the log (A h)."""
    capacity_param_ah: float | None = None
    """The pack capacity the log's parameters give (``BAT_CAPACITY``… mA h → A h), if set."""
    notes: list[str] = field(default_factory=list)

    @property
    def resistance(self) -> float:
        """Total DC resistance ``R₀ + R₁`` (Ω)."""
        return self.r0 + self.r1

    @property
    def c1(self) -> float:
        """RC-branch capacitance ``C₁ = τ / R₁`` (F)."""
        return self.tau / self.r1 if self.r1 > 0 else math.inf

    def battery_section(self, base: Any = None) -> dict[str, Any]:
        """A ``[battery]`` section (dict) for the simulator: ``base``'s battery (a config-like,
        default the ``paper`` preset) with the fitted values (see the module doc)."""
        cfg = resolve(base)
        bat = dict(cfg["battery"])
        n = self.cells
        table = np.asarray(bat["ocv_table"], dtype=np.float64)
        cell_ocv = self.e0 / n
        lo, hi = float(table[0, 1]), float(table[-1, 1])
        soc0 = float(np.interp(min(max(cell_ocv, lo), hi), table[:, 1], table[:, 0]))
        soc0 = min(max(soc0, 0.05), 1.0)
        seg = int(np.clip(np.searchsorted(table[:, 0], soc0) - 1, 0, len(table) - 2))
        slope = float((table[seg + 1, 1] - table[seg, 1]) / (table[seg + 1, 0] - table[seg, 0]))
        per_cell_k = self.ocv_slope / n
        capacity = slope / per_cell_k if per_cell_k > 1e-9 else math.inf
        if not 0.1 <= capacity <= 100.0:  # the flight did not identify the OCV slope
            capacity = self.capacity_param_ah or float(bat["capacity_ah"])
        bat.update(
            cells=n, soc0=soc0, capacity_ah=float(capacity), r0_per_cell=self.r0 / n,
            wire_resistance=0.0,
            rc_branches=[{"r": max(self.r1 / n, 1e-6), "c": n * min(self.c1, 1e7)}],
        )
        return bat

    def config(self, base: Any = None) -> Config:
        """``base`` (default the ``paper`` preset) with :meth:`battery_section` as its battery,
        validated."""
        cfg = resolve(base).copy()
        cfg["battery"] = self.battery_section(cfg)
        return cfg.validate()

    def to_dict(self) -> dict[str, Any]:
        """The fitted values and residuals (plain floats)."""
        return {
            "e0_v": self.e0, "ocv_slope_v_per_ah": self.ocv_slope, "r0_ohm": self.r0,
            "r1_ohm": self.r1, "tau_s": self.tau, "c1_f": self.c1,
            "resistance_ohm": self.resistance, "cells": self.cells,
            "rms_fit_v": self.rms_fit, "rms_holdout_v": self.rms_holdout,
            "holdout_from_s": self.split, "charge_ah": self.charge_ah, "notes": list(self.notes),
        }


def fit_battery(log: FlightLog | str | os.PathLike[str], *, holdout: float = 0.25,
                cells: int | None = None) -> BatteryFit:
    """Fit the Thevenin pack to ``log``'s battery voltage and current (see the module doc).

    ``holdout``: fraction (0–0.5) of the log's battery time span kept out of the fit, at its end;
    ``cells``: series cell count (default the log's ``BAT_N_CELLS``/``BAT1_N_CELLS``). Raises
    :class:`vdrone.logs.MissingSignalError` if the log has no battery voltage or current,
    :class:`vdrone.InputError` for a bad argument."""
    require("scipy", "logs", "vdrone.fit_battery")
    from scipy.optimize import least_squares

    if not isinstance(log, FlightLog):
        log = read_log(log)
    if not (isinstance(holdout, int | float) and 0.0 <= holdout <= 0.5):
        raise InputError(f"`holdout` = {holdout!r} (expected a fraction in [0, 0.5])")
    v_s: Stream = log.require_stream("battery_voltage", "fit_battery")
    i_s: Stream = log.require_stream("battery_current", "fit_battery")
    n = cells if cells is not None else log.cells
    if n is None:
        raise InputError(f"{log.path}: the log has no BAT_N_CELLS parameter; give `cells`")
    if not (isinstance(n, int) and n >= 1):
        raise InputError(f"`cells` = {n!r} (expected an integer >= 1)")
    t = v_s.t
    current = np.interp(t, i_s.t, i_s.values, left=np.nan, right=np.nan)
    ok = np.isfinite(current) & np.isfinite(v_s.values)
    t, volt, current = t[ok], v_s.values[ok], current[ok]
    if t.size < 50 or np.ptp(current) < 1.0:
        spread = float(np.ptp(current)) if t.size else 0.0
        raise LogError(f"{log.path}: fit_battery needs a varying measured current (got "
                       f"{t.size} samples, current range {spread:.2f} A)")
    split = float(t[0] + (1.0 - holdout) * (t[-1] - t[0]))
    train = t < split if holdout > 0 else np.ones(t.size, dtype=bool)

    def residual(p: F64) -> F64:
        return thevenin_voltage(t[train], current[train], *p) - volt[train]

    x0 = np.array([volt[0] + 0.02 * current[0], 0.1, 0.02, 0.01, 10.0])
    vmax = float(np.max(volt))
    res = least_squares(residual, x0, bounds=([0.5 * vmax, 0.0, 0.0, 0.0, 0.1],
                                              [1.5 * vmax, 1e3, 1.0, 1.0, 300.0]),
                        x_scale=[1.0, 0.1, 0.01, 0.01, 10.0])
    e0, k, r0, r1, tau = (float(x) for x in res.x)
    model = thevenin_voltage(t, current, e0, k, r0, r1, tau)
    err = model - volt
    rms_fit = float(np.sqrt(np.mean(err[train] ** 2)))
    rms_hold = float(np.sqrt(np.mean(err[~train] ** 2))) if np.any(~train) else math.nan
    charge = float(np.sum(current[:-1] * np.diff(t)) / 3600.0)
    notes = []
    if not res.success:
        notes.append(f"least_squares did not converge: {res.message}")
    for name, val, lo, hi in (("tau", tau, 0.1, 300.0), ("ocv_slope", k, 0.0, 1e3)):
        if math.isclose(val, lo, abs_tol=1e-9) or math.isclose(val, hi, rel_tol=1e-6):
            notes.append(f"{name} = {val:g} is at its bound [{lo:g}, {hi:g}]")
    cap = next((log.params[p] / 1000.0 for p in ("BAT1_CAPACITY", "BAT_CAPACITY",
                                                  "BATT_CAPACITY")
                if log.params.get(p, -1.0) > 0), None)
    if k / n < 1e-9:
        notes.append("the OCV slope is not identified by this flight (k ≈ 0: the RC branch "
                     "takes the sag); the [battery] section's capacity is "
                     + (f"the log's BAT_CAPACITY ({cap:g} A h)" if cap else
                        "the base config's (no capacity parameter in the log): an assumption"))
    return BatteryFit(capacity_param_ah=cap, e0=e0, ocv_slope=k, r0=r0, r1=r1, tau=tau, cells=n,
                      t=t, voltage=volt, current=current, model=model, split=split, rms_fit=rms_fit,
                      rms_holdout=rms_hold, charge_ah=charge, notes=notes)
