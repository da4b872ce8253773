#!/usr/bin/env python3
"""Fly the real ArduCopter (SITL, ``--model JSON``) on vdrone's plant (``vd-sim sitl``).

docs/ARDUPILOT_SITL.md says how to build ArduCopter SITL and what this script does. In short, per
flight it

1. starts ``vd-sim sitl`` (the plant, on the ground at home; its MCAP log and bridge report go to
   ``--out``) and ``arducopter --model JSON:127.0.0.1`` in a temporary working directory, with
   ArduPilot's ``copter.parm`` and ``copter-octaquad.parm`` defaults plus the vdrone parameters
   this script writes (OctaQuad X, the pack's ``MOT_BAT_VOLT_MAX/MIN``, hover learning on);
2. over MAVLink (pymavlink, tcp 5760): waits for the pre-arm checks, GUIDED, arms, takes off,
   flies to the scenario's start point, holds it, then streams ``SET_POSITION_TARGET_LOCAL_NED``
   (position, velocity, acceleration of the vdrone scenario's reference) at 50 Hz, and lands;
3. reads ArduCopter's own dataflash log of the flight (``CTUN``: throttle out and the learnt hover
   throttle ``ThH``; ``MOTB``: ``LiftMax``, the voltage-compensation state; ``PSCN/PSCE/PSCD``:
   the position controller's target and position; ``BAT``) and writes the metrics as JSON.

``--results FILE`` appends the flights' results to a JSON document (``docs/sitl/results.json``)
from which ``--table`` regenerates the comparison table without ArduPilot.

Needs: pymavlink (PyPI), the ``vd-sim`` binary (``cargo build --release -p vd-sim``) and an
ArduCopter SITL binary built with the JSON battery fields (``--arducopter`` or the environment
variable ``VDRONE_ARDUCOPTER``) and its source tree (``--ardupilot``, for the default parameter
files).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

# The study's scenarios, as vd-sim defines them (crates/vd-sim/src/scenario.rs, preset `paper`):
# the paper circle x = r sin wt, y = r cos wt, z = -h - a sin wt, r = 2 m, h = 2 m, a = 0.5 m.
SCENARIOS: dict[str, dict[str, Any]] = {
    "hover": {"kind": "hover", "duration": 60.0},
    "circle-T10": {"kind": "paper", "period": 10.0, "duration": 60.0},
    "circle-T5": {"kind": "paper", "period": 5.0, "duration": 60.0},
    # the 10 % bus step needs the fault at a known physics time: not placed yet (docs §6)
}
RADIUS, HEIGHT, AMPLITUDE = 2.0, 2.0, 0.5
TRANSIENT = 10.0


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


def vdrone_params(cells: int, capacity_ah: float, compensation: bool) -> str:
    """The parameters this script sets on top of ArduPilot's octaquad defaults."""
    vmax = 4.2 * cells if compensation else 0.0  # MOT_BAT_VOLT_MAX 0 turns the compensation off
    lines = {
        "FRAME_CLASS": 4,  # OctaQuad
        "FRAME_TYPE": 1,  # X (copter.parm sets 0, PLUS; copter-octaquad.parm does not override)
        "SIM_RATE_HZ": 1200,
        # vdrone's open-loop ESC: thrust ~ (duty)^2 at an ideal motor -> the usual 0.65 fit over
        # SPIN_MIN..SPIN_MAX = 0.15..0.95 (the winding resistance flattens the curve a little)
        "MOT_THST_EXPO": 0.65,
        "MOT_HOVER_LEARN": 2,
        "MOT_BAT_VOLT_MAX": vmax,
        "MOT_BAT_VOLT_MIN": 3.3 * cells,
        "BATT_MONITOR": 4,
        "BATT_CAPACITY": int(capacity_ah * 1000),
        "BATT_LOW_VOLT": 3.4 * cells,
        "BATT_CRT_VOLT": 3.3 * cells,
        "BATT_FS_LOW_ACT": 0,
        "BATT_FS_CRT_ACT": 0,
        "BATT_ARM_VOLT": 0,
        "LOG_DISARMED": 0,
    }
    return "".join(f"{k} {v}\n" for k, v in lines.items())


