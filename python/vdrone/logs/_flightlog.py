"""The :class:`FlightLog` record of a real flight and the helpers the readers share."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .._vdrone import LogError

__all__ = ["NEEDS", "REQUIRED", "SIGNALS", "FlightLog", "MissingSignalError", "Stream"]

F64 = npt.NDArray[np.float64]

#: The per-sample signals of a :class:`FlightLog`: name → (unit and frame, per-sample shape).
#: ``None`` in a log means the format or this log does not carry the signal.
SIGNALS: dict[str, tuple[str, str]] = {
    "attitude": ("quaternion [w, x, y, z], body FRD → NED", "N×4"),
    "body_rate": ("rad/s, body FRD", "N×3"),
    "specific_force": ("m/s², body FRD (accelerometer: ≈ −9.81 along z_B in hover)", "N×3"),
    "velocity": ("m/s, NED", "N×3"),
    "position": ("m, NED (local origin of the flight stack)", "N×3"),
    "position_ref": ("m, NED, position set-point", "N×3"),
    "thrust_command": ("dimensionless, collective thrust set-point, 0–1 (upward)", "N"),
    "torque_command": ("dimensionless, normalised roll/pitch/yaw torque set-point, −1–1", "N×3"),
    "actuator_outputs": ("see `actuator_unit` (µs PWM or normalised 0–1)", "N×k"),
    "throttle": ("dimensionless motor commands 0–1 (from the outputs)", "N×k"),
    "battery_voltage": ("V, bus", "N"),
    "battery_current": ("A, discharge positive", "N"),
    "hover_thrust_estimate": ("dimensionless, the flight stack's hover thrust 0–1", "N"),
}


class MissingSignalError(LogError):
    """A signal an analysis needs is not in the log; names the signal, the topic or message it
    comes from and the analysis."""


@dataclass
class Stream:
    """One logged signal at its own rate: sample times ``t`` (s, on the log's time base) and
    values (``(n,)`` or ``(n, k)``)."""

    t: F64
    values: F64


@dataclass
class FlightLog:
    """A real flight, read by :func:`vdrone.logs.read_log`.

    Time base: ``t`` (s) is the flight stack's boot clock (PX4 ``timestamp``/``TIME.StartTime``,
    ArduPilot ``TimeUS``/``TimeMS``) minus :attr:`time_origin`, the time of the first sample of any
    signal the reader uses; the samples are those of the thrust set-point stream (the attitude
    controller's rate) while every required signal (thrust, attitude, body rate, specific force,
    velocity, position) has data. Every other signal is linearly
    interpolated onto it (quaternions component-wise, then normalised); outside a stream's own
    span the value is NaN. Units SI, earth frame NED, body frame FRD, like :class:`vdrone.Flight`
    (see :data:`SIGNALS`). A signal the log lacks is ``None``; :meth:`require` turns that into a
    :class:`MissingSignalError` that names where it would come from.

    ``streams`` keeps the battery and IMU signals at their native rates (for the battery fit);
    ``params`` the flight stack's parameters (``MPC_THR_HOVER``, ``BAT*``, ``MOT_*``, …);
    ``airframe`` the airframe id (PX4 ``SYS_AUTOSTART``, ArduPilot ``FRAME_CLASS``);
    ``sources`` signal → the topic/message field it was read from (or, for a missing one, where
    it would be); ``warnings`` what the reader noticed (truncation, a skipped instance).
    """

    path: str
    format: str
    t: F64
    attitude: F64
    body_rate: F64
    specific_force: F64
    velocity: F64
    position: F64
    thrust_command: F64
    position_ref: F64 | None = None
    torque_command: F64 | None = None
    actuator_outputs: F64 | None = None
    actuator_unit: str = ""
    throttle: F64 | None = None
    battery_voltage: F64 | None = None
    battery_current: F64 | None = None
    hover_thrust_estimate: F64 | None = None
    params: dict[str, float] = field(default_factory=dict)
    airframe: int | None = None
    sources: dict[str, str] = field(default_factory=dict)
    streams: dict[str, Stream] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    time_origin: float = 0.0
    """The flight stack's clock (s since boot) at ``t = 0``."""
    firmware: str = ""
    """The firmware the log names (``ArduCopter V3.0.1``, ``PX4 …``), ``""`` if it names none."""
    missing: list[str] = field(default_factory=list)
    """Flight signals the log lacks (NaN on the time base): only for a log read with
    ``need="battery"``, whose time base is then the battery voltage's samples."""

    def __len__(self) -> int:
        """Number of samples on the time base."""
        return int(self.t.shape[0])

    def __repr__(self) -> str:
        have = [s for s in SIGNALS if getattr(self, s) is not None]
        return (f"FlightLog({self.format}, {self.duration:.1f} s, {len(self)} samples, "
                f"airframe={self.airframe}, signals={have})")

    @property
    def duration(self) -> float:
        """``t[-1] − t[0]`` (s)."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    @property
    def cells(self) -> int | None:
        """Series cell count from the parameters (PX4 ``BAT_N_CELLS``/``BAT1_N_CELLS``), if set."""
        for name in ("BAT1_N_CELLS", "BAT_N_CELLS"):
            v = self.params.get(name)
            if v is not None and v >= 1:
                return int(v)
        return None

    def require(self, signal: str, analysis: str) -> F64:
        """The signal ``signal`` or a :class:`MissingSignalError` naming its source and
        ``analysis``."""
        value = getattr(self, signal, None)
        if value is None or not np.any(np.isfinite(value)):
            where = self.sources.get(signal, "no source in this format")
            raise MissingSignalError(
                f"{self.path}: {analysis} needs `{signal}` ({SIGNALS[signal][0]}), which this "
                f"{self.format} log does not carry (expected from {where})")
        return np.asarray(value, dtype=np.float64)

    def require_stream(self, name: str, analysis: str) -> Stream:
        """The native-rate stream ``name`` or a :class:`MissingSignalError`."""
        s = self.streams.get(name)
        if s is None or s.t.size == 0:
            where = self.sources.get(name, "no source in this format")
            raise MissingSignalError(
                f"{self.path}: {analysis} needs `{name}`, which this {self.format} log does not "
                f"carry (expected from {where})")
        return s

    def euler(self) -> F64:
        """``[roll, pitch, yaw]`` (rad, ZYX) from :attr:`attitude`, shape ``(N, 3)``."""
        return quat_to_euler(self.attitude)


# --- shared helpers of the readers ---

def euler_to_quat(roll: F64, pitch: F64, yaw: F64) -> F64:
    """ZYX Euler angles (rad) → quaternions ``[w, x, y, z]`` (body → NED), shape ``(n, 4)``."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ], axis=1)


