"""``run``: every section, then ``RESULTS.md``, ``results.json`` and ``figures/``."""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import plot
from ..flight import Comparison
from . import (
    divergence,
    figures,
    flying,
    montecarlo,
    recommended,
    report,
    sections,
    sitl,
    splits,
    stability,
    upstream,
)
from .catalogue import BUILT_CONTROLLERS, COMPOSITIONS, FAULTS, RECOMMENDED
from .flying import Settings


def _commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _previous(out: Path) -> dict[str, Any] | None:
    """The ``results.json`` already in ``out`` (the previous version), if readable."""
    path = out / "results.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def run(out: Path, settings: Settings) -> dict[str, Any]:
    """Run every section, write ``RESULTS.md``, ``results.json`` and ``figures/`` into ``out``.

    ``out``'s parent is taken as the repository root (``benches/instructions.json``, the stored
    SITL result ``docs/sitl/results.json``). Prints the wall time of each section to stderr.
    Before anything is overwritten, the ``results.json`` already in ``out`` is read: the
    conclusions whose verdict changed since then get a paragraph each in "What changed since the
    previous version" (:func:`vdrone.study.report.what_changed`)."""
    started = time.perf_counter()
    load_start = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    cpu_started = _cpu_time()
    out = Path(out)
    previous = _previous(out)
    results: dict[str, Any] = {}
    timings: dict[str, float] = {}

    def timed(name: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter()
        value = fn(*args, **kwargs)
        timings[name] = time.perf_counter() - t
        print(f"[study] {name}: {timings[name]:.0f} s (total {time.perf_counter() - started:.0f}"
              " s)", file=sys.stderr, flush=True)
        return value

    t2 = timed("table_ii", sections.table_ii, settings)
    results["table_ii"] = t2["rows"]
    results["headline"] = {"paper": {"rows": t2["rows"], "start": t2["start"],
                                     "duration": t2["duration"]}}
    for name in flying.available_presets(settings.presets):
        if name == "paper":
            continue
        h = timed(f"table_ii[{name}]", sections.table_ii, settings, name, full=False)
        results["headline"][name] = {"rows": h["rows"], "start": h["start"],
                                     "duration": h["duration"]}
        del h
    rest = timed("table_ii[rest]", sections.table_ii, settings, "paper", start="rest",
                 duration=settings.rest_duration, full=False)
    results["table_ii_rest"] = {"rows": rest["rows"], "start": rest["start"],
                                "duration": rest["duration"]}
    del rest
    for name, fn in (("aggressiveness", sections.aggressiveness),
                     ("observer_gain", sections.observer_gain),
                     ("monte_carlo", montecarlo.monte_carlo), ("faults", sections.faults),
                     ("feed_forward_loop", sections.feed_forward_loop),
                     ("endurance", montecarlo.endurance), ("ablation", sections.ablation)):
        results[name] = timed(name, fn, settings)
    if "realistic" in flying.available_presets(settings.presets):
        results["monte_carlo_realistic"] = timed(
            "monte_carlo[realistic]", montecarlo.monte_carlo, settings, preset_name="realistic",
            controllers=settings.realistic_controllers, count=settings.monte_carlo_realistic)
    results["stability_map"] = timed("stability_map", stability.section, settings)
    results["sensor_failures"] = timed("sensor_failures", recommended.sensor_failures, settings)
    results["divergences"] = timed(
        "divergences", divergence.section, settings, results,
        {name: sections.fault_config(settings, name) for name in FAULTS})
    results["energy_budget"] = montecarlo.energy_budget(
        settings, {r["controller"]: r["mean_power_w"] for r in t2["rows"]})
    for c, s in results["monte_carlo"]["summary"].items():
        s["endurance"] = results["endurance"]["summary"].get(c)
    results["plant"] = sections.plant_summary(settings.presets)
    results["upstream"] = timed("upstream", upstream.checks)
    by_comparator: dict[str, list[dict[str, Any]]] = {}
    for check in results["upstream"]:
        by_comparator.setdefault(check["comparator"], []).append(check)
    results["upstream_by_comparator"] = by_comparator
    root = out.resolve().parent
    results["sitl"] = sitl.read(root)
    mcs = {"paper": results["monte_carlo"]}
    if "monte_carlo_realistic" in results:
        mcs["realistic"] = results["monte_carlo_realistic"]
    results["recommended"] = {"name": RECOMMENDED, "composition": COMPOSITIONS.get(RECOMMENDED),
                              "built": RECOMMENDED in BUILT_CONTROLLERS,
                              "verdict": recommended.verdict(mcs, root),
                              "tick_cost": recommended.tick_cost(root),
                              "split": splits.describe()}
    results["questions"] = report.questions(results)
    results["conclusions"] = report.conclusions(results)
    results["what_changed"] = report.what_changed(previous, results)
    results["meta"] = {
        "load_average": load_start,
        "commit": _commit(), "wall_time_s": time.perf_counter() - started,
        "section_wall_time_s": timings,
        "previous_commit": (previous or {}).get("meta", {}).get("commit"),
        "settings": {k: v for k, v in settings.__dict__.items() if k != "extra"},
    }
    figure_dir = out / "figures"
    figure_dir.mkdir(parents=True, exist_ok=True)
    paper = {c: t2["flights"][c] for c in ("baseline", "ndo", "vdo") if c in t2["flights"]}
    plot.paper_figures(Comparison(paper), figure_dir)
    figures.write(results, figure_dir)
    stability.figure(results["stability_map"], figure_dir)
    results["meta"]["wall_time_s"] = time.perf_counter() - started
    # CPU time of this process and its threads (the flights run on rayon threads): on a shared
    # machine the wall time depends on the other load, the CPU time much less
    results["meta"]["cpu_time_s"] = _cpu_time() - cpu_started
    (out / "results.json").write_text(json.dumps(results, indent=1, default=_json_default) + "\n",
                                      encoding="utf-8")
    flown = {"stability_map": stability.markdown(results["stability_map"])}
    (out / "RESULTS.md").write_text(report.markdown(results, flown), encoding="utf-8")
    return results


def _cpu_time() -> float:
    """User + system CPU time of this process, every thread included (s)."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