class Procs:
    """The child processes of one flight; all stopped (by pid) on exit."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[bytes]] = []

    def start(self, args: list[str], cwd: Path, log: Path) -> subprocess.Popen[bytes]:
        out = open(log, "wb")
        p = subprocess.Popen(args, cwd=cwd, stdout=out, stderr=subprocess.STDOUT)
        self.procs.append(p)
        return p

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


def wait_for(pred: Any, timeout: float, what: str) -> Any:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        r = pred()
        if r:
            return r
    raise RuntimeError(f"timed out waiting for {what}")


def fly(args: argparse.Namespace, name: str, compensation: bool) -> dict[str, Any]:
    from pymavlink import mavutil

    sc = SCENARIOS[name]
    tag = f"{name}-{'comp' if compensation else 'nocomp'}"
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f"vdrone-sitl-{tag}-"))
    procs = Procs()
    try:
        parm = work / "vdrone.parm"
        parm.write_text(vdrone_params(6, 3.3, compensation))
        mcap = out / f"{tag}.mcap"
        report = out / f"{tag}.bridge.json"
        for p in (mcap, report):
            if p.exists():
                raise SystemExit(f"{p} exists; choose another --out")
        vd = [
            args.vd_sim,
            "sitl",
            "--preset",
            args.preset,
            "--mcap",
            str(mcap),
            "--report",
            str(report),
            "--idle-timeout",
            "5",
        ]
        procs.start(vd, work, out / f"{tag}.vd-sim.log")
        time.sleep(0.5)
        ap = Path(args.ardupilot).resolve()
        defaults = ",".join(
            str(p)
            for p in [
                ap / "Tools/autotest/default_params/copter.parm",
                ap / "Tools/autotest/default_params/copter-octaquad.parm",
                parm,
            ]
        )
        procs.start(
            [
                args.arducopter,
                "--model",
                "JSON:127.0.0.1",
                "--speedup",
                str(args.speedup),
                "-I0",
                "-w",
                "--defaults",
                defaults,
            ],
            work,
            out / f"{tag}.arducopter.log",
        )
        m = mavutil.mavlink_connection("tcp:127.0.0.1:5760", retries=60)
        m.wait_heartbeat(timeout=60)
        m.mav.request_data_stream_send(
            m.target_system, m.target_component, mavutil.mavlink.MAV_DATA_STREAM_ALL, 10, 1
        )

        def armable() -> bool:
            msg = m.recv_match(type="SYS_STATUS", blocking=True, timeout=1)
            if msg is None:
                return False
            ok = mavutil.mavlink.MAV_SYS_STATUS_PREARM_CHECK
            return bool(msg.onboard_control_sensors_health & ok)

        wait_for(armable, 600, "the pre-arm checks")
        m.set_mode("GUIDED")
        m.arducopter_arm()
        m.motors_armed_wait()
        m.mav.command_long_send(
            m.target_system,
            m.target_component,
            mavutil.mavlink.MAV_CMD_NAV_TAKEOFF,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            HEIGHT,
        )

        def local() -> Any:
            return m.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=1)

        wait_for(
            lambda: (lambda p: p is not None and p.z < -0.95 * HEIGHT)(local()), 300, "the take-off"
        )
        kind, period = sc["kind"], sc.get("period", 10.0)
        mask = 0b110000000000  # use position, velocity, acceleration; ignore yaw and yaw rate
        boot0 = None

        def target(t: float) -> None:
            p, v, a = reference(kind, period, t)
            m.mav.set_position_target_local_ned_send(
                0,
                m.target_system,
                m.target_component,
                mavutil.mavlink.MAV_FRAME_LOCAL_NED,
                mask,
                *p,
                *v,
                *a,
                0,
                0,
            )

        # go to the start point and hold it (hover learning settles, tau = 10 s)
        settle = args.settle
        t_start = None
        while True:
            msg = m.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=1)
            if msg is None:
                continue
            if boot0 is None:
                boot0 = msg.time_boot_ms
            el = (msg.time_boot_ms - boot0) / 1000.0
            if t_start is None:
                target(0.0)
                if el >= settle:
                    t_start = msg.time_boot_ms
            else:
                t = (msg.time_boot_ms - t_start) / 1000.0
                if t > sc["duration"]:
                    break
                target(t)
        m.set_mode("LAND")
        m.motors_disarmed_wait()
        m.close()
        procs.stop()
        logs = sorted((work / "logs").glob("*.BIN"))
        result = analyse(logs[-1], t_start / 1000.0, sc, kind, period)
        result.update(name=name, compensation=compensation, scenario=sc, speedup=args.speedup)
        if report.exists():
            result["bridge"] = json.loads(report.read_text())
        return result
    finally:
        procs.stop()
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


def analyse(
    binlog: Path, t0: float, sc: dict[str, Any], kind: str, period: float
) -> dict[str, Any]:
    """Metrics of the scenario window from ArduCopter's dataflash log."""
    from pymavlink import DFReader

    log = DFReader.DFReader_binary(str(binlog))
    psc: dict[str, list[tuple[float, float, float]]] = {"PSCN": [], "PSCE": [], "PSCD": []}
    ctun: list[tuple[float, float, float]] = []
    motb: list[tuple[float, float, float]] = []
    while True:
        msg = log.recv_match(type=["PSCN", "PSCE", "PSCD", "CTUN", "MOTB"])
        if msg is None:
            break
        t = msg.TimeUS / 1e6 - t0
        typ = msg.get_type()
        if typ in psc:
            axis = typ[-1]
            psc[typ].append((t, getattr(msg, f"TP{axis}"), getattr(msg, f"P{axis}")))
        elif typ == "CTUN":
            ctun.append((t, msg.ThO, msg.ThH))
        elif typ == "MOTB":
            motb.append((t, msg.LiftMax, msg.BatVolt))
    dur = sc["duration"]

    errs: dict[str, list[float]] = {"N": [], "E": [], "D": []}
    for key, axis, idx in (("PSCN", "N", 0), ("PSCE", "E", 1), ("PSCD", "D", 2)):
        for t, _tp, p in psc[key]:
            if TRANSIENT <= t <= dur:
                ref = reference(kind, period, t)[0][idx]
                errs[axis].append(p - ref)
    n = min(len(v) for v in errs.values())
    rmse = {
        a: math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan") for a, v in errs.items()
    }
    rmse_3d = math.sqrt(sum(rmse[a] ** 2 for a in rmse))

    def series(
        rows: list[tuple[float, float, float]], col: int, step: float = 1.0
    ) -> list[list[float]]:
        outp: list[list[float]] = []
        nxt = rows[0][0] if rows else 0.0
        for r in rows:
            if r[0] >= nxt:
                outp.append([round(r[0], 3), r[col]])
                nxt = r[0] + step
        return outp

    return {
        "rmse_m": {"x": rmse["N"], "y": rmse["E"], "z": rmse["D"], "3d": rmse_3d},
        "samples": n,
        "hover_throttle": series(ctun, 2),
        "throttle_out": series(ctun, 1),
        "lift_max": series(motb, 1),
        "battery_voltage": series(motb, 2),
    }


