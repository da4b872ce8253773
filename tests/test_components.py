"""Components on synthetic data against closed-form answers: observers, battery, plant."""

from __future__ import annotations

import numpy as np
import pytest

import vdrone

M, G = 2.8, 9.81
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def level_hover_data(n: int, dt: float, lift_loss: float) -> dict[str, np.ndarray]:
    """Level attitude, constant thrust f = m g, constant true lift loss D along Θ = e3 (down):
    m v̇_z = m g − f + D, so v_z = (D/m) t exactly."""
    t = np.arange(n) * dt
    v = np.zeros((n, 3))
    v[:, 2] = lift_loss / M * t
    return {
        "t": t,
        "velocity": v,
        "attitude": np.tile(LEVEL, (n, 1)),
        "body_rate": np.zeros((n, 3)),
        "applied_thrust": np.full(n, M * G),
    }


@pytest.mark.parametrize("gain", [0.5, 1.0, 4.0])
def test_vdo_error_is_exponential(gain: float) -> None:
    """Δf̃(t) = −D e^{−λt} for a constant lift loss D, level attitude, zero initial estimate."""
    d, dt = 3.0, 0.01
    data = level_hover_data(1000, dt, d)
    vdo = vdrone.VDO(gain=gain, mass=M, gravity=G)
    est = vdo.run(data["velocity"], data["attitude"], data["body_rate"],
                  data["applied_thrust"], dt)
    assert est.shape == (1000,) and est.dtype == np.float64
    err = est - d
    np.testing.assert_allclose(err, -d * np.exp(-gain * data["t"]), atol=1e-4 * d)
    assert vdo.lift_loss == est[-1]


def test_vdo_update_equals_run_and_literal_variant_agrees_at_zero_rate() -> None:
    d, dt = 2.0, 0.01
    data = level_hover_data(200, dt, d)
    a = vdrone.VDO()
    per_tick = [a.update(data["velocity"][i], data["attitude"][i], data["body_rate"][i],
                         float(data["applied_thrust"][i]), dt) for i in range(200)]
    b = vdrone.VDO()
    vec = b.run(data["velocity"], data["attitude"], data["body_rate"],
                data["applied_thrust"], np.full(200, dt))
    np.testing.assert_array_equal(per_tick, vec)
    lit = vdrone.VDO(variant="literal")
    np.testing.assert_allclose(lit.run(data["velocity"], data["attitude"], data["body_rate"],
                                       data["applied_thrust"], dt), vec, atol=1e-12)
    a.reset()
    assert a.lift_loss == 0.0


def test_ndo_error_is_exponential_per_axis() -> None:
    """ΔF̃_i(t) = −D_i e^{−l_i t} for a constant force disturbance D (NED)."""
    dt, n = 0.01, 800
    dist = np.array([0.4, -0.3, 2.0])
    gains = np.array([1.0, 2.0, 3.0])
    t = np.arange(n) * dt
    # m v̇ = m g e3 − f e3 + D with f = m g: v = D t / m
    v = np.outer(t, dist) / M
    ndo = vdrone.NDO(gain=gains, mass=M, gravity=G)
    est = ndo.run(v, np.tile(LEVEL, (n, 1)), np.zeros((n, 3)), np.full(n, M * G), dt)
    assert est.shape == (n, 3)
    np.testing.assert_allclose(est - dist, -dist * np.exp(-np.outer(t, gains)), atol=1e-4)
    np.testing.assert_array_equal(ndo.force, est[-1])


def test_smo_converges_to_a_constant_torque_disturbance() -> None:
    """A constant disturbance about x with no applied torque: J ω̇ = d, ω = J⁻¹ d t exactly
    (ω × Jω = 0). The SMO converges in fixed time; its chatter is about J l3 dt."""
    inertia = np.diag([0.045, 0.045, 0.08])
    d = np.array([0.05, 0.0, 0.0])
    dt, n = 0.002, 2000
    t = np.arange(n) * dt
    w = np.outer(t, d / np.diag(inertia))
    smo = vdrone.SMO(inertia=inertia)
    est = smo.run(w, np.zeros((n, 3)), dt)
    assert est.shape == (n, 3)
    tail = est[t > 2.0]
    chatter = 0.045 * 5.0 * dt  # J_xx l3 dt
    assert np.max(np.abs(tail[:, 0] - d[0])) < 5 * chatter
    assert np.max(np.abs(tail[:, 1:])) < 1e-9
    per_tick = vdrone.SMO(inertia=inertia)
    for i in range(50):
        np.testing.assert_array_equal(per_tick.update(w[i], [0.0, 0.0, 0.0], dt), est[i])


