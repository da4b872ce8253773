"""The study's sections, each a function of :class:`Settings` returning plain data (so tests can run
them on short settings): :func:`table_ii`, :func:`aggressiveness`, :func:`observer_gain`,
:func:`monte_carlo`, :func:`faults`, :func:`feed_forward_loop`."""


from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _vdrone
from ..config import PRESETS, Config, preset
from ..flight import Flight, flatten_metrics, simulate_many
from .catalogue import (
    CONTROLLERS,
    FAULTS,
    MONTE_CARLO_RANGES,
    SENSOR_NOISE,
    monte_carlo_draws,
    worst_draw,
)


@dataclass
class Settings:
    """How much to fly. :meth:`quick` is the short version the tests run."""

    duration: float = 300.0
    periods: tuple[float, ...] = (20.0, 10.0, 6.0, 5.0, 4.0)
    gains: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0)
    monte_carlo: int = 200
    #: Duration of every Monte Carlo flight (s); chosen with the energy budget of
    #: :func:`energy_budget` so that a cut-off is the exception.
    monte_carlo_duration: float = 180.0
    fault_time: float = 60.0
    fault_duration: float = 120.0
    workers: int | None = None
    progress: bool = True
    controllers: tuple[str, ...] = CONTROLLERS
    #: Presets of the headline Table II (each flown if it exists in this build).
    presets: tuple[str, ...] = ("paper", "realistic")
    #: Duration of the "from rest" Table II (s).
    rest_duration: float = 60.0
    #: Draws of the endurance experiment, and its longest flight (s).
    endurance_draws: int = 4
    endurance_duration: float = 1800.0
    #: Sample rate (Hz) of the records the sections that need time series keep.
    record_hz: int = 20
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def quick(cls) -> Settings:
        """A few seconds of flying per section (for tests and smoke runs)."""
        return cls(
            duration=14.0, periods=(10.0, 5.0), gains=(1.0, 5.0), monte_carlo=3,
            monte_carlo_duration=12.0, fault_time=11.0, fault_duration=13.0, progress=False,
            controllers=("baseline", "ndo", "vdo", "px4", "ardupilot", "vdo-vff"),
            rest_duration=12.0, endurance_draws=1, endurance_duration=20.0,
        )


def available_presets(names: tuple[str, ...]) -> list[str]:
    """The names of ``names`` that are presets of this build (``realistic`` may be missing)."""
    return [n for n in names if n in PRESETS]


def _config(duration: float, preset_name: str = "paper", **overrides: Any) -> Config:
    cfg = preset(preset_name)
    cfg["scenario.duration"] = duration
    for key, value in overrides.items():
        cfg[key.replace("__", ".")] = value
    return cfg


def has_key(cfg: Config, dotted: str) -> bool:
    """``True`` if the dotted key exists in ``cfg`` (a key of a merge still to come may not)."""
    node: Any = cfg.to_dict()
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _fly(jobs: list[tuple[Config, str]], settings: Settings, record: str | None = None,
         record_hz: int | None = None) -> list[Flight]:
    return simulate_many(jobs, workers=settings.workers, progress=settings.progress,
                         record=record, record_hz=record_hz)


def _fly_reduced(
    jobs: list[tuple[Config, str]], settings: Settings, reduce: Any, batch: int = 32,
    record: str | None = None, record_hz: int | None = None,
) -> list[Any]:
    """Fly ``jobs`` in batches and keep only ``reduce(flight)`` of each: a 300 s flight's record
    is ~24 MB, so thousands of them must not be held at once."""
    out: list[Any] = []
    for i in range(0, len(jobs), batch):
        out.extend(reduce(f) for f in _fly(jobs[i:i + batch], settings, record, record_hz))
    return out


def _stats(flight: Flight, window: Any) -> dict[str, float]:
    m = flight.metrics(window)
    return {
        "z_rmse": m["z"]["rmse"], "z_mae": m["z"]["mae"],
        "norm_rmse": m["norm"]["rmse"], "norm_mae": m["norm"]["mae"],
        "z_max": m["z"]["max"], "lift_loss_rmse": m["lift_loss"]["rmse"],
    }


def _window(flight: Flight) -> Any:
    """After the transient when the flight is long enough, else the whole flight."""
    return "transient" if flight.duration > float(flight.config["scenario.transient"]) else None


