"""The design set and the test set of the controller vdrone recommends (issue 25), fixed before
its design started.

Rule. The recommended controller's structure and gains are chosen on the **design set** only:
:func:`design_draws` — ``DESIGN_DRAWS`` Monte Carlo draws of the study's ranges
(:data:`~vdrone.study.catalogue.MONTE_CARLO_RANGES`) from the seed ``DESIGN_SEED``, flown for
``DESIGN_DURATION`` s on each preset of ``DESIGN_PRESETS`` (the paper circle, T = 10 s). Among
the candidates, the one picked is the one with the largest *smaller* of the two presets' paired
ratios ``p95(best of px4, ardupilot) / p95(candidate)`` (3-D RMSE after the transient) that
completed every design flight; a tie (within 2 %) goes to the candidate with fewer parts.

It is **scored** on the **test set**, every flight the study flies and nothing of the design set:
the study's Monte Carlo draws (seed ``TEST_SEED`` = the study's 2026, on ``paper`` and on
``realistic``), the endurance draws (seed 7), the faults, the Table II flights of both presets
(the presets' own plant seed) and from rest, the aggressiveness and observer-gain sweeps.
:func:`check_disjoint` proves the plant seeds of the two sets do not overlap (the seed sets the
motor mismatch and the sensor noise of a flight, so a shared seed with the same battery would
be the same flight).

A design change made after the test set was looked at is a new design round: it is recorded in
:data:`ROUNDS` with the fresh test seed it is scored on.
"""

from __future__ import annotations

from typing import Any

from .catalogue import monte_carlo_draws

__all__ = [
    "DESIGN_DRAWS", "DESIGN_DURATION", "DESIGN_PRESETS", "DESIGN_SEED", "ENDURANCE_SEED",
    "ROUNDS", "TEST_SEED", "check_disjoint", "describe", "design_draws",
]

#: Seed of the design draws (never used by any section of the study).
DESIGN_SEED = 4711
#: Number of design draws per preset.
DESIGN_DRAWS = 40
#: Duration of a design flight (s): the Monte Carlo's.
DESIGN_DURATION = 180.0
#: Presets the design draws are flown on.
DESIGN_PRESETS: tuple[str, ...] = ("paper", "realistic")
#: Seed of the study's Monte Carlo draws: the test set.
TEST_SEED = 2026
#: Seed of the study's endurance draws: test set too.
ENDURANCE_SEED = 7

#: Design rounds: (round, what changed, test seed it was scored on). One round unless the design
#: was changed after the test set was seen.
ROUNDS: tuple[tuple[int, str, int], ...] = (
    (1, "structure and gains chosen on the design draws", TEST_SEED),
)


def design_draws(count: int = DESIGN_DRAWS) -> list[dict[str, Any]]:
    """The design set's config overrides (plant seed and battery), the first ``count`` draws of
    seed :data:`DESIGN_SEED`."""
    return monte_carlo_draws(count, DESIGN_SEED)


def check_disjoint(design: list[dict[str, Any]], test: list[dict[str, Any]],
                   preset_seeds: tuple[int, ...] = (1,)) -> None:
    """Raise ``ValueError`` if a design draw's plant seed is one of the test draws' or one of the
    presets' own (``preset_seeds``, the Table II flights')."""
    used = {int(d["seed"]) for d in test} | set(preset_seeds)
    shared = sorted(int(d["seed"]) for d in design if int(d["seed"]) in used)
    if shared:
        raise ValueError(f"design draws share plant seeds with the test set: {shared}")


def describe() -> dict[str, Any]:
    """The split as data, for the report."""
    return {
        "design_seed": DESIGN_SEED, "design_draws": DESIGN_DRAWS,
        "design_duration_s": DESIGN_DURATION, "design_presets": list(DESIGN_PRESETS),
        "test_seed": TEST_SEED, "endurance_seed": ENDURANCE_SEED,
        "rounds": [list(r) for r in ROUNDS],
    }
