#!/usr/bin/env python3
"""Why the PX4-style hover-thrust estimator diverges: the command line of
:mod:`vdrone.analysis.hover_thrust` (report ``docs/PX4_HOVER_THRUST.md``).

Usage::

    .venv/bin/python scripts/px4_hover_thrust.py            # everything (~1-3 min on 2 cores)
    .venv/bin/python scripts/px4_hover_thrust.py --quick    # step replay + 40 Monte Carlo draws
"""

from __future__ import annotations

from pathlib import Path

from vdrone.analysis.hover_thrust import main

if __name__ == "__main__":
    raise SystemExit(main(figures=Path(__file__).resolve().parent.parent / "docs" / "figures"))