def port_flight(vd_sim: str, preset: str, name: str) -> dict[str, Any]:
    """The study's `ardupilot` port on the same plant, scenario, seed and pack (vd-sim run)."""
    sc = SCENARIOS[name]
    cmd = [
        vd_sim,
        "run",
        "--controller",
        "ardupilot",
        "--preset",
        preset,
        "--json",
        "--scenario",
        sc["kind"],
        "--duration",
        str(sc["duration"]),
    ]
    if "period" in sc:
        cmd += ["--period", str(sc["period"])]
    doc = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    run = doc["runs"][0]
    at = run["after_transient"]
    return {
        "name": name,
        "controller": "ardupilot",
        "rmse_m": {**at["rmse_m"], "3d": at["rmse_3d_m"]},
        "battery": run["battery"],
    }


def _z(r: dict[str, Any]) -> float:
    return float(r["rmse_m"]["z"])


def _3d(r: dict[str, Any]) -> float:
    return float(r["rmse_m"]["3d"])


METRICS: list[tuple[str, Callable[[dict[str, Any]], float]]] = [
    ("z RMSE (m)", _z),
    ("3-D RMSE (m)", _3d),
]


def table(doc: dict[str, Any]) -> str:
    """The comparison table (markdown) of a results document: ArduCopter SITL beside the port,
    the relative difference and the 20 % verdict per metric."""
    rows = [
        "| scenario | metric | ArduCopter (SITL, real firmware) | `ardupilot` (port) | "
        "port − SITL | verdict |",
        "|---|---|---|---|---|---|",
    ]
    ports = {p["name"]: p for p in doc.get("port", [])}
    for f in doc.get("flights", []):
        if not f.get("compensation", True):
            continue
        p = ports.get(f["name"])
        for label, get in METRICS:
            a = get(f)
            b = get(p) if p else float("nan")
            rel = (b - a) / a if a else float("nan")
            verdict = "within 20 %" if abs(rel) <= 0.2 else "differs by more than 20 %"
            if math.isnan(rel):
                verdict = "no port figure"
            rows.append(
                f"| {f['name']} | {label} | {a:.4f} | {b:.4f} | {100 * rel:+.1f} % | {verdict} |"
            )
    return "\n".join(rows) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--arducopter", default=os.environ.get("VDRONE_ARDUCOPTER"))
    ap.add_argument("--ardupilot", help="ArduPilot source tree (its Tools/autotest/default_params)")
    ap.add_argument("--vd-sim", default=str(REPO / "target/release/vd-sim"))
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--scenarios", default="hover", help=f"comma list of {', '.join(SCENARIOS)}")
    ap.add_argument("--compensation", default="on", choices=["on", "off", "both"])
    ap.add_argument("--speedup", type=int, default=20)
    ap.add_argument("--settle", type=float, default=30.0, help="hold before the scenario (s)")
    ap.add_argument("--hover-duration", type=float, help="override the hover's duration (s)")
    ap.add_argument("--out", default="runs/sitl")
    ap.add_argument("--results", help="JSON document to add the flights' results to")
    ap.add_argument("--keep", action="store_true", help="keep ArduPilot's working directories")
    ap.add_argument(
        "--port",
        action="store_true",
        help="fly the `ardupilot` port on the same scenarios (no ArduPilot needed)",
    )
    ap.add_argument("--table", metavar="RESULTS", help="print the comparison table of RESULTS")
    args = ap.parse_args()
    if args.table:
        print(table(json.loads(Path(args.table).read_text())), end="")
        return 0
    if args.port:
        if not args.results:
            print("--port needs --results", file=sys.stderr)
            return 2
        path = Path(args.results)
        doc = json.loads(path.read_text()) if path.exists() else {"flights": []}
        doc["port"] = [port_flight(args.vd_sim, args.preset, n) for n in args.scenarios.split(",")]
        tmp = path.with_suffix(".json.partial")
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
        tmp.replace(path)
        return 0
    if not args.arducopter or not args.ardupilot:
        print("needs --arducopter (or VDRONE_ARDUCOPTER) and --ardupilot", file=sys.stderr)
        return 2
    if not 1 <= args.speedup <= 1000:
        print(f"--speedup {args.speedup}: expected 1..1000", file=sys.stderr)
        return 2
    if args.hover_duration:
        if not 10.0 < args.hover_duration <= 600.0:
            print(f"--hover-duration {args.hover_duration}: expected (10, 600] s", file=sys.stderr)
            return 2
        SCENARIOS["hover"]["duration"] = args.hover_duration
    if not 0.0 <= args.settle <= 300.0:
        print(f"--settle {args.settle}: expected [0, 300] s", file=sys.stderr)
        return 2
    comps = {"on": [True], "off": [False], "both": [True, False]}[args.compensation]
    results = []
    for name in args.scenarios.split(","):
        if name not in SCENARIOS:
            print(f"--scenarios: unknown {name!r}", file=sys.stderr)
            return 2
        for c in comps:
            r = fly(args, name, c)
            print(json.dumps({k: r[k] for k in ("name", "compensation", "rmse_m")}))
            results.append(r)
    if args.results:
        path = Path(args.results)
        doc = json.loads(path.read_text()) if path.exists() else {"flights": []}
        doc["flights"].extend(results)
        tmp = path.with_suffix(".json.partial")
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
        tmp.replace(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
