"""Every divergence of the study, with the measurement that gives it a mechanism (issue 25 §2).

The cases: every flight of the other sections that did not complete by its own doing (the Table
II flights, the aggressiveness sweep, the Monte Carlo's self-caused failures, the endurance
draws, the faults; ``diverged``, ``controller-fault``, or a cut-off on a draw another controller
completed), up to ``PROBE_CAP`` per (section, controller). Each case is flown again, unchanged,
with a 5 Hz record (the measurement), and once per probe with one change (the test):

* ``torque-authority``: the rate loop's lost gain given back, `ĝ` on α_d
  (`controller.torque_authority.compensation = "lift-loss-ratio"`: ĝ = (m̂/m) f/(f − Δf̂), so for
  `px4-hover` the hover-thrust estimator's ĝ = m̂/m);
* ``velocity-integral`` (only for controllers without integral action): the position-error
  integral (`controller.translational.ki = controller.integral_gain`), what the PX4 stack's
  velocity PI adds around the same hover-thrust estimator.

From the record of the unchanged flight: the onset (the first time after the transient at which
the roll/pitch attitude error exceeds ``ONSET_TILT_ERROR_RAD``), ρ = Δf/(f − Δf) there (the
lift-loss ratio of docs/VDO_AXIS_COUPLING.md), and the fraction of the 10 s before the onset with
a saturated rotor. Classification, per case, from the numbers: *torque authority* if the
``torque-authority`` probe completes the flight; else *saturation* if a rotor was saturated over
at least half of the 10 s before the onset; else *not explained by these probes* (listed).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config import Config
from ..flight import Flight
from .flying import Settings, apply_overrides, base_config, fly_reduced

#: Most cases flown per (section, controller) (the first ones, in the section's order).
PROBE_CAP = 40
#: Roll/pitch attitude error that marks the onset (rad): 5°.
ONSET_TILT_ERROR_RAD = math.radians(5.0)
#: Saturated share of the 10 s before the onset that classifies a case as saturation.
SATURATION_SHARE = 0.5
#: Record rate of the re-flown unchanged flights (Hz).
RECORD_HZ = 5

PROBES: dict[str, dict[str, Any]] = {
    "torque-authority": {"controller.torque_authority.compensation": "lift-loss-ratio"},
    "velocity-integral": {"controller.translational.ki": "@controller.integral_gain"},
}

#: Controllers that already integrate (the ``velocity-integral`` probe is not flown for them).
_INTEGRATING = ("pid", "px4", "ardupilot")
_PACK_ENDS = ("battery-cutoff", "power-limit")


def _with(base: Config, draw: dict[str, Any]) -> Config:
    cfg = base.copy()
    for k, v in draw.items():
        if k != "index":
            cfg[k] = v
    return cfg


def cases(settings: Settings, results: dict[str, Any],
          fault_configs: dict[str, Config]) -> list[dict[str, Any]]:
    """The failed flights of ``results`` (the study's sections) as ``{"section", "label",
    "controller", "end", "config"}``, at most :data:`PROBE_CAP` per (section, controller)."""
    out: list[dict[str, Any]] = []

    def add(section: str, label: str, c: str, end: str, cfg: Config) -> None:
        if sum(x["section"] == section and x["controller"] == c for x in out) < PROBE_CAP:
            out.append({"section": section, "label": label, "controller": c, "end": end,
                        "config": cfg})

    for name, h in results.get("headline", {}).items():
        for r in h["rows"]:
            if r["end_reason"] != "completed":
                add(f"table_ii[{name}]", name, r["controller"], r["end_reason"],
                    base_config(h["duration"], name))
    agg = results.get("aggressiveness", {})
    for c, ends in agg.get("end_reasons", {}).items():
        for T, end in zip(agg["periods"], ends, strict=True):
            if end != "completed":
                add("aggressiveness", f"T = {T:g} s", c, end,
                    base_config(settings.duration, scenario__period=T))
    for sec, dur in (("monte_carlo", settings.monte_carlo_duration),
                     ("endurance", settings.endurance_duration)):
        m = results.get(sec)
        if not m:
            continue
        per = m["per_flight"]
        ends = ({c: v["end"] for c, v in per.items()} if sec == "monte_carlo"
                else {c: [r["end_reason"] for r in v] for c, v in per.items()})
        for c, e in ends.items():
            for i, end in enumerate(e):
                if end in ("completed", "interrupted"):
                    continue
                if end in _PACK_ENDS and (sec == "endurance" or not any(
                        ends[o][i] == "completed" for o in ends if o != c)):
                    continue
                add(sec, f"draw {i}", c, end, _with(base_config(dur), m["draws"][i]))
    for name, by_c in results.get("faults", {}).get("result", {}).items():
        for c, r in by_c.items():
            if r["end_reason"] != "completed":
                add("faults", name, c, r["end_reason"], fault_configs[name])
    return out


def _measure(f: Flight) -> dict[str, Any]:
    t0 = float(f.config["scenario.transient"])
    err = np.abs(f.euler[:, :2] - f.euler_ref[:, :2]).max(axis=1)
    over = np.nonzero((f.t >= t0) & (err > ONSET_TILT_ERROR_RAD))[0]
    produced = f.thrust_command - f.lift_loss
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(produced > 0, f.lift_loss / produced, np.nan)
    out: dict[str, Any] = {"end": f.end_reason, "duration": f.duration, "onset_s": None,
                           "rho": None, "saturated_share": None}
    if over.size:
        i = int(over[0])
        before = (f.t >= f.t[i] - 10.0) & (f.t < f.t[i])
        out.update(onset_s=float(f.t[i]),
                   rho=float(rho[i]) if np.isfinite(rho[i]) else None,
                   saturated_share=float(np.mean(f.saturated[before])) if before.any()
                   else None)
    return out


def section(settings: Settings, results: dict[str, Any],
            fault_configs: dict[str, Config]) -> dict[str, Any]:
    """Fly every case of :func:`cases` unchanged (recorded) and under each probe; classify."""
    found = cases(settings, results, fault_configs)
    jobs: list[tuple[Config, str]] = []
    kinds: list[tuple[int, str]] = []
    for k, case in enumerate(found):
        jobs.append((case["config"], case["controller"]))
        kinds.append((k, "as-is"))
        for probe, ov in PROBES.items():
            if probe == "velocity-integral" and case["controller"] in _INTEGRATING:
                continue
            jobs.append((apply_overrides(case["config"], ov), case["controller"]))
            kinds.append((k, probe))
    as_is = [i for i, (_, p) in enumerate(kinds) if p == "as-is"]
    probed = [i for i, (_, p) in enumerate(kinds) if p != "as-is"]
    measured = fly_reduced([jobs[i] for i in as_is], settings, _measure, record_hz=RECORD_HZ)
    ends = fly_reduced([jobs[i] for i in probed], settings, lambda f: f.end_reason,
                       record="metrics")
    rows: list[dict[str, Any]] = [
        {k: v for k, v in c.items() if k != "config"} | {"probes": {}} for c in found]
    for i, m in zip(as_is, measured, strict=True):
        rows[kinds[i][0]]["measured"] = m
    for i, e in zip(probed, ends, strict=True):
        rows[kinds[i][0]]["probes"][kinds[i][1]] = e
    for r in rows:
        m = r["measured"]
        if r["probes"].get("torque-authority") == "completed":
            r["mechanism"] = "torque authority"
        elif (m["saturated_share"] or 0.0) >= SATURATION_SHARE:
            r["mechanism"] = "saturation"
        else:
            r["mechanism"] = "not explained by these probes"
    return {"rows": rows, "cap": PROBE_CAP, "onset_tilt_error_deg": math.degrees(
        ONSET_TILT_ERROR_RAD), "saturation_share": SATURATION_SHARE, "probes": PROBES}
