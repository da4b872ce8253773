"""scripts/readme_summary.py: the README's summary block is what the committed study results give,
and its numbers are the results' (hand-made results, hand-formatted values)."""

from __future__ import annotations

import json
from typing import Any

import pytest
from script_loader import SCRIPTS, load

rs = load("readme_summary")


def test_the_committed_readme_block_is_the_committed_results() -> None:
    results = json.loads((SCRIPTS.parent / "docs" / "results.json").read_text(encoding="utf-8"))
    readme = (SCRIPTS.parent / "README.md").read_text(encoding="utf-8")
    assert rs.rewrite(readme, rs.block(results)) == readme, (
        "README.md's recommended block is stale: run python3 scripts/readme_summary.py")


def _results(met: bool) -> dict[str, Any]:
    best = {"a": "vdrone", "b": "ardupilot", "n": 123, "p95_a": 0.00125, "p95_b": 0.0031,
            "ratio": 2.48}
    rows = [{"controller": c, "end_reason": "completed",
             "after": {"z_rmse": 0.001 * (k + 1), "norm_rmse": 0.00105 * (k + 1)}}
            for k, c in enumerate(rs.EXCERPT)]
    return {"recommended": {"name": "vdrone", "verdict": {
                "goal": 2.0, "met": met, "presets": {"paper": {"best": best}}}},
            "table_ii": rows}


def test_the_block_carries_the_results_numbers() -> None:
    text = rs.block(_results(met=True))
    assert "`paper`: 1.2 mm against `ardupilot`'s 3.1 mm, **2.48×** (n = 123 paired draws)" in text
    assert "It meets the project's 2× goal" in text
    assert "| `vdrone` | completed | 1.0 | 1.1 |" in text
    assert "| `baseline` | completed | 7.0 | 7.3 |" in text
    assert text.startswith(rs.BEGIN) and text.endswith(rs.END)
    assert "does **not** meet" in rs.block(_results(met=False))


def test_a_readme_without_the_markers_is_an_error() -> None:
    with pytest.raises(ValueError, match="recommended:begin"):
        rs.rewrite("# vdrone\n", "x")
    assert rs.rewrite(f"a\n{rs.BEGIN}\nold\n{rs.END}\nb\n", "NEW") == "a\nNEW\nb\n"
