"""Independent replays of the upstream flight-stack equations, and the checks of the wheel's ports
against them (``results.json["upstream"]``, the report's "Upstream replays" table).

Every replay here is written from the facts of issue 13 §1 and the module docs of
``crates/vd-core/src/compensation/*.rs`` (which cite the upstream files), not by calling the port:

* :func:`hte_replay` — PX4 ``ZeroOrderHoverThrustEkf``
  (PX4-Autopilot ``src/modules/mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.cpp``,
  defaults of ``hover_thrust_estimator_params.c``);
* :func:`px4_scale_replay` and :func:`px4_output_replay` — PX4 battery scaling
  (``src/lib/battery/battery.cpp`` ``Battery::computeScale``; the scale multiplies the normalised
  thrust before the thrust model ``THR_MDL_FAC`` is inverted);
* :func:`ardupilot_output_replay` — ArduPilot ``AP_MotorsMulticopter``
  (``update_lift_max_from_batt_voltage``, ``get_compensation_gain``,
  ``apply_thrust_curve_and_volt_scaling``);
* :func:`throttle_hover_replay` — ArduPilot ``AP_MotorsMulticopter::update_throttle_hover``
  (``MOT_THST_HOVER`` learning: ``th ← clamp(th + dt/(dt + 10 s) (throttle − th), 0.125, 0.6875)``,
  ``AP_MOTORS_THST_HOVER_TC`` = 10 s, ``AP_MOTORS_THST_HOVER_MIN/MAX`` = 0.125/0.6875, in
  ``AP_MotorsMulticopter.h``).

:func:`checks` runs each port (``vdrone.HoverThrustEstimator``, ``vdrone.CascadeController`` with a
bus voltage) on a short open-loop input and returns one ``{"check", "port", "replay",
"tolerance", "passed", ...}`` per comparator. ``passed`` is ``|port − replay| ≤ tolerance`` with
the tolerance's meaning stated in ``"tolerance_kind"`` (relative or absolute).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import _vdrone
from ..config import Config, preset

__all__ = [
    "HteParams", "ardupilot_output_replay", "checks", "hte_replay", "hte_step_time",
    "px4_output_replay", "px4_scale_replay", "throttle_hover_replay",
]

#: Standard gravity used by the replays (m/s²), as the ``paper`` preset's ``vehicle.gravity``.
G = 9.80665


@dataclass(frozen=True)
class HteParams:
    """PX4 ``HTE_*`` defaults (``hover_thrust_estimator_params.c``) and the filter's constants
    (``zero_order_hover_thrust_ekf.hpp``)."""

    #: ``HTE_HT_NOISE`` (1/s): process noise 1σ of the hover thrust; ``q = σ²``.
    process_noise: float = 0.0036
    #: ``HTE_HT_ERR_INIT`` (dimensionless): initial 1σ of the hover thrust.
    initial_std: float = 0.1
    #: Initial accelerometer-noise variance ((m/s²)², ``resetAccelNoise``).
    acc_var_init: float = 5.0
    #: ``HTE_ACC_GATE`` (σ).
    gate: float = 3.0
    #: Accelerometer-noise learning time constant (s).
    noise_tau: float = 2.0
    #: Residual-bias and signed-test-ratio low-pass time constant (s).
    bias_tau: float = 1.0
    #: Bounds of the learnt accelerometer variance ((m/s²)²).
    acc_var_bounds: tuple[float, float] = (1.0, 400.0)
    #: |low-passed signed test ratio| above which the state variance is bumped.
    offset_ratio: float = 0.2
    #: Bounds of the hover thrust (dimensionless).
    hover_bounds: tuple[float, float] = (0.1, 0.9)
    #: Bounds of the state variance.
    var_bounds: tuple[float, float] = (1e-10, 1.0)


def hte_replay(thrust: npt.ArrayLike, up_acceleration: npt.ArrayLike, dt: float, hover0: float,
               params: HteParams | None = None, gravity: float = G) -> npt.NDArray[np.float64]:
    """PX4's zero-order hover-thrust EKF over samples of the normalised vertical thrust
    ``thrust`` and the measured upward acceleration (m/s²), every ``dt`` s, started at ``hover0``.
    Returns the estimate after each sample. At zero speed (the noise scale of
    ``MulticopterHoverThrustEstimator`` is 1)."""
    p = params or HteParams()
    q = p.process_noise ** 2
    x, var = hover0, p.initial_std ** 2
    acc_var, bias, ratio_lp = p.acc_var_init, 0.0, 0.0
    a_b = dt / (p.bias_tau + dt)
    a_n = dt / (p.noise_tau + dt)
    out = np.empty(len(np.asarray(thrust)))
    for k, (t, a) in enumerate(zip(np.asarray(thrust, float), np.asarray(up_acceleration, float),
                                   strict=True)):
        var += q * dt * dt                                 # predict: P += q dt²
        h = -gravity * t / (x * x)                         # ∂(g T/x − g)/∂x
        nu = a - (gravity * t / x - gravity)
        s = max(h * var * h + acc_var, acc_var)
        k_gain = var * h / s
        test = nu * nu / (p.gate ** 2 * s)
        if test < 1.0:
            x = min(max(x + k_gain * nu, p.hover_bounds[0]), p.hover_bounds[1])
            var = min(max((1.0 - k_gain * h) * var, p.var_bounds[0]), p.var_bounds[1])
            resid = a - (gravity * t / x - gravity)
        else:
            resid = nu
            if abs(ratio_lp) > p.offset_ratio:
                var += 1e3 * q * dt                        # bumpStateVariance
        bias = (1 - a_b) * bias + a_b * resid
        ratio_lp = (1 - a_b) * ratio_lp + a_b * min(max(math.copysign(test, nu), -1.0), 1.0)
        h = -gravity * t / (x * x)
        acc_var = min(max((1 - a_n) * acc_var + a_n * ((resid - bias) ** 2 + h * var * h),
                          p.acc_var_bounds[0]), p.acc_var_bounds[1])
        out[k] = x
    return out


def hte_step_time(estimate: npt.ArrayLike, dt: float, start: int, before: float,
                  after: float) -> float:
    """Time (s) from sample ``start`` until ``estimate`` first covers 63.2 % of the step from
    ``before`` to ``after`` (inf if never)."""
    e = np.asarray(estimate, float)[start:]
    target = before + (1 - math.exp(-1)) * (after - before)
    hit = np.nonzero((e - target) * math.copysign(1.0, after - before) >= 0)[0]
    return float((hit[0] + 1) * dt) if hit.size else math.inf


def px4_scale_replay(cell_voltage: float, charged: float = 4.2, empty: float = 3.6,
                     max_scale: float = 1.3) -> float:
    """PX4's battery scale for a settled (low-passed) compensated cell voltage (V):
    ``clamp(V_charged / max(V_cell, V_empty), 1, s_max)``."""
    return min(max(charged / max(cell_voltage, empty), 1.0), max_scale)


def px4_output_replay(x: float, scale: float, fac: float) -> float:
    """Actuator output after PX4's scaling: ``r⁻¹(s r(x))`` with ``r(x) = fac x² + (1 − fac) x``
    (``THR_MDL_FAC`` = ``fac``)."""
    y = scale * (fac * x * x + (1 - fac) * x)
    if fac == 0:
        return y
    b = 1 - fac
    return (-b + math.sqrt(b * b + 4 * fac * y)) / (2 * fac)


def ardupilot_output_replay(x: float, v: float, expo: float = 0.65) -> float:
    """ArduPilot's actuator output for the nominal command ``x`` at the filtered resting-voltage
    ratio ``v``: the thrust ``t = curve(x)`` times ``1/lift_max``, then
    ``curve⁻¹(lift_max t)/v``, with ``curve(x) = (1 − e) x + e x²`` and
    ``lift_max = v (1 − e) + e v²``, clamped to [0, 1]."""
    lift_max = v * (1 - expo) + expo * v * v
    t = ((1 - expo) * x + expo * x * x) / lift_max
    y = lift_max * t
    if expo == 0:
        inv = y
    else:
        b = 1 - expo
        inv = (-b + math.sqrt(b * b + 4 * expo * y)) / (2 * expo)
    return min(max(inv / v, 0.0), 1.0)


def throttle_hover_replay(throttle: npt.ArrayLike, dt: float, hover0: float = 0.35,
                          tc: float = 10.0, bounds: tuple[float, float] = (0.125, 0.6875)
                          ) -> npt.NDArray[np.float64]:
    """ArduPilot's ``MOT_THST_HOVER`` learning over throttle samples every ``dt`` s."""
    th, out = hover0, []
    for u in np.asarray(throttle, float):
        th = min(max(th + dt / (dt + tc) * (u - th), bounds[0]), bounds[1])
        out.append(th)
    return np.asarray(out)


