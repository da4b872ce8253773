"""Bad inputs raise ValueError or TypeError naming the argument; none reaches Rust as a panic."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vdrone

NAN, INF = math.nan, math.inf
Q = [1.0, 0.0, 0.0, 0.0]
Z3 = [0.0, 0.0, 0.0]


def raises(exc: type[Exception], match: str, fn: Callable[[], Any]) -> None:
    with pytest.raises(exc, match=match):
        fn()


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"duration": 0.0}, ValueError, "duration"),
        ({"duration": -5.0}, ValueError, "duration"),
        ({"duration": NAN}, ValueError, "duration"),
        ({"duration": INF}, ValueError, "duration"),
        ({"duration": "10"}, TypeError, "duration"),
        ({"period": 0.0}, ValueError, "period"),
        ({"seed": -1}, ValueError, "seed"),
        ({"seed": 1.5}, TypeError, "seed"),
        ({"controller": "lqr"}, ValueError, "controller"),
        ({"controller": 3}, TypeError, "controller"),
        ({"mcap": 3}, TypeError, "mcap"),
    ],
)
def test_simulate_arguments(kwargs: dict[str, Any], exc: type[Exception], match: str) -> None:
    raises(exc, match, lambda: vdrone.simulate(**{"duration": 1.0, **kwargs}))


@pytest.mark.parametrize(
    ("config", "exc", "match"),
    [
        ({"scenario": {"durration": 5.0}}, ValueError, "durration"),
        ({"nonsense": 1}, ValueError, "nonsense"),
        ({"battery": {"capacity_ah": -1.0}}, ValueError, "battery.capacity_ah"),
        ({"battery": {"capacity_ah": NAN}}, ValueError, "battery.capacity_ah"),
        ({"controller": {"smo": {"l1": -5.0}}}, ValueError, "controller.smo.l1"),
        ({"controller": {"vdo": {"gain": 0.0}}}, ValueError, "controller.vdo.gain"),
        ({"run": {"rotational_hz": 300}}, ValueError, "run.rotational_hz"),
        ({"scenario": {"kind": "loop"}}, ValueError, "scenario.kind"),
        ({"scenario": {"duration": "long"}}, TypeError, "scenario.duration"),
        ({"vehicle": {"mass": [1.0]}}, TypeError, "vehicle.mass"),
        ({"controller": {"translational": {"kp": [1.0, 2.0]}}}, TypeError, "kp"),
        ("no-such-preset-or-file", ValueError, "config"),
        (42, TypeError, "config"),
    ],
)
def test_bad_configs(config: Any, exc: type[Exception], match: str) -> None:
    raises(exc, match, lambda: vdrone.simulate(config, duration=1.0))


def test_bad_toml_and_presets(tmp_path: Path) -> None:
    raises(ValueError, "preset", lambda: vdrone.preset("fast"))
    raises(ValueError, "scenario", lambda: vdrone.Config.from_toml("[scenario]\nperiodd = 3\n"))
    raises(TypeError, "TOML", lambda: vdrone.Config.from_toml(3))  # type: ignore[arg-type]
    p = tmp_path / "bad.toml"
    p.write_text("[battery]\ncells = 0\n")
    raises(ValueError, "battery.cells", lambda: vdrone.simulate(p))
    raises(ValueError, "config", lambda: vdrone.simulate(tmp_path / "missing.toml"))
    cfg = vdrone.preset()
    cfg["scenario"]["duration"] = NAN
    raises(ValueError, "scenario.duration", cfg.to_toml)


def test_compare_and_many_arguments() -> None:
    raises(ValueError, "controllers", lambda: vdrone.compare(controllers=[], duration=1.0))
    raises(ValueError, "duplicates", lambda: vdrone.compare(controllers=["vdo", "vdo"]))
    raises(ValueError, "controller", lambda: vdrone.compare(controllers=["x"], duration=1.0))
    raises(ValueError, "workers", lambda: vdrone.simulate_many([None], workers=0))
    raises(TypeError, "workers", lambda: vdrone.simulate_many([None], workers=1.5))  # type: ignore[arg-type]
    raises(TypeError, "configs", lambda: vdrone.simulate_many({"seed": 1}))
    raises(ValueError, r"configs\[1\]", lambda: vdrone.simulate_many(
        [None, {"battery": {"cells": 0}}]))
    raises(ValueError, r"configs\[0\]", lambda: vdrone.simulate_many([(None, "lqr")]))


def test_metrics_window(flight: vdrone.Flight) -> None:
    raises(ValueError, "window", lambda: flight.metrics((5.0, 1.0)))
    raises(ValueError, "window", lambda: flight.metrics((NAN, 1.0)))
    raises(ValueError, "window", lambda: flight.metrics("later"))
    raises(TypeError, "window", lambda: flight.metrics([1.0, 2.0, 3.0]))
    short = vdrone.simulate(duration=2.0)
    raises(ValueError, "transient", lambda: short.metrics("transient"))


OBS_GOOD: dict[str, Any] = {
    "velocity": np.zeros((5, 3)), "attitude": np.tile(Q, (5, 1)),
    "body_rate": np.zeros((5, 3)), "applied_thrust": np.full(5, 27.0), "dt": 0.01,
}


@pytest.mark.parametrize("cls", [vdrone.VDO, vdrone.NDO])
@pytest.mark.parametrize(
    ("arg", "value", "exc", "match"),
    [
        ("velocity", np.zeros((5, 2)), ValueError, r"velocity.*shape"),
        ("velocity", np.zeros(15), ValueError, r"velocity.*shape"),
        ("velocity", np.full((5, 3), NAN), ValueError, r"velocity\[0, 0\]"),
        ("velocity", np.zeros((4, 3)), ValueError, "velocity"),
        ("attitude", np.tile([2.0, 0, 0, 0], (5, 1)), ValueError, "attitude"),
        ("attitude", np.zeros((5, 3)), ValueError, "attitude"),
        ("body_rate", np.full((5, 3), INF), ValueError, "body_rate"),
        ("body_rate", np.zeros((5, 3), dtype=complex), TypeError, "body_rate"),
        ("body_rate", np.array([["a"] * 3] * 5), TypeError, "body_rate"),
        ("applied_thrust", np.zeros(6), ValueError, "applied_thrust"),
        ("applied_thrust", np.zeros((5, 1)), ValueError, "applied_thrust"),
        ("applied_thrust", "27", TypeError, "applied_thrust"),
        ("dt", 0.0, ValueError, "dt"),
        ("dt", -0.01, ValueError, "dt"),
        ("dt", NAN, ValueError, "dt"),
        ("dt", 5.0, ValueError, "dt"),
        ("dt", np.full(4, 0.01), ValueError, "dt"),
        ("dt", object(), TypeError, "dt"),
    ],
)
def test_force_observer_run_inputs(
    cls: Any, arg: str, value: Any, exc: type[Exception], match: str
) -> None:
    obs = cls()
    before = obs.run(**OBS_GOOD)
    raises(exc, match, lambda: obs.run(**{**OBS_GOOD, arg: value}))
    # a rejected call leaves the state unchanged
    fresh = cls()
    fresh.run(**OBS_GOOD)
    np.testing.assert_array_equal(obs.run(**OBS_GOOD), fresh.run(**OBS_GOOD))
    assert before.shape[0] == 5


def test_observer_update_and_parameters() -> None:
    vdo = vdrone.VDO()
    raises(ValueError, "dt", lambda: vdo.update(Z3, Q, Z3, 27.0, 0.0))
    raises(ValueError, "applied_thrust", lambda: vdo.update(Z3, Q, Z3, NAN, 0.01))
    raises(ValueError, "velocity", lambda: vdo.update([0.0, 0.0], Q, Z3, 27.0, 0.01))
    raises(TypeError, "dt", lambda: vdo.update(Z3, Q, Z3, 27.0, "0.01"))  # type: ignore[arg-type]
    raises(ValueError, "vdo.gain", lambda: vdrone.VDO(gain=-1.0))
    raises(ValueError, "variant", lambda: vdrone.VDO(variant="paper"))
    raises(ValueError, "mass", lambda: vdrone.VDO(mass=0.0))
    raises(ValueError, "ndo.gain", lambda: vdrone.NDO(gain=[1.0, 0.0, 1.0]))
    raises(ValueError, "gain", lambda: vdrone.NDO(gain=[1.0, 1.0]))
    raises(ValueError, "smo.l3", lambda: vdrone.SMO(l3=0.0))
    raises(ValueError, "inertia", lambda: vdrone.SMO(inertia=np.eye(2)))
    raises(ValueError, "inertia", lambda: vdrone.SMO(inertia=-np.eye(3)))
    smo = vdrone.SMO()
    raises(ValueError, "applied_torque", lambda: smo.update(Z3, [NAN, 0, 0], 0.002))
    raises(ValueError, "applied_torque", lambda: smo.run(np.zeros((3, 3)), np.zeros((2, 3)),
                                                         0.002))


def test_component_inputs() -> None:
    bat = vdrone.Battery()
    raises(ValueError, "currents", lambda: bat.discharge([1.0, NAN], 0.1))
    raises(ValueError, "currents", lambda: bat.discharge(np.zeros((2, 2)), 0.1))
    raises(TypeError, "currents", lambda: bat.discharge(["a"], 0.1))
    raises(ValueError, "dt", lambda: bat.discharge([1.0], 0.0))
    raises(ValueError, "dt", lambda: bat.step(1.0, -1.0))
    raises(ValueError, "current", lambda: bat.step(INF, 0.1))
    raises(ValueError, "battery.soc0", lambda: vdrone.Battery({"battery": {"soc0": 2.0}}))
    assert bat.soc == 0.95

    plant = vdrone.Plant()
    raises(ValueError, "rotor_speeds", lambda: plant.step_rotor_speeds(np.zeros(7), 0.001))
    raises(ValueError, "rotor_speeds", lambda: plant.step_rotor_speeds(np.full(8, -1.0), 0.001))
    raises(ValueError, "rotor_speeds", lambda: plant.run_rotor_speeds(np.zeros((3, 4)), 0.001))
    raises(ValueError, "dt", lambda: plant.run_rotor_speeds(np.zeros((3, 8)), 0.0))
    raises(ValueError, "commands", lambda: plant.step(np.full(8, NAN), 0.001))
    raises(ValueError, "attitude", lambda: plant.set_state(attitude=[0.0, 0.0, 0.0, 0.0]))
    raises(ValueError, "position", lambda: plant.set_state(position=[NAN, 0.0, 0.0]))
    raises(TypeError, "seed", lambda: vdrone.Plant(seed="1"))  # type: ignore[arg-type]
    np.testing.assert_array_equal(plant.position, 0.0)

    ctrl = vdrone.CascadeController()
    raises(ValueError, "controller", lambda: vdrone.CascadeController(controller="lqr"))
    raises(ValueError, "position_ref", lambda: ctrl.translational_tick(
        Z3, Z3, Q, Z3, [NAN, 0, 0], 0.01))
    raises(ValueError, "attitude", lambda: ctrl.translational_tick(
        Z3, Z3, [1.0, 1.0, 0, 0], Z3, Z3, 0.01))
    raises(ValueError, "dt", lambda: ctrl.rotational_tick(Q, Z3, 0.0))
    raises(ValueError, "bus_voltage", lambda: ctrl.rotational_tick(Q, Z3, 0.002,
                                                                   bus_voltage=-1.0))


def test_flight_construction_and_config_access() -> None:
    raises(ValueError, "position", lambda: vdrone.Flight({"t": [0.0]}))
    cfg = vdrone.preset()
    with pytest.raises(KeyError):
        cfg["nope.x"]
    raises(TypeError, "string", lambda: vdrone.Config({1: 2}).to_json())  # type: ignore[dict-item]
    raises(TypeError, "mapping", lambda: vdrone.Config([1, 2]))  # type: ignore[arg-type]


# --------------------------------------------------------------------------- classes by variant


def test_the_hierarchy_keeps_value_error_and_type_error() -> None:
    for cls in (vdrone.ConfigError, vdrone.InputError, vdrone.LogError):
        assert issubclass(cls, vdrone.VdroneError) and issubclass(cls, ValueError)
    assert issubclass(vdrone.ConfigTypeError, vdrone.ConfigError)
    assert issubclass(vdrone.ConfigTypeError, TypeError)
    assert vdrone.ConfigError.__module__ == "vdrone"
    assert not issubclass(vdrone.InputError, TypeError)


def moving_state(i: int) -> dict[str, Any]:
    return {"position": [0.0, 0.0, -2.0 + 1e-3 * i], "velocity": Z3, "attitude": Q,
            "body_rate": Z3, "position_ref": [0.0, 0.0, -2.0], "dt": 0.01}


def tick_twice(ctrl: vdrone.CascadeController) -> None:
    for _ in range(2):
        ctrl.translational_tick(**moving_state(0))


@pytest.mark.parametrize(
    ("variant", "fn", "cls", "names"),
    [
        # vd_core::Error
        ("InvalidParameter", lambda: vdrone.VDO(gain=-1.0), vdrone.ConfigError,
         ["vdo.gain", "-1"]),
        ("NonFinite", lambda: vdrone.HoverThrustEstimator().update(0.3, NAN, 0.01),
         vdrone.InputError, ["acceleration"]),
        ("MissingMeasurement", lambda: vdrone.CascadeController(
            controller="px4-hover").translational_tick(**moving_state(0)), vdrone.InputError,
         ["acceleration"]),
        ("SingularAttitudeReference", lambda: vdrone.CascadeController().translational_tick(
            **moving_state(0), acceleration_ref=[0.0, 0.0, 9.81]), vdrone.InputError,
         ["free fall"]),
        ("StaleState", lambda: tick_twice(vdrone.CascadeController()), vdrone.InputError,
         ["bit-identical"]),
        # vd_sim::SimError
        ("InvalidConfig", lambda: vdrone.Battery({"battery": {"soc0": 2.0}}), vdrone.ConfigError,
         ["battery.soc0", "2"]),
        ("ParseConfig (type)", lambda: vdrone.Plant({"scenario": {"duration": "long"}}),
         vdrone.ConfigTypeError, ["scenario.duration", "long"]),
        ("ParseConfig (key)", lambda: vdrone.Plant({"scenario": {"durration": 5.0}}),
         vdrone.ConfigError, ["durration"]),
        ("InvalidInput", lambda: setattr(vdrone.Battery(), "soc", NAN), vdrone.InputError,
         ["soc", "NaN"]),
        # checks of the bindings and of the Python package
        ("argument", lambda: vdrone.VDO().update(Z3, Q, Z3, NAN, 0.01), vdrone.InputError,
         ["applied_thrust", "NaN"]),
        ("dt", lambda: vdrone.SMO().update(Z3, Z3, -1.0), vdrone.InputError, ["dt", "-1"]),
        ("Config value", lambda: vdrone.Config({"seed": INF}).to_json(), vdrone.ConfigError,
         ["seed", "inf"]),
        ("config name", lambda: vdrone.Allocator("fast"), vdrone.ConfigError, ["fast"]),
    ],
)
def test_each_variant_raises_its_class_naming_field_and_value(
    variant: str, fn: Callable[[], Any], cls: type[Exception], names: list[str]
) -> None:
    with pytest.raises(cls) as info:
        fn()
    assert type(info.value) is cls, variant
    for name in names:
        assert name in str(info.value), (variant, name, str(info.value))
    assert "\n" not in str(info.value)


def test_io_errors_stay_os_errors(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        vdrone.simulate(duration=0.5, mcap=tmp_path / "no" / "such" / "dir" / "f.mcap")


def test_per_sample_errors_keep_their_class_and_name_the_sample() -> None:
    thrust = np.full(4, 0.3)
    acc = np.array([0.0, 0.0, 1e200, 0.0])  # finite, but its square overflows in the filter
    hte = vdrone.HoverThrustEstimator()
    with pytest.raises(vdrone.InputError, match=r"sample 2.*hover_thrust"):
        hte.run(thrust, acc, 0.01)
    assert hte.estimate == vdrone.HoverThrustEstimator().estimate  # nothing committed
    with pytest.raises(vdrone.InputError, match=r"sample 0.*dt"):
        vdrone.SMO().run(np.zeros((2, 3)), np.zeros((2, 3)), [0.0, 0.01])
