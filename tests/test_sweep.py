"""Metrics-only flights, empty windows, pickling, executors and the resumable Parquet sweep."""

from __future__ import annotations

import json
import math
import os
import pickle
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vdrone
from vdrone import _vdrone
from vdrone.flight import flatten_metrics, metrics_identical

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")


def _cfg(duration: float = 2.0, seed: int = 1, transient: float = 0.5,
         capacity: float = 3.3) -> vdrone.Config:
    c = vdrone.preset("paper")
    c["scenario.duration"] = duration
    c["scenario.transient"] = transient
    c["seed"] = seed
    c["battery.capacity_ah"] = capacity
    return c


def _bits(row: dict[str, Any]) -> dict[str, Any]:
    """Floats as their bytes (so NaN == NaN and 0.0 != -0.0), the rest as is."""
    return {k: (np.float64(v).tobytes() if isinstance(v, float) else v) for k, v in row.items()}


def test_metrics_only_flight_equals_the_full_record_bit_for_bit() -> None:
    for controller in ("vdo", "ndo", "baseline"):
        full = vdrone.simulate(_cfg(), controller=controller)
        only = vdrone.simulate(_cfg(), controller=controller, record="metrics")
        assert len(only) == 0 and len(full) == 200
        assert only.record_mode == "metrics"
        assert _bits(only.summary()) == _bits(full.summary())
        # independently of the in-flight accumulators: from the full record's arrays
        for window, key in ((None, "whole"), ("transient", "after_transient")):
            start, end = full.window(window)
            from_arrays = _vdrone.metrics(full.t, full.position, full.position_ref,
                                          full.lift_loss, full.lift_loss_estimate, start, end)
            assert metrics_identical(from_arrays, full.flight_metrics[key]), key
            assert metrics_identical(only.metrics(window), from_arrays), key
        assert full.battery["v_end"] == full.battery_voltage[-1]
        acc = 0.0
        for x in full.battery_current.tolist():  # in sample order, as defined
            acc += x
        assert full.battery["mean_current"] == acc / len(full)


def test_decimated_record_keeps_every_nth_sample_and_full_metrics() -> None:
    full = vdrone.simulate(_cfg())
    dec = vdrone.simulate(_cfg(), record_hz=20)  # log_hz 100: every 5th sample
    np.testing.assert_array_equal(dec.t, full.t[::5])
    np.testing.assert_array_equal(dec.position, full.position[::5])
    assert metrics_identical(dec.flight_metrics, full.flight_metrics)
    with pytest.raises(vdrone.ConfigError, match=r"run\.record_hz"):
        vdrone.simulate(_cfg(), record_hz=30)
    with pytest.raises(vdrone.InputError, match="record"):
        vdrone.simulate(_cfg(), record="none")
    with pytest.raises(vdrone.InputError, match="record_hz"):
        vdrone.simulate(_cfg(), record_hz=0)
    with pytest.raises(TypeError, match="record"):
        vdrone.simulate(_cfg(), record=1)  # type: ignore[arg-type]


def test_an_empty_window_is_nan_not_a_perfect_score() -> None:
    f = vdrone.simulate(_cfg(duration=0.5, transient=10.0))
    a = f.summary()
    assert a["after_transient.samples"] == 0
    for k in ("after_transient.z.rmse", "after_transient.norm.mae", "after_transient.x.max"):
        assert math.isnan(a[k]), k
    assert a["whole.samples"] == 50 and math.isfinite(a["whole.z.rmse"])
    m = f.metrics((20.0, 30.0))
    assert m["samples"] == 0 and math.isnan(m["z"]["rmse"])
    doc = json.loads(vdrone.Comparison({"vdo": f}).to_json())
    run = doc["runs"][0]
    assert run["after_transient"]["rmse_m"]["z"] is None
    assert run["after_transient"]["samples"] == 0
    assert run["battery"]["samples"] == 50


def test_flights_configs_and_rows_pickle() -> None:
    cloudpickle = pytest.importorskip("cloudpickle")
    for record in ("full", "metrics"):
        f = vdrone.simulate(_cfg(duration=1.0, transient=5.0), record=record)
        for dumps in (pickle.dumps, cloudpickle.dumps):
            back = pickle.loads(dumps(f))
            assert back.equals(f)
            assert _bits(back.summary()) == _bits(f.summary())
            cfg = pickle.loads(dumps(f.config))
            assert cfg == f.config
            row = pickle.loads(dumps(f.summary()))
            assert _bits(row) == _bits(f.summary())


