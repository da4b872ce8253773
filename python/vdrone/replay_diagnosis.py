"""Why the VDO's lift loss on a real flight differs from the NDO's and the measurement:
:func:`vdo_diagnosis` replays the same window with one ingredient changed at a time and reports
each run's end-of-window lift loss beside the reference figures.

The observers (docs/DESIGN.md §4.3–4.4) both filter the residual force ``r = m v̇ − m g e3 + f Θ``
of the differentiated velocity: in continuous time the VDO is the first-order filter of the
projection ``Θᵀ r``, the NDO the projection ``Θᵀ`` of the filtered 3-vector ``r``; the two agree
over a 5-s mean unless the axis ``Θ`` moves within the filter's time constant while ``r`` has
components across it. The VDO gets ``Θᵀ r`` through ``d(Θᵀ m v)/dt = Θᵀ m v̇ + Θ̇ᵀ m v``: in
discrete time the product's increment has the extra term ``ΔΘᵀ m Δv``, which does not vanish
when the tilt and the horizontal velocity change together (they do: a tilt is how a multirotor
accelerates sideways). The runs separate the candidates:

* ``as logged``: the replay of the report;
* ``axis smoothed``: ``Θ`` (the attitude) through a centred 1-s moving average — removes the
  axis' fast motion, keeps its mean;
* ``velocity smoothed``: ``v`` through a centred 1-s moving average — removes the
  differentiation noise;
* ``vertical only``: the horizontal velocity set to zero and the attitude to level — the VDO
  then sees only the vertical channel ``m v̇_z − m g + f`` (what the accelerometer measurement
  uses), no axis at all;
* ``rate from the attitude``: the body rate replaced by the rate of the logged attitude itself
  (``2 vec(q̄ₖ₋₁ ⊗ qₖ)/Δt``): ``Θ̇`` consistent with ``Θ`` (the VDO's ``ζ̇ = λ Θ̇ᵀ`` comes from
  the gyro, ``Θ`` from the attitude estimate);
* ``literal VDO``: the paper's equation as printed (no ``− ζ̇ m v`` term, vd-core's
  ``VdoVariant::PaperLiteral``);
* ``projected residual``: no observer, the 5-s mean of ``Θᵀ r`` computed here (``v̇`` by
  backward differences), and ``Θᵀ`` of the mean ``r``.

Each figure is the lift loss in % of the start-of-window thrust, like the report's table.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from ._vdrone import VDO
from .logs import FlightLog
from .replay import Replay, _smooth, replay

__all__ = ["vdo_diagnosis"]

F64 = npt.NDArray[np.float64]


def _loss(r: Replay, name: str) -> float:
    e = getattr(r, f"effectiveness_{name}")
    end = r.t >= r.t[-1] - r.reference
    return float(100.0 * (1.0 - np.mean(e[end])))


def _smoothed(log: FlightLog, field: str, seconds: float) -> FlightLog:
    x = np.array(getattr(log, field), dtype=np.float64)
    for k in range(x.shape[1]):
        x[:, k] = _smooth(x[:, k], log.t, seconds)
    if field == "attitude":
        x /= np.linalg.norm(x, axis=1, keepdims=True)
    changes: dict[str, Any] = {field: x}
    return dataclasses.replace(log, **changes)


def _attitude_rate(log: FlightLog) -> F64:
    """Body rate (rad/s) of the logged attitude: ``2 vec(q̄ₖ₋₁ ⊗ qₖ) / Δt``."""
    q = log.attitude
    a, b = q[:-1], q[1:]
    w1, x1, y1, z1 = a[:, 0], -a[:, 1], -a[:, 2], -a[:, 3]
    w2, x2, y2, z2 = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    d = np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                  w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                  w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                  w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=1)
    d[d[:, 0] < 0] *= -1.0
    out = np.empty_like(log.body_rate)
    out[1:] = 2.0 * d[:, 1:] / np.diff(log.t)[:, None]
    out[0] = out[1]
    return np.asarray(out, dtype=np.float64)


def vdo_diagnosis(r: Replay) -> dict[str, Any]:
    """The runs of the module doc over ``r``'s window (same reference span and gain):
    ``{run: {"vdo": %, "ndo": %}}`` plus ``"projected residual"`` and ``"measured"`` (%)."""
    log = r.log
    window = (float(r.t[0]) - 1e-9, float(r.t[-1]) + 1e-9)
    runs: dict[str, Any] = {}

    def run(name: str, lg: FlightLog, variant: str = "corrected") -> None:
        rr = replay(lg, window=window, reference=r.reference, vdo_variant=variant)
        runs[name] = {"vdo": _loss(rr, "vdo"), "ndo": _loss(rr, "ndo")}

    runs["as logged"] = {"vdo": _loss(r, "vdo"), "ndo": _loss(r, "ndo")}
    run("axis smoothed", _smoothed(log, "attitude", 1.0))
    run("velocity smoothed", _smoothed(log, "velocity", 1.0))
    level = np.zeros_like(log.attitude)
    level[:, 0] = 1.0
    v = np.array(log.velocity)
    v[:, :2] = 0.0
    run("vertical only", dataclasses.replace(log, velocity=v, attitude=level))
    run("rate from the attitude", dataclasses.replace(log, body_rate=_attitude_rate(log)))
    run("literal VDO", log, "literal")
    # the residual itself, no observer (per unit mass, f = η₀ T as the replay does)
    idx = r.indices
    t = r.t
    q = log.attitude[idx]
    axis = np.stack([2 * (q[:, 1] * q[:, 3] + q[:, 0] * q[:, 2]),
                     2 * (q[:, 2] * q[:, 3] - q[:, 0] * q[:, 1]),
                     1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2)], axis=1)
    vel = log.velocity[idx]
    vdot = np.diff(vel, axis=0) / np.diff(t)[:, None]
    g = np.array([0.0, 0.0, 9.81])
    res = r.mass * (vdot - g) + r.applied_thrust[1:, None] * axis[1:]
    f = r.applied_thrust[1:]
    tt = t[1:]
    ref = tt <= tt[0] + r.reference
    end = tt >= tt[-1] - r.reference

    def pct(x_end: float, x_ref: float, f_end: float, f_ref: float) -> float:
        return float(100.0 * (1.0 - ((f_end - x_end) / f_end) / ((f_ref - x_ref) / f_ref)))

    proj = np.sum(res * axis[1:], axis=1)
    runs["projected residual"] = {
        "mean of Θᵀr": pct(float(np.mean(proj[end])), float(np.mean(proj[ref])),
                           float(np.mean(f[end])), float(np.mean(f[ref]))),
        "Θᵀ of mean r": pct(float(np.mean(axis[1:][end], axis=0) @ np.mean(res[end], axis=0)),
                            float(np.mean(axis[1:][ref], axis=0) @ np.mean(res[ref], axis=0)),
                            float(np.mean(f[end])), float(np.mean(f[ref]))),
    }
    # the discrete product term: mean of ΔΘᵀ m Δv / Δt over the end span (N per kg)
    cross = np.sum(np.diff(axis, axis=0) * np.diff(vel, axis=0), axis=1) / np.diff(t) * r.mass
    runs["ΔΘᵀ m Δv / Δt"] = {"end_mean": float(np.mean(cross[end])),
                             "reference_mean": float(np.mean(cross[ref])),
                             "thrust_per_kg": float(np.mean(f[end]) / r.mass)}
    # the corrected VDO's extra drive ζ̇ m v = λ Θ̇ᵀ m v (Θ̇ = R (ω × e3) from the gyro), filtered
    # at the VDO's bandwidth: its change between the reference span and the end, in % of thrust
    w = log.body_rate[idx]
    rot = _rotate(q, np.cross(w, np.array([0.0, 0.0, 1.0])))
    drive = np.sum(rot * vel, axis=1)
    lam = float(VDO().gain)
    filt = np.zeros_like(drive)
    decay = np.exp(-lam * np.diff(t, prepend=t[0]))
    for k in range(1, drive.size):
        filt[k] = decay[k] * filt[k - 1] + (1.0 - decay[k]) * drive[k]
    e, rf = t >= t[-1] - r.reference, t <= t[0] + r.reference
    fm = float(np.mean(r.applied_thrust)) / r.mass
    runs["Θ̇ᵀv"] = {"reference_mean": float(np.mean(drive[rf])), "end_mean":
                   float(np.mean(drive[e])), "filtered_change_pct": float(
                       100.0 * (np.mean(filt[e]) - np.mean(filt[rf])) / fm)}
    runs["measured"] = _loss(r, "measured")
    return runs


def _rotate(q: F64, vb: F64) -> F64:
    """``R(q) vb`` per sample (body → NED)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return np.asarray(np.einsum("ijn,nj->ni", r, vb), dtype=np.float64)
