#!/usr/bin/env python3
"""Why the VDO loses to the NDO under a large lift loss: the command line of
:mod:`vdrone.analysis.axis_coupling` (report ``docs/VDO_AXIS_COUPLING.md``).

Usage::

    .venv/bin/python scripts/vdo_axis_coupling.py            # everything (~2-3 min on 2 cores)
    .venv/bin/python scripts/vdo_axis_coupling.py --quick    # model + short flights only
"""

from __future__ import annotations

from pathlib import Path

from vdrone.analysis.axis_coupling import main

if __name__ == "__main__":
    raise SystemExit(main(figures=Path(__file__).resolve().parent.parent / "docs" / "figures"))
