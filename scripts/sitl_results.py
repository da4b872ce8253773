"""The stored results of the ArduCopter SITL flights (``scripts/ardupilot_sitl.py``): the scenarios,
the SITL clock, the scoring of a firmware flight on the plant's true state, the paired flights of
the port and of vdrone's controllers, and the tables of docs/ARDUPILOT_SITL.md §5. Needs numpy,
mcap and pymavlink (scoring), the ``vdrone`` wheel (paired flights and the table's reader); no
ArduPilot.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

# The study's scenarios, as vd-sim defines them (crates/vd-sim/src/scenario.rs, preset `paper`):
# the paper circle x = r sin wt, y = r cos wt, z = -h - a sin wt, r = 2 m, h = 2 m, a = 0.5 m.
# `step10`: a hover through a sudden 10 % bus-voltage drop (a failing cell link) `step_at` s into
# the scenario.
SCENARIOS: dict[str, dict[str, Any]] = {
    "hover": {"kind": "hover", "duration": 60.0},
    "circle-T10": {"kind": "paper", "period": 10.0, "duration": 60.0},
    "circle-T5": {"kind": "paper", "period": 5.0, "duration": 60.0},
    "step10": {"kind": "hover", "duration": 60.0, "voltage_step": 0.10, "step_at": 30.0},
}
RADIUS, HEIGHT, AMPLITUDE = 2.0, 2.0, 0.5
#: vd-sim's metrics window starts after this transient (s of scenario time).
TRANSIENT = 10.0
#: SITL's frame rate (`SIM_RATE_HZ`) set by :func:`vdrone_params`.
FRAME_RATE = 1200
#: Physics time per second of SITL time. SITL's JSON backend advances its clock by each frame's
#: timestamp difference in whole microseconds (`time_now_us += deltat * 1.0e6` into a uint64:
#: libraries/SITL/SIM_JSON.cpp), so a 1/1200 s frame moves it 833 µs, not 833.33: its clock runs
#: 0.04 % slow, 24 ms per minute. Every SITL time (MAVLink `time_boot_ms`, dataflash `TimeUS`) is
#: turned into physics time with this factor (exact while no frame is resent; the bridge report
#: counts resends).
SITL_CLOCK_SCALE = (1e6 / FRAME_RATE) / math.floor(1e6 / FRAME_RATE)


def physics_time(sitl_s: float) -> float:
    """The physics time (s) of a SITL time (s): :data:`SITL_CLOCK_SCALE`."""
    return sitl_s * SITL_CLOCK_SCALE



def reference(kind: str, period: float, t: float) -> tuple[list[float], list[float], list[float]]:
    """Position, velocity, acceleration (NED, m, m/s, m/s^2) of the scenario at time t (s)."""
    if kind == "hover":
        return [0.0, 0.0, -HEIGHT], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    w = 2.0 * math.pi / period
    s, c = math.sin(w * t), math.cos(w * t)
    r, a = RADIUS, AMPLITUDE
    return (
        [r * s, r * c, -HEIGHT - a * s],
        [r * w * c, -r * w * s, -a * w * c],
        [-r * w * w * s, -r * w * w * c, a * w * w * s],
    )


def read_mcap(path: Path) -> dict[str, Any]:
    """The ``/sitl`` channel of a ``vd-sim sitl`` log as numpy arrays by field."""
    import numpy as np
    from mcap.reader import make_reader

    rows: list[dict[str, Any]] = []
    with open(path, "rb") as f:
        for _schema, _channel, message in make_reader(f).iter_messages(topics=["/sitl"]):
            rows.append(json.loads(message.data))
    if not rows:
        raise RuntimeError(f"{path}: no /sitl messages")
    keys = ["t", "position", "velocity", "measured_position", "bus_voltage", "current", "soc",
            "on_ground"]
    return {k: np.asarray([r[k] for r in rows], dtype=float) for k in keys}


def clock_offset(log: dict[str, Any], track: list[tuple[float, float, float, float]],
                 t_start: float, duration: float) -> float:
    """The time shift (s) that best matches ArduCopter's position estimate
    (``LOCAL_POSITION_NED`` at the times of ``track``, from the take-off to the scenario's end: the
    climb makes the fit sharp even for a hover) to the position the plant told SITL
    (``measured_position`` of the MCAP log), by a grid search of ±0.5 s in 1 ms steps; a fit on
    the grid's edge is an error. With ``track`` in physics time (:func:`physics_time`) it is the
    check of the clock mapping plus the EKF's lag, a few ms."""
    import numpy as np

    tr = np.asarray([r for r in track if r[0] <= t_start + duration])
    if len(tr) < 20:
        raise RuntimeError("too few position messages to align the clocks")
    best = (math.inf, 0.0)
    for shift in np.arange(-0.5, 0.5005, 0.001):
        t = tr[:, 0] + shift
        err = 0.0
        for i in range(3):
            err += float(np.mean((np.interp(t, log["t"], log["measured_position"][:, i])
                                  - tr[:, 1 + i]) ** 2))
        best = min(best, (err, float(shift)))
    if abs(best[1]) >= 0.5:
        raise RuntimeError(f"clock offset fit on the edge of its grid ({best[1]:+.3f} s)")
    return best[1]


