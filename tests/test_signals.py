"""The ``vd-sim`` binary seen from Python: ``python -m vdrone paper`` prints the same report, and
crash-safe logs (issue 6): SIGINT or SIGTERM during ``vd-sim compare`` finishes the MCAP files of
the partial flights and exits 130 with a one-line message; the files read back with the ``mcap``
reader and ``vdrone.read_mcap``.

The binary: ``$VD_SIM`` (scripts/test.sh points it at the one ``cargo test`` built), else the newest
of ``target/{release,debug}/vd-sim``, else ``cargo build -p vd-sim`` builds it."""

from __future__ import annotations

import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader

import vdrone

ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def vd_sim() -> pathlib.Path:
    env = os.environ.get("VD_SIM")
    if env:
        path = pathlib.Path(env)
        assert path.is_file(), f"VD_SIM={env} does not exist"
        return path
    built = [p for p in (ROOT / "target" / "release" / "vd-sim",
                         ROOT / "target" / "debug" / "vd-sim") if p.is_file()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    if shutil.which("cargo") is None:
        pytest.skip("no vd-sim binary and no cargo to build one")
    subprocess.run(["cargo", "build", "-p", "vd-sim", "--bin", "vd-sim"], cwd=ROOT, check=True)
    return ROOT / "target" / "debug" / "vd-sim"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_compare_leaves_finished_logs(vd_sim: pathlib.Path, tmp_path: pathlib.Path,
                                                    sig: signal.Signals) -> None:
    # a pack that cannot run flat and a flight far longer than the test: only the signal ends it
    # (logged at 10 Hz to keep the files, and the test, small). The flights start from rest: the
    # default on-reference start first flies a 30 s pre-flight that is not logged, which a debug
    # binary on a loaded machine may not finish before the signal, leaving every log empty.
    (tmp_path / "long.toml").write_text(
        "[battery]\ncapacity_ah = 10000.0\n[run]\nlog_hz = 10\n[scenario]\nstart = \"rest\"\n"
    )
    out_dir = tmp_path / "out"
    proc = subprocess.Popen(
        [str(vd_sim), "compare", "--config", "long.toml", "--duration", "10000",
         "--out-dir", "out", "--json"],
        cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )
    try:
        # the flights run in memory and write their logs when they end: let them fly a little
        time.sleep(0.7)
        assert proc.poll() is None, proc.communicate()[1].decode()
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    err = stderr.decode()
    assert proc.returncode == 130, err
    assert len(err.strip().splitlines()) == 1 and "interrupted" in err, err
    assert stdout.strip().startswith(b"{")
    names = sorted(p.name for p in out_dir.iterdir())
    assert names == [f"long-{c}-seed1.mcap" for c in ("baseline", "ndo", "vdo")]
    flown = 0
    for name in names:
        path = out_dir / name
        # a finished file: the summary section and footer are there, every message decodes
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            assert summary is not None and summary.statistics is not None
            messages = summary.statistics.message_count
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            assert metadata["vdrone"]["end_reason"] == "interrupted"
            topics = {channel.topic for _, channel, _ in reader.iter_messages()}
        flight = vdrone.read_mcap(path)
        assert flight.end_reason == "interrupted"
        assert 0.0 <= flight.duration < 10000.0
        assert np.all(np.isfinite(flight.position))
        assert np.all(np.isfinite(flight.lift_loss_estimate))
        # on 2 cores a third flight may not have started: an empty but finished log
        if flight.duration > 0.0:
            flown += 1
            assert messages > 0 and flight.t.size > 0
            assert {"/state", "/battery", "/observers"} <= topics
    assert flown >= 1


def _without_wall_times(text: str) -> str:
    """The table without its last column (wall-clock seconds, different in every run)."""
    return re.sub(r"\|\s+[0-9.]+$", "|", text, flags=re.MULTILINE)


def test_cli_and_python_print_the_same_report(vd_sim: pathlib.Path, tmp_path: pathlib.Path) -> None:
    """`vd-sim compare` and `python -m vdrone paper` print the same table and write the same JSON
    document (apart from wall-clock times) for the same flights."""
    args = [str(vd_sim), "compare", "--duration", "11", "--no-log"]
    table = subprocess.run(args, capture_output=True, text=True, check=True, timeout=300).stdout
    doc = json.loads(
        subprocess.run([*args, "--json"], capture_output=True, text=True, check=True,
                       timeout=300).stdout)
    r = subprocess.run(
        [sys.executable, "-m", "vdrone", "paper", "--out", str(tmp_path), "--duration", "11",
         "--no-progress"],
        capture_output=True, text=True, check=False, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    printed = r.stdout.splitlines(keepends=True)
    assert printed[-1].startswith("wrote ")
    assert "Paper, Table II" in table and "VDO vs NDO" in table
    assert _without_wall_times("".join(printed[:-1])) == _without_wall_times(table)
    written = json.loads((tmp_path / "table.json").read_text())
    for runs in (doc["runs"], written["runs"]):
        for run in runs:
            assert run.pop("wall_time_s") > 0
    assert written == doc
    assert [run["controller"] for run in doc["runs"]] == ["baseline", "ndo", "vdo"]
