"""The real ArduCopter on vdrone's plant (issue 22), from the stored runs (``docs/sitl/``).

The study does not fly ArduPilot: ``scripts/ardupilot_sitl.py fly`` flew the firmware through
``vd-sim sitl`` and stored each flight's metrics on the plant's true state; ``... port`` flew the
study's ``ardupilot`` port and vdrone's controllers on the same plant, scenario, seed, pack state
and bus step (``port``, ``paired``). This module turns that document into the study's section
(:func:`markdown`) and tells the Monte Carlo verdict why it has no SITL row (:func:`load`).

Format (what the script writes)::

    {"flights": [{"name": "hover", "compensation": true, "tune": "default",
                  "rmse_m": {"x", "y", "z", "3d"}, "descent_m": {"max", "mean"},
                  "hover_throttle": {"start", "end", "series"}, "lift_max": {...}, ...}],
     "port":   [{"name", "compensation", "controller": "ardupilot", "rmse_m", "descent_m"}],
     "paired": [{"name", "compensation": true, "controller": "vdrone", ...}],
     "autotune": {"ATC_RAT_RLL_P": ..., ...}}
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from .catalogue import RECOMMENDED

#: Where the SITL result is stored (relative to the repository root).
SITL_RESULTS = Path("docs") / "sitl" / "results.json"

#: The 20 % rule of issue 22 §3 (relative to the firmware's figure).
TOLERANCE = 0.20

#: The metrics judged: (label, key path).
METRICS: tuple[tuple[str, str], ...] = (
    ("z RMSE* (m)", "rmse_m.z"),
    ("3-D RMSE* (m)", "rmse_m.3d"),
    ("max descent below z_ref* (m)", "descent_m.max"),
    ("learnt hover throttle T̂_h at the end", "hover_throttle.end"),
    ("lift_max at the end", "lift_max.end"),
)


def read(root: Path) -> dict[str, Any] | None:
    """The stored SITL document, or ``None`` when there is none (or it is unreadable)."""
    path = root / SITL_RESULTS
    if not path.is_file():
        return None
    try:
        doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if doc.get("flights") else None


def load(root: Path, preset_name: str, seed: int, duration: float, draws: int
         ) -> tuple[str | None, dict[str, list[Any]] | None, str]:
    """The Monte Carlo verdict's SITL row: there is none. The firmware flies in lockstep at a few
    times real time, so it flew the study's scenarios (§9b), not the Monte Carlo's draws; a row is
    never paired with flights other than its own. Returns ``(None, None, why)``."""
    doc = read(root)
    if doc is None:
        return None, None, f"no {SITL_RESULTS} stored"
    why = (f"the real ArduCopter flew the scenarios of §9b ({SITL_RESULTS}), not the {draws} "
           f"Monte Carlo draws on `{preset_name}`")
    ratios = scenario_ratios(doc, RECOMMENDED, preset_name)
    if ratios:
        why += ("; on those flights (same plant, seed, pack and bus step; 3-D RMSE* with "
                f"compensation on) `{RECOMMENDED}` against the firmware: "
                + ", ".join(f"{n} {1e3 * own:.3g} vs {1e3 * fw:.3g} mm ({_ratio(fw / own)})"
                            for n, fw, own in ratios)
                + ". Most of that gap is not control: the firmware flies on its EKF's estimate "
                "(vdrone's flights on the plant's state) and GUIDED shapes the reference "
                "(docs/ARDUPILOT_SITL.md §5)")
    return None, None, why


def scenario_ratios(doc: dict[str, Any], controller: str, preset_name: str
                    ) -> list[tuple[str, float, float]]:
    """Per stored firmware flight on ``preset_name`` with the compensation on, and its paired
    flight of ``controller``: ``(scenario, firmware 3-D RMSE*, controller's 3-D RMSE*)`` (m)."""
    paired = {p["name"]: p for p in doc.get("paired", [])
              if p.get("controller") == controller and p.get("compensation")}
    out = []
    for f in doc["flights"]:
        if not f.get("compensation") or f.get("preset", preset_name) != preset_name:
            continue
        own = value(paired.get(f["name"]), "rmse_m.3d")
        fw = value(f, "rmse_m.3d")
        if own > 0 and math.isfinite(fw):
            out.append((f["name"], fw, own))
    return out


def _ratio(r: float) -> str:
    return f"{r:.0f}×" if r >= 10 else f"{r:.1f}×"


def value(row: dict[str, Any] | None, path: str) -> float:
    """The figure at ``path`` (dotted keys) of ``row``; NaN if absent."""
    v: Any = row
    for k in path.split("."):
        if not isinstance(v, dict) or k not in v:
            return math.nan
        v = v[k]
    return float(v)


def verdicts(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """Per firmware flight and metric: the firmware's and the port's figure, their relative
    difference ``(port − SITL)/|SITL|`` and whether it is within :data:`TOLERANCE`."""
    ports = {(p["name"], p["compensation"]): p for p in doc.get("port", [])}
    out = []
    for f in doc["flights"]:
        p = ports.get((f["name"], f["compensation"]))
        for label, path in METRICS:
            a, b = value(f, path), value(p, path)
            rel = (b - a) / abs(a) if a and not math.isnan(a) else math.nan
            out.append({"scenario": f["name"], "compensation": bool(f["compensation"]),
                        "metric": label, "sitl": a, "port": b, "relative": rel,
                        "within": None if math.isnan(rel) else abs(rel) <= TOLERANCE})
    return out


def _f(x: float) -> str:
    return "—" if math.isnan(x) else f"{x:.4f}"


def markdown(doc: dict[str, Any] | None) -> list[str]:
    """§9b: the firmware beside the port and vdrone's controllers, and the 20 % verdicts."""
    L = ["## 9b. The `ardupilot` port against the real ArduCopter (SITL)", ""]
    if doc is None:
        return [*L, f"No stored SITL runs (`{SITL_RESULTS}`): see docs/ARDUPILOT_SITL.md.", ""]
    fl = doc["flights"]
    tune = sorted({str(f.get("tune", "default")) for f in fl})
    L += ["ArduCopter SITL (the real firmware) flew vdrone's plant through `vd-sim sitl`; the "
          "port and vdrone's controllers flew the same plant, scenario, seed, pack state at the "
          "scenario's start and bus step (`scripts/ardupilot_sitl.py port`). Every figure is on "
          f"the plant's true state after the transient. Tune: {', '.join(tune)}. Read from the "
          f"stored runs `{SITL_RESULTS}` (docs/ARDUPILOT_SITL.md has the versions, parameters "
          "and commands).", ""]
    paired = [*doc.get("port", []), *doc.get("paired", [])]
    names = list(dict.fromkeys(f["name"] for f in fl))
    ctrls = list(dict.fromkeys(p["controller"] for p in paired))
    L += ["| scenario | metric | ArduCopter (SITL, real firmware) | "
          + " | ".join(f"`{c}`" + (" (port)" if c == "ardupilot" else "") for c in ctrls) + " |",
          "|---|---|---|" + "---|" * len(ctrls)]
    for n in names:
        f = next((x for x in fl if x["name"] == n and x["compensation"]), None)
        if f is None:
            continue
        for label, path in METRICS:
            cells = [_f(value(next((p for p in paired if p["name"] == n and p["compensation"]
                                    and p["controller"] == c), None), path)) for c in ctrls]
            L.append(f"| {n} | {label} | {_f(value(f, path))} | " + " | ".join(cells) + " |")
    v = verdicts(doc)
    L += ["", f"The port judged against the firmware (the {100 * TOLERANCE:.0f} % rule, relative "
          "to the firmware's figure; compensation off = `MOT_BAT_VOLT_MAX 0` on both):", "",
          "| scenario | compensation | metric | SITL | port | port − SITL | verdict |",
          "|---|---|---|---|---|---|---|"]
    for r in v:
        verdict = ("no port figure" if r["within"] is None
                   else "within 20 %" if r["within"] else "**differs by more than 20 %**")
        rel = "—" if math.isnan(r["relative"]) else f"{100 * r['relative']:+.1f} %"
        L.append(f"| {r['scenario']} | {'on' if r['compensation'] else 'off'} | {r['metric']} | "
                 f"{_f(r['sitl'])} | {_f(r['port'])} | {rel} | {verdict} |")
    within = sum(1 for r in v if r["within"])
    judged = sum(1 for r in v if r["within"] is not None)
    L += ["", f"{within} of {judged} judged figures are within 20 %. Learnt hover throttle "
          "(`CTUN.ThH`) and lift compensation (`MOTB.LiftMax`) of the firmware at the scenario's "
          "start → end:", "",
          "| scenario | compensation | ThH start → end | LiftMax start → end |",
          "|---|---|---|---|"]
    for f in fl:
        h, lm = f.get("hover_throttle", {}), f.get("lift_max", {})
        L.append(f"| {f['name']} | {'on' if f['compensation'] else 'off'} | "
                 f"{_f(value(h, 'start'))} → {_f(value(h, 'end'))} | "
                 f"{_f(value(lm, 'start'))} → {_f(value(lm, 'end'))} |")
    L += ["", "Why the port and the firmware differ where they do: docs/ARDUPILOT_SITL.md §5.", ""]
    return L
