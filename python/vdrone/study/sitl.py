"""The hook for a stored real-ArduCopter SITL result (issue 22): ``docs/sitl/results.json``.

The study does not fly ArduPilot. When that file exists, its Monte Carlo rows join the industry
rows the recommended controller is scored against (pairwise, over the draws both completed).
Format (JSON; lists aligned with the study's draws, draw ``i`` = the ``i``-th draw of ``seed``)::

    {"controller": "arducopter-sitl",
     "description": "ArduCopter x.y.z SITL, ...",
     "monte_carlo": {
        "paper": {"seed": 2026, "duration": 180.0,
                  "end": ["completed", ...],      # the study's end reasons
                  "norm": [0.0041, ...],          # 3-D RMSE after the transient (m)
                  "z": [0.0035, ...]},            # z RMSE after the transient (m)
        "realistic": {...}}}

A preset whose ``seed`` or ``duration`` differ from the study's Monte Carlo is not used (the
reason is returned), so a SITL row is never paired with other flights than its own draws.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

#: Where the SITL result is stored (relative to the repository root).
SITL_RESULTS = Path("docs") / "sitl" / "results.json"


def load(root: Path, preset_name: str, seed: int, duration: float, draws: int
         ) -> tuple[str | None, dict[str, list[Any]] | None, str]:
    """``(name, per-draw rows, status)`` of the stored SITL Monte Carlo on ``preset_name``;
    ``(None, None, why)`` when there is none that matches the study's draws."""
    path = root / SITL_RESULTS
    if not path.is_file():
        return None, None, f"no {SITL_RESULTS} (issue 22 has not stored a SITL result yet)"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        name = str(data["controller"])
        mc = data["monte_carlo"][preset_name]
        rows = {k: list(mc[k]) for k in ("end", "norm", "z")}
    except (OSError, ValueError, KeyError, TypeError) as e:
        return None, None, f"{SITL_RESULTS} unreadable for `{preset_name}`: {e!r}"
    if int(mc.get("seed", -1)) != seed or float(mc.get("duration", -1)) != duration:
        return None, None, (f"{SITL_RESULTS} `{preset_name}`: seed/duration "
                            f"{mc.get('seed')}/{mc.get('duration')} ≠ the study's "
                            f"{seed}/{duration:g}")
    if any(len(v) < draws for v in rows.values()):
        return None, None, f"{SITL_RESULTS} `{preset_name}`: fewer than {draws} draws"
    return name, {k: v[:draws] for k, v in rows.items()}, f"{SITL_RESULTS} used"
