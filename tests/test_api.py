"""The public API as a user sees it: shapes, dtypes, config round trips, metrics, pandas."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import vdrone

N3 = ["position", "position_ref", "velocity", "velocity_ref", "euler", "euler_ref",
      "body_rate", "torque_command", "force_estimate", "torque_disturbance",
      "torque_disturbance_estimate"]
N1 = ["t", "thrust_command", "battery_voltage", "battery_current", "soc",
      "battery_temperature", "battery_ocv", "lift_loss", "lift_loss_estimate", "hover_throttle",
      "battery_scale"]


def test_flight_arrays_shapes_and_dtypes(flight: vdrone.Flight) -> None:
    n = len(flight)
    assert n == 1200  # 12 s at the default 100 Hz log rate
    for name in N1:
        a = getattr(flight, name)
        assert a.dtype == np.float64 and a.shape == (n,), name
    for name in N3:
        a = getattr(flight, name)
        assert a.dtype == np.float64 and a.shape == (n, 3), name
    for name in ("rotor_speed", "throttle"):
        a = getattr(flight, name)
        assert a.dtype == np.float64 and a.shape == (n, 8), name
    assert flight.attitude.shape == (n, 4)
    assert flight.saturated.dtype == np.bool_ and flight.saturated.shape == (n,)
    assert list(vdrone.ARRAYS) == [f[0] for f in vdrone._vdrone.FLIGHT_ARRAYS]
    assert np.all(np.diff(flight.t) > 0)
    assert flight.controller == "vdo"
    assert flight.end_reason == "completed"
    assert flight.duration == pytest.approx(12.0)
    assert isinstance(flight.config, vdrone.Config)
    assert flight.config["scenario.duration"] == 12.0
    assert np.all(np.isfinite(flight.position))
    # arrays are read-only views of the record
    with pytest.raises(ValueError):
        flight.position[0, 0] = 1.0


def test_metrics_match_numpy(flight: vdrone.Flight) -> None:
    m = flight.metrics()
    e = flight.position_ref - flight.position
    assert m["samples"] == len(flight)
    for i, ax in enumerate("xyz"):
        assert m[ax]["rmse"] == pytest.approx(np.sqrt(np.mean(e[:, i] ** 2)), rel=1e-12)
        assert m[ax]["mae"] == pytest.approx(np.mean(np.abs(e[:, i])), rel=1e-12)
    after = flight.metrics("transient")
    assert after["from"] == 10.0 and after["samples"] == 200
    assert flight.metrics((2.0, 4.0))["samples"] == 201
    assert flight.metrics(5.0)["samples"] == 700


def test_preset_is_editable_and_round_trips_toml(tmp_path: Path) -> None:
    cfg = vdrone.preset("paper")
    assert cfg["scenario"]["duration"] == 300.0
    cfg["scenario"]["duration"] = 3.0
    cfg["battery.soc0"] = 0.5
    text = cfg.to_toml()
    assert "soc0 = 0.5" in text
    back = vdrone.Config.from_toml(text)
    assert back == cfg
    path = tmp_path / "c.toml"
    cfg.save(path)
    assert vdrone.Config.from_file(path) == cfg
    f = vdrone.simulate(path, controller="baseline")
    assert f.duration == pytest.approx(3.0)
    assert f.soc[0] == pytest.approx(0.5, abs=1e-3)
    assert f.config == cfg
    # a partial dict takes the paper values for the rest
    part = vdrone.Config({"scenario": {"duration": 2.0}}).validate()
    assert part["vehicle.mass"] == 2.8 and part["scenario.duration"] == 2.0
    assert json.loads(cfg.to_json())["battery"]["soc0"] == 0.5


def test_config_forms_are_equivalent() -> None:
    cfg = vdrone.preset()
    a = vdrone.simulate(cfg, duration=2.0)
    b = vdrone.simulate(cfg.to_dict(), duration=2.0)
    c = vdrone.simulate("paper", duration=2.0)
    d = vdrone.simulate(None, duration=2.0)
    assert a.equals(b) and a.equals(c) and a.equals(d)


def test_overrides(flight: vdrone.Flight) -> None:
    f = vdrone.simulate(duration=2.0, period=5.0, seed=7, controller="ndo")
    assert f.config["scenario.period"] == 5.0
    assert f.config["seed"] == 7
    assert f.controller == "ndo"
    g = vdrone.simulate(duration=2.0, period=5.0, seed=8, controller="ndo")
    assert not np.array_equal(f.position, g.position)  # the motor mismatch is seeded


def test_compare_table(comparison: vdrone.Comparison) -> None:
    assert list(comparison) == ["baseline", "ndo", "vdo"]
    rows = comparison.table()
    assert [r["controller"] for r in rows] == ["baseline", "ndo", "vdo"]
    for r in rows:
        assert r["from_s"] == 10.0 and r["samples"] == 500
        assert r["z_rmse_m"] >= r["z_mae_m"] > 0
    md = comparison.to_markdown()
    assert md.startswith("| controller | e_z RMSE (m)")
    doc = json.loads(comparison.to_json())
    assert [r["controller"] for r in doc["runs"]] == ["baseline", "ndo", "vdo"]
    for r, row in zip(doc["runs"], rows, strict=True):
        assert r["after_transient"]["rmse_m"]["z"] == row["z_rmse_m"]
        assert r["after_transient"]["samples"] == row["samples"]
    text = comparison.to_text()
    assert text.startswith("vd-sim — paper: scenario paper")
    assert "Paper, Table II" in text and "VDO vs NDO" in text
    z = {r["controller"]: r["z_rmse_m"] for r in rows}
    assert z["vdo"] < z["baseline"] and z["ndo"] < z["baseline"]


def test_to_pandas(flight: vdrone.Flight) -> None:
    pd = pytest.importorskip("pandas")
    df = flight.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert len(df) == len(flight)
    assert df.index.name == "t"
    np.testing.assert_array_equal(df["position_z"].to_numpy(), flight.position[:, 2])
    np.testing.assert_array_equal(df["throttle_7"].to_numpy(), flight.throttle[:, 7])
    assert "attitude_w" in df.columns


def test_progress_bar_runs(capsys: pytest.CaptureFixture[str]) -> None:
    f = vdrone.simulate(duration=2.0, progress=True)
    assert f.end_reason == "completed"


def test_controller_component_runs_a_hover_tick() -> None:
    ctrl = vdrone.CascadeController(controller="vdo")
    assert ctrl.controller == "vdo"
    q = [1.0, 0.0, 0.0, 0.0]
    out = ctrl.translational_tick([0, 0, -2.0], [0, 0, 0], q, [0, 0, 0], [0, 0, -2.0], 0.01)
    assert out["thrust"] == pytest.approx(2.8 * 9.81, rel=1e-9)
    np.testing.assert_allclose(out["euler_ref"], 0.0, atol=1e-12)
    rot = ctrl.rotational_tick(q, [0, 0, 0], 0.002)
    assert rot["commands"].shape == (8,)
    assert rot["collective"] == pytest.approx(2.8 * 9.81, rel=1e-9)
    assert not rot["saturated"]
    np.testing.assert_allclose(rot["torque"], 0.0, atol=1e-9)


def test_version() -> None:
    assert vdrone.__version__.count(".") == 2


def test_flight_arrays_table_matches_the_flight(flight: vdrone.Flight) -> None:
    """The schema the Rust core exports describes every array of a Flight: shape, dtype, unit."""
    table = vdrone._vdrone.FLIGHT_ARRAYS
    names = [f[0] for f in table]
    assert len(set(names)) == len(names) == len(vdrone.ARRAYS)
    n = len(flight)
    topics = set()
    for name, shape, dtype, unit, topic, key in table:
        a = getattr(flight, name)
        assert a.shape == (n, *shape), name
        assert a.dtype == np.dtype(dtype), name
        assert unit and key, name
        assert vdrone.ARRAYS[name] == (unit, "N" + "".join(f"×{w}" for w in shape))
        topics.add(topic)
    assert topics == {"/state", "/reference", "/control", "/battery", "/observers"}
    assert dict((f[0], f[1]) for f in table)["throttle"] == (8,)
    # the typed attributes of Flight (for mypy) name exactly the schema's arrays, in its order
    typed = [k for k, v in vdrone.Flight.__annotations__.items() if "NDArray" in str(v)]
    assert typed == names


def test_flight_pickles_exactly(flight: vdrone.Flight) -> None:
    import pickle

    g = pickle.loads(pickle.dumps(flight))
    assert isinstance(g, vdrone.Flight) and g is not flight
    assert g.equals(flight) and g.wall_time == flight.wall_time
    for name in vdrone.ARRAYS:
        a, b = getattr(flight, name), getattr(g, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), name
        assert not b.flags.writeable, name
    assert g.metrics() == flight.metrics()
    assert g.metrics("transient") == flight.metrics("transient")
    assert g.config == flight.config
