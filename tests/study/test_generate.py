"""The study command cannot rot: run it on its quick settings and check what it writes."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from vdrone import study


def test_quick_study_writes_results_and_figures(tmp_path: Path) -> None:
    # a previous version in the output directory: what changed is computed against it
    previous = {"table_ii": [], "monte_carlo": {"summary": {}}, "meta": {"commit": "abc"}}
    (tmp_path / "results.json").write_text(json.dumps(previous), encoding="utf-8")
    results = study.run(tmp_path, study.Settings.quick())
    text = (tmp_path / "RESULTS.md").read_text(encoding="utf-8")
    for heading in ("What changed since the previous version", "Table II analogue",
                    "From rest", "The paper's claims, checked", "Aggressiveness",
                    "Observer gain", "left its limit", "Monte Carlo", "**Paired** over the",
                    "energy budget", "Endurance", "questions of issue 13",
                    "independent replays", "Faults", "feed-forward", "Fairness and caveats"):
        assert heading in text, heading
    assert "commit `abc`" in text
    # figures are shown as images, and every image exists
    images = re.findall(r"!\[[^\]]+\]\(figures/([^)]+)\)", text)
    assert {"fig1_baseline_descent.png", "monte_carlo.png", "endurance.png"} <= set(images)
    for name in images:
        assert (tmp_path / "figures" / name).is_file(), name
    # no figure named as a bare file name outside an image
    assert not re.search(r"(?<!\()`?figures/[a-z0-9_]+\.png`", text)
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
        e = s["endurance"]
        assert e["n"] == (len(data["endurance"]["common_draws"]) if e["paired"] else 0)
    # upstream replays: one result per check, in the results.json shape
    assert data["upstream"] and all(
        {"check", "port", "replay", "tolerance", "passed"} <= set(c) for c in data["upstream"])
    # the whole-stack rows are in the headline
    assert {"px4", "ardupilot"} <= {r["controller"] for r in data["headline"]["paper"]["rows"]}
    assert data["table_ii_rest"]["start"] == "rest"
    assert isinstance(data["what_changed"], list)
    # the gain sweep: one onset record per flight
    for c in ("ndo", "vdo"):
        g = data["observer_gain"]["result"][c]
        assert len(g["onset"]) == len(g["end"]) == len(data["observer_gain"]["gains"])


def test_the_previous_version_is_read_back_and_compared(tmp_path: Path) -> None:
    """What a second run would compare: the written results.json, read back as the previous
    version, has the same verdicts as the results it was written from (nothing changed)."""
    from vdrone.study import generate, report

    settings = study.Settings.quick()
    settings.controllers = ("baseline", "ndo", "vdo")
    settings.presets = ("paper",)
    first = study.run(tmp_path, settings)
    previous = generate._previous(tmp_path)
    assert previous is not None and previous["meta"]["commit"] == first["meta"]["commit"]
    assert report.conclusions(previous) == json.loads(json.dumps(first["conclusions"]))
    assert report.what_changed(previous, first) == []
    (tmp_path / "results.json").write_text("not json", encoding="utf-8")
    assert generate._previous(tmp_path) is None
