"""The flight-stack parameters a fitted pack suggests (:func:`parameters_to_set`) and the stack's
own battery compensation as the log's parameters configure it (:func:`stack_compensation`).

Every value is derived from the fit (:class:`vdrone.BatteryFit`) and the logged current, then
clipped into the parameter's documented range (a clipped value says so). The documentation
cited for each is the upstream parameter definition:

* PX4: ``src/lib/battery/module.yaml`` (``BAT${i}_*``, rendered in the PX4 parameter reference,
  https://docs.px4.io/main/en/advanced_config/parameter_reference.html) and
  ``src/modules/mc_rate_control/mc_rate_control_params.c`` (``MC_BAT_SCALE_EN``);
* ArduPilot: ``libraries/AP_Motors/AP_MotorsMulticopter.cpp`` (``MOT_BAT_VOLT_MAX/MIN``) and
  ``libraries/AP_BattMonitor/AP_BattMonitor_Params.cpp`` (``BATT_ARM_VOLT``,
  ``BATT_LOW_VOLT``), rendered in https://ardupilot.org/copter/docs/parameters.html.

Derivations (``N`` cells, ``R = R₀ + Σ Rₖ`` the fitted DC resistance of the pack, ``I_hover``
the median current while flying, ``I_max`` the 99th percentile of the logged current, ``Q`` the
fitted capacity, ``OCV`` the fit's per-cell table):

* ``BAT1_R_INTERNAL = R / N`` (Ω per cell: the steady sag per ampere, what PX4's load
  compensation ``V_cell + I R_internal`` needs);
* ``BAT1_V_LOAD_DROP = R I_max / N`` (V per cell at the largest logged load, a lower bound of
  the full-throttle load);
* ``BAT1_N_CELLS = N``; ``BAT1_V_CHARGED``/``BAT1_V_EMPTY`` checked against the resting voltage
  per cell and the fit's end-of-flight OCV;
* ``MOT_BAT_VOLT_MAX = 4.2 N`` (range 6–53 V) and ``MOT_BAT_VOLT_MIN = 3.3 N`` (6–42 V), the
  recommendations of the current ``AP_MotorsMulticopter.cpp`` (older releases recommended 4.4 N
  and 3.5 N within 6–35 V), beside the loaded range the log shows;
* ``BATT_LOW_VOLT = N OCV(s_res) − R I_hover``: the loaded voltage at the logged hover load when
  the pack is at the reserve SoC ``s_res`` (default 25 %); the reserve it leaves is
  ``s_res Q`` A h, ``60 s_res Q / I_hover`` minutes at that load;
* ``BATT_LOW_VOLT`` and ``BATT_ARM_VOLT`` have no documented range upstream (units V): they are
  bounded here to 0–100 V;
* ``BATT_ARM_VOLT = N OCV(s_res + ΔSoC)`` with ``ΔSoC`` the SoC the logged flight used: a pack
  armed below it would end a flight like this one under the reserve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .battery_fit import BatteryFit, ocv, rest_threshold
from .logs import FlightLog

__all__ = ["Suggestion", "parameters_to_set", "stack_compensation"]

_PX4_BAT = "PX4 src/lib/battery/module.yaml"
_PX4_MC = "PX4 src/modules/mc_rate_control/mc_rate_control_params.c"
_AP_MOT = "ArduPilot libraries/AP_Motors/AP_MotorsMulticopter.cpp"
_AP_BATT = "ArduPilot libraries/AP_BattMonitor/AP_BattMonitor_Params.cpp"


@dataclass
class Suggestion:
    """One parameter: the value derived, its documented range, the log's current value."""

    stack: str
    """``"PX4"`` or ``"ArduPilot"``."""
    name: str
    """Parameter name."""
    value: float | None
    """Suggested value (``None``: a check only)."""
    unit: str
    """Unit of the value."""
    low: float
    """Documented minimum."""
    high: float
    """Documented maximum."""
    doc: str
    """The upstream file that documents it."""
    derivation: str
    """How the value follows from the fit."""
    logged: float | None = None
    """The value the log's parameters hold, if any."""

    def to_dict(self) -> dict[str, Any]:
        """Plain values."""
        return dict(self.__dict__)


