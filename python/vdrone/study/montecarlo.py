"""The Monte Carlo sections: :func:`energy_budget` (will the worst draw's pack last?),
:func:`monte_carlo` (paired over the draws), :func:`endurance` (flown until the pack is down),
:func:`paired_statistics` (the all-controllers intersection) and :func:`pairwise` (A against B
over the draws both completed: the verdict of every "A beats B")."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _vdrone
from ..config import preset
from ..flight import Flight
from .catalogue import MONTE_CARLO_RANGES, monte_carlo_draws, worst_draw
from .flying import Settings, base_config, endurance_of, fly_reduced, stats, window_of
from .splits import ENDURANCE_SEED, TEST_SEED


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


def monte_carlo(settings: Settings, seed: int = TEST_SEED, preset_name: str = "paper",
                controllers: tuple[str, ...] | None = None, count: int | None = None
                ) -> dict[str, Any]:
    """Random battery health, start SoC, ambient temperature and mismatch seeds, per controller
    (default ``settings.controllers``) on ``preset_name``, the first ``count`` (default
    ``settings.monte_carlo``) draws of ``seed`` (metrics only: no sample is kept)."""
    controllers = settings.controllers if controllers is None else controllers
    base = base_config(settings.monte_carlo_duration, preset_name)
    n = settings.monte_carlo if count is None else count
    draws = [{**d, "index": i} for i, d in enumerate(monte_carlo_draws(n, seed))]
    jobs = []
    for d in draws:
        cfg = base.copy()
        for k, v in d.items():
            if k != "index":
                cfg[k] = v
        for c in controllers:
            jobs.append((cfg, c))
    reduced = fly_reduced(jobs, settings, lambda f: (stats(f, window_of(f)), f.end_reason),
                           batch=256, record="metrics")
    per: dict[str, dict[str, list[Any]]] = {c: {"z": [], "norm": [], "end": []}
                                            for c in controllers}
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
            "ranges": MONTE_CARLO_RANGES, "preset": preset_name, "seed": seed}


def endurance(settings: Settings, seed: int = ENDURANCE_SEED) -> dict[str, Any]:
    """A few draws flown until the pack is down (or ``endurance_duration``), every controller on
    the same draws: time to cut-off, mean electrical power, energy, tracking error until then
    (after the transient). The controllers that reached the cut-off on every draw are compared
    over all draws; the others are listed with how their flights ended and how long they flew."""
    base = base_config(settings.endurance_duration)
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
                "endurance_s": endurance_of(f),
                # None for a flight that ended in its pre-flight (no sample)
                "mean_power_w": float(np.mean(p)) if p.size else None,
                "energy_wh": energy / 3600, **stats(f, window_of(f))}

    reduced = fly_reduced(jobs, settings, reduce, record_hz=1)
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




def pairwise(per: dict[str, dict[str, list[Any]]], a: str, b: str, key: str = "norm"
             ) -> dict[str, Any]:
    """``a`` against ``b`` over the draws *both* completed (not over every controller's common
    set): ``n``, each one's mean and p95 of the ``key`` RMSE (m; p95 ``None`` below
    :data:`MIN_FLIGHTS_FOR_P95` flights) and ``ratio`` = p95(b)/p95(a) (> 1: ``a`` better;
    ``None`` without a p95)."""
    both = [i for i, (ea, eb) in enumerate(zip(per[a]["end"], per[b]["end"], strict=True))
            if ea == "completed" and eb == "completed"]
    out: dict[str, Any] = {"a": a, "b": b, "n": len(both)}
    for name, c in (("a", a), ("b", b)):
        x = np.asarray([per[c][key][i] for i in both], dtype=float)
        out[f"mean_{name}"] = float(np.mean(x)) if x.size else None
        out[f"p95_{name}"] = (float(np.percentile(x, 95))
                              if x.size >= MIN_FLIGHTS_FOR_P95 else None)
    pa, pb = out["p95_a"], out["p95_b"]
    out["ratio"] = pb / pa if pa and pb is not None else None
    return out
