"""The study's flying sections, each a function of :class:`~vdrone.study.flying.Settings`
returning plain data (so tests can run them on short settings): :func:`table_ii`,
:func:`aggressiveness`, :func:`observer_gain`, :func:`ablation`, :func:`faults`,
:func:`feed_forward_loop`. The Monte Carlo sections are in :mod:`~vdrone.study.montecarlo`."""


from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config import PRESETS, Config, preset
from ..flight import Flight, flatten_metrics
from .catalogue import FAULTS, MONTE_CARLO_RANGES, SENSOR_NOISE
from .flying import (
    Settings,
    available_presets,
    base_config,
    endurance_of,
    fly,
    fly_reduced,
    start_of,
    stats,
    window_of,
    with_start,
)


def table_ii(settings: Settings, preset_name: str = "paper", start: str | None = None,
             duration: float | None = None, full: bool = True) -> dict[str, Any]:
    """The Table II analogue on the paper scenario for every controller, on ``preset_name``,
    with ``scenario.start`` = ``start`` (``None``: the preset's default), ``duration`` (s,
    default ``settings.duration``). ``full``: keep the full records (the paper figures need
    them), else ``settings.record_hz``."""
    cfg = with_start(base_config(duration or settings.duration, preset_name), start)
    flights = fly([(cfg, c) for c in settings.controllers], settings,
                   record_hz=None if full else settings.record_hz)
    rows = []
    for c, f in zip(settings.controllers, flights, strict=True):
        b = f.battery_voltage
        ez = f.position_ref[:, 2] - f.position[:, 2]
        t0 = float(f.config["scenario.transient"])
        span = min(60.0, max(1.0, (f.duration - t0) / 3))
        early = (f.t >= t0) & (f.t < t0 + span)
        late = f.t >= f.duration - span
        power = f.battery_voltage * f.battery_current
        rows.append({
            "controller": c, "end_reason": f.end_reason, "duration": f.duration,
            "ez_early": float(np.mean(ez[early])) if early.any() else math.nan,
            "ez_late": float(np.mean(ez[late])) if late.any() else math.nan,
            "window_s": span,
            "whole": stats(f, None), "after": stats(f, window_of(f)),
            "v_start": float(b[0]), "v_end": float(b[-1]), "soc_end": float(f.soc[-1]),
            "mean_power_w": float(np.mean(power)), "endurance_s": endurance_of(f),
            "wall_time": f.wall_time,
        })
    return {"rows": rows, "flights": dict(zip(settings.controllers, flights, strict=True)),
            "preset": preset_name, "start": start_of(cfg),
            "duration": float(cfg["scenario.duration"])}


def aggressiveness(settings: Settings) -> dict[str, Any]:
    """z and 3-D RMSE after the transient against the circle period."""
    wanted = ("baseline", "pid", "ndo", "vdo", "vdo-literal", "px4", "ardupilot", "vdo-vff",
              "vdo-torque")
    ctrls: list[str] = [c for c in wanted if c in settings.controllers or c == "vdo-literal"]
    jobs = [(base_config(settings.duration, scenario__period=T), c)
            for T in settings.periods for c in ctrls]
    reduced = fly_reduced(jobs, settings, lambda f: (stats(f, window_of(f)), f.end_reason),
                           record="metrics")
    out: dict[str, dict[str, list[float]]] = {c: {"z": [], "norm": [], "lift": []} for c in ctrls}
    ends: dict[str, list[str]] = {c: [] for c in ctrls}
    for (_, c), (s, end) in zip(jobs, reduced, strict=True):
        out[c]["z"].append(s["z_rmse"])
        out[c]["norm"].append(s["norm_rmse"])
        out[c]["lift"].append(s["lift_loss_rmse"])
        ends[c].append(end)
    return {"periods": list(settings.periods), "rmse": out, "end_reasons": ends}


#: The gain sweep's "left its limit" test: the trailing ``ONSET_WINDOW_S`` RMS of e_z against
#: ``ONSET_FACTOR`` × its median over the ``ONSET_REFERENCE_S`` that end ``ONSET_GAP_S`` earlier
#: (the flight's own recent level), evaluated every ``ONSET_STEP_S``.
#: The window is long enough to average the bursts that sensor noise gives a 2 s RMS (×2–3 on
#: the paper circle), so only a sustained rise counts.
ONSET_WINDOW_S = 10.0
ONSET_FACTOR = 3.0
ONSET_REFERENCE_S = 60.0
ONSET_GAP_S = 10.0
ONSET_STEP_S = 0.5
#: Length of the windows before and after the onset (s).
ONSET_SPAN_S = 20.0


