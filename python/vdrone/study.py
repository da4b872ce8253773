"""The study: the paper's comparison reproduced in simulation, beside what PX4 and ArduPilot ship.

``python -m vdrone study --out docs/`` regenerates ``docs/RESULTS.md``, ``docs/results.json`` and
``docs/figures/*.png``. Every number in RESULTS.md comes from the flights this module runs; the
prose around them is written from those numbers (the ``findings`` section states each claim with
the figure that supports it, computed here, so a regeneration that changes a conclusion changes the
text too).

Sections (each a function returning plain data, so tests can run them on short settings):

* :func:`table_ii` — the paper scenario (300 s, T = 10 s) for every controller: RMSE/MAE of z and
  of the 3-D error, whole flight and after the transient, beside the paper's Table II;
* :func:`aggressiveness` — the circle period T ∈ {20, 10, 6, 5, 4} s;
* :func:`observer_gain` — λ ∈ {0.5, 1, 2, 5, 10} with sensor noise on;
* :func:`monte_carlo` — battery health, start SoC, ambient temperature and motor-mismatch seeds;
* :func:`faults` — a sudden 10 % voltage step, one motor at 70 % thrust, 10 ms sensor latency;
* :func:`feed_forward_loop` — is the throttle → sag → throttle loop of the voltage feed-forward a
  real risk? Loop gain from first principles, checked against flights with voltage-sensor noise,
  filtering and latency.
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config, preset
from .flight import Comparison, Flight, simulate_many

#: The paper's Table II (e_z, real flight, > 280 s).
PAPER_TABLE_II: dict[str, dict[str, float]] = {
    "baseline": {"rmse": 0.7436, "mae": 0.6388},
    "ndo": {"rmse": 0.0260, "mae": 0.0227},
    "vdo": {"rmse": 0.0239, "mae": 0.0197},
}

#: Every controller of the study, in table order.
CONTROLLERS: tuple[str, ...] = (
    "baseline", "pid", "ndo", "vdo", "vdo-literal",
    "px4-battery", "px4-hover", "px4", "ardupilot-battery", "vdo-vff", "vdo-torque",
)

#: What each controller is, for the tables.
DESCRIPTIONS: dict[str, str] = {
    "baseline": "paper baseline (PD + feed-forward, no observer)",
    "pid": "baseline + position integral (K_i = K_p K_v / 10, anti-windup)",
    "ndo": "NDO + SMO (paper comparator)",
    "vdo": "VDO + SMO (paper, corrected ζ̇ term)",
    "vdo-literal": "VDO as printed (no ζ̇ m v term) + SMO",
    "px4-battery": "baseline + PX4-style battery scaling",
    "px4-hover": "baseline + PX4-style hover-thrust estimator",
    "px4": "PID + hover-thrust estimator + battery scaling (PX4-like stack)",
    "ardupilot-battery": "baseline + ArduPilot-style lift compensation",
    "vdo-vff": "VDO + SMO + measured bus-voltage feed-forward (vdrone hybrid)",
    "vdo-torque": "VDO + SMO + torque-authority gain f/(f − Δf̂) on α_d (vdrone)",
}

#: Motion-capture-like sensor noise (1σ) for the sections that switch noise on.
SENSOR_NOISE: dict[str, Any] = {
    "sensors.enabled": True,
    "sensors.position_noise_std": 0.002,
    "sensors.velocity_noise_std": 0.02,
    "sensors.attitude_noise_std": 0.002,
    "sensors.rate_noise_std": 0.01,
}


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
            controllers=("baseline", "ndo", "vdo", "px4", "vdo-vff"),
        )


def _config(duration: float, **overrides: Any) -> Config:
    cfg = preset("paper")
    cfg["scenario.duration"] = duration
    for key, value in overrides.items():
        cfg[key.replace("__", ".")] = value
    return cfg


def _with(cfg: Config, values: dict[str, Any]) -> Config:
    c = cfg.copy()
    for k, v in values.items():
        c[k] = v
    return c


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
    wanted = ("baseline", "pid", "ndo", "vdo", "vdo-literal", "px4", "vdo-vff", "vdo-torque")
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


def monte_carlo_draws(count: int, seed: int = 2026) -> list[dict[str, Any]]:
    """The Monte Carlo's config overrides: mismatch/noise seed, R0 × U(1, 3), capacity × U(0.7, 1),
    start SoC U(0.6, 1), ambient U(0, 40) °C. The first ``count`` of one seeded sequence, so any
    analysis can fly the study's first draws (``scripts/*.py`` do)."""
    rng = np.random.default_rng(seed)
    base = preset("paper")
    return [{
        "seed": int(rng.integers(1, 2**31)),
        "battery.r0_per_cell": float(base["battery.r0_per_cell"]) * float(rng.uniform(1, 3)),
        "battery.capacity_ah": float(base["battery.capacity_ah"]) * float(rng.uniform(0.7, 1)),
        "battery.soc0": float(rng.uniform(0.6, 1.0)),
        "battery.ambient_temperature_c": float(rng.uniform(0.0, 40.0)),
    } for _ in range(count)]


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
        }
    return {"draws": draws, "summary": summary, "per_flight": per}


FAULTS: dict[str, dict[str, Any]] = {
    "voltage step −10 %": {"faults.voltage_step_fraction": 0.10},
    "motor 0 at 70 % thrust": {"faults.motor_efficiency": [0.7] + [1.0] * 7},
    "sensor latency 10 ms": {"sensors.enabled": True, "sensors.latency_s": 0.010},
}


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
            jobs.append((_with(cfg, v), c))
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
    jobs.append((_with(cfg, SENSOR_NOISE), "vdo"))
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


def _commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run(out: Path, settings: Settings) -> dict[str, Any]:
    """Run every section, write ``RESULTS.md``, ``results.json`` and ``figures/`` into ``out``."""
    from . import plot, study_report

    started = time.perf_counter()
    results: dict[str, Any] = {}
    t2 = table_ii(settings)
    results["table_ii"] = t2["rows"]
    results["aggressiveness"] = aggressiveness(settings)
    results["observer_gain"] = observer_gain(settings)
    results["monte_carlo"] = monte_carlo(settings)
    results["faults"] = faults(settings)
    results["feed_forward_loop"] = feed_forward_loop(settings)
    results["meta"] = {
        "commit": _commit(), "wall_time_s": time.perf_counter() - started,
        "settings": {k: v for k, v in settings.__dict__.items() if k != "extra"},
    }
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    paper = {c: t2["flights"][c] for c in ("baseline", "ndo", "vdo") if c in t2["flights"]}
    plot.paper_figures(Comparison(paper), figures)
    study_report.figures(results, figures)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=_json_default) + "\n",
                                      encoding="utf-8")
    (out / "RESULTS.md").write_text(study_report.markdown(results), encoding="utf-8")
    return results


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
