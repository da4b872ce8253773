"""Flight ↔ MCAP round trip, parallel runs equal sequential ones, plots and the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vdrone
from vdrone import plot


def test_mcap_round_trip_from_simulate(tmp_path: Path) -> None:
    path = tmp_path / "flight.mcap"
    f = vdrone.simulate(duration=4.0, controller="ndo", seed=3, mcap=path)
    assert path.is_file()
    g = vdrone.read_mcap(path)
    assert isinstance(g, vdrone.Flight)
    assert g.equals(f)
    for name in vdrone.ARRAYS:
        a, b = getattr(f, name), getattr(g, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert (g.controller, g.end_reason, g.config["seed"]) == ("ndo", "completed", 3)
    assert g.metrics() == f.metrics()
    assert g.wall_time == pytest.approx(f.wall_time)


def test_mcap_round_trip_from_flight(tmp_path: Path, flight: vdrone.Flight) -> None:
    path = tmp_path / "again.mcap"
    flight.to_mcap(path)
    g = vdrone.read_mcap(str(path))
    assert g.equals(flight)
    # a read flight writes the same file content again
    path2 = tmp_path / "again2.mcap"
    g.to_mcap(path2)
    assert vdrone.read_mcap(path2).equals(flight)


def test_mcap_has_foxglove_topics(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    path = tmp_path / "f.mcap"
    vdrone.simulate(duration=1.0, mcap=path)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert topics["/tf"] == "foxglove.FrameTransform"
        assert topics["/pose"] == "foxglove.PoseInFrame"
        assert topics["/reference/pose"] == "foxglove.PoseInFrame"
        for _, ch, msg in reader.iter_messages(topics=["/battery"]):
            doc = json.loads(msg.data)
            assert set(doc) == {"t", "voltage", "current", "soc", "temperature", "ocv"}
            assert msg.log_time == round(doc["t"] * 1e9)
            assert ch.message_encoding == "json"
            break


def test_read_mcap_rejects_other_files(tmp_path: Path) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap file")
    with pytest.raises(Exception):  # noqa: B017 - the mcap package's own error type
        vdrone.read_mcap(bad)


def test_simulate_many_parallel_equals_sequential() -> None:
    configs = [
        ({"seed": s, "scenario": {"duration": 4.0, "period": p}}, c)
        for s, p, c in [(1, 10.0, "vdo"), (2, 6.0, "ndo"), (3, 8.0, "baseline"),
                        (4, 10.0, "vdo-literal"), (5, 5.0, "vdo"), (6, 7.0, "ndo")]
    ]
    parallel = vdrone.simulate_many(configs, workers=2)
    sequential = [vdrone.simulate(cfg, controller=c) for cfg, c in configs]
    assert len(parallel) == len(sequential) == 6
    for a, b in zip(parallel, sequential, strict=True):
        assert a.equals(b)
    # the default pool and one worker agree too
    for a, b in zip(vdrone.simulate_many(configs), vdrone.simulate_many(configs, workers=1),
                    strict=True):
        assert a.equals(b)
    assert vdrone.simulate_many([]) == []
    # plain configs take the `controller` keyword
    plain = vdrone.simulate_many([{"scenario": {"duration": 1.0}}], controller="baseline")
    assert plain[0].controller == "baseline"


def test_simulate_many_releases_the_gil() -> None:
    """Another Python thread keeps running while the flights run in Rust."""
    import threading
    import time

    span: list[float] = []
    stamps: list[float] = []

    def work() -> None:
        span.append(time.perf_counter())
        vdrone.simulate_many([{"scenario": {"duration": 200.0}}] * 4, workers=1)
        span.append(time.perf_counter())

    th = threading.Thread(target=work)
    th.start()
    while th.is_alive():
        stamps.append(time.perf_counter())
        time.sleep(0.001)
    th.join()
    t0, t1 = span
    inside = [s for s in stamps if t0 + 0.01 < s < t1 - 0.01]
    assert t1 - t0 > 0.1
    # the main thread ran all along (about every ms), not only between GIL hand-overs
    assert len(inside) > 0.3 * (t1 - t0) / 0.001 * 0.5


def test_plots_render_with_agg(tmp_path: Path, comparison: vdrone.Comparison) -> None:
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"
    figs = {
        "fig1.png": plot.baseline_descent(comparison["baseline"], tmp_path / "fig1.png"),
        "fig5.png": plot.trajectory_3d(comparison["vdo"], tmp_path / "fig5.png"),
        "fig6.png": plot.tracking(comparison, tmp_path / "fig6.png"),
        "battery.png": plot.battery(comparison, tmp_path / "battery.png"),
        "lift.png": plot.lift_loss(comparison, tmp_path / "lift.png"),
    }
    for name, fig in figs.items():
        p = tmp_path / name
        assert p.stat().st_size > 10_000, name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert fig.axes
    written = plot.paper_figures(comparison, tmp_path / "all")
    assert len(written) == 5 and all(p.is_file() for p in written)
    assert vdrone.plot is plot


def test_cli_paper(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    r = subprocess.run(
        [sys.executable, "-m", "vdrone", "paper", "--out", str(out), "--duration", "12",
         "--no-progress"],
        capture_output=True, text=True, check=False, timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert (out / "table.md").read_text().startswith("| controller |")
    doc = json.loads((out / "table.json").read_text())
    assert [row["controller"] for row in doc["table"]] == ["baseline", "ndo", "vdo"]
    assert len(list(out.glob("*.png"))) == 5
    bad = subprocess.run(
        [sys.executable, "-m", "vdrone", "paper", "--out", str(out), "--duration", "-1"],
        capture_output=True, text=True, check=False, timeout=60,
    )
    assert bad.returncode == 2 and "duration" in bad.stderr
