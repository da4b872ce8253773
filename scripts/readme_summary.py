#!/usr/bin/env python3
"""Write the README's summary of the recommended controller from the study's `docs/results.json`.

The block between `<!-- recommended:begin -->` and `<!-- recommended:end -->` in README.md: the
paired verdict against the best industry row on each preset (p95 3-D RMSE after the transient,
the ratio and its n) and a Table II excerpt on `paper`. Every number is read from the results;
run it after `python -m vdrone study --out docs/`. `--check` writes nothing and exits 1 when the
README's block differs from what the results give (the test suite runs it that way).

Usage: python3 scripts/readme_summary.py [--check]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- recommended:begin -->", "<!-- recommended:end -->"

#: The Table II rows of the excerpt, in this order (the recommended controller first).
EXCERPT = ("vdrone", "ardupilot", "px4", "vdo-vff", "vdo", "ndo", "baseline")


def _mm(x: float) -> str:
    return f"{1e3 * x:.1f}"


def block(results: dict[str, Any]) -> str:
    """The README block (markers included) for the study's `results`."""
    rec = results["recommended"]
    name = rec["name"]
    verdict = rec["verdict"]
    parts = []
    for preset, v in verdict["presets"].items():
        b = v["best"]
        parts.append(f"`{preset}`: {_mm(b['p95_a'])} mm against `{b['b']}`'s {_mm(b['p95_b'])} mm, "
                     f"**{b['ratio']:.2f}×** (n = {b['n']} paired draws)")
    goal = f"{verdict['goal']:g}×"
    met = ("It meets the project's " + goal + " goal on every preset" if verdict["met"]
           else "It does **not** meet the project's " + goal + " goal on every preset")
    rows = {r["controller"]: r for r in results["table_ii"]}
    lines = [
        BEGIN,
        f"**The controller vdrone recommends: `{name}`** — the corrected VDO at λ = 2 s⁻¹ + SMO + "
        "the measured bus-voltage feed-forward + the torque-authority gain ĝ = f/(f − Δf̂) on the "
        "rate loop, chosen on a design set of Monte Carlo draws and scored on a disjoint test set "
        "(`python/vdrone/study/splits.py`, docs/RECOMMENDED_CONTROLLER.md). Paired p95 of the 3-D "
        "tracking error against the best industry stack on the study's test draws, over the draws "
        "both completed: " + "; ".join(parts) + f". {met}; docs/RESULTS.md §0 has the verdict, "
        "its cost and what happens when its voltage reading fails, §14 the mechanism of every "
        "divergence.",
        "",
        "| controller (study, `paper`, 300 s circle) | end | z RMSE* (mm) | 3-D RMSE* (mm) |",
        "|---|---|---|---|",
    ]
    for c in EXCERPT:
        r = rows[c]
        lines.append(f"| `{c}` | {r['end_reason']} | {_mm(r['after']['z_rmse'])} | "
                     f"{_mm(r['after']['norm_rmse'])} |")
    lines += ["", "(Generated from the study's `docs/results.json` by `python3 "
              "scripts/readme_summary.py`; `*` after the transient.)", END]
    return "\n".join(lines)


def rewrite(readme: str, new_block: str) -> str:
    """`readme` with its block replaced by `new_block`; ValueError if the markers are missing."""
    start, end = readme.find(BEGIN), readme.find(END)
    if start < 0 or end < start:
        raise ValueError(f"README.md has no {BEGIN} … {END} block")
    return readme[:start] + new_block + readme[end + len(END):]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if README.md's block is not what the results give")
    args = p.parse_args()
    results = json.loads((ROOT / "docs" / "results.json").read_text(encoding="utf-8"))
    path = ROOT / "README.md"
    old = path.read_text(encoding="utf-8")
    new = rewrite(old, block(results))
    if args.check:
        if new != old:
            print("README.md's recommended block is stale: run python3 scripts/readme_summary.py",
                  file=sys.stderr)
            return 1
        return 0
    if new != old:
        path.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
