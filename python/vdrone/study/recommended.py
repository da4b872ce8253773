"""The controller vdrone recommends (:data:`~vdrone.study.catalogue.RECOMMENDED`) on the test set:
its verdict against the industry stacks on each preset (:func:`verdict`), the flights without
its extra sensor (:func:`sensor_failures`) and its cost per tick (:func:`tick_cost`).

The verdict of "A beats B" is the **pairwise** paired ratio p95(B)/p95(A) of the 3-D RMSE after
the transient over the draws A and B both completed (:func:`~vdrone.study.montecarlo.pairwise`);
the ratio over the draws *every* controller of the Monte Carlo completed is reported beside it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .catalogue import INDUSTRY, RECOMMENDED, SENSOR_NOISE
from .flying import Settings, base_config, fly_reduced, stats, window_of
from .montecarlo import MIN_FLIGHTS_FOR_P95, paired_statistics, pairwise
from .sitl import load as load_sitl

#: The goal of issue 25: at least this paired ratio against the best industry row.
GOAL = 2.0


def verdict(mc: dict[str, Any], root: Path) -> dict[str, Any]:
    """Per Monte Carlo result of ``mc`` (preset → :func:`~vdrone.study.montecarlo.monte_carlo`),
    the recommended controller against each industry row (and the stored SITL row,
    :mod:`~vdrone.study.sitl`): pairwise n, p95s and ratio; the best industry row (the smallest
    ratio); the ratio over the common draws of every controller; the recommended controller's
    self-caused failures; and whether the goal is met on every preset."""
    out: dict[str, Any] = {"goal": GOAL, "presets": {}}
    for name, m in mc.items():
        per = dict(m["per_flight"])
        if RECOMMENDED not in per:
            continue
        n = len(per[RECOMMENDED]["end"])
        sitl_name, sitl_rows, sitl_status = load_sitl(root, name, m["seed"], m["duration"], n)
        if sitl_name and sitl_rows:
            per[sitl_name] = sitl_rows
        against = [*INDUSTRY, *([sitl_name] if sitl_name else [])]
        rows = [pairwise(per, RECOMMENDED, ind) for ind in against if ind in per]
        scored = [r for r in rows if r["ratio"] is not None]
        best = min(scored, key=lambda r: r["ratio"]) if scored else None
        common = paired_statistics(per)
        cp = common["paired"]
        inter = None
        if cp[RECOMMENDED]["p95_norm_rmse"] is not None:
            ref = min((ind for ind in INDUSTRY if ind in cp), key=lambda c: cp[c]["p95_norm_rmse"])
            inter = {"n": len(common["common"]), "reference": ref,
                     "p95_reference": cp[ref]["p95_norm_rmse"],
                     "p95_recommended": cp[RECOMMENDED]["p95_norm_rmse"],
                     "ratio": cp[ref]["p95_norm_rmse"] / cp[RECOMMENDED]["p95_norm_rmse"]}
        out["presets"][name] = {
            "pairwise": rows, "best": best, "intersection": inter,
            "controllers": list(m["per_flight"]), "sitl": sitl_status,
            "self_caused": common["self_caused"][RECOMMENDED],
            "met": bool(best and best["ratio"] >= GOAL),
        }
    ps = out["presets"].values()
    out["met"] = bool(ps) and all(p["met"] for p in ps)
    out["min_flights"] = MIN_FLIGHTS_FOR_P95
    return out


#: The extra sensor's failures: name → config overrides (paper preset, motion-capture noise on).
#: "stuck" holds the first reading for the whole flight (a feed-forward filter that never moves:
#: τ = 10⁹ s); "noisy" is a 0.5 V (1σ) voltage reading, 5× the feed-forward study's.
SENSOR_FAILURES: dict[str, dict[str, Any]] = {
    "nominal": {},
    "voltage stuck at the first reading": {"controller.voltage_feed_forward.time_constant": 1e9},
    "voltage noise 0.5 V": {"power_sensor.voltage_noise_std": 0.5},
}


def sensor_failures(settings: Settings, controllers: tuple[str, ...] = (RECOMMENDED, "vdo-vff")
                    ) -> dict[str, Any]:
    """The recommended controller (and ``vdo-vff``) with its bus-voltage reading failed, on the
    paper circle with motion-capture noise (``fault_duration`` s): z and 3-D RMSE after the
    transient and the end."""
    jobs = []
    keys = []
    for name, ov in SENSOR_FAILURES.items():
        cfg = base_config(settings.fault_duration).with_values(SENSOR_NOISE)
        for k, v in ov.items():
            cfg[k] = v
        for c in controllers:
            jobs.append((cfg, c))
            keys.append((name, c))
    red = fly_reduced(jobs, settings, lambda f: {**stats(f, window_of(f)),
                                                 "end_reason": f.end_reason}, record="metrics")
    out: dict[str, dict[str, Any]] = {}
    for (name, c), r in zip(keys, red, strict=True):
        out.setdefault(name, {})[c] = r
    return {"cases": SENSOR_FAILURES, "result": out}


def tick_cost(root: Path) -> dict[str, Any]:
    """Instructions per tick of the recommended composition from ``benches/instructions.json``
    (the callgrind baselines; ``None`` where not measured), beside the reference ticks."""
    try:
        data = json.loads((root / "benches" / "instructions.json").read_text(encoding="utf-8"))
        ins = data.get("instructions", {})
    except (OSError, ValueError):
        ins = {}
    keys = ("translational_tick_f64", "translational_tick_f32", "rotational_tick_f64",
            "rotational_tick_f32")
    return {"reference": {k: ins.get(k) for k in keys},
            "recommended": {k: ins.get(f"recommended_{k}") for k in keys}}
