"""Shared fixtures: short flights (the whole suite must stay well under three minutes)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest

import vdrone


@pytest.fixture(scope="session")
def flight() -> vdrone.Flight:
    """A 12 s VDO flight of the paper preset."""
    return vdrone.simulate("paper", controller="vdo", duration=12.0)


@pytest.fixture(scope="session")
def comparison() -> vdrone.Comparison:
    """Baseline, NDO and VDO, 15 s each."""
    return vdrone.compare(duration=15.0)
