"""The recommended controller's bookkeeping: the split, pairwise pairing, the SITL hook, the
divergence classes and the verdict text, on hand-made data (no flights)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vdrone.study import (
    catalogue,
    conclusions,
    divergence,
    montecarlo,
    recommended,
    sitl,
    splits,
    verdict,
)


def test_the_design_draws_share_no_plant_seed_with_the_test_draws() -> None:
    design = splits.design_draws()
    test = catalogue.monte_carlo_draws(200, splits.TEST_SEED)
    endurance = catalogue.monte_carlo_draws(4, splits.ENDURANCE_SEED)
    splits.check_disjoint(design, test + endurance)
    with pytest.raises(ValueError, match="share plant seeds"):
        splits.check_disjoint(design, design[:1])


def _per(ends_a: list[str], ends_b: list[str], a: list[float], b: list[float]
         ) -> dict[str, dict[str, list[Any]]]:
    return {"A": {"end": ends_a, "norm": a, "z": a}, "B": {"end": ends_b, "norm": b, "z": b}}


def test_pairwise_pairs_over_the_draws_both_completed_only() -> None:
    n = 40
    a = [0.001 * (i + 1) for i in range(n)]
    b = [2 * x for x in a]
    ends_a = ["completed"] * n
    ends_b = ["completed"] * (n - 5) + ["diverged"] * 5
    r = montecarlo.pairwise(_per(ends_a, ends_b, a, b), "A", "B")
    assert r["n"] == n - 5
    # by hand: the p95 of the first 35 of each, B = 2 A on every draw
    assert r["p95_a"] == pytest.approx(float(np.percentile(a[:35], 95)))
    assert r["ratio"] == pytest.approx(2.0)
    few = montecarlo.pairwise(_per(ends_a[:10], ends_b[:10], a[:10], b[:10]), "A", "B")
    assert few["p95_a"] is None and few["ratio"] is None


def test_the_sitl_hook_never_pairs_scenario_flights_with_the_draws(tmp_path: Path) -> None:
    # the stored SITL runs are scenario flights (§9b), not the Monte Carlo's draws: the verdict
    # gets no SITL row, and says why, with or without a stored document
    name, rows, why = sitl.load(tmp_path, "paper", 2026, 180.0, 3)
    assert name is None and rows is None and "no docs" in why
    path = tmp_path / sitl.SITL_RESULTS
    path.parent.mkdir(parents=True)
    flight = {"name": "hover", "compensation": True, "preset": "paper",
              "rmse_m": {"z": 0.003, "3d": 0.004}}
    path.write_text(json.dumps({"flights": [flight]}), encoding="utf-8")
    name, rows, why = sitl.load(tmp_path, "paper", 2026, 180.0, 3)
    assert name is None and rows is None and "§9b" in why and "3 Monte Carlo draws" in why
    assert sitl.read(tmp_path) == {"flights": [flight]}
    # with the recommended controller's paired flight, the verdict quotes both (hand values:
    # 4 mm vs 0.5 mm is 8.0×), never a flight of another preset or with compensation off
    paired = [{"name": "hover", "compensation": True, "controller": catalogue.RECOMMENDED,
               "rmse_m": {"3d": 0.0005}},
              {"name": "hover", "compensation": True, "controller": "vdo",
               "rmse_m": {"3d": 0.0001}}]
    off = {**flight, "compensation": False, "rmse_m": {"3d": 0.1}}
    path.write_text(json.dumps({"flights": [flight, off], "paired": paired}), encoding="utf-8")
    _, _, why = sitl.load(tmp_path, "paper", 2026, 180.0, 3)
    assert "hover 0.5 vs 4 mm (8.0×)" in why and "EKF" in why, why
    assert why.count(" vs ") == 1
    _, _, why = sitl.load(tmp_path, "realistic", 2026, 180.0, 3)
    assert " vs " not in why, why


def _mc(per: dict[str, dict[str, list[Any]]]) -> dict[str, Any]:
    return {"per_flight": per, "seed": 2026, "duration": 180.0}


def test_the_verdict_takes_the_best_industry_row_pairwise(tmp_path: Path) -> None:
    n = 40
    rec = [0.002] * n
    px4 = [0.005] * n
    ap = [0.0035] * n
    per = {catalogue.RECOMMENDED: {"end": ["completed"] * n, "norm": rec, "z": rec},
           "px4": {"end": ["completed"] * n, "norm": px4, "z": px4},
           "ardupilot": {"end": ["completed"] * n, "norm": ap, "z": ap}}
    v = recommended.verdict({"paper": _mc(per)}, tmp_path)
    p = v["presets"]["paper"]
    assert p["best"]["b"] == "ardupilot" and p["best"]["ratio"] == pytest.approx(1.75)
    assert not p["met"] and not v["met"]
    assert p["intersection"]["ratio"] == pytest.approx(1.75)
    text = "\n".join(verdict.recommended({"recommended": {
        "name": catalogue.RECOMMENDED, "composition": ("vdo-vff", {}), "built": False,
        "verdict": v, "tick_cost": recommended.tick_cost(tmp_path),
        "split": splits.describe()}}))
    assert "1.75×" in text and "**not met**" in text and "2.0 mm" in text


def test_the_cost_line_reads_the_recommended_tick_baselines(tmp_path: Path) -> None:
    # tick_cost reads `recommended_<tick>` beside each paper tick; the text gives both and the
    # relative difference (hand values: 1100 vs 1000 is +10 %), or says it is not measured
    (tmp_path / "benches").mkdir()
    keys = ("translational_tick_f64", "translational_tick_f32", "rotational_tick_f64",
            "rotational_tick_f32")
    ins = {k: 1000 for k in keys} | {f"recommended_{k}": 1100 for k in keys}
    (tmp_path / "benches" / "instructions.json").write_text(
        json.dumps({"instructions": ins}), encoding="utf-8")
    tc = recommended.tick_cost(tmp_path)
    assert tc["recommended"] == {k: 1100 for k in keys}
    assert tc["reference"] == {k: 1000 for k in keys}
    rec = {"name": catalogue.RECOMMENDED, "composition": ("vdo-vff", {}), "tick_cost": tc}
    text = "\n".join(verdict._cost({"recommended": rec}, catalogue.RECOMMENDED,
                                    rec["composition"]))
    assert "rotational_f32 1100 (VDO + SMO 1000, +10.0 %)" in text, text
    assert "bus voltage" in text
    del ins["recommended_rotational_tick_f32"]
    (tmp_path / "benches" / "instructions.json").write_text(
        json.dumps({"instructions": ins}), encoding="utf-8")
    rec["tick_cost"] = recommended.tick_cost(tmp_path)
    text = "\n".join(verdict._cost({"recommended": rec}, catalogue.RECOMMENDED,
                                    rec["composition"]))
    assert "not measured" in text and "rotational_f32 1000" in text, text


def test_divergence_classes_group_and_count_the_probes() -> None:
    rows = []
    for k in range(3):
        rows.append({"section": "monte_carlo", "label": f"draw {k}", "controller": "vdo",
                     "end": "diverged", "probes": {"torque-authority": "completed"},
                     "measured": {"end": "diverged", "rho": 0.6 + 0.01 * k,
                                  "saturated_share": 0.0}, "mechanism": "torque authority"})
    cl = conclusions.classes({"rows": rows, "probes": divergence.PROBES})
    assert len(cl) == 1
    c = cl[0]
    assert c["n"] == 3 and c["reproduced"] == 3
    assert c["probes_completed"] == {"torque-authority": 3}
    assert c["rho"] == (pytest.approx(0.61), pytest.approx(0.6), pytest.approx(0.62))