# --- the checks ---------------------------------------------------------------------------------

_LEVEL = [1.0, 0.0, 0.0, 0.0]
_ZERO = [0.0, 0.0, 0.0]


def _check(name: str, port: float, replay: float, tolerance: float, kind: str = "relative",
           **extra: Any) -> dict[str, Any]:
    err = abs(port - replay) / abs(replay) if kind == "relative" and replay else abs(port - replay)
    passed = bool(math.isfinite(port) and math.isfinite(replay) and err <= tolerance)
    return {"comparator": name.split(":")[0].split(",")[0], "check": name, "port": float(port),
            "replay": float(replay), "tolerance": tolerance, "tolerance_kind": kind,
            "error": float(err), "passed": passed, **extra}


def hte_check(settle_s: float = 20.0, after_s: float = 40.0, dt: float = 0.01,
              config: Config | None = None) -> dict[str, Any]:
    """Settled at hover for ``settle_s``, then an open-loop 10 % hover-thrust step (the thrust is
    held, the vehicle's true hover thrust rises by 10 %): the 63 % time of the port against the
    replay's (tolerance 20 %)."""
    cfg = config or preset("paper")
    hte = _vdrone.HoverThrustEstimator(cfg.to_json())
    h0 = float(hte.estimate)
    n0, n1 = round(settle_s / dt), round(after_s / dt)
    thrust = np.full(n0 + n1, h0)
    gravity = float(cfg["vehicle.gravity"])
    up = np.concatenate([np.zeros(n0), np.full(n1, gravity / 1.1 - gravity)])
    port = np.asarray(hte.run(thrust, up, dt)["estimate"])
    replay = hte_replay(thrust, up, dt, h0, gravity=gravity)
    tp = hte_step_time(port, dt, n0, h0, 1.1 * h0)
    tr = hte_step_time(replay, dt, n0, h0, 1.1 * h0)
    return _check("px4-hover: 63 % time of an open-loop 10 % hover-thrust step (s)", tp, tr, 0.2,
                  settle_s=settle_s, port_final=float(port[-1]), replay_final=float(replay[-1]))


