"""``run``: every section, then ``RESULTS.md``, ``results.json`` and ``figures/``."""

from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import plot
from ..flight import Comparison
from . import figures, report, sections
from .sections import Settings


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
    started = time.perf_counter()
    results: dict[str, Any] = {}
    t2 = sections.table_ii(settings)
    results["table_ii"] = t2["rows"]
    for name in ("aggressiveness", "observer_gain", "monte_carlo", "faults", "feed_forward_loop"):
        results[name] = getattr(sections, name)(settings)
    results["meta"] = {
        "commit": _commit(), "wall_time_s": time.perf_counter() - started,
        "settings": {k: v for k, v in settings.__dict__.items() if k != "extra"},
    }
    figure_dir = out / "figures"
    figure_dir.mkdir(parents=True, exist_ok=True)
    paper = {c: t2["flights"][c] for c in ("baseline", "ndo", "vdo") if c in t2["flights"]}
    plot.paper_figures(Comparison(paper), figure_dir)
    figures.write(results, figure_dir)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=_json_default) + "\n",
                                      encoding="utf-8")
    (out / "RESULTS.md").write_text(report.markdown(results), encoding="utf-8")
    return results


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