def quat_to_euler(q: F64) -> F64:
    """Quaternions ``[w, x, y, z]`` → ZYX Euler angles (rad), shape ``(n, 3)``."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def resample(base: F64, stream: Stream) -> F64:
    """``stream`` linearly interpolated at the times ``base``; NaN outside its span."""
    t, v = stream.t, stream.values
    if t.size == 0:
        return np.full((base.size, *v.shape[1:]), np.nan)
    cols = v.reshape(v.shape[0], -1)
    out = np.empty((base.size, cols.shape[1]))
    for k in range(cols.shape[1]):
        out[:, k] = np.interp(base, t, cols[:, k], left=np.nan, right=np.nan)
    return out.reshape((base.size, *v.shape[1:]))


def resample_quat(base: F64, stream: Stream) -> F64:
    """Quaternion stream at ``base``: sign-continuous, interpolated per component, normalised."""
    q = np.array(stream.values, dtype=np.float64)
    for i in range(1, q.shape[0]):  # keep consecutive quaternions in one hemisphere
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    out = resample(base, Stream(stream.t, q))
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(out / norm, dtype=np.float64)


def sorted_stream(t: Any, values: Any, name: str, path: str) -> Stream:
    """A :class:`Stream` from raw times (s) and values, sorted by time, duplicates dropped."""
    tt = np.asarray(t, dtype=np.float64)
    vv = np.asarray(values, dtype=np.float64)
    if tt.shape[0] != vv.shape[0]:
        raise LogError(f"{path}: `{name}` has {vv.shape[0]} values for {tt.shape[0]} times")
    order = np.argsort(tt, kind="stable")
    tt, vv = tt[order], vv[order]
    if tt.size:
        keep = np.concatenate([[True], np.diff(tt) > 0])
        tt, vv = tt[keep], vv[keep]
    return Stream(tt, vv)


#: The signals every flight analysis (replay, hover window) needs.
REQUIRED = ("thrust_command", "attitude", "body_rate", "specific_force", "velocity", "position")

#: What :func:`vdrone.logs.read_log` may be asked to need: ``"flight"`` (every
#: :data:`REQUIRED` signal, else a :class:`MissingSignalError`) or ``"battery"`` (battery
#: voltage; the flight signals a log lacks are NaN and listed in :attr:`FlightLog.missing`).
NEEDS = ("flight", "battery")


def numeric_params(path: str, raw: Mapping[Any, Any]) -> dict[str, float]:
    """The parameters as floats; a parameter that is not a number is a :class:`LogError`."""
    out: dict[str, float] = {}
    for k, v in raw.items():
        try:
            out[str(k)] = float(v)
        except (TypeError, ValueError) as e:
            raise LogError(f"{path}: parameter {k!s} = {v!r} is not a number") from e
    return out


def assemble(path: str, fmt: str, streams: Mapping[str, Stream | None],
             sources: dict[str, str], params: dict[str, float], airframe: int | None,
             actuator_unit: str, warnings: list[str], *, need: str = "flight",
             firmware: str = "") -> FlightLog:
    """Put the native streams of a reader on the thrust set-point's time base.

    ``streams`` maps a :data:`SIGNALS` name to its stream (``None`` if absent); the required ones
    (attitude, body rate, specific force, velocity, position, thrust) raise a
    :class:`MissingSignalError` naming their source when absent, unless ``need`` is
    ``"battery"``: then the time base is the battery voltage's samples and the absent flight
    signals are NaN (listed in :attr:`FlightLog.missing`)."""
    missing = [n for n in REQUIRED if (s := streams.get(n)) is None or s.t.size < 2]
    volt = streams.get("battery_voltage")
    for name in missing:
        if need == "battery":
            break
        raise MissingSignalError(
            f"{path}: the {fmt} log has no `{name}` ({SIGNALS[name][0]}; expected from "
            f"{sources.get(name, '?')}), which every analysis of vdrone.logs needs")
    if missing and (volt is None or volt.t.size < 2):
        raise MissingSignalError(
            f"{path}: the {fmt} log has neither the flight signals ({', '.join(missing)} "
            f"missing) nor `battery_voltage` (expected from "
            f"{sources.get('battery_voltage', '?')})")
    t0 = min(float(s.t[0]) for s in streams.values() if s is not None and s.t.size)
    if missing:
        assert volt is not None
        base = volt.t
    else:
        thrust = streams["thrust_command"]
        assert thrust is not None
        lo = max(float(s.t[0]) for n in REQUIRED if (s := streams[n]) is not None)
        hi = min(float(s.t[-1]) for n in REQUIRED if (s := streams[n]) is not None)
        sel = (thrust.t >= lo) & (thrust.t <= hi)
        if np.count_nonzero(sel) < 2:
            raise LogError(f"{path}: the required signals of the {fmt} log do not overlap in "
                           "time")
        base = thrust.t[sel]
    shifted = {n: Stream(s.t - t0, s.values) for n, s in streams.items()
               if s is not None and s.t.size}
    t = base - t0
    values: dict[str, Any] = {}
    for name in SIGNALS:
        s = shifted.get(name)
        if s is None and name in REQUIRED:
            width = {"attitude": 4, "thrust_command": 0}.get(name, 3)
            values[name] = np.full((t.size, width) if width else t.size, np.nan)
        elif s is None:
            values[name] = None
        elif name == "attitude":
            values[name] = resample_quat(t, s)
        else:
            values[name] = resample(t, s)
    kept = ("battery_voltage", "battery_current", "battery_charge", "specific_force",
            "thrust_command")
    native: dict[str, Stream] = {n: shifted[n] for n in kept if n in shifted}
    log = FlightLog(path=path, format=fmt, t=t, params=params, airframe=airframe,
                    sources=sources, streams=native, warnings=warnings,
                    actuator_unit=actuator_unit, time_origin=t0, firmware=firmware,
                    missing=missing, **values)
    _check_units(log)
    return log


def _check_units(log: FlightLog) -> None:
    """Sanity checks of the units a reader produced (a failure is a reader bug or a foreign
    variant of a format): a broken log is better refused than silently misread."""
    norm = np.linalg.norm(log.specific_force, axis=1)
    f = float(np.median(norm[np.isfinite(norm)])) if np.any(np.isfinite(norm)) else math.nan
    if math.isfinite(f) and not 1.0 < f < 100.0:
        raise LogError(f"{log.path}: specific force median |f| = {f:.3g} (expected m/s², "
                       "≈ 9.8 at rest); unsupported unit variant")
    if log.battery_voltage is not None:
        v = np.nanmedian(log.battery_voltage)
        if math.isfinite(v) and not 0.5 < v < 1000.0:
            raise LogError(f"{log.path}: battery voltage median {v:.3g} (expected volts); "
                           "unsupported unit variant")