def test_simulate_many_on_an_executor_is_bit_identical() -> None:
    configs = [_cfg(duration=1.0, seed=s) for s in range(7)]
    local = vdrone.simulate_many(configs, record="metrics")
    with ThreadPoolExecutor(2) as ex:
        remote = vdrone.simulate_many(configs, record="metrics", executor=ex, chunk_size=3)
    assert len(remote) == 7
    for a, b in zip(local, remote, strict=True):
        assert a.equals(b)
    with pytest.raises(TypeError, match="executor"):
        vdrone.simulate_many(configs, executor="dask")  # type: ignore[arg-type]
    with ThreadPoolExecutor(1) as ex, pytest.raises(vdrone.InputError, match="chunk_size"):
        vdrone.simulate_many(configs, executor=ex, chunk_size=0)


def _grid(n: int) -> list[vdrone.Config]:
    return [_cfg(duration=1.0, seed=i % 4, capacity=3.0 + 0.1 * (i // 4)) for i in range(n)]


def test_sweep_writes_a_table_and_resumes(tmp_path: Path) -> None:
    configs = _grid(24)
    table = tmp_path / "sweep"
    gen = vdrone.sweep(configs, parquet=table, chunk_size=5)
    first = [next(gen) for _ in range(5)]  # the first chunk, then stop
    gen.close()
    assert len(pq.read_table(table)) == 5
    rest = list(vdrone.sweep(configs, parquet=table, chunk_size=5))
    assert len(rest) == 19
    assert {r["key"] for r in first}.isdisjoint(r["key"] for r in rest)
    t = pq.read_table(table).to_pylist()
    assert len(t) == 24 and len({r["key"] for r in t}) == 24
    assert sorted(r["job"] for r in t) == list(range(24))
    # a third run has nothing left to fly
    assert list(vdrone.sweep(configs, parquet=table)) == []
    # the varied keys are columns; the row equals the flight's own summary, bit for bit
    by_job = {r["job"]: r for r in t}
    flights = vdrone.simulate_many(configs, record="metrics")
    for i, f in enumerate(flights):
        row = by_job[i]
        assert row["config.battery.capacity_ah"] == configs[i]["battery.capacity_ah"]
        assert row["seed"] == configs[i]["seed"]
        assert row["commit"] == _vdrone.GIT_COMMIT and row["version"] == vdrone.__version__
        summary = f.summary()
        assert _bits({k: row[k] for k in summary}) == _bits(summary)
    assert "config.scenario.duration" not in t[0]  # the same in every config
    assert not [p for p in os.listdir(table) if not p.startswith("part-")]  # no temp file left


def test_sweep_refuses_what_it_did_not_create(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("mine")
    with pytest.raises(vdrone.InputError, match="not a directory"):
        vdrone.sweep(_grid(2), parquet=f)
    assert f.read_text() == "mine"
    link = tmp_path / "link"
    (tmp_path / "real").mkdir()
    link.symlink_to(tmp_path / "real")
    with pytest.raises(vdrone.InputError, match="not a directory"):
        vdrone.sweep(_grid(2), parquet=link)
    table = tmp_path / "t"
    list(vdrone.sweep(_grid(4), parquet=table))
    other = [_cfg(duration=1.0, seed=9, transient=0.25 * i) for i in range(1, 3)]
    with pytest.raises(vdrone.InputError, match="other columns"):
        list(vdrone.sweep(other, parquet=table))


def test_sweep_arguments_are_checked() -> None:
    with pytest.raises(vdrone.InputError, match="record"):
        vdrone.sweep(_grid(2), record="all")
    with pytest.raises(vdrone.InputError, match="max_pending"):
        vdrone.sweep(_grid(2), max_pending=0)
    with pytest.raises(TypeError, match="configs"):
        vdrone.sweep(_cfg())
    with pytest.raises(vdrone.ConfigError, match=r"configs\[1\]"):
        vdrone.sweep([_cfg(), {"run": {"plant_hz": 0}}])
    with pytest.raises(vdrone.InputError, match="columns"):
        vdrone.sweep(_grid(2), columns=["battery.nope"])


def test_sweep_streams_from_an_executor_and_repeats_are_rows() -> None:
    configs = [*_grid(6), _grid(1)[0]]  # the last repeats the first
    local = list(vdrone.sweep(configs, chunk_size=2))
    with ThreadPoolExecutor(2) as ex:
        remote = list(vdrone.sweep(configs, executor=ex, chunk_size=2, max_pending=2))
    assert len(local) == len(remote) == 7
    assert len({r["key"] for r in local}) == 7
    a = {r["key"]: _bits(r) for r in local}
    b = {r["key"]: _bits(r) for r in remote}
    assert a == b
    flat = flatten_metrics({"a": {"b": 1.0}, "c": 2})
    assert flat == {"a.b": 1.0, "c": 2}