def window_metrics(t: Any, position: Any, ref: Any) -> dict[str, Any]:
    """vd-sim's tracking metrics of one window: RMSE, MAE and max |e| per axis and of the norm."""
    import numpy as np

    e = position - ref
    out: dict[str, Any] = {"samples": len(t)}
    for i, axis in enumerate("xyz"):
        out[axis] = {"rmse": float(np.sqrt(np.mean(e[:, i] ** 2))),
                     "mae": float(np.mean(np.abs(e[:, i]))), "max": float(np.max(np.abs(e[:, i])))}
    n = np.linalg.norm(e, axis=1)
    out["norm"] = {"rmse": float(np.sqrt(np.mean(n**2))), "mae": float(np.mean(n)),
                   "max": float(np.max(n))}
    return out


def analyse(mcap: Path, binlog: Path, track: list[tuple[float, float, float, float]],
            t_start: float, sc: dict[str, Any]) -> dict[str, Any]:
    """Metrics of the scenario on the plant's true state, and ArduCopter's own log."""
    import numpy as np
    from pymavlink import DFReader

    log = read_mcap(mcap)
    dur = float(sc["duration"])
    shift = clock_offset(log, track, t_start, dur)
    t0 = t_start  # physics time of the scenario's start
    kind, period = sc["kind"], float(sc.get("period", 10.0))
    sel = (log["t"] >= t0 + TRANSIENT) & (log["t"] <= t0 + dur)
    ts = log["t"][sel] - t0
    ref = np.asarray([reference(kind, period, float(t))[0] for t in ts])
    pos = log["position"][sel]
    metrics = window_metrics(ts, pos, ref)
    # descent: how far below the reference the vehicle sank (NED z − z_ref > 0), worst and mean
    dz = pos[:, 2] - ref[:, 2]
    i0 = int(np.searchsorted(log["t"], t0))
    df = DFReader.DFReader_binary(str(binlog))
    ctun: list[list[float]] = []
    motb: list[list[float]] = []
    bat: list[list[float]] = []
    # the position controller's own target (after its kinematic shaping) and estimate, per axis
    psc: dict[str, list[list[float]]] = {"N": [], "E": [], "D": []}
    while True:
        msg = df.recv_match(type=["CTUN", "MOTB", "BAT", "PSCN", "PSCE", "PSCD"])
        if msg is None:
            break
        t = physics_time(msg.TimeUS / 1e6) - t0  # scenario time
        typ = msg.get_type()
        if typ.startswith("PSC"):
            a = typ[-1]
            psc[a].append([t, getattr(msg, f"TP{a}"), getattr(msg, f"P{a}")])
        elif typ == "CTUN":
            ctun.append([t, msg.ThO, msg.ThH])
        elif typ == "MOTB":
            motb.append([t, msg.LiftMax, msg.BatVolt])
        elif typ == "BAT":
            bat.append([t, msg.Volt, msg.Curr])

    # where the firmware's error comes from (RMS over the window, 3-D): its shaped target against
    # the reference, its estimate against the truth, its estimate against its own target
    def decomposition() -> dict[str, float]:
        if not all(psc[a] for a in "NED"):
            return {}
        n = min(len(psc[a]) for a in "NED")
        rows = np.asarray([[psc[a][k] for a in "NED"] for k in range(n)])  # (n, axis, 3)
        tt = rows[:, 0, 0]
        keep = (tt >= TRANSIENT) & (tt <= dur)
        rows, tt = rows[keep], tt[keep]
        if len(tt) == 0:
            return {}
        target, est = rows[:, :, 1], rows[:, :, 2]
        ref_t = np.asarray([reference(kind, period, float(x))[0] for x in tt])
        true_t = np.stack([np.interp(tt + t0, log["t"], log["position"][:, i]) for i in range(3)],
                          axis=1)

        def rms(e: Any) -> float:
            return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))

        return {"target_vs_reference_m": rms(target - ref_t),
                "estimate_vs_truth_m": rms(est - true_t),
                "estimate_vs_target_m": rms(est - target),
                "samples": len(tt)}

    def series(rows: list[list[float]], step: float = 1.0) -> list[list[float]]:
        out: list[list[float]] = []
        nxt = -math.inf
        for r in rows:
            if r[0] >= nxt and -60.0 <= r[0] <= dur:
                out.append([round(v, 5) for v in r])
                nxt = r[0] + step
        return out

    def at(rows: list[list[float]], col: int, t: float) -> float:
        prior = [r[col] for r in rows if r[0] <= t]
        return float(prior[-1]) if prior else math.nan

    return {
        "estimate_time_shift_s": shift,
        "error_sources_3d_rms": decomposition(),
        "scenario_start_physics_s": t0,
        "after_transient": metrics,
        "rmse_m": {"x": metrics["x"]["rmse"], "y": metrics["y"]["rmse"],
                   "z": metrics["z"]["rmse"], "3d": metrics["norm"]["rmse"]},
        "descent_m": {"max": float(np.max(dz)), "mean": float(np.mean(dz))},
        "pack_at_start": {"soc": float(log["soc"][i0]),
                          "bus_voltage": float(log["bus_voltage"][i0])},
        "pack_at_end": {"soc": float(log["soc"][sel][-1]),
                        "bus_voltage": float(log["bus_voltage"][sel][-1])},
        "hover_throttle": {"start": at(ctun, 2, 0.0), "end": at(ctun, 2, dur),
                           "series": series([[r[0], r[2]] for r in ctun])},
        "throttle_out": series([[r[0], r[1]] for r in ctun]),
        "lift_max": {"start": at(motb, 1, 0.0), "end": at(motb, 1, dur),
                     "series": series([[r[0], r[1], r[2]] for r in motb])},
        "battery_monitor": series(bat),
    }


