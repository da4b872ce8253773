"""The study's sections, each a function of :class:`Settings` returning plain data (so tests can run
them on short settings): :func:`table_ii`, :func:`aggressiveness`, :func:`observer_gain`,
:func:`monte_carlo`, :func:`faults`, :func:`feed_forward_loop`."""


from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _vdrone
from ..config import Config, preset
from ..flight import Flight, simulate_many
from .catalogue import CONTROLLERS, FAULTS, SENSOR_NOISE, monte_carlo_draws


@dataclass
class Settings:
    """How much to fly. :meth:`quick` is the short version the tests run."""

    duration: float = 300.0
    periods: tuple[float, ...] = (20.0, 10.0, 6.0, 5.0, 4.0)
    gains: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0)
    monte_carlo: int = 200
    monte_carlo_duration: float = 300.0
    fault_time: float = 60.0
    fault_duration: float = 120.0
    workers: int | None = None
    progress: bool = True
    controllers: tuple[str, ...] = CONTROLLERS
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def quick(cls) -> Settings:
        """A few seconds of flying per section (for tests and smoke runs)."""
        return cls(
            duration=14.0, periods=(10.0, 5.0), gains=(1.0, 5.0), monte_carlo=3,
            monte_carlo_duration=12.0, fault_time=11.0, fault_duration=13.0, progress=False,
            controllers=("baseline", "ndo", "vdo", "px4", "ardupilot", "vdo-vff"),
        )


def _config(duration: float, **overrides: Any) -> Config:
    cfg = preset("paper")
    cfg["scenario.duration"] = duration
    for key, value in overrides.items():
        cfg[key.replace("__", ".")] = value
    return cfg


def _fly(jobs: list[tuple[Config, str]], settings: Settings) -> list[Flight]:
    return simulate_many(jobs, workers=settings.workers, progress=settings.progress)


def _fly_reduced(
    jobs: list[tuple[Config, str]], settings: Settings, reduce: Any, batch: int = 32,
) -> list[Any]:
    """Fly ``jobs`` in batches and keep only ``reduce(flight)`` of each: a 300 s flight's record
    is ~24 MB, so thousands of them must not be held at once."""
    out: list[Any] = []
    for i in range(0, len(jobs), batch):
        out.extend(reduce(f) for f in _fly(jobs[i:i + batch], settings))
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


def table_ii(settings: Settings) -> dict[str, Any]:
    """The Table II analogue on the paper scenario for every controller."""
    cfg = _config(settings.duration)
    flights = _fly([(cfg, c) for c in settings.controllers], settings)
    rows = []
    for c, f in zip(settings.controllers, flights, strict=True):
        b = f.battery_voltage
        ez = f.position_ref[:, 2] - f.position[:, 2]
        t0 = float(f.config["scenario.transient"])
        span = min(60.0, max(1.0, (f.duration - t0) / 3))
        early = (f.t >= t0) & (f.t < t0 + span)
        late = f.t >= f.duration - span
        rows.append({
            "controller": c, "end_reason": f.end_reason, "duration": f.duration,
            "ez_early": float(np.mean(ez[early])) if early.any() else math.nan,
            "ez_late": float(np.mean(ez[late])) if late.any() else math.nan,
            "window_s": span,
            "whole": _stats(f, None), "after": _stats(f, _window(f)),
            "v_start": float(b[0]), "v_end": float(b[-1]), "soc_end": float(f.soc[-1]),
            "wall_time": f.wall_time,
        })
    return {"rows": rows, "flights": dict(zip(settings.controllers, flights, strict=True))}