def _hover_commands(cfg: Config, controller: str, voltage: float, seconds: float = 8.0
                    ) -> tuple[npt.NDArray[np.float64], dict[str, Any]]:
    """ESC commands of ``controller`` holding a level hover at the reference (open loop, no
    plant), with the bus voltage ``voltage`` (V) and zero current for ``seconds``: returns the
    last rotational tick's commands and the last translational tick's ``compensation``."""
    cfg = cfg.copy()
    cfg["controller.stale_state.enabled"] = False  # the open-loop state is constant on purpose
    c = _vdrone.CascadeController(cfg.to_json(), controller=controller)
    comp: dict[str, Any] = {}
    cmds = np.zeros(8)
    for _ in range(round(seconds * 100)):
        out = c.translational_tick(_ZERO, _ZERO, _LEVEL, _ZERO, _ZERO, 0.01,
                                   acceleration=_ZERO, bus_voltage=voltage, current=0.0)
        comp = out.get("compensation") or {}
        for _ in range(5):
            r = c.rotational_tick(_LEVEL, _ZERO, 0.002, bus_voltage=voltage)
        cmds = np.asarray(r["commands"])
    return cmds, comp


def px4_scaling_checks(config: Config | None = None, fraction: float = 0.89
                       ) -> list[dict[str, Any]]:
    """``px4-battery`` at ``fraction`` of the reference voltage against its own commands at the
    reference voltage, for ``THR_MDL_FAC`` 0 (PX4 default) and 1 (this plant): the mean command
    ratio of the port against the replay's ``r⁻¹(s r(u))/u`` (tolerance 0.1 %), and the scale."""
    base = config or preset("paper")
    cells = int(base["battery.cells"])
    v_ref = 4.2 * cells
    out = []
    for fac in (0.0, 1.0):
        cfg = base.copy()
        cfg["controller.px4_scaling.thrust_model_factor"] = fac
        u, _ = _hover_commands(cfg, "px4-battery", v_ref)
        x, comp = _hover_commands(cfg, "px4-battery", fraction * v_ref)
        s = px4_scale_replay(fraction * 4.2,
                             float(cfg["controller.px4_scaling.charged_cell_voltage"]),
                             float(cfg["controller.px4_scaling.empty_cell_voltage"]),
                             float(cfg["controller.px4_scaling.max_scale"]))
        replay = float(np.mean([px4_output_replay(ui, s, fac) / ui for ui in u]))
        out.append(_check(
            f"px4-battery, THR_MDL_FAC = {fac:g}: motor-command ratio at V = {fraction:g} V_ref",
            float(np.mean(x / u)), replay, 1e-3, thrust_model_factor=fac,
            port_scale=float(comp.get("scale", math.nan)), replay_scale=s))
    # the V_empty floor: far below V_empty the scale stops at V_charged / V_empty
    cfg = base.copy()
    _, comp = _hover_commands(cfg, "px4-battery", 0.75 * v_ref)
    out.append(_check("px4-battery: scale with the V_empty floor at V = 0.75 V_ref",
                      float(comp.get("scale", math.nan)),
                      px4_scale_replay(0.75 * 4.2,
                                       float(cfg["controller.px4_scaling.charged_cell_voltage"]),
                                       float(cfg["controller.px4_scaling.empty_cell_voltage"]),
                                       float(cfg["controller.px4_scaling.max_scale"])), 1e-3))
    return out


