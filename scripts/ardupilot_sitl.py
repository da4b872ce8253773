#!/usr/bin/env python3
"""Fly the real ArduCopter (SITL, ``--model JSON``) on vdrone's plant (``vd-sim sitl``).

docs/ARDUPILOT_SITL.md says how to build ArduCopter SITL and what this script does. Commands:

``fly``
    per scenario and compensation setting: start ``vd-sim sitl`` (the plant on the ground at home;
    its MCAP log goes to ``--out``) and ``arducopter --model JSON:127.0.0.1`` in a temporary working
    directory with ArduPilot's ``copter.parm`` + ``copter-octaquad.parm`` defaults and the vdrone
    parameters (:func:`vdrone_params`: OctaQuad X, the pack's ``MOT_BAT_VOLT_MAX/MIN``, hover
    learning on, the tune of ``--tune``); over MAVLink (pymavlink, tcp 5760) wait for the pre-arm
    checks, GUIDED, arm, take off, hold the scenario's start point, stream
    ``SET_POSITION_TARGET_LOCAL_NED`` (position, velocity, acceleration of the scenario's
    reference) at 50 Hz, land; then score the flight on the plant's *true* state (the MCAP log)
    exactly as vd-sim scores its own flights, and read ArduCopter's dataflash log (``CTUN.ThH``
    the learnt hover throttle, ``MOTB.LiftMax`` the voltage compensation, ``BAT``).
``port``
    fly the study's ``ardupilot`` port through the wheel on the same plant, scenario, seed and pack
    state as each stored firmware flight (paired: same state of charge at the scenario's start,
    same bus step at the same scenario time, compensation on or off alike).
``autotune``
    run ArduCopter's own ``AUTOTUNE`` on the plant (roll, pitch, yaw) and store the gains it
    saves, for ``fly --tune autotune``.
``table``
    print the comparison table (markdown) of a results document: no ArduPilot needed.

Needs: pymavlink, numpy, mcap (PyPI), the ``vd-sim`` binary (``cargo build --release -p vd-sim``),
the ``vdrone`` wheel (for ``port``), and an ArduCopter SITL binary built with the JSON battery
fields (``--arducopter`` or ``VDRONE_ARDUCOPTER``) with its source tree (``--ardupilot`` or
``VDRONE_ARDUPILOT``, for the default parameter files).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

# the results half (scoring, pairing, tables) beside this script
sys.path.insert(0, str(Path(__file__).resolve().parent))
from sitl_results import (  # noqa: E402
    FRAME_RATE,
    HEIGHT,
    PAIRED_CONTROLLERS,
    SCENARIOS,
    TRANSIENT,
    analyse,
    clock_offset,
    docs_with_table,
    pairs,
    physics_time,
    port_flight,
    read_results,
    reference,
    table,
    window_metrics,
    write_results,
)

__all__ = ["clock_offset", "docs_with_table", "pairs", "reference", "table", "window_metrics"]

#: Physics time of the `step10` bus step: late enough for the pre-arm checks (~41 s), the take-off
#: and the hold at the start point (s).
STEP_PHYSICS_TIME = 150.0
#: Streaming rate of the position targets (Hz).
TARGET_HZ = 50.0
#: Bounds of what a user can ask for.
MAX_SPEEDUP, MAX_SETTLE_S, MAX_DURATION_S = 1000, 300.0, 600.0


def preset_config(vd_sim: str, preset: str) -> dict[str, Any]:
    """The preset as vd-sim prints it (TOML), parsed."""
    text = subprocess.run(
        [vd_sim, "preset", preset], check=True, capture_output=True, text=True
    ).stdout
    return tomllib.loads(text)


def vdrone_params(config: dict[str, Any], compensation: bool, gains: dict[str, float]) -> str:
    """The parameters set on top of ArduPilot's octaquad defaults, for the pack of ``config``."""
    cells = int(config["battery"]["cells"])
    capacity_ah = float(config["battery"]["capacity_ah"])
    lines: dict[str, float | int] = {
        "FRAME_CLASS": 4,  # OctaQuad
        "FRAME_TYPE": 1,  # X (copter.parm sets 0, PLUS; copter-octaquad.parm does not override)
        "SIM_RATE_HZ": FRAME_RATE,
        # vdrone's open-loop ESC: thrust ~ duty^2 at an ideal motor; over SPIN_MIN..SPIN_MAX =
        # 0.15..0.95 the least-squares MOT_THST_EXPO of (0.15 + 0.8 a)^2 is 0.65
        "MOT_THST_EXPO": 0.65,
        "MOT_HOVER_LEARN": 2,
        # MOT_BAT_VOLT_MAX 0 turns the voltage compensation off (AP_MotorsMulticopter.cpp)
        "MOT_BAT_VOLT_MAX": 4.2 * cells if compensation else 0.0,
        "MOT_BAT_VOLT_MIN": 3.3 * cells,
        "BATT_MONITOR": 4,
        "BATT_CAPACITY": int(capacity_ah * 1000),
        "BATT_LOW_VOLT": 3.4 * cells,
        "BATT_CRT_VOLT": 3.3 * cells,
        "BATT_FS_LOW_ACT": 0,
        "BATT_FS_CRT_ACT": 0,
        "BATT_ARM_VOLT": 0,
        "LOG_DISARMED": 0,
        # the plant's sensors are exact (`sensors.enabled = false`, as the port's flights): no
        # SITL sensor noise or drift on top (copter.parm already sets SIM_BARO_RND 0)
        "SIM_DRIFT_SPEED": 0,
        "SIM_DRIFT_TIME": 0,
    }
    lines.update(gains)
    return "".join(f"{k} {v}\n" for k, v in lines.items())