def aggressiveness(settings: Settings) -> dict[str, Any]:
    """z and 3-D RMSE after the transient against the circle period."""
    wanted = ("baseline", "pid", "ndo", "vdo", "vdo-literal", "px4", "ardupilot", "vdo-vff",
              "vdo-torque")
    ctrls: list[str] = [c for c in wanted if c in settings.controllers or c == "vdo-literal"]
    jobs = [(_config(settings.duration, scenario__period=T), c)
            for T in settings.periods for c in ctrls]
    reduced = _fly_reduced(jobs, settings, lambda f: (_stats(f, _window(f)), f.end_reason))
    out: dict[str, dict[str, list[float]]] = {c: {"z": [], "norm": [], "lift": []} for c in ctrls}
    ends: dict[str, list[str]] = {c: [] for c in ctrls}
    for (_, c), (s, end) in zip(jobs, reduced, strict=True):
        out[c]["z"].append(s["z_rmse"])
        out[c]["norm"].append(s["norm_rmse"])
        out[c]["lift"].append(s["lift_loss_rmse"])
        ends[c].append(end)
    return {"periods": list(settings.periods), "rmse": out, "end_reasons": ends}


def observer_gain(settings: Settings) -> dict[str, Any]:
    """RMSE against the observer bandwidth λ (VDO ζ = λΘᵀ, NDO L = λI), sensor noise on."""
    jobs = []
    for lam in settings.gains:
        for c in ("ndo", "vdo"):
            cfg = _config(settings.duration, **{k.replace(".", "__"): v
                                                 for k, v in SENSOR_NOISE.items()})
            cfg["controller.vdo.gain"] = lam
            cfg["controller.ndo.gain"] = [lam, lam, lam]
            jobs.append((cfg, c))
    # noise passed to the actuators: std of the thrust command's first difference
    reduced = _fly_reduced(jobs, settings, lambda f: (
        _stats(f, _window(f)), float(np.std(np.diff(f.thrust_command)))))
    out: dict[str, dict[str, list[float]]] = {c: {"z": [], "lift": [], "thrust_std": []}
                                              for c in ("ndo", "vdo")}
    for (_, c), (s, noise) in zip(jobs, reduced, strict=True):
        out[c]["z"].append(s["z_rmse"])
        out[c]["lift"].append(s["lift_loss_rmse"])
        out[c]["thrust_std"].append(noise)
    return {"gains": list(settings.gains), "noise": SENSOR_NOISE, "result": out}


def monte_carlo(settings: Settings, seed: int = 2026) -> dict[str, Any]:
    """Random battery health, start SoC, ambient temperature and mismatch seeds, per controller."""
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
    reduced = _fly_reduced(jobs, settings, lambda f: (_stats(f, _window(f)), f.end_reason))
    per: dict[str, dict[str, list[Any]]] = {c: {"z": [], "norm": [], "end": []}
                                            for c in settings.controllers}
    for (_, c), (s, end) in zip(jobs, reduced, strict=True):
        per[c]["z"].append(s["z_rmse"])
        per[c]["norm"].append(s["norm_rmse"])
        per[c]["end"].append(end)
    summary = {}
    paired = paired_statistics(per)
    for c, runs in per.items():
        done = [i for i, e in enumerate(runs["end"]) if e == "completed"]
        z = np.asarray([runs["z"][i] for i in done]) if done else np.asarray([math.nan])
        norm = np.asarray([runs["norm"][i] for i in done]) if done else np.asarray([math.nan])
        ends: dict[str, int] = {}
        for e in runs["end"]:
            ends[e] = ends.get(e, 0) + 1
        summary[c] = {
            # statistics over this controller's completed flights only: a flight cut short by
            # the battery or by divergence is counted in `end_reasons`, not averaged in
            "mean_z_rmse": float(np.mean(z)), "p95_z_rmse": float(np.percentile(z, 95)),
            "mean_norm_rmse": float(np.mean(norm)),
            "p95_norm_rmse": float(np.percentile(norm, 95)),
            "completed": len(done), "end_reasons": ends,
            "flights": len(runs["end"]),
            "paired": paired["paired"][c], "self_caused": paired["self_caused"][c],
        }
    return {"draws": draws, "summary": summary, "per_flight": per,
            "common_draws": paired["common"]}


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
    # the worst case the pack allows: an aged pack (R0 × 3) at the end of the flight
    worst_rho = 3 * r_pack * float(np.max(flights[0].battery_current)) / float(
        np.min(flights[0].battery_voltage))
    return {"r_pack": r_pack, "rows": rows, "worst_rho": worst_rho,
            "worst_loop_gain": 3 * worst_rho / (1 + 2 * worst_rho)}