def test_battery_discharge_matches_coulomb_counting() -> None:
    bat = vdrone.Battery()
    soc0, q = bat.soc, bat.capacity_ah
    dt = 0.01  # 0.92 A h in all: within the pack (a longer profile stops at the cut-off)
    currents = np.concatenate([np.full(3000, 40.0), np.full(3000, 10.0), np.full(3000, 60.0)])
    out = bat.discharge(currents, dt)
    arrays = {"t", "current", "voltage", "cell_voltage", "soc", "temperature"}
    assert set(out) == {*arrays, "end_reason"}
    assert out["end_reason"] == "completed"
    for k in arrays:
        v = out[k]  # type: ignore[literal-required]
        assert v.shape == currents.shape and v.dtype == np.float64
    expected = soc0 - np.cumsum(currents) * dt / (3600.0 * q)
    np.testing.assert_allclose(out["soc"], expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["t"], np.arange(1, currents.size + 1) * dt)
    # sag: the voltage is lower at high current; the pack warms up
    assert out["voltage"][5999] > out["voltage"][6001]
    assert out["temperature"][-1] > out["temperature"][0]
    assert bat.soc == out["soc"][-1]
    # per-step stepping gives the same state
    b2 = vdrone.Battery()
    for c in currents[:100]:
        b2.step(float(c), dt)
    b3 = vdrone.Battery()
    o3 = b3.discharge(currents[:100], dt)
    assert b2.soc == o3["soc"][-1] and b2.voltage == o3["voltage"][-1]
    assert b2.temperature == o3["temperature"][-1]


def test_battery_power_profile_stops_at_cutoff() -> None:
    bat = vdrone.Battery({"battery": {"soc0": 0.2}})
    out = bat.discharge_power(np.full(100_000, 600.0), 0.1)
    assert 0 < out["t"].size < 100_000
    assert out["end_reason"] == "cutoff"
    # it stopped because the next step would start below the 3.0 V cut-off
    assert out["cell_voltage"][-1] < 3.05
    assert np.all(np.diff(out["soc"]) < 0)


