"""The report and the figures are independent of the flying: no import circle, no pyplot state."""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import pytest

from vdrone.study import figures, report


def test_the_study_modules_import_each_other_without_a_circle() -> None:
    """Relative imports between the modules of vdrone.study form a DAG (study.py ↔ study_report.py
    imported each other before the package existed)."""
    root = Path(report.__file__).parent
    graph: dict[str, set[str]] = {}
    for path in root.glob("*.py"):
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps |= {node.module} if node.module else {a.name for a in node.names}
        graph[path.stem] = deps - {"__init__"}
    # the Markdown writers read results only: they import each other and the catalogue, never
    # a module that flies
    writers = {"report", "format", "conclusions", "narrative", "verdict", "sitl"}
    for w in writers:
        assert graph[w] <= writers | {"catalogue"}, (w, graph[w])
    assert graph["catalogue"] == set()
    done: set[str] = set()

    def visit(name: str, stack: tuple[str, ...]) -> None:
        assert name not in stack, " → ".join((*stack, name))
        if name not in done:
            for dep in graph.get(name, ()):
                visit(dep, (*stack, name))
            done.add(name)

    for name in graph:
        visit(name, ())


def test_improvement_percentages() -> None:
    assert report._pct(0.5, 1.0) == pytest.approx(50.0)
    assert report._pct(2.0, 1.0) == pytest.approx(-100.0)
    assert report._mm(0.0123) == "12.3" and report._mm(float("nan")) == "—"


def results() -> dict[str, Any]:
    z = {"z": [0.01, 0.02], "norm": [0.02, 0.03], "lift": [0.1, 0.2]}
    return {
        "aggressiveness": {"periods": [10.0, 5.0], "rmse": {"vdo": z, "ndo": z}},
        "observer_gain": {"gains": [1.0, 5.0], "result": {
            "vdo": {"z": [0.01, 0.02], "thrust_std": [0.1, 0.2]}}},
        "monte_carlo": {"per_flight": {"vdo": {"z": [0.01, 0.02, 0.03]}},
                        "summary": {"vdo": {"flights": 3}}},
        "faults": {"result": {"step": {"vdo": {"peak_ez": 0.05}, "ndo": {"peak_ez": 0.08}}}},
    }


def test_figures_are_written_without_pyplot(tmp_path: Path) -> None:
    plt.close("all")
    written = figures.write(results(), tmp_path)
    assert [p.name for p in written] == ["aggressiveness.png", "observer_gain.png",
                                         "monte_carlo.png", "faults.png"]
    assert all(p.stat().st_size > 1000 for p in written)
    assert plt.get_fignums() == []
