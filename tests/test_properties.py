"""Property tests (hypothesis) of the laws that hold under random input, through the wheel
(issue 6): the VDO error bound, allocation of feasible wrenches, the unit quaternion, the
battery's SoC and voltage range."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import vdrone
from vdrone.logs._flightlog import euler_to_quat

M, G = 2.8, 9.81
CONFIG = json.loads(vdrone._vdrone.preset_json("paper"))
OCV_FULL = max(v for _, v in CONFIG["battery"]["ocv_table"])
CUTOFF = CONFIG["battery"]["cutoff_cell_voltage"]

small = settings(max_examples=15, deadline=None)


def thrust_axis(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Θ = R e3."""
    return np.stack([
        np.cos(psi) * np.sin(theta) * np.cos(phi) + np.sin(psi) * np.sin(phi),
        np.sin(psi) * np.sin(theta) * np.cos(phi) - np.cos(psi) * np.sin(phi),
        np.cos(theta) * np.cos(phi),
    ], axis=-1)


@small
@given(
    a0=st.floats(0.0, 5.0), a1=st.floats(0.0, 1.0), w1=st.floats(0.1, 2.0),
    amp=st.tuples(st.floats(0.0, 0.35), st.floats(0.0, 0.35)),
    freq=st.tuples(st.floats(0.2, 1.5), st.floats(0.2, 1.5)),
    yaw_rate=st.floats(-0.5, 0.5), gain=st.floats(0.5, 4.0),
    v0=st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-1.0, 1.0)),
)
def test_vdo_error_bound(a0: float, a1: float, w1: float, amp: tuple[float, float],
                         freq: tuple[float, float], yaw_rate: float, gain: float,
                         v0: tuple[float, float, float]) -> None:
    """|Δf̂ − Δf| ≤ sup|Δḟ|/λ after the transient, for Δf = a0 + a1 sin(w1 t) under a random
    roll/pitch/yaw trajectory (the truth integrated on a 20× finer grid)."""
    dt, duration, sub = 0.01, 12.0, 20
    h = dt / sub
    tf = np.arange(round(duration / h) + 1) * h
    phi = amp[0] * np.sin(freq[0] * tf + 0.3)
    theta = amp[1] * np.sin(freq[1] * tf + 1.1)
    psi = yaw_rate * tf
    dphi = amp[0] * freq[0] * np.cos(freq[0] * tf + 0.3)
    dtheta = amp[1] * freq[1] * np.cos(freq[1] * tf + 1.1)
    dpsi = np.full_like(tf, yaw_rate)
    axis = thrust_axis(phi, theta, psi)
    lift = a0 + a1 * np.sin(w1 * tf)
    thrust = M * G  # held constant, so holding it per interval is exact
    acc = axis * ((lift - thrust) / M)[:, None] + np.array([0.0, 0.0, G])
    # v(t) = v0 + ∫ a dt (the acceleration depends on t only): cumulative trapezoid
    v = np.vstack([np.zeros(3), np.cumsum((acc[1:] + acc[:-1]) * h / 2, axis=0)]) + np.array(v0)
    # ω = C⁻¹(η) η̇ (body rates of the ZYX trajectory)
    rate = np.stack([
        dphi - dpsi * np.sin(theta),
        dtheta * np.cos(phi) + dpsi * np.sin(phi) * np.cos(theta),
        -dtheta * np.sin(phi) + dpsi * np.cos(phi) * np.cos(theta),
    ], axis=-1)
    k = slice(None, None, sub)
    q = euler_to_quat(phi, theta, psi)[k]
    vdo = vdrone.VDO(gain=gain, mass=M, gravity=G)
    est = vdo.run(v[k], q, rate[k], np.full(q.shape[0], thrust), dt)
    t = tf[k]
    err = np.abs(est - lift[k])
    bound = 1.01 * a1 * w1 / gain + 3e-3 + 2.0 * (a0 + a1) * np.exp(-gain * t)
    after = t > 8.0 / gain
    assert np.all(np.isfinite(est))
    assert np.all(err[after] <= bound[after]), float(np.max(err[after] - bound[after]))


allocator = vdrone.Allocator()
B = allocator.effectiveness
B_PINV = np.linalg.pinv(B)
T_MIN, T_MAX = allocator.thrust_limits


