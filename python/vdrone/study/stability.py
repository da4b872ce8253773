"""Stability map of the VDO's limit cycle (issue 13 §4, first question).

Does the limit cycle of docs/VDO_AXIS_COUPLING.md survive a change of the attitude gain ``K_η``
(``controller.rotational.k_eta``, roll and pitch; 12 s⁻¹ in the preset, not from the paper) and of
the motor time constant ``τ_m`` (``rotors.time_constant``, the plant only: the controller has no
model of the rotor lag — its airframe model is mass, inertia and the allocation's geometry,
coefficients, ``K_v``, ``V_ref`` and command range, ``SimConfig::vehicle_params`` /
``allocation_params`` in ``crates/vd-sim/src/config/sim.rs``)?

For every ``(K_η, τ_m)`` of a grid and every controller of :data:`CONTROLLERS` one flight is flown
in which the lift-loss ratio ``ρ = Δf/(f − Δf)`` ramps up: the paper circle on a pack of reduced
capacity (``battery.capacity_ah``, :class:`Ramp`), so that the same sag that the 3.3 A h pack builds
over minutes builds over one flight, until the cut-off. :func:`detect_onset` finds the time at
which the limit cycle sets in — the band-passed roll/pitch attitude error's windowed RMS rises above
a threshold and stays there (:class:`Detector`, the 1° RMS of the κ sweep of
``vdrone.analysis.axis_coupling``, here restricted to the band of the attitude mode so that the
circle's own tracking error does not count) — and the ρ reached then; "no onset" is ``None`` with
the largest ρ the flight reached. Beside it, the lifted linear model of
:mod:`vdrone.analysis.axis_coupling_model` with the same gains gives the predicted critical ρ.

:func:`section` flies it (``Settings.quick()`` flies a two-point grid), :func:`markdown` writes the
report section and :func:`figure` the map.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.lib.stride_tricks import sliding_window_view
from scipy import signal

from ..analysis.axis_coupling_model import Gains, critical_rho, dominant, eta_of
from ..config import Config, preset
from ..flight import Flight, simulate_many
from ..plot import save
from .catalogue import SENSOR_NOISE
from .flying import Settings

__all__ = [
    "CONTROLLERS",
    "EXCITATIONS",
    "KETA_GRID",
    "QUICK_KETA_GRID",
    "QUICK_TAU_GRID",
    "TAU_GRID",
    "Detector",
    "Ramp",
    "band_error",
    "detect_onset",
    "figure",
    "markdown",
    "noise_floor",
    "predicted",
    "ramp_config",
    "section",
]

#: The controllers mapped: the paper's VDO, the NDO comparator, the VDO with its torque authority.
CONTROLLERS: tuple[str, ...] = ("vdo", "ndo", "vdo-torque")
#: How the flights are excited: the study's sensor noise, or ideal sensors.
EXCITATIONS: tuple[str, ...] = ("noise", "ideal")
#: Roll/pitch attitude gains K_η (s⁻¹) of the full map: half to twice the preset's 12.
KETA_GRID: tuple[float, ...] = (6.0, 9.0, 12.0, 18.0, 24.0)
#: Motor time constants τ_m (s) of the full map: 20–80 ms around the preset's 30 ms (small
#: multirotor motors and props span about this range; not measured for this airframe).
TAU_GRID: tuple[float, ...] = (0.02, 0.03, 0.05, 0.08)
#: The quick map (``Settings.quick()``): the preset point and the doubled attitude gain.
QUICK_KETA_GRID: tuple[float, ...] = (12.0, 24.0)
#: The quick map's τ_m (s): the preset's.
QUICK_TAU_GRID: tuple[float, ...] = (0.03,)


@dataclass(frozen=True)
class Ramp:
    """The flight in which ρ ramps up: the paper circle from a full pack of reduced capacity."""

    #: Pack capacity ``battery.capacity_ah`` (A h); the preset's is 3.3 A h. Smaller drains faster.
    capacity_ah: float = 1.0
    #: Flight length ``scenario.duration`` (s): long enough for the pack to reach its cut-off.
    duration: float = 300.0
    #: Circle period ``scenario.period`` (s).
    period: float = 10.0
    #: Start of charge ``battery.soc0`` (dimensionless).
    soc0: float = 0.95
    #: Rate of the kept record ``run.record_hz`` (Hz): well above the ~2 Hz attitude mode.
    record_hz: int = 50


#: The quick ramp: a smaller pack over a shorter flight (the same sag, about 3× faster).
QUICK_RAMP = Ramp(capacity_ah=0.35, duration=110.0)


@dataclass(frozen=True)
class Detector:
    """When a flight's limit cycle sets in: the windowed RMS of the band-passed roll/pitch
    attitude error above ``threshold_deg`` for at least ``hold`` seconds (or until the flight
    ends), not before ``skip`` seconds."""

    #: Pass band (rad/s) of the attitude error: around the lifted model's 9–14 rad/s modes,
    #: excluding the circle's 0.63 rad/s and its first harmonics.
    band: tuple[float, float] = (4.0, 25.0)
    #: Length of the RMS window (s).
    window: float = 2.0
    #: Step between windows (s).
    step: float = 0.5
    #: RMS threshold (degrees) of the 2-axis error norm: the κ sweep's "limit cycle" level.
    threshold_deg: float = 1.0
    #: With a noise floor (:func:`noise_floor` of a stable flight with the same noise: the map
    #: uses the NDO at the preset point), the threshold is raised to ``floor_factor`` × that
    #: floor: sensor noise alone keeps the band-passed error near 1° (the attitude set-point
    #: moves with the noisy velocity), the VDO's limit cycles reach 20–50°.
    floor_factor: float = 6.0
    #: Length (s) of the early window, from ``skip``, over which the floor is the median RMS.
    floor_window: float = 10.0
    #: How long the RMS must stay above the threshold (s).
    hold: float = 3.0
    #: Ignored start of the flight (s): the launch transient (the vehicle may start at rest while
    #: the circle's reference already moves).
    skip: float = 15.0


def ramp_config(k_eta: float, tau: float, ramp: Ramp = Ramp(), base: Config | None = None
                ) -> Config:
    """The ``paper`` preset (or ``base``) with the roll/pitch attitude gain ``k_eta`` (s⁻¹; yaw
    unchanged), the rotor time constant ``tau`` (s) and the ramp's pack and flight."""
    c = (base if base is not None else preset("paper")).copy()
    k = list(c["controller.rotational.k_eta"])
    c["controller.rotational.k_eta"] = [float(k_eta), float(k_eta), k[2]]
    c["rotors.time_constant"] = float(tau)
    c["battery.capacity_ah"] = ramp.capacity_ah
    c["battery.soc0"] = ramp.soc0
    c["scenario.kind"] = "paper"
    c["scenario.period"] = ramp.period
    c["scenario.duration"] = ramp.duration
    return c