def _clip(s: Suggestion) -> Suggestion:
    if s.value is not None and not s.low <= s.value <= s.high:
        raw = s.value
        s.value = float(min(max(raw, s.low), s.high))
        s.derivation += f" (derived {raw:.4g}, clipped into the documented range)"
    if s.value is not None:
        s.value = round(s.value, 4)
    return s


def _flying(fit: BatteryFit) -> Any:
    return fit.current > rest_threshold(fit.current)


def parameters_to_set(fit: BatteryFit, log: FlightLog, *, reserve: float = 0.25) -> list[
        Suggestion]:
    """The parameters of both stacks the fit suggests (see the module doc); ``reserve``: the
    SoC left at ``BATT_LOW_VOLT`` (0–0.9)."""
    if not 0.0 <= reserve <= 0.9:
        raise ValueError(f"`reserve` = {reserve!r} (expected a fraction in [0, 0.9])")
    n, r = fit.cells, fit.resistance
    fly = _flying(fit)
    i_hover = float(np.median(fit.current[fly])) if np.any(fly) else float(np.median(fit.current))
    i_max = float(np.percentile(fit.current, 99))
    p = log.params
    used = fit.charge_ah / fit.capacity_ah
    v_rest = fit.rest_voltage
    soc_end = fit.soc_end
    low_v = n * float(ocv(np.array([reserve]), fit.table)[0]) - r * i_hover
    arm_soc = min(1.0, reserve + used)
    arm_v = n * float(ocv(np.array([arm_soc]), fit.table)[0])
    minutes = 60.0 * reserve * fit.capacity_ah / i_hover if i_hover > 0 else math.inf
    known = fit.capacity_identified
    reserve_text = (f"leaves {reserve * fit.capacity_ah:.2f} A h, {minutes:.1f} min at that load"
                    if known else "the reserve in A h and minutes is unknown: the flight does "
                    "not identify the capacity")
    out = [
        Suggestion("PX4", "BAT1_R_INTERNAL", r / n, "Ω", 0.0, 0.2, _PX4_BAT,
                   f"fitted DC resistance {r:.4f} Ω / {n} cells", p.get("BAT1_R_INTERNAL",
                                                                      p.get("BAT_R_INTERNAL"))),
        Suggestion("PX4", "BAT1_V_LOAD_DROP", r * i_max / n, "V", 0.07, 0.5, _PX4_BAT,
                   f"{r:.4f} Ω × {i_max:.1f} A (99th percentile of the logged current) / {n} "
                   "cells; PX4 uses it only when BAT1_R_INTERNAL is negative",
                   p.get("BAT1_V_LOAD_DROP", p.get("BAT_V_LOAD_DROP"))),
        Suggestion("PX4", "BAT1_N_CELLS", float(n), "", 1.0, 50.0, _PX4_BAT,
                   next(x for x in fit.notes if x.startswith("cells")),
                   p.get("BAT1_N_CELLS", p.get("BAT_N_CELLS"))),
        Suggestion("PX4", "BAT1_V_CHARGED", None, "V", 3.0, 5.0, _PX4_BAT,
                   "check: " + ("no resting voltage before take-off" if v_rest is None else
                                f"the pack rested at {v_rest / n:.3f} V/cell before take-off"),
                   p.get("BAT1_V_CHARGED", p.get("BAT_V_CHARGED"))),
        Suggestion("PX4", "BAT1_V_EMPTY", None, "V", 2.5, 4.0, _PX4_BAT,
                   f"check: the fit ends the flight at OCV "
                   f"{float(ocv(np.array([soc_end]), fit.table)[0]):.3f} V/cell (SoC "
                   f"{100 * soc_end:.0f} %)", p.get("BAT1_V_EMPTY", p.get("BAT_V_EMPTY"))),
        Suggestion("ArduPilot", "MOT_BAT_VOLT_MAX", 4.2 * n, "V", 6.0, 53.0, _AP_MOT,
                   f"4.2 V × {n} cells (upstream recommendation); the log's highest voltage "
                   f"{float(np.max(fit.voltage)):.2f} V", p.get("MOT_BAT_VOLT_MAX")),
        Suggestion("ArduPilot", "MOT_BAT_VOLT_MIN", 3.3 * n, "V", 6.0, 42.0, _AP_MOT,
                   f"3.3 V × {n} cells (upstream recommendation); the log's lowest loaded "
                   f"voltage {float(np.min(fit.voltage)):.2f} V", p.get("MOT_BAT_VOLT_MIN")),
        Suggestion("ArduPilot", "BATT_LOW_VOLT", low_v, "V", 0.0, 100.0, _AP_BATT,
                   f"{n} × OCV({100 * reserve:.0f} % SoC) − {r:.4f} Ω × {i_hover:.1f} A "
                   f"(median flying current): {reserve_text}; upstream documents no range "
                   "(units V), bounded here to 0–100 V",
                   p.get("BATT_LOW_VOLT", p.get("LOW_VOLT"))),
        Suggestion("ArduPilot", "BATT_ARM_VOLT", arm_v if known else None, "V", 0.0, 100.0,
                   _AP_BATT,
                   (f"{n} × OCV({100 * arm_soc:.0f} % SoC): the logged flight used "
                    f"{100 * used:.0f} % of the fitted {fit.capacity_ah:.2f} A h; armed below it "
                    f"a flight like this one ends under the {100 * reserve:.0f} % reserve")
                   if known else "not derived: the flight does not identify the capacity, so "
                   "the share of the pack it used is unknown", p.get("BATT_ARM_VOLT")),
        # (BATT_ARM_VOLT: no upstream range either, units V; bounded here to 0–100 V)
    ]
    return [_clip(s) for s in out]


