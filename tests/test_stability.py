"""The stability map's onset detector (vdrone.study.stability), against criteria that do not use
it: a closed-form synthetic oscillation, the attitude error's amplitude in the band of the linear
model's unstable mode, and the model's own critical ρ."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vdrone
from vdrone.analysis import axis_coupling_model as model
from vdrone.analysis.axis_coupling import cfg_for
from vdrone.study import stability
from vdrone.study.catalogue import SENSOR_NOISE
from vdrone.study.flying import Settings

#: The map's quick ramp (a 0.35 A h pack over 110 s).
RAMP = stability.QUICK_RAMP

@pytest.fixture(scope="module")
def failing() -> dict[str, vdrone.Flight]:
    """The failing case of docs/VDO_AXIS_COUPLING.md §3 (b): SoC0 0.5, circle T = 10 s, 40 s,
    ideal sensors — the VDO limit-cycles (9.4° RMS attitude error there), the NDO does not."""
    out = vdrone.simulate_many([(cfg_for(0.5, 10.0), c) for c in ("vdo", "ndo")], record_hz=50)
    return dict(zip(("vdo", "ndo"), out, strict=True))


def _band_amplitude(f: vdrone.Flight, t0: float, t1: float, omega: float) -> float:
    """Peak single-sided amplitude (degrees) of the roll error's DFT within ±30 % of ``omega``
    (rad/s), over [t0, t1) with a Hann window (amplitude-corrected)."""
    w = (f.t >= t0) & (f.t < t1)
    e = np.degrees(f.euler[w, 0] - f.euler_ref[w, 0])
    e = e - e.mean()
    win = np.hanning(e.size)
    spec = 2 * np.abs(np.fft.rfft(e * win)) / win.sum()
    om = 2 * np.pi * np.fft.rfftfreq(e.size, d=float(f.t[1] - f.t[0]))
    band = (om > 0.7 * omega) & (om < 1.3 * omega)
    return float(spec[band].max())


def test_the_detector_finds_the_failing_case_and_not_the_stable_one(
        failing: dict[str, vdrone.Flight]) -> None:
    vdo = stability.detect_onset(failing["vdo"])
    ndo = stability.detect_onset(failing["ndo"])
    assert vdo["t_onset"] is not None and vdo["rho_onset"] is not None
    # past the model's critical ρ from the start of the window: the cycle is already there
    assert vdo["from_start"]
    assert vdo["rho_onset"] > model.rho_critical("vdo (current axis)", "none")
    assert ndo["t_onset"] is None and ndo["rho_onset"] is None and not ndo["from_start"]
    # "no onset up to ρ_max": representable, and the NDO flew past the VDO's predicted onset
    assert ndo["rho_max"] is not None
    assert ndo["rho_max"] > model.rho_critical("vdo (current axis)", "none")


def test_the_attitude_mode_amplitude_agrees(failing: dict[str, vdrone.Flight]) -> None:
    """Independent criterion: the roll error's amplitude in the band of the lifted model's
    unstable VDO mode (ω at ρ = 0.7, η = 1/(1+ρ), ≈ 9.4 rad/s) against the threshold "the
    tracking error the circle itself drives in the stable flight" (its amplitude at the circle
    frequency 2π/T): a limit cycle is far above it, a stable loop far below."""
    omega = model.dominant(0.7, "vdo", eta=1 / 1.7)[2]
    assert 8.0 < omega < 11.0
    det = stability.Detector()
    t1 = failing["vdo"].duration
    circle = 2 * np.pi / float(failing["ndo"].config["scenario.period"])
    threshold = _band_amplitude(failing["ndo"], det.skip, t1, circle)
    assert threshold > 0
    assert _band_amplitude(failing["vdo"], det.skip, t1, omega) > 10 * threshold
    assert _band_amplitude(failing["ndo"], det.skip, t1, omega) < 0.1 * threshold
    # the mode the detector saw is the model's (within ±30 %)
    assert stability.detect_onset(failing["vdo"])["omega"] == pytest.approx(omega, rel=0.3)


def test_a_noisy_ramp_finds_the_vdo_onset_near_the_model(tmp_path: Path) -> None:
    """The map's own flight (quick ramp, the study's sensor noise) at the preset point: the
    VDO's onset lies between the model's critical ρ with and without the torque loss; the NDO,
    with the same noise and threshold, shows none up to the cut-off."""
    cfg = stability.ramp_config(12.0, 0.03, RAMP).with_values(SENSOR_NOISE)
    vdo, ndo = vdrone.simulate_many([(cfg, "vdo"), (cfg, "ndo")], record_hz=RAMP.record_hz)
    floor = stability.noise_floor(ndo)
    assert floor is not None and floor > 0
    on = stability.detect_onset(vdo, floor_deg=floor)
    none = stability.detect_onset(ndo, floor_deg=floor)
    assert on["threshold_deg"] == pytest.approx(stability.Detector().floor_factor * floor)
    assert on["rho_onset"] is not None and not on["from_start"]
    lo = model.rho_critical("vdo (current axis)", "none")
    hi = model.rho_critical("vdo (current axis)", "ideal")
    assert lo - 0.05 < on["rho_onset"] < hi
    assert none["t_onset"] is None and none["rho_max"] > on["rho_onset"]


def _synthetic(f: vdrone.Flight, t0: float, amp_deg: float) -> vdrone.Flight:
    """``f`` with a roll oscillation of amplitude ``amp_deg`` at 9.4 rad/s added from ``t0``."""
    d: dict[str, Any] = f.to_dict()
    euler = np.array(d["euler"], copy=True)
    on = f.t >= t0
    euler[on, 0] += np.radians(amp_deg) * np.sin(9.4 * (f.t[on] - t0))
    d["euler"] = euler
    return vdrone.Flight(d)


def test_onset_of_a_synthetic_oscillation_matches_the_closed_form(
        failing: dict[str, vdrone.Flight]) -> None:
    """A sine of amplitude A switched on at t0 has RMS A·√(s/(2w)) over a window of w s holding
    s s of it: with A = 2° and w = 2 s the 1° threshold is crossed at s = 2w(1°/A)² = 1 s, i.e.
    by the window ending at t0 + 1 s; the run then lasts to the end of the flight."""
    det = stability.Detector()
    base = failing["ndo"]
    t0 = 25.0
    amp = 2.0
    s = 2 * det.window * det.threshold_deg**2 / amp**2  # (A²/2)(s/w) = thr²
    out = stability.detect_onset(_synthetic(base, t0, amp), det)
    assert out["t_onset"] == pytest.approx(t0 + s, abs=det.step + 0.1)
    rho = stability.rho_true(base)
    w = (base.t > out["t_onset"] - det.window) & (base.t <= out["t_onset"])
    assert out["rho_onset"] == pytest.approx(float(np.median(rho[w])), abs=2e-3)
    assert out["omega"] == pytest.approx(9.4, rel=0.15)
    # below the threshold (A/√2 < 1°) nothing is detected
    assert stability.detect_onset(_synthetic(base, t0, 1.2), det)["t_onset"] is None


def test_predictions_match_the_analysis_variants() -> None:
    """The map's predictions at the preset point are the analysis's critical ρ (§2 of
    docs/VDO_AXIS_COUPLING.md), computed through the other code path (ζ < 0 of a named
    variant against any pole with Re s > 0)."""
    cfg = vdrone.preset()
    vdo = stability.predicted(cfg, "vdo")
    assert vdo["rho"] == pytest.approx(model.rho_critical("vdo (current axis)", "none"), abs=2e-3)
    assert vdo["rho_ideal_smo"] == pytest.approx(
        model.rho_critical("vdo (current axis)", "ideal"), abs=2e-3)
    assert stability.predicted(cfg, "ndo")["rho"] is None
    uncapped = model.critical_rho("vdo", model.PAPER, rate_gain_cap=1e9)
    assert uncapped == pytest.approx(model.rho_critical("vdo, K_pp,K_ii·(1+ρ)", "none"),
                                     abs=2e-3)
    # the ĝ clamp at 2.5 only matters beyond ρ = 1.5
    torque = stability.predicted(cfg, "vdo-torque")["rho"]
    assert torque is not None and 1.5 <= torque <= uncapped + 2e-3
    # a stiffer attitude loop over a slower motor: the closed form says K_η matters
    cfg["controller.rotational.k_eta"] = [24.0, 24.0, 6.0]
    assert stability.predicted(cfg, "vdo")["rho"] != pytest.approx(vdo["rho"], abs=0.01)
    with pytest.raises(ValueError, match="controller"):
        stability.predicted(cfg, "pid")


def test_quick_section_markdown_and_figure(tmp_path: Path) -> None:
    res = stability.section(Settings.quick())
    n = len(stability.QUICK_KETA_GRID) * len(stability.QUICK_TAU_GRID) * len(
        stability.EXCITATIONS) * len(stability.CONTROLLERS)
    assert res["quick"] and len(res["rows"]) == n and res["flights"] == n + 1
    md = stability.markdown(res)
    assert md.startswith("## Stability map of the limit cycle")
    for r in res["rows"]:
        if r["t_onset"] is None:
            assert f"none ≤ {r['rho_max']:.2f}" in md
        elif r["rho_onset"] is None:
            assert (f"diverged at {r['duration']:.1f} s" if r["duration"] > 0
                    else "diverged in the pre-flight") in md
        else:
            assert f"{r['rho_onset']:.2f}" in md
    paths = stability.figure(res, tmp_path)
    assert [p.name for p in paths] == ["stability_map.png"]
    assert paths[0].stat().st_size > 1000
    assert math.isfinite(res["wall_time_s"])