def rho_true(f: Flight) -> np.ndarray:
    """ρ = Δf/(f − Δf) per sample, from the true lift loss and the allocated collective."""
    return np.asarray(f.lift_loss / np.maximum(f.thrust_command - f.lift_loss, 1e-6))


def band_error(f: Flight, band: tuple[float, float]) -> np.ndarray:
    """The roll and pitch attitude errors (rad, shape (n, 2)), zero-phase band-passed to
    ``band`` (rad/s; 2nd-order Butterworth)."""
    e = f.euler[:, :2] - f.euler_ref[:, :2]
    e = (e + np.pi) % (2 * np.pi) - np.pi
    fs = 1.0 / float(f.t[1] - f.t[0])
    hi = min(band[1] / (2 * np.pi), 0.45 * fs)
    sos = signal.butter(2, [band[0] / (2 * np.pi), hi], btype="band", fs=fs, output="sos")
    if len(e) <= 3 * 2 * sos.shape[0]:
        return np.zeros_like(e)
    return np.asarray(signal.sosfiltfilt(sos, e, axis=0))


def _windows(f: Flight, det: Detector) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window end times (s), RMS of the band-passed 2-axis error norm (degrees) and the median ρ
    of each window (all empty for a flight shorter than one window)."""
    if len(f.t) < 2:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    dt = float(f.t[1] - f.t[0])
    n = max(2, round(det.window / dt))
    stride = max(1, round(det.step / dt))
    if len(f.t) < n:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    e2 = np.sum(band_error(f, det.band) ** 2, axis=1)
    rms = np.degrees(np.sqrt(sliding_window_view(e2, n)[::stride].mean(axis=1)))
    rho = np.median(sliding_window_view(rho_true(f), n)[::stride], axis=1)
    ends = f.t[n - 1::stride][: len(rms)]
    return ends, rms, rho


def noise_floor(f: Flight, det: Detector = Detector()) -> float | None:
    """The median window RMS (degrees) of ``f``'s band-passed attitude error over
    [``skip``, ``skip + floor_window``]: the level noise alone drives in a stable loop."""
    ends, rms, _ = _windows(f, det)
    w = (ends >= det.skip) & (ends < det.skip + det.floor_window)
    return float(np.median(rms[w])) if w.any() else None


def detect_onset(f: Flight, det: Detector = Detector(), floor_deg: float | None = None
                 ) -> dict[str, Any]:
    """The limit cycle's onset in ``f``: ``t_onset`` (s) and ``rho_onset`` (the median ρ over the
    first window of a run of windows above the threshold lasting ``hold`` s, or reaching the end
    of the flight), or both ``None``; also ``rho_max`` (the largest window median of ρ after
    ``skip``), ``end`` (the end reason), ``peak_rms_deg`` (the largest window RMS after ``skip``),
    ``threshold_deg`` (``det.threshold_deg``, raised to ``det.floor_factor × floor_deg`` when a
    floor is given) and ``omega`` (rad/s, the roll/pitch error's spectral peak in the band over
    the 5 s from the onset window's start; ``None`` without onset).

    ``from_start`` is true when the error was already above the threshold at ``skip`` (the
    launch transient never decayed: ``rho_onset`` is then only an upper bound) or the flight
    diverged before ``skip`` (``t_onset`` 0 and ``rho_onset`` ``None``: while it diverges, ρ
    means nothing). A flight that
    diverges or faults without a ``hold``-long run has its onset at its first window above the
    threshold, or its last window: instability by another route is still instability. A battery
    cut-off or power limit is the end of the ramp, not an onset.
    """
    ends, rms, rho = _windows(f, det)
    keep = ends >= det.skip
    ends, rms, rho = ends[keep], rms[keep], rho[keep]
    thr = det.threshold_deg if floor_deg is None else max(det.threshold_deg,
                                                          det.floor_factor * floor_deg)
    unstable_end = f.end_reason in ("diverged", "controller-fault")
    out: dict[str, Any] = {"end": f.end_reason, "t_onset": None, "rho_onset": None,
                           "from_start": False, "threshold_deg": thr, "floor_deg": floor_deg,
                           "rho_max": float(np.max(rho)) if rho.size else None,
                           "peak_rms_deg": float(np.max(rms)) if rms.size else None,
                           "omega": None, "duration": float(f.duration)}
    if not rms.size:
        if unstable_end:  # diverged before the launch transient was over: no ρ to speak of
            out.update(t_onset=0.0, from_start=True)
        return out
    above = rms > thr
    need = max(1, math.ceil(det.hold / det.step))
    onset = None
    run = 0
    for i, a in enumerate(above):
        run = run + 1 if a else 0
        if run >= need or (a and i == len(above) - 1):
            onset = i - run + 1
            break
    if onset is None and unstable_end:
        crossed = np.nonzero(above)[0]
        onset = int(crossed[0]) if crossed.size else len(rms) - 1
    if onset is None:
        return out
    t_on = float(ends[onset])
    out["t_onset"] = t_on
    out["rho_onset"] = float(rho[onset])
    out["from_start"] = onset == 0
    w = (f.t >= t_on - det.window) & (f.t < t_on - det.window + 5.0)
    if np.count_nonzero(w) > 16:
        e = signal.detrend(f.euler[w, 0] - f.euler_ref[w, 0])
        fr, p = signal.periodogram(e, fs=1.0 / float(f.t[1] - f.t[0]), window="hann")
        om = 2 * np.pi * fr
        b = (om >= det.band[0]) & (om <= det.band[1])
        if b.any():
            out["omega"] = float(om[b][np.argmax(p[b])])
    return out


def predicted(cfg: Config, controller: str) -> dict[str, float | None]:
    """The lifted linear model's critical ρ for ``controller`` with ``cfg``'s gains and rotor lag:
    ``rho`` with the torque effectiveness η = 1/(1+ρ) (the case that matched the simulator,
    docs/VDO_AXIS_COUPLING.md §2) and ``rho_ideal_smo`` with η = 1 (``None`` = stable up to
    ``rho_search``), and ``omega`` (rad/s), the frequency of the mode that goes unstable."""
    g = Gains.from_config(cfg)
    cap: float | None = None
    mode = "vdo"
    if controller == "ndo":
        mode = "ndo"
        g = replace(g, lam=float(cfg["controller.ndo.gain"][0]))
    elif controller == "vdo-torque":
        cap = float(cfg["controller.torque_authority.max_gain"])
    elif controller != "vdo":
        raise ValueError(f"controller = {controller!r} (expected one of {', '.join(CONTROLLERS)})")
    hi = 3.0
    # a 0.1 grid refined by 12 halvings: ρ to 3e-5, enough for a map (and ~40 model solves)
    r = critical_rho(mode, g, smo="none", rate_gain_cap=cap, hi=hi, points=31, halvings=12)
    r1 = critical_rho(mode, g, smo="ideal", rate_gain_cap=cap, hi=hi, points=31, halvings=12)
    omega = None
    if math.isfinite(r):
        gg = g if cap is None else replace(g, kpp=g.kpp * min(1 + r, cap),
                                           kii=g.kii * min(1 + r, cap))
        omega = dominant(r, mode, eta=eta_of(r, "none"), gains=gg)[2]
    return {"rho": r if math.isfinite(r) else None,
            "rho_ideal_smo": r1 if math.isfinite(r1) else None,
            "omega": omega, "rho_search": hi}


def _is_quick(settings: Settings) -> bool:
    return settings.duration < 60.0


def _reduce(flights: list[Flight], points: list[tuple[Any, ...]], det: Detector,
            floor: float | None) -> list[dict[str, Any]]:
    """:func:`detect_onset` of each flight; the flights with sensor noise (``points[i][2]`` =
    ``"noise"``) with the noise floor ``floor``."""
    return [detect_onset(f, det, floor if p[2] == "noise" else None)
            for p, f in zip(points, flights, strict=True)]


def section(settings: Settings) -> dict[str, Any]:
    """Fly the map (quick grid when ``settings.duration`` < 60 s) and return plain data:
    ``grid`` (``k_eta``, ``tau``), ``controllers``, ``excitations``, ``ramp``, ``detector``,
    ``rows`` (one per grid point, excitation and controller: ``k_eta``, ``tau``, ``excitation``,
    ``controller``, the :func:`detect_onset` fields and ``predicted``), ``ramp_check`` (the
    preset point flown with the preset's full pack, a 3.3× slower ramp: the detector's bias from
    the ramp rate; full settings only), ``flights`` and ``wall_time_s``.

    Excitations: ``"noise"`` — the study's motion-capture noise (``SENSOR_NOISE`` of
    :mod:`vdrone.study.catalogue`); ``"ideal"`` — ideal sensors, the circle's smooth reference
    the only excitation."""
    started = time.perf_counter()
    quick = _is_quick(settings)
    ketas = QUICK_KETA_GRID if quick else KETA_GRID
    taus = QUICK_TAU_GRID if quick else TAU_GRID
    ramp = QUICK_RAMP if quick else Ramp()
    det = Detector()
    base = preset("paper")
    k0 = float(base["controller.rotational.k_eta"][0])
    t0 = float(base["rotors.time_constant"])

    def job(k: float, t: float, x: str, c: str, r: Ramp) -> tuple[Config, str]:
        cfg = ramp_config(k, t, r, base)
        return (cfg.with_values(SENSOR_NOISE) if x == "noise" else cfg), c

    # the noise floor: the NDO at the preset point, with noise (a loop the model calls stable;
    # at other grid points the NDO may itself be near its own limit)
    floor_flight = simulate_many([job(k0, t0, "noise", "ndo", ramp)], workers=settings.workers,
                                 record_hz=ramp.record_hz)[0]
    floor = noise_floor(floor_flight, det)
    points = [(k, t, x, c) for x in EXCITATIONS for t in taus for k in ketas
              for c in CONTROLLERS]
    found: list[dict[str, Any]] = []
    for i in range(0, len(points), 16):
        chunk = points[i:i + 16]
        flights = simulate_many([job(*p, ramp) for p in chunk], workers=settings.workers,
                                progress=settings.progress, record_hz=ramp.record_hz)
        found.extend(_reduce(flights, chunk, det, floor))
    pred = {(k, t, c): predicted(ramp_config(k, t, ramp, base), c)
            for k, t, _, c in points}
    rows = [{"k_eta": k, "tau": t, "excitation": x, "controller": c, **d,
             "predicted": pred[(k, t, c)]}
            for (k, t, x, c), d in zip(points, found, strict=True)]
    ramp_check = None
    n = len(points)
    if not quick:
        slow = replace(ramp, capacity_ah=float(base["battery.capacity_ah"]), duration=900.0)
        check = [(k0, t0, x, c) for x in EXCITATIONS for c in CONTROLLERS]
        flights = simulate_many([job(*p, slow) for p in check], workers=settings.workers,
                                progress=settings.progress, record_hz=slow.record_hz)
        fast = {(r["excitation"], r["controller"]): r["rho_onset"] for r in rows
                if r["k_eta"] == k0 and r["tau"] == t0}
        ramp_check = {"ramp": asdict(slow), "rows": [
            {"excitation": x, "controller": c, **d, "fast_rho_onset": fast[(x, c)]}
            for (_, _, x, c), d in zip(check, _reduce(flights, check, det, floor),
                                       strict=True)]}
        n += len(check)
    return {
        "grid": {"k_eta": list(ketas), "tau": list(taus)}, "controllers": list(CONTROLLERS),
        "excitations": list(EXCITATIONS), "quick": quick, "ramp": asdict(ramp),
        "detector": asdict(det), "rows": rows, "ramp_check": ramp_check, "flights": n + 1,
        "noise_floor_deg": floor,
        # the launch: the config's default (at rest at p_d(0) before `scenario.start` existed)
        "start": str(base["scenario.start"]) if "scenario.start" in base else "rest",
        "noise": dict(SENSOR_NOISE),
        "preset": {"k_eta": k0, "tau": t0, "capacity_ah": float(base["battery.capacity_ah"])},
        "wall_time_s": time.perf_counter() - started,
    }


# --------------------------------------------------------------------------- report


def _f(x: float | None, spec: str = ".2f") -> str:
    return "—" if x is None else format(x, spec)


def _measured(r: dict[str, Any]) -> str:
    """The measured onset of one row, as text."""
    if r["from_start"] and r["rho_onset"] is None:
        if r["duration"] <= 0.0:  # the pre-flight of scenario.start = "on-reference" ended it
            return "diverged in the pre-flight"
        return f"diverged at {r['duration']:.1f} s"
    if r["rho_onset"] is None:
        return f"none ≤ {_f(r['rho_max'])}"
    if r["from_start"]:
        return f"≤ {r['rho_onset']:.2f} (from start)"
    return f"**{r['rho_onset']:.2f}**"


def _cell(r: dict[str, Any]) -> str:
    p = r["predicted"]["rho"]
    return f"{_measured(r)} ({'∞' if p is None else f'{p:.2f}'})"


def _row(result: dict[str, Any], x: str, c: str, k: float, t: float) -> dict[str, Any] | None:
    return next((r for r in result["rows"] if r["excitation"] == x and r["controller"] == c
                 and r["k_eta"] == k and r["tau"] == t), None)


def _point(r: dict[str, Any]) -> str:
    return f"K_η = {r['k_eta']:g}, τ_m = {1e3 * r['tau']:g} ms"


def _sentences(result: dict[str, Any], x: str) -> list[str]:
    rows = [r for r in result["rows"] if r["excitation"] == x]
    pre = result["preset"]
    out = []
    parts = []
    for c in result["controllers"]:
        r = _row(result, x, c, pre["k_eta"], pre["tau"])
        if r is None:
            continue
        pr = r["predicted"]["rho"]
        pr_s = (f"the model predicts no onset up to ρ = {r['predicted']['rho_search']:g}"
                if pr is None else f"predicted {pr:.2f}")
        om = "" if r["omega"] is None else f" at {r['omega']:.1f} rad/s"
        parts.append(f"`{c}` {_measured(r)}{om} ({pr_s})")
    if parts:
        out.append(f"At the preset point (K_η = {pre['k_eta']:g} s⁻¹, τ_m = "
                   f"{1e3 * pre['tau']:g} ms): " + "; ".join(parts) + ".")
    n = len(result["grid"]["k_eta"]) * len(result["grid"]["tau"])
    nominal = [r for r in rows if r["controller"] == result["controllers"][0]
               and r["predicted"]["rho"] == 0.0]
    if nominal:
        bad = [r for r in rows if r["predicted"]["rho"] == 0.0]
        hit = [r for r in bad if r["t_onset"] is not None]
        out.append(f"At {len(nominal)} of {n} grid points the model's loop is unstable without "
                   f"any lift loss (ρ_crit = 0, every controller: "
                   + ", ".join(_point(r) for r in nominal)
                   + f"); {len(hit)} of those {len(bad)} flights diverged or limit-cycled.")
    for c in result["controllers"]:
        mine = [r for r in rows if r["controller"] == c]
        hit = [r for r in mine if r["t_onset"] is not None]
        start = [r for r in hit if r["from_start"]]
        s = (f"`{c}`: unstable before the cut-off at {len(hit)} of {n} grid points "
             f"({len(start)} of them from the start)")
        ramp = [r for r in hit if not r["from_start"]]
        if len(ramp) == 1:
            s += f"; onset during the ramp at ρ = {ramp[0]['rho_onset']:.2f} ({_point(ramp[0])})"
        elif ramp:
            lo = min(ramp, key=lambda r: r["rho_onset"])
            hi = max(ramp, key=lambda r: r["rho_onset"])
            s += (f"; onsets during the ramp from ρ = {lo['rho_onset']:.2f} ({_point(lo)}) to "
                  f"{hi['rho_onset']:.2f} ({_point(hi)})")
        free = [r for r in mine if r["t_onset"] is None and r["rho_max"] is not None]
        if free:
            s += (f"; no onset up to ρ_max {min(r['rho_max'] for r in free):.2f}–"
                  f"{max(r['rho_max'] for r in free):.2f} at the other {len(free)}")
        both = [r for r in ramp if r["predicted"]["rho"]]
        if both:
            d = [r["rho_onset"] - r["predicted"]["rho"] for r in both]
            s += (f"; measured − predicted ρ: {min(d):+.2f} to {max(d):+.2f} (median "
                  f"{float(np.median(d)):+.2f}, {len(both)} point{'s' if len(both) > 1 else ''})")
        miss = [r for r in free if r["predicted"]["rho"] is not None
                and r["rho_max"] > r["predicted"]["rho"]]
        if miss:
            s += (f"; {len(miss)} flight(s) passed the predicted ρ_crit without a detected limit "
                  "cycle (" + ", ".join(_point(r) for r in miss) + ")")
        out.append(s + ".")
    for what, key, fixed, label in (("K_η", "k_eta", ("tau", pre["tau"]), "s⁻¹"),
                                    ("τ_m", "tau", ("k_eta", pre["k_eta"]), "s")):
        line = sorted((r for r in rows if r["controller"] == "vdo" and r[fixed[0]] == fixed[1]),
                      key=lambda r: r[key])
        if len(line) > 1:
            other = (f"τ_m = {1e3 * fixed[1]:g} ms" if fixed[0] == "tau"
                     else f"K_η = {fixed[1]:g} s⁻¹")
            out.append(f"`vdo` at {other}, against {what} ({label}): " + ", ".join(
                f"{r[key]:g} → {_measured(r)} (model "
                f"{'∞' if r['predicted']['rho'] is None else _f(r['predicted']['rho'])})"
                for r in line) + ".")
    rc = result.get("ramp_check")
    if rc:
        parts = []
        for r in rc["rows"]:
            if r["excitation"] != x:
                continue
            fast = "none" if r["fast_rho_onset"] is None else _f(r["fast_rho_onset"])
            parts.append(f"`{r['controller']}` {_measured(r)} (the map's ramp: {fast})")
        out.append(f"Ramp-rate check, preset point on the preset's "
                   f"{rc['ramp']['capacity_ah']:g} A h pack (a ramp "
                   f"{rc['ramp']['capacity_ah'] / result['ramp']['capacity_ah']:.1f}× slower): "
                   + "; ".join(parts) + ".")
    return out


_EXCITATION_TEXT = {
    "noise": "with the study's motion-capture noise",
    "ideal": "with ideal sensors (the circle's smooth reference the only excitation)",
}


def markdown(result: dict[str, Any]) -> str:
    """The section "Stability map of the limit cycle": a table per excitation and sentences
    generated from ``result`` (every number comes from it)."""
    ramp, det = result["ramp"], result["detector"]
    thr = max(det["threshold_deg"], det["floor_factor"] * (result["noise_floor_deg"] or 0.0))
    lines = ["## Stability map of the limit cycle", ""]
    noise = ", ".join(f"`{k}` = {v:g}" for k, v in result["noise"].items()
                      if not isinstance(v, bool))
    lines.append(
        f"Each cell: the lift-loss ratio ρ = Δf/(f − Δf) at which the limit cycle set in, measured "
        f"in a flight where ρ ramps up (paper circle T = {ramp['period']:g} s; a "
        f"{ramp['capacity_ah']:g} A h pack — the preset's is {result['preset']['capacity_ah']:g} "
        f"A h — from SoC {ramp['soc0']:g}, drained until its cut-off), and in brackets the lifted "
        "linear model's critical ρ (η = 1/(1+ρ); ∞ = stable up to ρ = 3, 0 = unstable without "
        "lift loss). K_η is the roll/pitch attitude gain (`controller.rotational.k_eta`, yaw kept),"
        " τ_m the plant's rotor time constant (`rotors.time_constant`; the controller has no model"
        " of it, so only the plant changes). Onset: the RMS of the roll/pitch attitude error "
        f"band-passed to {det['band'][0]:g}–{det['band'][1]:g} rad/s, over {det['window']:g} s "
        f"windows every {det['step']:g} s, above the threshold for {det['hold']:g} s (after "
        f"t = {det['skip']:g} s, the launch transient; start: {result['start']}); ρ is that "
        "window's median. Threshold: "
        f"{det['threshold_deg']:g}° with ideal sensors; with noise, {det['floor_factor']:g}× the "
        f"noise floor ({_f(result['noise_floor_deg'])}° median RMS of the `ndo` at the preset "
        f"point) = {_f(thr)}°. "
        '"none ≤ x": no onset before the cut-off, x the largest ρ reached; "from start": '
        "already above the threshold at the end of the launch transient. The detector fires "
        "after the linear threshold is crossed (the oscillation needs time to grow while ρ keeps "
        f"rising), so a measured onset is an upper bound for its ramp. Noise: {noise}.")
    lines.append("")
    for x in result["excitations"]:
        lines += [f"### {x.capitalize()}: {_EXCITATION_TEXT.get(x, x)}", ""]
        head = ("| K_η (s⁻¹) | τ_m (ms) | " + " | ".join(f"`{c}`" for c in result["controllers"])
                + " |")
        lines += [head, "|---|---|" + "---|" * len(result["controllers"])]
        for t in result["grid"]["tau"]:
            for k in result["grid"]["k_eta"]:
                cells = []
                for c in result["controllers"]:
                    r = _row(result, x, c, k, t)
                    cells.append("—" if r is None else _cell(r))
                lines.append(f"| {k:g} | {1e3 * t:g} | " + " | ".join(cells) + " |")
        lines.append("")
        lines += [f"* {s}" for s in _sentences(result, x)]
        lines.append("")
    lines.append(f"({result['flights']} flights, {result['wall_time_s']:.0f} s of wall time.)")
    return "\n".join(lines) + "\n"


def figure(result: dict[str, Any], figure_dir: Path) -> list[Path]:
    """``stability_map.png``: one row per excitation, one panel per controller: ρ at onset
    against K_η, one colour per τ_m (filled circles: measured onset; open triangles: no onset up
    to the marked ρ_max; crosses at 0: diverged before the end of the launch transient; dashed:
    the linear model's critical ρ)."""
    ctrls, exc = result["controllers"], result["excitations"]
    fig = Figure(figsize=(4.2 * len(ctrls), 3.6 * len(exc)))
    axes = fig.subplots(len(exc), len(ctrls), sharey=True, sharex=True, squeeze=False)
    ketas = result["grid"]["k_eta"]
    for i, x in enumerate(exc):
        for ax, c in zip(axes[i], ctrls, strict=True):
            for j, t in enumerate(result["grid"]["tau"]):
                col = f"C{j}"
                rs = [_row(result, x, c, k, t) for k in ketas]
                got = [(k, r) for k, r in zip(ketas, rs, strict=True) if r is not None]
                on = [(k, r["rho_onset"]) for k, r in got if r["rho_onset"] is not None]
                ax.plot([k for k, _ in on], [v for _, v in on], "o-", color=col,
                        label=f"τ_m = {1e3 * t:g} ms")
                free = [(k, r["rho_max"]) for k, r in got
                        if r["t_onset"] is None and r["rho_max"] is not None]
                if free:
                    ax.plot([k for k, _ in free], [m for _, m in free], "^", mfc="none",
                            color=col)
                div = [k for k, r in got if r["t_onset"] is not None and r["rho_onset"] is None]
                if div:
                    ax.plot(div, [0.0] * len(div), "x", color=col)
                ax.plot([k for k, _ in got],
                        [math.nan if r["predicted"]["rho"] is None else r["predicted"]["rho"]
                         for _, r in got], "--", color=col, lw=0.9)
            ax.set_title(f"{c}, {x}")
            ax.grid(alpha=0.3)
            if i == len(exc) - 1:
                ax.set_xlabel("attitude gain K_η (s⁻¹)")
        axes[i][0].set_ylabel("ρ = Δf/(f − Δf) at onset")
    axes[0][0].legend(fontsize=7, title="o onset, ^ none up to, x diverged, -- model",
                      title_fontsize=7)
    fig.tight_layout()
    return [save(fig, Path(figure_dir) / "stability_map.png")]