class Procs:
    """The child processes of one flight; all stopped (by pid) on exit."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[bytes]] = []

    def start(self, args: list[str], cwd: Path, log: Path) -> subprocess.Popen[bytes]:
        with open(log, "xb") as out:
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


def wait_for(pred: Callable[[], Any], timeout: float, what: str) -> Any:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        r = pred()
        if r:
            return r
    raise RuntimeError(f"timed out waiting for {what}")


class Vehicle:
    """The MAVLink side of one flight: ArduCopter on tcp 5760."""

    def __init__(self) -> None:
        from pymavlink import mavutil

        self.mavutil = mavutil
        self.m: Any = mavutil.mavlink_connection("tcp:127.0.0.1:5760", retries=120)
        self.m.wait_heartbeat(timeout=120)
        self.m.mav.request_data_stream_send(
            self.m.target_system, self.m.target_component, mavutil.mavlink.MAV_DATA_STREAM_ALL,
            10, 1,
        )
        # LOCAL_POSITION_NED at the target rate: the scenario's clock and the clock-offset fit
        self.command(mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                     mavutil.mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1e6 / TARGET_HZ)
        # the estimated position at every LOCAL_POSITION_NED: (SITL boot time s, x, y, z)
        self.track: list[tuple[float, float, float, float]] = []
        self.statustext: list[str] = []

    def recv(self, types: list[str], timeout: float = 1.0) -> Any:
        """The next message of ``types``; positions and status texts are kept on the way."""
        want = [*types, "LOCAL_POSITION_NED", "STATUSTEXT"]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.m.recv_match(type=want, blocking=True, timeout=0.2)
            if msg is None:
                continue
            typ = msg.get_type()
            if typ == "LOCAL_POSITION_NED":
                self.track.append((physics_time(msg.time_boot_ms / 1000.0), msg.x, msg.y, msg.z))
            elif typ == "STATUSTEXT":
                self.statustext.append(str(msg.text))
            if typ in types:
                return msg
        return None

    def wait_armable(self, timeout: float) -> None:
        ok = self.mavutil.mavlink.MAV_SYS_STATUS_PREARM_CHECK

        def armable() -> bool:
            msg = self.recv(["SYS_STATUS"])
            return msg is not None and bool(msg.onboard_control_sensors_health & ok)

        wait_for(armable, timeout, "the pre-arm checks")

    def command(self, cmd: int, *params: float) -> None:
        p = [*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:7]
        self.m.mav.command_long_send(self.m.target_system, self.m.target_component, cmd, 0, *p)

    def arm(self, timeout: float) -> None:
        """GUIDED and arm, retried: the pre-arm flag can be set a moment before the EKF's
        position estimate is ready ("Arm: Need Position Estimate")."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.m.set_mode("GUIDED")
            self.m.arducopter_arm()
            tried = time.monotonic()
            while time.monotonic() - tried < 2.0:
                if self.armed_state() is True:
                    return
        raise RuntimeError(f"ArduCopter did not arm: {self.statustext[-5:]}")

    def armed_state(self) -> bool | None:
        """Armed or not from the autopilot's next heartbeat (``None`` if none came)."""
        msg = self.recv(["HEARTBEAT"])
        if msg is None or msg.get_srcComponent() != 1:
            return None
        return bool(msg.base_mode & self.mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    def take_off(self, height: float, timeout: float) -> None:
        self.arm(120)
        self.command(self.mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, height)

        def up() -> bool:
            p = self.recv(["LOCAL_POSITION_NED"])
            return p is not None and p.z < -0.95 * height

        wait_for(up, timeout, "the take-off")

    def target(self, p: list[float], v: list[float], a: list[float]) -> None:
        mask = 0b110000000000  # use position, velocity, acceleration; ignore yaw and yaw rate
        self.m.mav.set_position_target_local_ned_send(
            0, self.m.target_system, self.m.target_component,
            self.mavutil.mavlink.MAV_FRAME_LOCAL_NED, mask, *p, *v, *a, 0, 0,
        )

    def boot_time(self) -> float:
        """The physics time (s) of the latest position message (its SITL time, scaled)."""
        msg = self.recv(["LOCAL_POSITION_NED"], timeout=5.0)
        if msg is None:
            raise RuntimeError("ArduCopter sends no LOCAL_POSITION_NED")
        return physics_time(float(msg.time_boot_ms) / 1000.0)

    def land(self, timeout: float) -> None:
        self.m.set_mode("LAND")
        wait_for(lambda: not self._armed(), timeout, "the landing and disarm")

    def _armed(self) -> bool:
        return self.armed_state() is not False

    def params(self, names: list[str]) -> dict[str, float]:
        out: dict[str, float] = {}
        for name in names:
            self.m.param_fetch_one(name)
            msg = wait_for(lambda: self.recv(["PARAM_VALUE"]), 10.0, f"parameter {name}")
            out[str(msg.param_id)] = float(msg.param_value)
        return out

    def close(self) -> None:
        self.m.close()


class Session:
    """One ``vd-sim sitl`` + ``arducopter`` pair in a scratch directory."""

    def __init__(self, args: argparse.Namespace, tag: str, compensation: bool,
                 extra_vd_sim: list[str], gains: dict[str, float]) -> None:
        self.out = Path(args.out).resolve()
        self.out.mkdir(parents=True, exist_ok=True)
        self.mcap = self.out / f"{tag}.mcap"
        self.report = self.out / f"{tag}.bridge.json"
        for p in (self.mcap, self.report):
            if p.exists():
                raise SystemExit(f"{p} exists; choose another --out")
        self.work = Path(tempfile.mkdtemp(prefix=f"vdrone-sitl-{tag}-"))
        self.keep = bool(args.keep)
        self.procs = Procs()
        self.config = preset_config(args.vd_sim, args.preset)
        parm = self.work / "vdrone.parm"
        parm.write_text(vdrone_params(self.config, compensation, gains))
        vd = [
            args.vd_sim, "sitl", "--preset", args.preset, "--mcap", str(self.mcap),
            "--report", str(self.report), "--idle-timeout", "5", *extra_vd_sim,
        ]
        self.procs.start(vd, self.work, self.out / f"{tag}.vd-sim.log")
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
        self.procs.start(
            [args.arducopter, "--model", "JSON:127.0.0.1", "--speedup", str(args.speedup),
             "-I0", "-w", "--defaults", defaults],
            self.work,
            self.out / f"{tag}.arducopter.log",
        )
        self.wall0 = time.monotonic()

    def dataflash(self) -> Path:
        logs = sorted((self.work / "logs").glob("*.BIN"))
        if not logs:
            raise RuntimeError(f"ArduCopter wrote no dataflash log in {self.work}")
        return logs[-1]

    def finish(self) -> None:
        self.procs.stop()
        if not self.keep:
            shutil.rmtree(self.work, ignore_errors=True)


def fly(args: argparse.Namespace, name: str, compensation: bool,
        gains: dict[str, float]) -> dict[str, Any]:
    """One firmware flight of scenario ``name``; its results (see module doc)."""
    sc = SCENARIOS[name]
    tag = f"{name}-{'comp' if compensation else 'nocomp'}"
    extra: list[str] = []
    if "voltage_step" in sc:
        extra = ["--voltage-step", str(sc["voltage_step"]), "--fault-time",
                 str(STEP_PHYSICS_TIME)]
    session = Session(args, tag, compensation, extra, gains)
    load = os.getloadavg()[0]
    try:
        v = Vehicle()
        v.wait_armable(900)
        v.take_off(HEIGHT, 300)
        kind, period = sc["kind"], float(sc.get("period", 10.0))
        # hold the start point: at least --settle s (the hover learning's time constant is
        # 10 s), and for the bus step until the step falls `step_at` s into the scenario
        hold_until = v.boot_time() + args.settle
        if "step_at" in sc:
            start = STEP_PHYSICS_TIME - float(sc["step_at"])  # physics time
            if start < hold_until:
                raise RuntimeError(
                    f"the take-off ended at {hold_until - args.settle:.1f} s: too late for the "
                    f"bus step at {STEP_PHYSICS_TIME} s; raise STEP_PHYSICS_TIME"
                )
            hold_until = start
        p0, _, _ = reference(kind, period, 0.0)
        next_send = 0.0
        while True:
            now = v.boot_time()
            if now >= hold_until:
                break
            if now >= next_send:
                v.target(p0, [0.0] * 3, [0.0] * 3)
                next_send = now + 1.0 / TARGET_HZ
        t_start = v.boot_time()
        next_send = t_start
        while True:
            now = v.boot_time()
            t = now - t_start
            if t > sc["duration"]:
                break
            if now >= next_send:
                v.target(*reference(kind, period, t))
                next_send = now + 1.0 / TARGET_HZ
        v.land(300)
        track = v.track
        messages = v.statustext
        v.close()
        wall = time.monotonic() - session.wall0
        session.procs.stop()
        result = analyse(session.mcap, session.dataflash(), track, t_start, sc)
        result.update(
            name=name, compensation=compensation, scenario=sc, speedup=args.speedup,
            preset=args.preset, seed=int(session.config["seed"]), wall_time_s=wall,
            statustext=[m for m in messages if "PreArm" not in m][:40], load_average=load,
            mcap=session.mcap.name,
        )
        if session.report.exists():
            result["bridge"] = json.loads(session.report.read_text())
        return result
    finally:
        session.finish()


#: The ArduCopter gains AUTOTUNE sets (and `fly --tune autotune` applies).
TUNED = [
    "ATC_RAT_RLL_P", "ATC_RAT_RLL_I", "ATC_RAT_RLL_D", "ATC_RAT_PIT_P", "ATC_RAT_PIT_I",
    "ATC_RAT_PIT_D", "ATC_RAT_YAW_P", "ATC_RAT_YAW_I", "ATC_ANG_RLL_P", "ATC_ANG_PIT_P",
    "ATC_ANG_YAW_P", "ATC_ACCEL_R_MAX", "ATC_ACCEL_P_MAX", "ATC_ACCEL_Y_MAX",
    # learnt in AUTOTUNE's altitude hold (zero pilot climb rate) and saved on the disarm
    # (MOT_HOVER_LEARN 2); GUIDED position streaming never learns (its desired climb rate is the
    # shaped, never exactly zero, velocity: Copter::update_throttle_hover, ArduCopter/Attitude.cpp)
    "MOT_THST_HOVER",
]


def autotune(args: argparse.Namespace) -> dict[str, Any]:
    """ArduCopter's AUTOTUNE (roll, pitch, yaw) in a hover on the plant, as upstream's own test
    (``Tools/autotest/arducopter.py`` ``AutoTuneSwitch``): take off, AUTOTUNE with the throttle
    stick centred (RC override), wait for ``AutoTune: Success``, then land *in AUTOTUNE mode*
    (throttle stick down) so that the disarm saves the tuned gains; returns them."""
    session = Session(args, "autotune", True, [], {"AUTOTUNE_AXES": 7})
    try:
        v = Vehicle()
        v.wait_armable(900)
        v.take_off(HEIGHT, 300)
        before = v.params(TUNED)
        ignore = 65535  # RC_CHANNELS_OVERRIDE: leave this channel alone

        def stick(throttle_us: int) -> None:
            # roll, pitch and yaw sticks centred (no pilot input: AUTOTUNE pauses on one)
            v.m.mav.rc_channels_override_send(
                v.m.target_system, v.m.target_component,
                1500, 1500, throttle_us, 1500, ignore, ignore, ignore, ignore,
            )

        # AUTOTUNE is entered from a mode that allows it (AltHold, Loiter, PosHold:
        # `Mode::allows_autotune`), not from GUIDED
        def mode_is(number: int) -> bool:
            stick(1500)
            msg = v.recv(["HEARTBEAT"])
            return msg is not None and msg.get_srcComponent() == 1 and msg.custom_mode == number

        for name, number in (("LOITER", 5), ("AUTOTUNE", 15)):
            v.m.set_mode(name)
            wait_for(functools.partial(mode_is, number), 60, f"mode {name}")
        deadline = time.monotonic() + args.autotune_timeout
        last = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() - last > 0.2:
                stick(1500)
                last = time.monotonic()
            v.recv(["HEARTBEAT"], timeout=0.2)
            if any("AutoTune: Success" in t or "Failed" in t for t in v.statustext):
                break
        texts = [t for t in v.statustext if "AutoTune" in t]
        # the distinct messages in order (AUTOTUNE repeats its progress lines)
        distinct = list(dict.fromkeys(texts))
        if not any("Success" in t for t in texts):
            print(json.dumps({"status": "failed", "messages": distinct}, indent=1))
            return {"status": "failed", "messages": distinct, "gains": before}

        def landed() -> bool:
            stick(1000)
            return not v._armed()

        wait_for(landed, 600, "the landing in AUTOTUNE mode")
        after = v.params(TUNED)
        v.close()
        print(json.dumps({"before": before, "after": after, "messages": distinct}, indent=1))
        return {"status": "success", "messages": distinct, "gains": after, "defaults": before}
    finally:
        session.finish()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("command", choices=["fly", "port", "autotune", "table"])
    ap.add_argument("results", nargs="?", default=str(REPO / "docs/sitl/results.json"),
                    help="the results document (default docs/sitl/results.json)")
    ap.add_argument("--arducopter", default=os.environ.get("VDRONE_ARDUCOPTER"))
    ap.add_argument("--ardupilot", default=os.environ.get("VDRONE_ARDUPILOT"),
                    help="ArduPilot source tree (its Tools/autotest/default_params)")
    ap.add_argument("--vd-sim", default=str(REPO / "target/release/vd-sim"))
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--scenarios", default="hover", help=f"comma list of {', '.join(SCENARIOS)}")
    ap.add_argument("--compensation", default="on", choices=["on", "off", "both"])
    ap.add_argument("--tune", default="default", choices=["default", "autotune"],
                    help="ArduCopter's default gains, or the AUTOTUNE gains stored in RESULTS")
    ap.add_argument("--speedup", type=int, default=100)
    ap.add_argument("--settle", type=float, default=30.0, help="hold before the scenario (s)")
    ap.add_argument("--duration", type=float, help="override the scenarios' duration (s)")
    ap.add_argument("--autotune-timeout", type=float, default=1800.0, help="wall clock (s)")
    ap.add_argument("--out", default="runs/sitl", help="folder of the MCAP logs and process logs")
    ap.add_argument("--keep", action="store_true", help="keep ArduPilot's working directories")
    ap.add_argument("--docs", nargs="?", const=str(REPO / "docs/ARDUPILOT_SITL.md"),
                    help="table: rewrite the generated block of this file (default "
                    "docs/ARDUPILOT_SITL.md) instead of printing")
    args = ap.parse_args()
    path = Path(args.results)
    if args.command == "table":
        if args.docs:
            docs = Path(args.docs)
            text = docs_with_table(docs.read_text(encoding="utf-8"), read_results(path))
            tmp = docs.with_name(f".{docs.name}.{os.getpid()}.partial")
            with open(tmp, "x", encoding="utf-8") as f:
                f.write(text)
            tmp.replace(docs)
        else:
            print(table(read_results(path)), end="")
        return 0
    if args.command == "port":
        doc = read_results(path)
        doc["port"] = [port_flight(f.get("preset", args.preset), f) for f in doc["flights"]]
        # vdrone's controllers on the same flights (compensation is the firmware's setting only)
        doc["paired"] = [
            port_flight(f.get("preset", args.preset), f, c)
            for f in doc["flights"] if f["compensation"] for c in PAIRED_CONTROLLERS[1:]
        ]
        write_results(path, doc)
        print(table(doc), end="")
        return 0
    if not args.arducopter or not args.ardupilot:
        print("needs --arducopter (or VDRONE_ARDUCOPTER) and --ardupilot (or VDRONE_ARDUPILOT)",
              file=sys.stderr)
        return 2
    if not 1 <= args.speedup <= MAX_SPEEDUP:
        print(f"--speedup {args.speedup}: expected 1..{MAX_SPEEDUP}", file=sys.stderr)
        return 2
    if not 0.0 <= args.settle <= MAX_SETTLE_S:
        print(f"--settle {args.settle}: expected [0, {MAX_SETTLE_S}] s", file=sys.stderr)
        return 2
    if args.duration is not None:
        if not TRANSIENT < args.duration <= MAX_DURATION_S:
            print(f"--duration {args.duration}: expected ({TRANSIENT}, {MAX_DURATION_S}] s",
                  file=sys.stderr)
            return 2
        for sc in SCENARIOS.values():
            sc["duration"] = args.duration
            if "step_at" in sc:
                sc["step_at"] = min(sc["step_at"], args.duration / 2)
    if not 1.0 <= args.autotune_timeout <= 7200.0:
        print(f"--autotune-timeout {args.autotune_timeout}: expected [1, 7200] s", file=sys.stderr)
        return 2
    doc = read_results(path)
    if args.command == "autotune":
        doc["autotune"] = autotune(args)
        write_results(path, doc)
        return 0
    gains: dict[str, float] = {}
    if args.tune == "autotune":
        if doc.get("autotune", {}).get("status") != "success":
            print(f"--tune autotune: {path} holds no successful AUTOTUNE (run `autotune` first)",
                  file=sys.stderr)
            return 2
        gains = {k: float(v) for k, v in doc["autotune"]["gains"].items()}
    comps = {"on": [True], "off": [False], "both": [True, False]}[args.compensation]
    names = args.scenarios.split(",")
    for name in names:
        if name not in SCENARIOS:
            print(f"--scenarios: unknown {name!r} (expected one of {', '.join(SCENARIOS)})",
                  file=sys.stderr)
            return 2
    for name in names:
        for c in comps:
            r = fly(args, name, c, gains)
            r["tune"] = args.tune
            print(json.dumps({k: r[k] for k in ("name", "compensation", "rmse_m", "descent_m")}))
            doc["flights"] = [f for f in doc["flights"]
                              if (f["name"], f["compensation"]) != (name, c)] + [r]
            write_results(path, doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