#: The controllers flown beside each firmware flight: the port first, then vdrone's.
PAIRED_CONTROLLERS = ("ardupilot", "vdrone", "vdo", "baseline")


def port_flight(preset: str, flight: dict[str, Any], controller: str = "ardupilot"
                ) -> dict[str, Any]:
    """A study controller (the ``ardupilot`` port by default) on the plant, scenario, seed and
    pack state of a firmware ``flight`` (its state of charge at the scenario's start; its bus step
    at the same scenario time; for the port, compensation off as ``MOT_BAT_VOLT_MAX 0``)."""
    import numpy as np

    import vdrone

    sc = flight["scenario"]
    values: dict[str, Any] = {
        "seed": flight["seed"],
        "scenario.kind": sc["kind"],
        "scenario.duration": sc["duration"],
        "scenario.period": sc.get("period", 10.0),
        "battery.soc0": flight["pack_at_start"]["soc"],
    }
    if "voltage_step" in sc:
        values["faults.voltage_step_fraction"] = sc["voltage_step"]
        values["faults.time"] = sc["step_at"]
    if not flight["compensation"]:
        values["controller.ardupilot_lift.max_voltage"] = 0.0
    cfg = vdrone.preset(preset).with_values(values)
    f = vdrone.simulate(cfg, controller=controller)
    m = f.metrics("transient")
    sel = f.t >= TRANSIENT
    dz = f.position[sel, 2] - f.position_ref[sel, 2]
    return {
        "name": flight["name"],
        "compensation": flight["compensation"],
        "controller": controller,
        "end_reason": f.end_reason,
        "after_transient": {k: m[k] for k in ("samples", "x", "y", "z", "norm")},
        "rmse_m": {"x": m["x"]["rmse"], "y": m["y"]["rmse"], "z": m["z"]["rmse"],
                   "3d": m["norm"]["rmse"]},
        "descent_m": {"max": float(np.max(dz)), "mean": float(np.mean(dz))},
        "pack_at_end": {"soc": float(f.soc[-1]), "bus_voltage": float(f.battery_voltage[-1])},
        # the port's learnt MOT_THST_HOVER (T̂_h) and its lift_max = 1/battery_scale, as the
        # firmware's CTUN.ThH and MOTB.LiftMax
        "hover_throttle": {"start": float(f.hover_throttle[0]), "end": float(f.hover_throttle[-1]),
                           "series": _every_second(f.t, f.hover_throttle)},
        "lift_max": {"start": float(1.0 / f.battery_scale[0]),
                     "end": float(1.0 / f.battery_scale[-1]),
                     "series": _every_second(f.t, 1.0 / f.battery_scale)},
    }


def _every_second(t: Any, x: Any) -> list[list[float]]:
    """``[t, x]`` pairs of a flight's samples, one per second."""
    out: list[list[float]] = []
    nxt = -math.inf
    for ti, xi in zip(t, x, strict=True):
        if ti >= nxt:
            out.append([round(float(ti), 5), round(float(xi), 5)])
            nxt = ti + 1.0
    return out


def _get(path: str) -> Callable[[dict[str, Any]], float]:
    """The figure at ``path`` (dotted keys) of a result; NaN if absent (the study's reader)."""
    from vdrone.study.sitl import value

    return lambda r: value(r, path)


