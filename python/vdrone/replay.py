"""Offline observers on a real flight: :func:`replay` runs vd-core's VDO and NDO (through the
wheel: :class:`vdrone.VDO`, :class:`vdrone.NDO`) over a :class:`~vdrone.logs.FlightLog`'s hover.

The observers' model (docs/DESIGN.md §4.1) is ``m v̇ = m g e3 − (f − Δf) Θ`` with ``Θ = R e3`` the
thrust axis (body z, NED), ``f`` the commanded collective thrust and ``Δf`` the lift loss (positive
= lift lost). A log carries the *normalised* thrust set-point ``T`` (0–1), so:

* with a vehicle (a :class:`vdrone.Config`, a config-like or a TOML file; its ``vehicle.mass`` and
  the collective maximum thrust ``T_max`` of its rotor model at ``V_ref``, as
  :class:`vdrone.HoverThrustEstimator` computes it), ``f = T T_max`` (N) and ``Δf̂`` is in newtons;
* without one, the observers run per unit mass (``m = 1`` kg) with ``f = η₀ T``, where
  ``η₀ = mean(−f_z) / mean(T)`` over the first ``reference`` seconds of the hover (``f_z`` the
  accelerometer's specific force along z_B): ``Δf̂`` is then in m/s² and needs no vehicle data.

Either way the result is also given as a **thrust-effectiveness** ratio relative to the start of
the hover: ``ε = (f − Δf̂) / f`` divided by its mean over the reference span, for the VDO, for the
NDO (``Δf̂ = Θᵀ ΔF̂``) and, measured directly without an observer, ``η/η₀`` with ``η = −f_z / T``.
Beside them the ratio that the battery voltage alone predicts for an open-loop ESC,
``(V/V₀)²`` (rotor speed ∝ voltage at a fixed command, thrust ∝ speed²), i.e. a lift loss of
``1 − (V/V₀)²``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._vdrone import NDO, VDO, InputError, LogError
from .components import HoverThrustEstimator
from .config import Config, resolve
from .logs import FlightLog, read_log
from .logs._flightlog import REQUIRED
from .record import _time

__all__ = ["Replay", "hover_window", "replay"]

F64 = npt.NDArray[np.float64]


def _smooth(x: F64, t: F64, seconds: float) -> F64:
    """Centred moving average over ``seconds`` (by sample count at the median step)."""
    if x.size < 3:
        return x.copy()
    dt = float(np.median(np.diff(t)))
    k = max(1, round(seconds / dt))
    if k >= x.size:
        return np.full_like(x, float(np.nanmean(x)))
    kernel = np.ones(k) / k
    pad = np.pad(x, (k // 2, k - 1 - k // 2), mode="edge")
    return np.convolve(pad, kernel, mode="valid")


def hover_window(log: FlightLog, *, max_climb: float = 1.0, max_speed: float = 6.0,
                 max_tilt_deg: float = 25.0, min_height: float = 2.0, min_duration: float = 10.0,
                 trim: float = 1.0) -> tuple[float, float]:
    """The longest span (s, on ``log.t``) of hover (steady-altitude flight): vertical speed
    (1-s average) below ``max_climb`` (m/s), horizontal speed below ``max_speed`` (m/s), tilt
    below ``max_tilt_deg``, at least ``min_height`` (m) above the position of the first second,
    thrust set-point above 0.05; ``trim`` seconds are cut at both ends (take-off and landing
    transients). Raises :class:`vdrone.LogError` if no span of ``min_duration`` (s) is found."""
    t = log.t
    climb = _smooth(np.abs(log.velocity[:, 2]), t, 1.0)
    speed = _smooth(np.linalg.norm(log.velocity[:, :2], axis=1), t, 1.0)
    q = log.attitude
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))
    ground = float(np.nanmedian(log.position[t <= t[0] + 1.0, 2]))
    height = ground - log.position[:, 2]
    ok = (climb < max_climb) & (speed < max_speed) & (_smooth(tilt, t, 1.0) < max_tilt_deg) \
        & (height > min_height) & (log.thrust_command > 0.05) & np.isfinite(log.thrust_command)
    best = (0.0, 0.0)
    start = None
    for i, flag in enumerate(np.append(ok, False)):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            a, b = float(t[start]), float(t[i - 1])
            if b - a > best[1] - best[0]:
                best = (a, b)
            start = None
    a, b = best[0] + trim, best[1] - trim
    if b - a < min_duration:
        raise LogError(
            f"{log.path}: no hover of at least {min_duration:g} s found (|v_z| < {max_climb:g} "
            f"m/s, horizontal speed < {max_speed:g} m/s, tilt < {max_tilt_deg:g}°, height > "
            f"{min_height:g} m; longest {max(0.0, b - a):.1f} s); give `window=(start, end)`")
    return (a, b)


@dataclass
class Replay:
    """The result of :func:`replay` over the hover window (every array over ``t``).

    Ratios are dimensionless, relative to the mean over the first ``reference`` s of the window;
    ``lift_loss_*`` are in N with a vehicle, m/s² (N per kg) without (``unit`` says which)."""

    log: FlightLog
    window: tuple[float, float]
    reference: float
    indices: npt.NDArray[np.intp]
    t: F64
    thrust: F64
    applied_thrust: F64
    mass: float
    unit: str
    thrust_max: float | None
    config: Config | None
    lift_loss_vdo: F64
    lift_loss_ndo: F64
    force_ndo: F64
    effectiveness_measured: F64
    effectiveness_vdo: F64
    effectiveness_ndo: F64
    effectiveness_voltage: F64 | None
    voltage: F64 | None
    current: F64 | None
    summary: dict[str, Any] = field(default_factory=dict)


def _vehicle(vehicle: Any) -> tuple[Config | None, float | None, float | None]:
    if vehicle is None:
        return None, None, None
    if isinstance(vehicle, str | os.PathLike) and not os.path.isfile(os.fspath(vehicle)) \
            and os.fspath(vehicle) != "paper":
        raise InputError(f"`vehicle` = {os.fspath(vehicle)!r}: no such TOML file")
    cfg = resolve(vehicle)
    thrust_max = HoverThrustEstimator(cfg).thrust_max
    return cfg, float(cfg["vehicle"]["mass"]), float(thrust_max)


def _window(window: Any) -> tuple[float, float]:
    """``window=(start, end)`` (s) as two floats; else the typed error naming ``window``."""
    if isinstance(window, str | bytes) or not isinstance(window, Sequence):
        raise TypeError(f"`window` must be (start, end) in s, got {window!r}")
    if len(window) != 2:
        raise TypeError(f"`window` = {window!r}: {len(window)} values (expected (start, end) "
                        "in s)")
    return _time(window[0], "start"), _time(window[1], "end")


def replay(log: FlightLog | str | os.PathLike[str], *, vehicle: Any = None,
           window: tuple[float, float] | None = None, reference: float = 5.0,
           gain: float | None = None, gravity: float = 9.81,
           vdo_variant: str = "corrected") -> Replay:
    """Run the VDO and the NDO over the hover of ``log`` (a :class:`FlightLog` or a path) at the
    log's own sample times (see the module doc).

    ``vehicle``: ``None`` (dimensionless), or a config-like / TOML path giving mass and thrust
    model; ``window``: ``(start, end)`` s on ``log.t`` (default :func:`hover_window`);
    ``reference``: the span (s) at the start of the window that defines the ratios' 1; ``gain``:
    the observers' bandwidth λ (1/s, default vd-core's, both observers the same);
    ``vdo_variant``: ``"corrected"`` (vd-core's default, with the ``− ζ̇ m v`` term) or
    ``"literal"`` (the paper's equation as printed).

    ``summary`` holds the figures of the report: end-of-hover ratios (mean over the last
    ``reference`` s), their correlation with the voltage prediction (1-s averages), the slope of
    the VDO's lift loss against the voltage prediction's."""
    if not isinstance(log, FlightLog):
        log = read_log(log)
    for signal in REQUIRED:
        log.require(signal, "replay")
    if not (isinstance(reference, int | float) and math.isfinite(reference) and reference > 0):
        raise InputError(f"`reference` = {reference!r} (expected a positive number of seconds)")
    cfg, mass, thrust_max = _vehicle(vehicle)
    a, b = hover_window(log) if window is None else _window(window)
    if not (math.isfinite(a) and math.isfinite(b) and b - a > reference):
        raise InputError(f"`window` = ({a}, {b}) (expected start < end, longer than "
                         f"`reference` = {reference} s)")
    spec = log.specific_force
    finite = np.isfinite(log.thrust_command) & np.all(np.isfinite(spec), axis=1) \
        & np.all(np.isfinite(log.velocity), axis=1) & np.all(np.isfinite(log.attitude), axis=1) \
        & np.all(np.isfinite(log.body_rate), axis=1)
    idx = np.nonzero((log.t >= a) & (log.t <= b) & finite)[0]
    if idx.size < 10:
        raise LogError(f"{log.path}: only {idx.size} complete samples in the window ({a}, {b}) s")
    t = log.t[idx]
    thrust = log.thrust_command[idx]
    up = -spec[idx, 2]
    ref = t <= t[0] + reference
    eta0 = float(np.mean(up[ref]) / np.mean(thrust[ref]))
    if mass is None or thrust_max is None:
        m, f, unit = 1.0, thrust * eta0, "m/s² (N per kg)"
    else:
        m, f, unit = mass, thrust * thrust_max, "N"
    dt = np.diff(t, prepend=t[0] - (t[1] - t[0]))
    q = log.attitude[idx]
    v = log.velocity[idx]
    w = log.body_rate[idx]
    axis = np.stack([2 * (q[:, 1] * q[:, 3] + q[:, 0] * q[:, 2]),
                     2 * (q[:, 2] * q[:, 3] - q[:, 0] * q[:, 1]),
                     1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2)], axis=1)  # Θ = R e3
    # start both observers at the static estimate of the reference span, Δf₀ = mean(f − m f_up)
    # (≈ 0 per unit mass by the choice of η₀; the model's offset with a vehicle)
    df0 = float(np.mean(f[ref] - m * up[ref]))
    vdo = VDO(gain, df0, mass=m, gravity=gravity, variant=vdo_variant)
    ndo = NDO(gain, df0 * axis[0], mass=m, gravity=gravity)
    ll_vdo = vdo.run(v, q, w, f, dt)
    force = ndo.run(v, q, w, f, dt)
    ll_ndo = np.sum(force * axis, axis=1)

    def rel(x: F64) -> F64:
        return x / float(np.mean(x[ref]))

    eff_meas = rel(up / thrust)
    eff_vdo = rel((f - ll_vdo) / f)
    eff_ndo = rel((f - ll_ndo) / f)
    voltage = current = eff_v = None
    if log.battery_voltage is not None and np.all(np.isfinite(log.battery_voltage[idx])):
        voltage = log.battery_voltage[idx]
        current = log.battery_current[idx] if log.battery_current is not None else None
        eff_v = (voltage / float(np.mean(voltage[ref]))) ** 2
    r = Replay(log=log, window=(float(t[0]), float(t[-1])), reference=float(reference),
               indices=idx, t=t, thrust=thrust, applied_thrust=f, mass=m, unit=unit,
               thrust_max=thrust_max, config=cfg, lift_loss_vdo=ll_vdo, lift_loss_ndo=ll_ndo,
               force_ndo=force, effectiveness_measured=eff_meas, effectiveness_vdo=eff_vdo,
               effectiveness_ndo=eff_ndo, effectiveness_voltage=eff_v, voltage=voltage,
               current=current)
    r.summary = _summary(r)
    return r


def _summary(r: Replay) -> dict[str, Any]:
    end = r.t >= r.t[-1] - r.reference
    body = r.t > r.t[0] + r.reference
    s: dict[str, Any] = {
        "window_s": list(r.window), "reference_s": r.reference, "samples": int(r.t.size),
        "rate_hz": float(1.0 / np.median(np.diff(r.t))), "unit": r.unit,
        "thrust_start": float(np.mean(r.thrust[r.t <= r.t[0] + r.reference])),
        "thrust_end": float(np.mean(r.thrust[end])),
        # how often the velocity estimate the observers differentiate actually changes
        "velocity_update_hz": float(np.count_nonzero(np.any(np.diff(
            r.log.velocity[r.indices], axis=0) != 0, axis=1)) / (r.t[-1] - r.t[0])),
    }
    for name in ("measured", "vdo", "ndo", "voltage"):
        e = getattr(r, f"effectiveness_{name}")
        s[f"effectiveness_end_{name}"] = None if e is None else float(np.mean(e[end]))
    s["lift_loss_end_vdo"] = float(np.mean(r.lift_loss_vdo[end]))
    s["lift_loss_end_ndo"] = float(np.mean(r.lift_loss_ndo[end]))
    if r.effectiveness_voltage is not None and np.count_nonzero(body) > 10:
        lv = _smooth(1 - r.effectiveness_voltage, r.t, 1.0)[body]
        for name in ("measured", "vdo", "ndo"):
            le = _smooth(1 - getattr(r, f"effectiveness_{name}"), r.t, 1.0)[body]
            s[f"correlation_{name}_voltage"] = float(np.corrcoef(le, lv)[0, 1])
            s[f"slope_{name}_voltage"] = float(np.dot(lv, le) / np.dot(lv, lv))
        s["voltage_start"] = float(np.mean(r.voltage[r.t <= r.t[0] + r.reference])) \
            if r.voltage is not None else None
        s["voltage_end"] = float(np.mean(r.voltage[end])) if r.voltage is not None else None
    return s