def test_plant_free_fall() -> None:
    """Rotors stopped: p = p0 + ½ g t² e3, v = g t e3, attitude and body rate unchanged."""
    plant = vdrone.Plant()
    p0 = np.array([1.0, -2.0, -10.0])
    plant.set_state(position=p0, rotor_speeds=np.zeros(8))
    dt, n = 0.001, 1500
    out = plant.run_rotor_speeds(np.zeros((n, 8)), dt)
    t = out["t"]
    np.testing.assert_allclose(t, np.arange(1, n + 1) * dt, rtol=1e-12)
    expected = p0 + np.outer(0.5 * G * t**2, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(out["position"], expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["velocity"][:, 2], G * t, rtol=1e-12)
    np.testing.assert_array_equal(out["attitude"], np.tile(LEVEL, (n, 1)))
    np.testing.assert_array_equal(out["body_rate"], 0.0)
    np.testing.assert_array_equal(out["rotor_speed"], 0.0)
    np.testing.assert_array_equal(plant.position, out["position"][-1])
    assert plant.time == pytest.approx(n * dt)


def test_plant_hover_with_rotor_speeds_and_with_esc_commands() -> None:
    plant = vdrone.Plant()
    p0 = np.array([0.0, 0.0, -2.0])
    commands = plant.set_hover(p0)
    speeds = plant.hover_speeds()
    assert speeds.shape == (8,) and commands.shape == (8,)
    out = plant.run_rotor_speeds(np.tile(speeds, (2000, 1)), 0.001)
    np.testing.assert_allclose(out["position"], np.tile(p0, (2000, 1)), atol=1e-9)
    np.testing.assert_allclose(out["collective_thrust"], M * G, rtol=1e-12)
    # through ESCs and the battery: the hover commands hold it too (the sag is slow)
    esc = vdrone.Plant()
    u = esc.set_hover(p0)
    for _ in range(500):
        step = esc.step(u, 0.001)
    assert step["status"] == "nominal"
    # the RC branch charges: the bus voltage sags and the open-loop ESCs lose thrust
    assert step["collective_thrust"] < M * G
    assert step["collective_thrust"] == pytest.approx(M * G, rel=1e-2)
    np.testing.assert_allclose(esc.position, p0, atol=1e-2)
    assert esc.soc < 0.95


# --------------------------------------------------------------------------- the comparators

HOVER = {"position": [0.0, 0.0, -2.0], "velocity": [0.0, 0.0, 0.0], "attitude": LEVEL,
         "body_rate": [0.0, 0.0, 0.0], "position_ref": [0.0, 0.0, -2.0], "dt": 0.01}
MEASURED = {"acceleration": [0.0, 0.0, 0.0], "bus_voltage": 21.0, "current": 20.0}


@pytest.mark.parametrize(
    ("controller", "needs"),
    [("px4-hover", "acceleration"), ("px4-battery", "bus_voltage"), ("px4", "bus_voltage"),
     ("ardupilot-battery", "bus_voltage"), ("ardupilot", "bus_voltage")],
)
def test_comparators_tick_with_their_measurements(controller: str, needs: str) -> None:
    ctrl = vdrone.CascadeController(controller=controller)
    with pytest.raises(vdrone.InputError, match=needs):
        ctrl.translational_tick(**HOVER)
    out = ctrl.translational_tick(**HOVER, **MEASURED)
    assert np.isfinite(out["thrust"]) and out["thrust"] > 0
    hover = controller in ("px4-hover", "px4")
    battery = controller != "px4-hover"
    assert (out["hover_thrust"] is not None) == hover
    assert (out["compensation"] is not None) == battery
    rot = ctrl.rotational_tick(LEVEL, [0.0, 0.0, 0.0], 0.002)
    assert rot["commands"].shape == (8,)
    if battery:
        assert rot["thrust_scale"] == out["compensation"]["scale"]


def test_px4_battery_scale_follows_the_compensated_cell_voltage() -> None:
    """First sample: R̂ is the configured R, V_cell = V/n + R I unfiltered, scale =
    clamp(V_charged / max(V_cell, V_empty), 1, max_scale) — at a sagged pack the scale grows."""
    cfg = vdrone.preset()
    r = cfg["controller.resistance.resistance"]
    n = cfg["controller.resistance.cells"]
    px4 = cfg["controller.px4_scaling"]
    ctrl = vdrone.CascadeController(cfg, controller="px4-battery")
    out = ctrl.translational_tick(**HOVER, **MEASURED)["compensation"]
    cell = MEASURED["bus_voltage"] / n + r * MEASURED["current"]
    expected = min(max(px4["charged_cell_voltage"] / max(cell, px4["empty_cell_voltage"]), 1.0),
                   px4["max_scale"])
    assert out["filtered"] == pytest.approx(cell, rel=1e-12)
    assert out["scale"] == pytest.approx(expected, rel=1e-12)
    assert out["scale"] > 1.1
    # a fresh controller at the charged voltage and no current does not scale
    full = vdrone.CascadeController(cfg, controller="px4-battery").translational_tick(
        **HOVER, **{**MEASURED, "bus_voltage": px4["charged_cell_voltage"] * n, "current": 0.0})
    assert full["compensation"]["scale"] == pytest.approx(1.0, abs=1e-12)


def test_ardupilot_lift_compensation_follows_the_thrust_curve() -> None:
    """First sample: v = clamp(V + I R n, max(V_min, 0.6 V_max), V_max)/V_max,
    scale = 1/(v (1 − e) + e v²)."""
    cfg = vdrone.preset()
    r = cfg["controller.resistance.resistance"]
    n = cfg["controller.resistance.cells"]
    ap = cfg["controller.ardupilot_lift"]
    out = vdrone.CascadeController(cfg, controller="ardupilot-battery").translational_tick(
        **HOVER, **MEASURED)["compensation"]
    floor = max(ap["min_voltage"], 0.6 * ap["max_voltage"])
    v = min(max(MEASURED["bus_voltage"] + MEASURED["current"] * r * n, floor),
            ap["max_voltage"]) / ap["max_voltage"]
    e = ap["thrust_expo"]
    assert out["filtered"] == pytest.approx(v, rel=1e-12)
    assert out["scale"] == pytest.approx(1 / (v * (1 - e) + e * v * v), rel=1e-12)
    assert out["scale"] > 1


def test_hover_thrust_estimate_sets_the_effective_mass() -> None:
    cfg = vdrone.preset()
    ctrl = vdrone.CascadeController(cfg, controller="px4-hover")
    hte = vdrone.HoverThrustEstimator(cfg)
    for i in range(5):  # a moving state: the stale-state check rejects a repeated one
        out = ctrl.translational_tick(**{**HOVER, "position": [0.0, 0.0, -2.0 + 1e-3 * i]},
                                      **MEASURED)
    h = out["hover_thrust"]
    assert 0.1 <= h["estimate"] <= 0.9 and isinstance(h["accepted"], bool)
    assert out["effective_mass"] == pytest.approx(
        h["estimate"] * hte.thrust_max / cfg["vehicle.gravity"], rel=1e-12)


def hover_thrust_reference(
    cfg: vdrone.Config, thrust_max: float, thrust: np.ndarray, a_up: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """PX4's ZeroOrderHoverThrustEkf written out (zero_order_hover_thrust_ekf.cpp; the binding
    passes zero speeds, so the measurement-noise scale is 1)."""
    hp = cfg["controller.hover_thrust_estimator"]
    g = cfg["vehicle.gravity"]
    x = min(max(cfg["vehicle.mass"] * g / thrust_max, hp["min"]), hp["max"])
    p, r = hp["initial_std"] ** 2, hp["acceleration_noise"] ** 2
    q = hp["process_noise"] ** 2
    res_lpf = ratio_lpf = 0.0
    est, acc = np.empty(thrust.size), np.zeros(thrust.size, bool)
    for i, (f, a) in enumerate(zip(thrust, a_up, strict=True)):
        p += q * dt * dt
        h = -g * f / x**2
        s = max(h * p * h + r, r)
        nu = a - (g * f / x - g)
        k = p * h / s
        ratio = nu * nu / (hp["gate"] ** 2 * s)
        residual = nu
        if ratio < 1.0:
            x = min(max(x + k * nu, hp["min"]), hp["max"])
            p = min(max((1 - k * h) * p, 1e-10), 1.0)
            residual = a - (g * f / x - g)
            acc[i] = True
        elif abs(ratio_lpf) > hp["offset_ratio"]:
            p += 1e3 * q * dt
        alpha = dt / (hp["bias_time_constant"] + dt)
        res_lpf = (1 - alpha) * res_lpf + alpha * residual
        ratio_lpf = (1 - alpha) * ratio_lpf + alpha * min(max(np.sign(nu) * ratio, -1.0), 1.0)
        alpha = dt / (hp["noise_time_constant"] + dt)
        r = min(max((1 - alpha) * r + alpha * ((residual - res_lpf) ** 2 + h * p * h),
                    hp["noise_variance_min"]), hp["noise_variance_max"])
        est[i] = x
    return est, acc


def test_hover_thrust_estimator_matches_its_equations_and_converges() -> None:
    cfg = vdrone.preset()
    hte = vdrone.HoverThrustEstimator(cfg)
    n, dt = 3000, 0.01
    rng = np.random.default_rng(7)
    true_th = 0.3
    thrust = 0.3 + 0.05 * np.sin(np.arange(n) * dt)
    g = cfg["vehicle.gravity"]
    a_up = g * thrust / true_th - g + rng.normal(0.0, 0.3, n)
    a_up[1500] = 50.0  # an outlier the 3σ gate rejects
    out = hte.run(thrust, a_up, dt)
    est, acc = hover_thrust_reference(cfg, hte.thrust_max, thrust, a_up, dt)
    np.testing.assert_allclose(out["estimate"], est, rtol=1e-12)
    np.testing.assert_array_equal(out["accepted"], acc)
    assert not out["accepted"][1500]
    assert abs(out["estimate"][-1] - true_th) < 0.01
    assert hte.estimate == out["estimate"][-1]
    hte.reset()
    step = hte.update(float(thrust[0]), float(a_up[0]), dt)
    assert step["estimate"] == out["estimate"][0]
    with pytest.raises(vdrone.InputError, match="up_acceleration"):
        hte.run(thrust, a_up[:10], dt)