@settings(max_examples=200, deadline=None)
@given(
    f=st.floats(1.0, 110.0),
    tau=st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-0.3, 0.3)),
)
def test_allocation_reproduces_any_feasible_wrench(f: float,
                                                   tau: tuple[float, float, float]) -> None:
    """A wrench whose minimum-norm rotor thrusts lie within [T_min, T_max] is allocated exactly,
    with no saturation; any other stays within the rotor range."""
    w = np.array([f, *tau])
    out = allocator.allocate(f, tau)
    thrusts = out["thrusts"]
    assert np.all(thrusts >= T_MIN - 1e-12) and np.all(thrusts <= T_MAX + 1e-12)
    assert np.all(np.isfinite(out["commands"]))
    ideal = B_PINV @ w
    if np.all(ideal >= T_MIN + 1e-9) and np.all(ideal <= T_MAX - 1e-9):
        assert not any(out["saturation"].values())
        np.testing.assert_allclose(B @ thrusts, w, atol=1e-9)
        assert out["collective"] == np.float64(out["collective"])
        np.testing.assert_allclose(out["torque"], tau, atol=1e-9)


@settings(max_examples=20, deadline=None)
@given(
    speeds=st.lists(st.lists(st.floats(0.0, 1100.0), min_size=8, max_size=8),
                    min_size=1, max_size=6),
    hold=st.integers(100, 1500),
)
def test_quaternion_stays_unit_over_long_random_flights(speeds: list[list[float]],
                                                        hold: int) -> None:
    """Open-loop random rotor speeds: the body tumbles, the quaternion keeps unit norm."""
    plant = vdrone.Plant()
    plant.set_state(position=[0.0, 0.0, -1000.0], rotor_speeds=np.zeros(8))
    profile = np.repeat(np.array(speeds), hold, axis=0)
    out = plant.run_rotor_speeds(profile, 0.001)
    norms = np.linalg.norm(out["attitude"], axis=1)
    assert np.all(np.abs(norms - 1.0) < 1e-12)


@settings(max_examples=30, deadline=None)
@given(
    currents=st.lists(st.floats(0.0, 150.0), min_size=1, max_size=300),
    dt=st.floats(1e-3, 1.0), soc0=st.floats(0.05, 1.0),
)
def test_battery_soc_monotone_and_voltage_within_cutoff_and_full_ocv(
        currents: list[float], dt: float, soc0: float) -> None:
    bat = vdrone.Battery({"battery": {"soc0": soc0}})
    out = bat.discharge(np.array(currents), dt)
    soc = np.concatenate([[soc0], out["soc"]])
    assert np.all(np.diff(soc) <= 0.0)
    cut = np.flatnonzero(out["cell_voltage"] < CUTOFF)
    end = cut[0] if cut.size else len(currents)  # the flight ends at cut-off
    cell = out["cell_voltage"][:end]
    assert np.all(cell >= CUTOFF) and np.all(cell <= OCV_FULL + 1e-12)
    assert np.all(out["voltage"][:end] <= CONFIG["battery"]["cells"] * OCV_FULL + 1e-12)


def _leaves(node: object, path: str = "") -> list[tuple[str, object]]:
    if isinstance(node, dict):
        return [leaf for k, v in node.items() for leaf in _leaves(v, f"{path}.{k}" if path else k)]
    return [(path, node)]


LEAVES = _leaves(CONFIG)
NUMERIC = [p for p, v in LEAVES if isinstance(v, int | float) and not isinstance(v, bool)]


@settings(max_examples=80, deadline=None)
@given(
    path=st.sampled_from([p for p, _ in LEAVES]),
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**20), 10**20),
        st.text(max_size=4), st.booleans(), st.none(),
        st.lists(st.floats(-1e3, 1e3), max_size=4),
    ),
)
def test_any_config_value_is_accepted_or_a_config_error(path: str, value: object) -> None:
    """Whatever a key is set to, the config is accepted or rejected with a one-line ConfigError
    (never another exception, never a panic)."""
    cfg = vdrone.preset()
    cfg[path] = value
    try:
        vdrone.Battery(cfg)
    except vdrone.ConfigError as e:
        assert "\n" not in str(e)


@settings(max_examples=40, deadline=None)
@given(path=st.sampled_from(NUMERIC), value=st.text(max_size=4))
def test_a_string_for_a_number_is_a_config_type_error_naming_the_key(path: str,
                                                                     value: str) -> None:
    cfg = vdrone.preset()
    cfg[path] = value
    try:
        vdrone.Plant(cfg)
    except vdrone.ConfigTypeError as e:
        assert f"`{path}`" in str(e) and isinstance(e, TypeError)
    else:
        raise AssertionError(f"{path} = {value!r} was accepted")
