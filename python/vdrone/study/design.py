"""The design round of the recommended controller (issue 25), on the design set of
:mod:`~vdrone.study.splits` only.

Each candidate is the ``vdo-vff`` controller (corrected VDO + SMO + measured bus-voltage
feed-forward) with some of the parts of docs/VDO_AXIS_COUPLING.md and of the industry stacks
switched on through existing config keys, so the candidates need no new build:

* ``ta`` — the torque-authority gain ĝ = f/(f − Δf̂) on α_d (`vdo-torque`'s): the rate loop's
  gain that the lift loss takes away, the cause of the VDO's limit cycle from ρ ≈ 0.6;
* ``i`` — integral action on the position error (`controller.integral_gain`, `pid`'s
  K_i = K_p K_v / 10 with its anti-windup): removes what the VDO's scalar estimate along the
  thrust axis cannot see (rotor drag, motor mismatch torque coupling, the observer's lag under a
  lift loss that keeps changing), as the industry stacks' velocity integrators do;
* ``λ`` — the VDO's bandwidth (`controller.vdo.gain`): its estimation error is Δḟ/λ.

``python -m vdrone.study.design`` flies every candidate and the industry stacks on the design
draws of both presets and prints the paired p95 ratios the selection rule of
:mod:`~vdrone.study.splits` uses.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from ..config import Config, preset
from ..flight import Flight, simulate_many
from . import splits
from .flying import apply_overrides

#: Candidate name → (base controller, config overrides). Values ``"@key"`` read another key.
CANDIDATES: dict[str, tuple[str, dict[str, Any]]] = {
    "vff": ("vdo-vff", {}),
    "vff+ta": ("vdo-vff", {"controller.torque_authority.compensation": "lift-loss-ratio"}),
    "vff+i": ("vdo-vff", {"controller.translational.ki": "@controller.integral_gain"}),
    "vff+ta+i": ("vdo-vff", {"controller.torque_authority.compensation": "lift-loss-ratio",
                             "controller.translational.ki": "@controller.integral_gain"}),
    "vff+ta+λ2": ("vdo-vff", {"controller.torque_authority.compensation": "lift-loss-ratio",
                              "controller.vdo.gain": 2.0}),
    "vff+ta+i+λ2": ("vdo-vff", {"controller.torque_authority.compensation": "lift-loss-ratio",
                                "controller.translational.ki": "@controller.integral_gain",
                                "controller.vdo.gain": 2.0}),
}

#: The industry rows the ratio is taken against.
INDUSTRY: tuple[str, ...] = ("px4", "ardupilot")


def _p95(x: list[float]) -> float:
    return float(np.percentile(np.asarray(x, dtype=float), 95)) if x else float("nan")


def evaluate(candidates: dict[str, tuple[str, dict[str, Any]]], draws: list[dict[str, Any]],
             presets: tuple[str, ...], duration: float, workers: int | None = None
             ) -> dict[str, Any]:
    """Fly every candidate and :data:`INDUSTRY` on ``draws`` of each preset; per preset and
    candidate, the paired p95 of the 3-D RMSE after the transient against the best industry row
    (over the draws both completed) and the failures."""
    out: dict[str, Any] = {}
    for name in presets:
        base = preset(name)
        base["scenario.duration"] = duration
        cfgs = []
        for d in draws:
            c = base.copy()
            for k, v in d.items():
                c[k] = v
            cfgs.append(c)
        rows: dict[str, list[tuple[str, float]]] = {}
        jobs: list[tuple[Config, str]] = []
        labels: list[str] = []
        for ind in INDUSTRY:
            jobs += [(c, ind) for c in cfgs]
            labels += [ind] * len(cfgs)
        for cand, (kind, ov) in candidates.items():
            jobs += [(apply_overrides(c, ov), kind) for c in cfgs]
            labels += [cand] * len(cfgs)
        flights: list[Flight] = simulate_many(jobs, workers=workers, record="metrics")
        for label, f in zip(labels, flights, strict=True):
            rows.setdefault(label, []).append(
                (f.end_reason, float(f.metrics("transient")["norm"]["rmse"])))
        per: dict[str, Any] = {}
        for cand in candidates:
            best: dict[str, Any] | None = None
            for ind in INDUSTRY:
                both = [i for i in range(len(cfgs))
                        if rows[cand][i][0] == "completed" and rows[ind][i][0] == "completed"]
                pc = _p95([rows[cand][i][1] for i in both])
                pi = _p95([rows[ind][i][1] for i in both])
                if best is None or pi < best["industry_p95"]:
                    best = {"industry": ind, "n": len(both), "industry_p95": pi,
                            "candidate_p95": pc, "ratio": pi / pc}
            fails = sum(e != "completed" for e, _ in rows[cand])
            per[cand] = {**(best or {}), "failed": fails}
        out[name] = per
    return out


def pick(result: dict[str, Any]) -> str:
    """The selection rule of :mod:`~vdrone.study.splits`: the largest smaller-of-the-presets
    ratio among the candidates without a failure; within 2 %, fewer parts (shorter override
    list) wins."""
    presets = list(result)
    scores: dict[str, float] = {}
    for cand in result[presets[0]]:
        if any(result[p][cand]["failed"] for p in presets):
            continue
        scores[cand] = float(min(result[p][cand]["ratio"] for p in presets))
    top = max(scores.values())
    close = [c for c, s in scores.items() if s >= top / 1.02]
    return min(close, key=lambda c: (len(CANDIDATES[c][1]), -scores[c]))


def main(argv: list[str] | None = None) -> None:
    """Run the design round and print it as JSON."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--draws", type=int, default=splits.DESIGN_DRAWS)
    ap.add_argument("--duration", type=float, default=splits.DESIGN_DURATION)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--only", nargs="*", default=None, help="candidate names")
    args = ap.parse_args(argv)
    cands = {k: v for k, v in CANDIDATES.items() if not args.only or k in args.only}
    t = time.perf_counter()
    res = evaluate(cands, splits.design_draws(args.draws), splits.DESIGN_PRESETS,
                   args.duration, args.workers)
    print(json.dumps({"result": res, "picked": pick(res),
                      "wall_time_s": time.perf_counter() - t}, indent=1))


if __name__ == "__main__":
    main()