#: The metrics judged, each with the 20 % rule (relative to the firmware's figure).
METRICS: list[tuple[str, Callable[[dict[str, Any]], float]]] = [
    ("z RMSE (m)", _get("rmse_m.z")),
    ("3-D RMSE (m)", _get("rmse_m.3d")),
    ("max descent below z_ref (m)", _get("descent_m.max")),
    ("learnt hover throttle at the end", _get("hover_throttle.end")),
    ("lift_max at the end", _get("lift_max.end")),
]


def pairs(doc: dict[str, Any]) -> Iterator[tuple[dict[str, Any], dict[str, Any] | None]]:
    ports = {(p["name"], p["compensation"]): p for p in doc.get("port", [])}
    for f in doc.get("flights", []):
        yield f, ports.get((f["name"], f["compensation"]))


def table(doc: dict[str, Any]) -> str:
    """The comparison table (markdown) of a results document: ArduCopter SITL beside the port,
    the relative difference and the 20 % verdict per metric."""
    rows = [
        "| scenario | compensation | metric | ArduCopter (SITL, real firmware) | `ardupilot` "
        "(port) | port − SITL | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, p in pairs(doc):
        for label, get in METRICS:
            a = get(f)
            b = get(p) if p else math.nan
            rel = (b - a) / abs(a) if a else math.nan
            if math.isnan(rel):
                verdict = "no port figure"
            elif abs(rel) <= 0.2:
                verdict = "within 20 %"
            else:
                verdict = "differs by more than 20 %"
            comp = "on" if f.get("compensation", True) else "off"
            rows.append(
                f"| {f['name']} | {comp} | {label} | {a:.4f} | {b:.4f} | {100 * rel:+.1f} % | "
                f"{verdict} |"
            )
    rows += [
        "",
        "Where the firmware's error comes from (3-D RMS after the transient, m, from its own "
        "dataflash `PSCN/PSCE/PSCD`: its kinematically shaped target `TP` and its EKF estimate "
        "`P`, against the scenario's reference and the plant's true position):",
        "",
        "| flight | true − reference (the score) | target − reference (shaping) | "
        "estimate − truth (EKF) | estimate − target (its own tracking) |",
        "|---|---|---|---|---|",
    ]
    for f, _p in pairs(doc):
        e = f.get("error_sources_3d_rms") or {}
        if not e:
            continue
        comp = "on" if f.get("compensation", True) else "off"
        rows.append(
            f"| {f['name']} ({comp}) | {_get('rmse_m.3d')(f):.4f} | "
            f"{e['target_vs_reference_m']:.4f} | {e['estimate_vs_truth_m']:.4f} | "
            f"{e['estimate_vs_target_m']:.4f} |"
        )
    rows += [
        "",
        "Lockstep (each flight's whole session, from `vd-sim sitl`'s report: wall time per frame "
        "spent in the bridge and waiting for ArduCopter):",
        "",
        "| flight | frames | physics (s) | wall (s) | real-time factor | bridge (µs/frame) | "
        "ArduCopter (µs/frame) |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, _p in pairs(doc):
        br: dict[str, Any] | None = f.get("bridge")
        if not br or not br.get("wall_time"):
            continue
        frames = br["stats"]["frames"]
        comp = "on" if f.get("compensation", True) else "off"
        rows.append(
            f"| {f['name']} ({comp}) | {frames} | {br['sim_time']:.1f} | {br['wall_time']:.1f} | "
            f"{br['sim_time'] / br['wall_time']:.1f}× | {1e6 * br['bridge_time'] / frames:.1f} | "
            f"{1e6 * br['peer_time'] / max(br['peer_gaps'], 1):.1f} |"
        )
    return "\n".join(rows) + "\n"


#: The block of docs/ARDUPILOT_SITL.md that ``table --docs`` regenerates.
DOCS_BEGIN = "<!-- sitl-table: generated by `python scripts/ardupilot_sitl.py table --docs` -->"
DOCS_END = "<!-- sitl-table: end -->"


def docs_with_table(text: str, doc: dict[str, Any]) -> str:
    """``text`` (docs/ARDUPILOT_SITL.md) with its generated block replaced by :func:`table`."""
    i, j = text.find(DOCS_BEGIN), text.find(DOCS_END)
    if i < 0 or j < i:
        raise ValueError(f"no block {DOCS_BEGIN!r} ... {DOCS_END!r} in the docs")
    return text[: i + len(DOCS_BEGIN)] + "\n" + table(doc) + text[j:]


def write_results(path: Path, doc: dict[str, Any]) -> None:
    """Replaces the results document ``path`` (this script's own output) atomically."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    with open(tmp, "x") as f:
        f.write(json.dumps(doc, indent=1) + "\n")
    tmp.replace(path)


def read_results(path: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(path.read_text()) if path.exists() else {}
    doc.setdefault("flights", [])
    return doc