def stack_compensation(log: FlightLog) -> dict[str, Any]:
    """Whether the log's parameters configure a battery compensation of the thrust: PX4
    ``MC_BAT_SCALE_EN`` (thrust and torque scaled by the battery's scale), ArduCopter
    ``MOT_BAT_VOLT_MAX > 0`` (3.3 and later: thrust scaled by ``MOT_BAT_VOLT_MAX / V``, the
    resting-voltage estimate clamped to ``[MOT_BAT_VOLT_MIN, MOT_BAT_VOLT_MAX]``). ``active``:
    ``True``/``False``, or ``None`` when the log's parameter set has neither (firmware without
    the feature, or parameters not logged)."""
    p = log.params
    if "MC_BAT_SCALE_EN" in p:
        on = p["MC_BAT_SCALE_EN"] > 0
        return {"stack": "PX4", "parameter": "MC_BAT_SCALE_EN", "active": on,
                "doc": _PX4_MC, "detail": f"MC_BAT_SCALE_EN = {p['MC_BAT_SCALE_EN']:g}"}
    if "MOT_BAT_VOLT_MAX" in p:
        vmax, vmin = p["MOT_BAT_VOLT_MAX"], p.get("MOT_BAT_VOLT_MIN", 0.0)
        on = vmax > 0 and vmin > 0 and vmax > vmin
        return {"stack": "ArduPilot", "parameter": "MOT_BAT_VOLT_MAX/MIN", "active": on,
                "doc": _AP_MOT, "detail": f"MOT_BAT_VOLT_MAX = {vmax:g}, MOT_BAT_VOLT_MIN = "
                f"{vmin:g}", "volt_max": vmax, "volt_min": vmin}
    return {"stack": "PX4" if "PX4" in log.format else "ArduPilot", "parameter": None,
            "active": None, "doc": "", "detail": "the log's parameters have no battery "
            "compensation (MC_BAT_SCALE_EN on PX4, MOT_BAT_VOLT_MAX on ArduCopter 3.3+): this "
            "firmware does not scale the thrust with the voltage"}


def compensated_share(log: FlightLog, v_start: float, v_end: float) -> float | None:
    """The share of a voltage drop ``v_start → v_end`` (V) that the stack's compensation
    covers: ArduCopter scales the thrust by the voltage clamped to ``[MOT_BAT_VOLT_MIN,
    MOT_BAT_VOLT_MAX]``, so it covers the part of the drop inside that band,
    ``(clamp(v_start) − clamp(v_end)) / (v_start − v_end)``; PX4's ``MC_BAT_SCALE_EN`` scales by
    the battery's own estimate over its whole range (share 1). ``None`` without an active
    compensation or without a drop."""
    comp = stack_compensation(log)
    if not comp["active"] or v_start <= v_end:
        return None
    if comp["stack"] == "PX4":
        return 1.0
    lo, hi = comp["volt_min"], comp["volt_max"]
    covered = min(max(v_start, lo), hi) - min(max(v_end, lo), hi)
    return float(covered / (v_start - v_end))