def endurance_of(flight: Flight) -> float | None:
    """Time of the battery cut-off (s), or ``None`` if the flight did not end by it: the
    summary's ``endurance_s`` where the build has it, else the duration of a flight whose end
    reason is ``battery-cutoff``."""
    summary = flight.summary()
    if "endurance_s" in summary:
        e = summary["endurance_s"]
        return None if e is None or (isinstance(e, float) and math.isnan(e)) else float(e)
    return flight.duration if flight.end_reason == "battery-cutoff" else None


def _start(cfg: Config, start: str | None) -> Config:
    """``cfg`` with ``scenario.start`` = ``start`` (``None``: the preset's default). A build
    without the key flies from rest, which is only allowed for ``start = "rest"``."""
    if start is None:
        return cfg
    if has_key(cfg, "scenario.start"):
        cfg["scenario.start"] = start
    elif start != "rest":
        raise _vdrone.InputError(f"scenario.start = {start!r}: this build has no such key")
    return cfg


def start_of(cfg: Config) -> str:
    """The start of a flight of ``cfg``: ``scenario.start``, or ``"rest"`` in a build without."""
    return str(cfg["scenario.start"]) if has_key(cfg, "scenario.start") else "rest"


def table_ii(settings: Settings, preset_name: str = "paper", start: str | None = None,
             duration: float | None = None, full: bool = True) -> dict[str, Any]:
    """The Table II analogue on the paper scenario for every controller, on ``preset_name``,
    with ``scenario.start`` = ``start`` (``None``: the preset's default), ``duration`` (s,
    default ``settings.duration``). ``full``: keep the full records (the paper figures need
    them), else ``settings.record_hz``."""
    cfg = _start(_config(duration or settings.duration, preset_name), start)
    flights = _fly([(cfg, c) for c in settings.controllers], settings,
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
            "whole": _stats(f, None), "after": _stats(f, _window(f)),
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
    jobs = [(_config(settings.duration, scenario__period=T), c)
            for T in settings.periods for c in ctrls]
    reduced = _fly_reduced(jobs, settings, lambda f: (_stats(f, _window(f)), f.end_reason),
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
            cfg = _config(settings.duration, **{k.replace(".", "__"): v
                                                 for k, v in SENSOR_NOISE.items()})
            cfg["controller.vdo.gain"] = lam
            cfg["controller.ndo.gain"] = [lam, lam, lam]
            jobs.append((cfg, c))

    def reduce(f: Flight) -> tuple[Any, ...]:
        ez = f.position_ref[:, 2] - f.position[:, 2]
        onset = limit_onset(f.t, ez, lift_loss_ratio(f), float(f.config["scenario.transient"]))
        # noise passed to the actuators: std of the thrust command's first difference (per
        # logged sample)
        return (_stats(f, _window(f)), float(np.std(np.diff(f.thrust_command))), f.end_reason,
                f.duration, onset)

    # the full record: the thrust-noise figure is per logged sample (``run.log_hz``)
    reduced = _fly_reduced(jobs, settings, reduce)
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


def energy_budget(settings: Settings, powers: dict[str, float], seed: int = 2026
                  ) -> dict[str, Any]:
    """Will the worst Monte Carlo draw finish? The pack of the worst corner of the draw ranges
    (:data:`~vdrone.study.catalogue.MONTE_CARLO_RANGES`: lowest SoC₀ and capacity, highest R0,
    coldest) discharged by the battery model at the highest mean electrical power ``powers``
    (W, per controller, from the Table II flights) until its cut-off: the time and the energy it
    delivers, against that power × the Monte Carlo duration."""
    cfg = preset("paper")
    for k, v in worst_draw().items():
        cfg[k] = v
    p_max = max(powers.values()) if powers else math.nan
    worst_c = max(powers, key=lambda c: powers[c]) if powers else None
    battery = _vdrone.Battery(cfg.to_json())
    dt = 0.1
    horizon = 7200.0
    d = battery.discharge_power(np.full(int(horizon / dt), p_max), dt)
    t_cut = float(d["t"][-1]) if d["end_reason"] != "completed" else math.inf
    return {
        "worst_draw": worst_draw(), "power_w": p_max, "power_controller": worst_c,
        "duration_s": settings.monte_carlo_duration,
        "needed_wh": p_max * settings.monte_carlo_duration / 3600,
        "time_to_cutoff_s": t_cut, "usable_wh": p_max * t_cut / 3600 if math.isfinite(t_cut)
        else None, "end_reason": d["end_reason"], "soc_end": float(d["soc"][-1]),
        "margin": t_cut / settings.monte_carlo_duration,
    }


def monte_carlo(settings: Settings, seed: int = 2026) -> dict[str, Any]:
    """Random battery health, start SoC, ambient temperature and mismatch seeds, per controller
    (metrics only: no sample is kept)."""
    base = _config(settings.monte_carlo_duration)
    draws = [{**d, "index": i} for i, d in enumerate(monte_carlo_draws(settings.monte_carlo, seed))]
    jobs = []
    for d in draws:
        cfg = base.copy()
        for k, v in d.items():
            if k != "index":
                cfg[k] = v
        for c in settings.controllers:
            jobs.append((cfg, c))
    reduced = _fly_reduced(jobs, settings, lambda f: (_stats(f, _window(f)), f.end_reason),
                           batch=256, record="metrics")
    per: dict[str, dict[str, list[Any]]] = {c: {"z": [], "norm": [], "end": []}
                                            for c in settings.controllers}
    for (_, c), (s, end) in zip(jobs, reduced, strict=True):
        per[c]["z"].append(s["z_rmse"])
        per[c]["norm"].append(s["norm_rmse"])
        per[c]["end"].append(end)
    summary = {}
    paired = paired_statistics(per)
    for c, runs in per.items():
        ends: dict[str, int] = {}
        for e in runs["end"]:
            ends[e] = ends.get(e, 0) + 1
        summary[c] = {
            "completed": ends.get("completed", 0), "end_reasons": ends,
            "flights": len(runs["end"]),
            "paired": paired["paired"][c], "self_caused": paired["self_caused"][c],
        }
    return {"draws": draws, "summary": summary, "per_flight": per,
            "common_draws": paired["common"], "duration": settings.monte_carlo_duration,
            "ranges": MONTE_CARLO_RANGES}


def endurance(settings: Settings, seed: int = 7) -> dict[str, Any]:
    """A few draws flown until the pack is down (or ``endurance_duration``), every controller on
    the same draws: time to cut-off, mean electrical power, energy, tracking error until then
    (after the transient). The controllers that reached the cut-off on every draw are compared
    over all draws; the others are listed with how their flights ended and how long they flew."""
    base = _config(settings.endurance_duration)
    draws = monte_carlo_draws(settings.endurance_draws, seed)
    jobs = []
    for d in draws:
        cfg = base.copy()
        for k, v in d.items():
            cfg[k] = v
        for c in settings.controllers:
            jobs.append((cfg, c))

    def reduce(f: Flight) -> dict[str, Any]:
        p = f.battery_voltage * f.battery_current
        energy = float(np.trapezoid(p, f.t)) if len(f.t) > 1 else 0.0
        return {"end_reason": f.end_reason, "duration": f.duration,
                "endurance_s": endurance_of(f), "mean_power_w": float(np.mean(p)),
                "energy_wh": energy / 3600, **_stats(f, _window(f))}

    reduced = _fly_reduced(jobs, settings, reduce, record_hz=1)
    per: dict[str, list[dict[str, Any]]] = {c: [] for c in settings.controllers}
    for (_, c), r in zip(jobs, reduced, strict=True):
        per[c].append(r)
    # the controllers that reached the cut-off on every draw are compared on all of them; one
    # that ended a draw otherwise (diverged, fault) is listed with its ends, not paired
    paired = [c for c in settings.controllers
              if all(r["endurance_s"] is not None for r in per[c])]
    common = list(range(len(draws))) if paired else []
    summary = {}
    for c, rows in per.items():
        sel = [rows[i] for i in common] if c in paired else []
        summary[c] = {
            "n": len(sel), "paired": c in paired,
            "mean_flown_s": float(np.mean([r["duration"] for r in rows])) if rows else None,
            "mean_endurance_s": float(np.mean([r["endurance_s"] for r in sel])) if sel else None,
            "mean_power_w": float(np.mean([r["mean_power_w"] for r in sel])) if sel else None,
            "mean_energy_wh": float(np.mean([r["energy_wh"] for r in sel])) if sel else None,
            "mean_z_rmse": float(np.mean([r["z_rmse"] for r in sel])) if sel else None,
            "mean_norm_rmse": float(np.mean([r["norm_rmse"] for r in sel])) if sel else None,
            "ends": {e: sum(r["end_reason"] == e for r in rows)
                     for e in sorted({r["end_reason"] for r in rows})},
        }
    return {"draws": draws, "duration": settings.endurance_duration, "per_flight": per,
            "common_draws": common, "summary": summary}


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
        cfg = _config(settings.duration, "realistic")
        for k, v in values.items():
            cfg[k] = v
        for c in ("ndo", "vdo"):
            jobs.append((cfg, c))
    reduced = _fly_reduced(jobs, settings, lambda f: (_stats(f, _window(f)), f.end_reason),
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


#: Fewest flights a 95th percentile is reported over (below it, ``None``).
MIN_FLIGHTS_FOR_P95 = 30

#: End reasons that only the pack causes: a cut-off or power limit is the controller's own doing
#: only if another compared controller completed the same draw.
_PACK_ENDS = ("battery-cutoff", "power-limit")


def paired_statistics(per: dict[str, dict[str, list[Any]]]) -> dict[str, Any]:
    """Statistics that compare like with like over one Monte Carlo's flights.

    ``per[c]`` holds, per draw in draw order, controller ``c``'s ``"z"`` and ``"norm"`` RMSE (m)
    and ``"end"`` reason. Returns ``common``, the draws that *every* controller completed;
    ``paired[c]``, ``c``'s mean and p95 of both RMSEs over exactly those draws with their count
    ``n`` (p95 ``None`` for ``n < 30``, means ``None`` for ``n = 0``); and ``self_caused[c]``,
    the flights ``c`` failed to complete because of itself, with ``count`` and ``kinds`` (end
    reason → count): every divergence or controller fault, and a battery cut-off or power limit
    on a draw that some other controller completed (the pack was enough for it). An interrupted
    flight is nobody's fault.
    """
    controllers = list(per)
    draws = len(per[controllers[0]]["end"]) if controllers else 0
    lengths = {c: len(per[c]["end"]) for c in controllers}
    if any(n != draws for n in lengths.values()):
        raise _vdrone.InputError(f"per: every controller must fly the same draws, got {lengths}")
    common = [i for i in range(draws)
              if all(per[c]["end"][i] == "completed" for c in controllers)]
    paired: dict[str, dict[str, Any]] = {}
    self_caused: dict[str, dict[str, Any]] = {}
    for c in controllers:
        stats: dict[str, Any] = {"n": len(common)}
        for key in ("z", "norm"):
            x = np.asarray([per[c][key][i] for i in common], dtype=float)
            stats[f"mean_{key}_rmse"] = float(np.mean(x)) if x.size else None
            stats[f"p95_{key}_rmse"] = (float(np.percentile(x, 95))
                                        if x.size >= MIN_FLIGHTS_FOR_P95 else None)
        paired[c] = stats
        kinds: dict[str, int] = {}
        for i, end in enumerate(per[c]["end"]):
            if end in ("completed", "interrupted"):
                continue
            others_completed = any(per[o]["end"][i] == "completed" for o in controllers if o != c)
            if end not in _PACK_ENDS or others_completed:
                kinds[end] = kinds.get(end, 0) + 1
        self_caused[c] = {"count": sum(kinds.values()), "kinds": kinds}
    return {"common": common, "paired": paired, "self_caused": self_caused}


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


def faults(settings: Settings) -> dict[str, Any]:
    """Who recovers from each fault, and how fast (|e_z| back inside 2 cm)."""
    out: dict[str, Any] = {}
    jobs = []
    keys = []
    for name, values in FAULTS.items():
        cfg = _config(settings.fault_duration)
        v = dict(values)
        if any(k.startswith("faults.") for k in v):
            v["faults.time"] = settings.fault_time
        for c in settings.controllers:
            jobs.append((cfg.with_values(v), c))
            keys.append((name, c))
    def reduce(name: str) -> Any:
        def summary(f: Flight) -> dict[str, Any]:
            t_fault = settings.fault_time if "latency" not in name else float(
                f.config["scenario.transient"])
            return {**_recovery(f, t_fault), "end_reason": f.end_reason,
                    **_stats(f, (t_fault, f.duration))}
        return summary

    for name in FAULTS:
        idx = [i for i, k in enumerate(keys) if k[0] == name]
        results = _fly_reduced([jobs[i] for i in idx], settings, reduce(name))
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
    cfg = _config(min(settings.duration, 120.0))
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
    flights = _fly(jobs, settings)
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
            **_stats(f, _window(f)),
        })
    # the worst case the Monte Carlo allows: the most aged pack of its range at the end of the
    # flight (the whole pack resistance scaled by the R0 factor, a conservative bound)
    factor = MONTE_CARLO_RANGES["battery.r0_per_cell ×"][1]
    worst_rho = factor * r_pack * float(np.max(flights[0].battery_current)) / float(
        np.min(flights[0].battery_voltage))
    return {"r_pack": r_pack, "rows": rows, "worst_rho": worst_rho, "worst_r0_factor": factor,
            "worst_loop_gain": 3 * worst_rho / (1 + 2 * worst_rho)}