def ardupilot_lift_check(config: Config | None = None, fraction: float = 0.89
                         ) -> list[dict[str, Any]]:
    """``ardupilot-battery`` at the reference voltage and at ``fraction`` of it (zero current, so
    the resting voltage is the bus voltage): the rotor speed ``∝ u V`` must be held to 0.1 %
    (the check compares the port's speed ratio with the replay's, 1), and the port's command
    ratio with the replay's ``x(v)/x(1)``."""
    cfg = config or preset("paper")
    v_max = float(cfg["controller.ardupilot_lift.max_voltage"])
    expo = float(cfg["controller.ardupilot_lift.thrust_expo"])
    v_ref = 4.2 * int(cfg["battery.cells"])
    u1, _ = _hover_commands(cfg, "ardupilot-battery", v_ref)
    u2, _ = _hover_commands(cfg, "ardupilot-battery", fraction * v_ref)
    speed_ratio = float(np.mean(u2 * fraction * v_ref / (u1 * v_ref)))
    r1, r2 = min(v_ref / v_max, 1.0), min(fraction * v_ref / v_max, 1.0)
    # the nominal command the port scales: invert the replay at v_ref
    nominal = [ui * r1 for ui in u1]  # x(1) = u/v ⇒ u = x v (for any expo, below the clamp)
    replay = float(np.mean([ardupilot_output_replay(n, r2, expo) / ardupilot_output_replay(
        n, r1, expo) for n in nominal]))
    return [
        _check(f"ardupilot-battery: rotor speed ratio across V → {fraction:g} V (held)",
               speed_ratio, 1.0, 1e-3),
        _check(f"ardupilot-battery: motor-command ratio at V = {fraction:g} V_ref",
               float(np.mean(u2 / u1)), replay, 1e-3),
    ]


def checks(config: Config | None = None) -> list[dict[str, Any]]:
    """Every upstream-replay check (short open-loop inputs, < 1 s of compute)."""
    out = [hte_check(config=config)]
    out += px4_scaling_checks(config)
    out += ardupilot_lift_check(config)
    return out