def _moving_rms(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """RMS of ``x`` over the trailing ``window`` s at every sample (uniform sampling)."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else window
    n = max(1, round(window / dt))
    c = np.concatenate([[0.0], np.cumsum(x * x)])
    k = np.arange(1, len(x) + 1)
    lo = np.maximum(0, k - n)
    out: np.ndarray = np.sqrt((c[k] - c[lo]) / (k - lo))
    return out


def limit_onset(t: np.ndarray, ez: np.ndarray, rho: np.ndarray, transient: float
                ) -> dict[str, Any]:
    """When a flight "left its limit": the first time ``t*`` after
    ``transient + ONSET_REFERENCE_S + ONSET_GAP_S`` at which the trailing ``ONSET_WINDOW_S`` RMS
    of ``e_z`` exceeds ``ONSET_FACTOR`` × its median over
    ``[t* − ONSET_GAP_S − ONSET_REFERENCE_S, t* − ONSET_GAP_S]`` — a sudden rise against the
    flight's own recent level (an oscillation setting in or a divergence), not the slow growth of
    the error with the sag. Returns ``onset_s`` (None if never), ``rho`` = Δf/(f − Δf) there (the
    ratio of docs/VDO_AXIS_COUPLING.md), the ``level`` (that median) and ``bound`` (m), the z RMSE
    over the ``ONSET_SPAN_S`` before and after ``t*`` (m), and ``rho_max`` over the flight after
    the transient."""
    rms = _moving_rms(t, ez, ONSET_WINDOW_S)
    finite_rho = rho[np.isfinite(rho) & (t >= transient)]
    out: dict[str, Any] = {"onset_s": None, "rho": None, "level": None, "bound": None,
                           "before_rmse": None, "after_rmse": None,
                           "rho_max": float(np.max(finite_rho)) if finite_rho.size else None}
    if len(t) < 2:
        return out
    first = transient + ONSET_REFERENCE_S + ONSET_GAP_S
    for t_eval in np.arange(first, float(t[-1]) + 1e-9, ONSET_STEP_S):
        ref = (t >= t_eval - ONSET_GAP_S - ONSET_REFERENCE_S) & (t < t_eval - ONSET_GAP_S)
        now = (t > t_eval - ONSET_STEP_S) & (t <= t_eval)
        if not ref.any() or not now.any():
            continue
        level = float(np.median(rms[ref]))
        over = np.nonzero(now & (rms > ONSET_FACTOR * level))[0]
        if over.size:
            i = int(over[0])
            t_on = float(t[i])
            before = (t >= t_on - ONSET_SPAN_S) & (t < t_on)
            after = (t >= t_on) & (t < t_on + ONSET_SPAN_S)
            out.update(
                onset_s=t_on, level=level, bound=ONSET_FACTOR * level,
                rho=float(rho[i]) if np.isfinite(rho[i]) else None,
                before_rmse=float(np.sqrt(np.mean(ez[before] ** 2))) if before.any() else None,
                after_rmse=float(np.sqrt(np.mean(ez[after] ** 2))) if after.any() else None)
            return out
    return out


def lift_loss_ratio(f: Flight) -> np.ndarray:
    """ρ = Δf/(f − Δf) per sample: the true lift loss over the thrust produced, with ``f`` the
    collective thrust command (N) (docs/VDO_AXIS_COUPLING.md's ratio)."""
    produced = f.thrust_command - f.lift_loss
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(produced > 0, f.lift_loss / produced, np.nan)


def observer_gain(settings: Settings) -> dict[str, Any]:
    """RMSE against the observer bandwidth λ (VDO ζ = λΘᵀ, NDO L = λI), sensor noise on; per
    flight its end reason and when (and at which ρ) it left its limit (:func:`limit_onset`)."""
    jobs = []
    for lam in settings.gains:
        for c in ("ndo", "vdo"):
            cfg = base_config(settings.duration, **{k.replace(".", "__"): v
                                                 for k, v in SENSOR_NOISE.items()})
            cfg["controller.vdo.gain"] = lam
            cfg["controller.ndo.gain"] = [lam, lam, lam]
            jobs.append((cfg, c))

    def reduce(f: Flight) -> tuple[Any, ...]:
        ez = f.position_ref[:, 2] - f.position[:, 2]
        onset = limit_onset(f.t, ez, lift_loss_ratio(f), float(f.config["scenario.transient"]))
        # noise passed to the actuators: std of the thrust command's first difference (per
        # logged sample)
        return (stats(f, window_of(f)), float(np.std(np.diff(f.thrust_command))), f.end_reason,
                f.duration, onset)

    # the full record: the thrust-noise figure is per logged sample (``run.log_hz``)
    reduced = fly_reduced(jobs, settings, reduce)
    out: dict[str, dict[str, list[Any]]] = {
        c: {"z": [], "lift": [], "thrust_std": [], "end": [], "duration": [], "onset": []}
        for c in ("ndo", "vdo")}
    for (_, c), (s, noise, end, dur, onset) in zip(jobs, reduced, strict=True):
        out[c]["z"].append(s["z_rmse"])
        out[c]["lift"].append(s["lift_loss_rmse"])
        out[c]["thrust_std"].append(noise)
        out[c]["end"].append(end)
        out[c]["duration"].append(dur)
        out[c]["onset"].append(onset)
    return {"gains": list(settings.gains), "noise": SENSOR_NOISE, "result": out,
            "onset_rule": {"window_s": ONSET_WINDOW_S, "factor": ONSET_FACTOR,
                           "reference_s": ONSET_REFERENCE_S, "gap_s": ONSET_GAP_S,
                           "span_s": ONSET_SPAN_S}}


#: The modelled effects of the ``realistic`` preset and the value of each key that switches the
#: effect off (removing an effect sets every key it has to that value; the ESC droop is in
#: ``paper`` too, so "off" is not "as in paper").
EFFECTS: dict[str, dict[str, Any]] = {
    "sensor noise": {"sensors.position_noise_std": 0.0, "sensors.velocity_noise_std": 0.0,
                     "sensors.attitude_noise_std": 0.0, "sensors.rate_noise_std": 0.0,
                     "sensors.acceleration_noise_std": 0.0},
    "sensor latency": {"sensors.latency_s": 0.0},
    "ESC droop": {"rotors.winding_resistance": 0.0},
    "rotor drag": {"rotors.drag_coefficient": 0.0},
    "power-sensor noise and latency": {"power_sensor.voltage_noise_std": 0.0,
                                       "power_sensor.current_noise_std": 0.0,
                                       "power_sensor.latency_s": 0.0},
}


def realistic_effects() -> dict[str, dict[str, Any]]:
    """Per effect of :data:`EFFECTS` that ``realistic`` has (some key not at its "off" value),
    the values that switch it off; empty when this build has no ``realistic`` preset."""
    if "realistic" not in PRESETS:
        return {}
    real = flatten_metrics(preset("realistic").to_dict())
    out: dict[str, dict[str, Any]] = {}
    for name, off in EFFECTS.items():
        present = {k: v for k, v in off.items() if k in real}
        if any(real[k] != v for k, v in present.items()):
            out[name] = present
    return out


def plant_summary(names: tuple[str, ...] = ("paper", "realistic")) -> dict[str, dict[str, Any]]:
    """Per available preset, the values of every key of :data:`EFFECTS` it has (what the report
    says about each plant is read from here, not written by hand)."""
    out: dict[str, dict[str, Any]] = {}
    for name in available_presets(names):
        flat = flatten_metrics(preset(name).to_dict())
        out[name] = {k: flat[k] for off in EFFECTS.values() for k in off if k in flat}
        out[name]["sensors.enabled"] = flat.get("sensors.enabled")
    return out


def ablation(settings: Settings) -> dict[str, Any]:
    """VDO against NDO on ``realistic`` and on ``realistic`` with one effect switched off at a
    time (:func:`realistic_effects`): z RMSE and MAE after the transient, and the VDO/NDO
    ratios."""
    effects = realistic_effects()
    if not effects:
        return {"available": False, "rows": []}
    variants: list[tuple[str, dict[str, Any]]] = [("realistic (all effects)", {})]
    variants += [(f"without {name}", values) for name, values in effects.items()]
    jobs = []
    for _, values in variants:
        cfg = base_config(settings.duration, "realistic")
        for k, v in values.items():
            cfg[k] = v
        for c in ("ndo", "vdo"):
            jobs.append((cfg, c))
    reduced = fly_reduced(jobs, settings, lambda f: (stats(f, window_of(f)), f.end_reason),
                           record="metrics")
    rows = []
    for i, (name, values) in enumerate(variants):
        (n, n_end), (v, v_end) = reduced[2 * i], reduced[2 * i + 1]
        rows.append({
            "variant": name, "removed": values, "ndo": {**n, "end_reason": n_end},
            "vdo": {**v, "end_reason": v_end},
            "rmse_ratio": v["z_rmse"] / n["z_rmse"] if n["z_rmse"] else math.nan,
            "mae_ratio": v["z_mae"] / n["z_mae"] if n["z_mae"] else math.nan,
        })
    return {"available": True, "rows": rows, "effects": effects}


def _recovery(f: Flight, t_fault: float, band: float = 0.02) -> dict[str, float]:
    t = f.t
    ez = f.position_ref[:, 2] - f.position[:, 2]
    after = t >= t_fault
    peak = float(np.max(np.abs(ez[after]))) if after.any() else math.nan
    outside = np.nonzero(after & (np.abs(ez) > band))[0]
    recovered = float(t[outside[-1]] - t_fault) if outside.size else 0.0
    if outside.size and outside[-1] == len(t) - 1:
        recovered = math.inf
    return {"peak_ez": peak, "time_outside_band": recovered}


def fault_config(settings: Settings, name: str) -> Config:
    """The config of the fault ``name`` of :data:`~vdrone.study.catalogue.FAULTS` (a fault with a
    time acts at ``settings.fault_time``)."""
    v = dict(FAULTS[name])
    if any(k.startswith("faults.") for k in v):
        v["faults.time"] = settings.fault_time
    return base_config(settings.fault_duration).with_values(v)


def faults(settings: Settings) -> dict[str, Any]:
    """Who recovers from each fault, and how fast (|e_z| back inside 2 cm)."""
    out: dict[str, Any] = {}
    jobs = []
    keys = []
    for name in FAULTS:
        cfg = fault_config(settings, name)
        for c in settings.controllers:
            jobs.append((cfg, c))
            keys.append((name, c))

    def reduce(name: str) -> Any:
        def summary(f: Flight) -> dict[str, Any]:
            t_fault = settings.fault_time if "latency" not in name else float(
                f.config["scenario.transient"])
            return {**_recovery(f, t_fault), "end_reason": f.end_reason,
                    **stats(f, (t_fault, f.duration))}
        return summary

    for name in FAULTS:
        idx = [i for i, k in enumerate(keys) if k[0] == name]
        results = fly_reduced([jobs[i] for i in idx], settings, reduce(name))
        for i, r in zip(idx, results, strict=True):
            out.setdefault(name, {})[keys[i][1]] = r
    return {"fault_time": settings.fault_time, "result": out}


def feed_forward_loop(settings: Settings) -> dict[str, Any]:
    """The throttle → sag → throttle loop of the voltage feed-forward.

    With ``u = ω_d / (K_v V̄)`` and ``ω_ss = K_v u V``, a bus-voltage perturbation δV moves the rotor
    speed by ``ω (δV − δV̄)/V``; the shaft power ``∝ ω³`` then moves the current by
    ``δI/I = 3 δω/ω − δV/V``, and the pack answers ``δV = −R δI``. With ``ρ = R I / V``
    (the relative IR drop) this closes the loop ``δV = 3ρ/(1 + 2ρ) · H(s) δV`` where ``H`` is the
    sensor/filter/latency path (``|H| ≤ 1``). By the small-gain theorem the loop is stable for any
    filter and latency while ``3ρ/(1+2ρ) < 1 ⇔ ρ < 1``, i.e. as long as the pack works below its
    maximum-power point. We compute ρ from the flights (R from the config, I and V from the
    record) and fly the hybrid with voltage-sensor noise, filters and latencies to look for
    oscillation.
    """
    cfg = base_config(min(settings.duration, 120.0))
    cases: list[dict[str, Any]] = []
    for tau in (0.002, 0.05, 0.5):
        for latency in (0.0, 0.05):
            cases.append({"tau": tau, "latency": latency})
    jobs = []
    for case in cases:
        c = cfg.copy()
        c["controller.voltage_feed_forward.time_constant"] = case["tau"]
        for k, v in SENSOR_NOISE.items():
            c[k] = v
        c["power_sensor.voltage_noise_std"] = 0.1
        c["power_sensor.current_noise_std"] = 0.2
        c["power_sensor.latency_s"] = case["latency"]
        jobs.append((c, "vdo-vff"))
    jobs.append((cfg.with_values(SENSOR_NOISE), "vdo"))
    flights = fly(jobs, settings)
    batt = cfg["battery"]
    r_pack = batt["cells"] * (batt["r0_per_cell"] + sum(b["r"] for b in batt["rc_branches"]))
    r_pack += batt["wire_resistance"]
    rows = []
    labels: list[dict[str, Any]] = [*cases, {"tau": None, "latency": 0.0}]
    for case, f in zip(labels, flights, strict=True):
        v, i = f.battery_voltage, f.battery_current
        rho = r_pack * float(np.mean(i)) / float(np.mean(v))
        rows.append({
            **case, "controller": f.controller, "end_reason": f.end_reason,
            "rho": rho, "loop_gain": 3 * rho / (1 + 2 * rho),
            "voltage_std": float(np.std(np.diff(v))), "current_std": float(np.std(np.diff(i))),
            **stats(f, window_of(f)),
        })
    # the worst case the Monte Carlo allows: the most aged pack of its range at the end of the
    # flight (the whole pack resistance scaled by the R0 factor, a conservative bound)
    factor = MONTE_CARLO_RANGES["battery.r0_per_cell ×"][1]
    worst_rho = factor * r_pack * float(np.max(flights[0].battery_current)) / float(
        np.min(flights[0].battery_voltage))
    return {"r_pack": r_pack, "rows": rows, "worst_rho": worst_rho, "worst_r0_factor": factor,
            "worst_loop_gain": 3 * worst_rho / (1 + 2 * worst_rho)}

