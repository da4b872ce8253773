"""The VDO's disagreement on the shipped X8 flight, measured (``vdrone.replay_diagnosis``): the
gap to the NDO and the accelerometer is the corrected VDO's ``ζ̇ m v`` term, not the noise of
the differentiated velocity, the gyro/attitude consistency or the discrete product term."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("pymavlink")

from vdrone import logs, replay
from vdrone.replay_diagnosis import vdo_diagnosis

X8 = Path(__file__).parent / "data" / "px4-octo-coaxial-01_07_59.px4log"


def test_the_x8_vdo_gap_is_the_corrected_term() -> None:
    d = vdo_diagnosis(replay(logs.read_log(X8)))
    gap = d["as logged"]["ndo"] - d["as logged"]["vdo"]
    assert gap > 1.0  # % of thrust: the disagreement of the report
    assert abs(d["literal VDO"]["vdo"] - d["as logged"]["ndo"]) < 0.1  # without ζ̇ m v: agrees
    assert abs(d["literal VDO"]["vdo"] - d["measured"]) < 0.2
    # the filtered drive λ Θ̇ᵀ m v accounts for the literal − corrected difference
    diff = d["literal VDO"]["vdo"] - d["as logged"]["vdo"]
    assert d["Θ̇ᵀv"]["filtered_change_pct"] == pytest.approx(diff, abs=0.15)
    # not the cause: the attitude's own rate instead of the gyro, the discrete product term
    assert abs(d["rate from the attitude"]["vdo"] - d["as logged"]["vdo"]) < 0.1
    cross = d["ΔΘᵀ m Δv / Δt"]
    assert abs(cross["end_mean"] - cross["reference_mean"]) / cross["thrust_per_kg"] < 1e-3
