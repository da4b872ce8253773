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


def _summary_topics(path: Path) -> tuple[dict[str, str], dict[str, str]]:
    """topic → schema name, topic → message encoding."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    names = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    encodings = {c.topic: c.message_encoding for c in summary.channels.values()}
    return names, encodings


def test_cdr_log_decodes_with_the_independent_ros2_decoder(tmp_path: Path) -> None:
    """The default log is ROS 2 CDR; Foxglove's own Python decoder (mcap-ros2-support, which
    parses our ros2msg schema text) reads every topic to the same numbers as the Flight."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = tmp_path / "f.mcap"
    f = vdrone.simulate(duration=1.0, mcap=path)
    names, encodings = _summary_topics(path)
    assert names["/tf"] == "foxglove_msgs/msg/FrameTransform"
    assert names["/pose"] == names["/reference/pose"] == "foxglove_msgs/msg/PoseInFrame"
    assert names["/state"] == "vdrone_msgs/msg/State"
    assert set(encodings.values()) == {"cdr"}
    seen: dict[str, int] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, ch, msg, m in reader.iter_decoded_messages():
            i = msg.sequence
            seen[ch.topic] = seen.get(ch.topic, 0) + 1
            assert msg.log_time == round(f.t[i] * 1e9)
            if ch.topic == "/tf":
                assert (m.parent_frame_id, m.child_frame_id) == ("ned", "base_link")
                assert m.timestamp.sec * 10**9 + m.timestamp.nanosec == msg.log_time
                assert [m.translation.x, m.translation.y, m.translation.z] == list(f.position[i])
                q = f.attitude[i]
                assert [m.rotation.w, m.rotation.x, m.rotation.y, m.rotation.z] == list(q)
            elif ch.topic == "/reference/pose":
                o = m.pose.orientation
                assert o.w**2 + o.x**2 + o.y**2 + o.z**2 == pytest.approx(1.0, abs=1e-12)
                assert m.pose.position.z == f.position_ref[i, 2]
            elif ch.topic == "/state":
                assert m.t == f.t[i]
                assert list(m.body_rate) == list(f.body_rate[i])
            elif ch.topic == "/control":
                assert m.thrust == f.thrust_command[i]
                assert list(m.rotor_speed) == list(f.rotor_speed[i])
                assert m.saturated == bool(f.saturated[i])
            elif ch.topic == "/battery":
                assert (m.voltage, m.soc, m.ocv) == (
                    f.battery_voltage[i], f.soc[i], f.battery_ocv[i])
            elif ch.topic == "/observers":
                assert m.lift_loss_estimate == f.lift_loss_estimate[i]
                assert list(m.torque_disturbance_estimate) == list(
                    f.torque_disturbance_estimate[i])
    assert seen == {t: len(f.t) for t in names}


def test_json_log_has_foxglove_topics_and_reads_back(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    path = tmp_path / "f.mcap"
    f = vdrone.simulate({"run": {"log_encoding": "json"}}, duration=1.0, mcap=path)
    names, encodings = _summary_topics(path)
    assert names["/tf"] == "foxglove.FrameTransform"
    assert names["/pose"] == names["/reference/pose"] == "foxglove.PoseInFrame"
    assert set(encodings.values()) == {"json"}
    with open(path, "rb") as fh:
        for _, _ch, msg in make_reader(fh).iter_messages(topics=["/battery"]):
            doc = json.loads(msg.data)
            assert set(doc) == {"t", "voltage", "current", "soc", "temperature", "ocv"}
            assert msg.log_time == round(doc["t"] * 1e9)
    assert vdrone.read_mcap(path).equals(f)


def test_read_mcap_rejects_a_corrupt_cdr_message(tmp_path: Path) -> None:
    from vdrone import mcap_io

    with pytest.raises(ValueError, match="/battery: a 3-byte CDR message, expected 52"):
        mcap_io._decode_topic("x.mcap", "/battery", "cdr", [b"\x00\x01\x00"])
    with pytest.raises(ValueError, match="not little-endian CDR"):
        mcap_io._decode_topic("x.mcap", "/battery", "cdr", [b"\x00\x00\x00\x00" + bytes(48)])
    with pytest.raises(ValueError, match="message encoding 'protobuf'"):
        mcap_io._decode_topic("x.mcap", "/battery", "protobuf", [])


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
    assert [run["controller"] for run in doc["runs"]] == ["baseline", "ndo", "vdo"]
    assert r.stdout.startswith("vd-sim — paper: scenario paper")
    assert "Paper, Table II" in r.stdout
    assert len(list(out.glob("*.png"))) == 5
    bad = subprocess.run(
        [sys.executable, "-m", "vdrone", "paper", "--out", str(tmp_path / "bad"), "--duration",
         "-1"],
        capture_output=True, text=True, check=False, timeout=60,
    )
    assert bad.returncode == 2 and "duration" in bad.stderr
