"""The study command cannot rot: run it on its quick settings and check what it writes."""

from __future__ import annotations

import json
import math
from pathlib import Path

from vdrone import study


def test_quick_study_writes_results_and_figures(tmp_path: Path) -> None:
    results = study.run(tmp_path, study.Settings.quick())
    text = (tmp_path / "RESULTS.md").read_text(encoding="utf-8")
    for heading in ("Table II analogue", "The paper's claims, checked", "Aggressiveness",
                    "Observer gain", "Monte Carlo", "**Paired** over the draws", "Faults",
                    "feed-forward"):
        assert heading in text, heading
    data = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert [r["controller"] for r in data["table_ii"]] == list(study.Settings.quick().controllers)
    for row in data["table_ii"]:
        assert math.isfinite(row["whole"]["z_rmse"]) and row["whole"]["z_rmse"] >= 0
    figures = {p.name for p in (tmp_path / "figures").iterdir()}
    assert {"aggressiveness.png", "observer_gain.png", "monte_carlo.png", "faults.png",
            "fig1_baseline_descent.png", "fig6_tracking.png"} <= figures
    # the feed-forward loop gain follows from ρ = R I / V and stays below 1
    for row in results["feed_forward_loop"]["rows"]:
        assert 0 < row["loop_gain"] < 1
        assert math.isclose(row["loop_gain"], 3 * row["rho"] / (1 + 2 * row["rho"]))
    # paired Monte Carlo statistics: every controller over the same common draws
    mc = data["monte_carlo"]
    common = mc["common_draws"]
    for c in study.Settings.quick().controllers:
        s = mc["summary"][c]
        assert s["paired"]["n"] == len(common)
        assert s["paired"]["p95_z_rmse"] is None  # 3 draws < 30
        assert s["self_caused"]["count"] == sum(s["self_caused"]["kinds"].values())
        assert all(mc["per_flight"][c]["end"][i] == "completed" for i in common)
