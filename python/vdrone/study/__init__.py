"""The study: the paper's comparison reproduced in simulation, beside what PX4 and ArduPilot ship.

``python -m vdrone study --out docs/`` (:func:`run`) regenerates ``docs/RESULTS.md``,
``docs/results.json`` and ``docs/figures/*.png``. Every number in RESULTS.md comes from the flights
this package runs; the prose around them is written from those numbers (the findings state each
claim with the figure that supports it, computed here, so a regeneration that changes a conclusion
changes the text too).

The package: :mod:`~vdrone.study.catalogue` (controllers, the paper's table, noise, faults, the
Monte Carlo draws), :mod:`~vdrone.study.flying` (:class:`Settings`, flying in batches),
:mod:`~vdrone.study.sections` and :mod:`~vdrone.study.montecarlo` (one function per section),
:mod:`~vdrone.study.divergence` (every divergence re-flown with the probes of its mechanism),
:mod:`~vdrone.study.splits` (the design and test sets of the recommended controller) and
:mod:`~vdrone.study.design` (its design round), :mod:`~vdrone.study.conclusions` (verdicts as
data), :mod:`~vdrone.study.report`, :mod:`~vdrone.study.narrative`, :mod:`~vdrone.study.verdict`
and :mod:`~vdrone.study.format` (Markdown), :mod:`~vdrone.study.figures` (PNG, through
:mod:`vdrone.plot`'s figures) and :mod:`~vdrone.study.generate` (:func:`run`).

Sections (each a function returning plain data, so tests can run them on short settings):

* :func:`table_ii` — the paper scenario (300 s, T = 10 s) for every controller: RMSE/MAE of z and
  of the 3-D error, whole flight and after the transient, beside the paper's Table II; on every
  preset of ``Settings.presets`` (``paper``, ``realistic``) from the on-reference start, and
  separately from rest;
* :func:`aggressiveness` — the circle period T ∈ {20, 10, 6, 5, 4} s;
* :func:`observer_gain` — λ ∈ {0.5, 1, 2, 5, 10} with sensor noise on, with each flight's end and
  the lift-loss ratio at which it left its limit (:func:`limit_onset`);
* :func:`monte_carlo` — battery health, start SoC, ambient temperature and motor-mismatch seeds,
  paired statistics over the common draws, ranges checked by :func:`energy_budget`;
* :func:`endurance` — a few draws flown until the battery cut-off, every controller;
* :func:`ablation` — VDO vs NDO on ``realistic`` with one modelled effect removed at a time;
* :mod:`~vdrone.study.upstream` — the ports against independent replays of PX4's and
  ArduPilot's equations;
* :func:`faults` — a sudden 10 % voltage step, one motor at 70 % thrust, 10 ms sensor latency;
* :func:`feed_forward_loop` — is the throttle → sag → throttle loop of the voltage feed-forward a
  real risk? Loop gain from first principles, checked against flights with voltage-sensor noise,
  filtering and latency.
"""

from __future__ import annotations

from .catalogue import (
    CONTROLLERS,
    DESCRIPTIONS,
    FAULTS,
    PAPER_TABLE_II,
    SENSOR_NOISE,
    monte_carlo_draws,
)
from .flying import Settings
from .generate import run
from .montecarlo import endurance, energy_budget, monte_carlo, pairwise
from .sections import (
    ablation,
    aggressiveness,
    faults,
    feed_forward_loop,
    limit_onset,
    observer_gain,
    table_ii,
)

__all__ = [
    "CONTROLLERS",
    "DESCRIPTIONS",
    "FAULTS",
    "PAPER_TABLE_II",
    "SENSOR_NOISE",
    "Settings",
    "ablation",
    "aggressiveness",
    "endurance",
    "energy_budget",
    "faults",
    "feed_forward_loop",
    "limit_onset",
    "monte_carlo",
    "monte_carlo_draws",
    "observer_gain",
    "pairwise",
    "run",
    "table_ii",
]
