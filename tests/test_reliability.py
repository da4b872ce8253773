"""Issue 12 through the Python API: CRC-checked, FIFO-safe log reading with one error class;
the battery model's domain and its stops; arguments that once raised OverflowError or
RecursionError. Everything happens in pytest's ``tmp_path``."""

from __future__ import annotations

import os
import random
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vdrone

# --- item 9: reading logs ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, vdrone.Flight]:
    path = tmp_path_factory.mktemp("log") / "f.mcap"
    flight = vdrone.simulate(duration=2.0, controller="vdo", mcap=path)
    return path, flight


def _same(a: vdrone.Flight, b: vdrone.Flight) -> bool:
    """The same samples (bit for bit, NaN included) and the same metadata."""
    da, db = a.to_dict(), b.to_dict()
    for k, v in da.items():
        if isinstance(v, np.ndarray):
            if not np.array_equal(v, db[k], equal_nan=v.dtype.kind == "f"):
                return False
        elif k in ("controller", "end_reason", "duration", "controller_faults") and v != db[k]:
            return False
    return True


def test_flipped_bits_never_load_wrong_numbers(log: tuple[Path, vdrone.Flight],
                                               tmp_path: Path) -> None:
    """Three flipped bits anywhere: a LogError naming the file, or (a flip outside the data, e.g.
    in the summary index) exactly the logged numbers. On a0c1316 5 of 6 such files loaded wrong
    numbers."""
    path, flight = log
    raw = path.read_bytes()
    rng = random.Random(12)
    failed = 0
    for trial in range(40):
        data = bytearray(raw)
        for _ in range(3):
            i = rng.randrange(len(data))
            data[i] ^= 1 << rng.randrange(8)
        bad = tmp_path / f"flip{trial}.mcap"
        bad.write_bytes(bytes(data))
        try:
            back = vdrone.read_mcap(bad)
        except vdrone.LogError as e:
            assert str(bad) in str(e)
            failed += 1
            continue
        assert _same(back, flight), f"trial {trial}: loaded wrong numbers"
    assert failed >= 30, failed  # the data section is ~all of the file


def test_broken_files_raise_one_error_class_naming_the_file(log: tuple[Path, vdrone.Flight],
                                                             tmp_path: Path) -> None:
    path, _ = log
    raw = path.read_bytes()
    cases = {
        "empty": b"",
        "garbage": bytes(random.Random(1).randrange(256) for _ in range(4096)),
        "magic-only": raw[:8],
        "half": raw[: len(raw) // 2],
        "no-footer": raw[:-20],
        "tail-only": raw[len(raw) // 2:],
    }
    for name, data in cases.items():
        bad = tmp_path / f"{name}.mcap"
        bad.write_bytes(data)
        with pytest.raises(vdrone.LogError, match=re.escape(str(bad))):
            vdrone.read_mcap(bad)
    # LogError is a ValueError; a missing file stays an OSError
    assert issubclass(vdrone.LogError, ValueError)
    with pytest.raises(OSError):
        vdrone.read_mcap(tmp_path / "missing.mcap")


def test_non_regular_files_are_refused_without_waiting(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    with pytest.raises(vdrone.LogError, match="not a regular file"):
        vdrone.read_mcap(fifo)  # on a0c1316 this blocked forever
    with pytest.raises(vdrone.LogError, match="not a regular file"):
        vdrone.read_mcap(tmp_path)


def _rewrite(src: Path, dst: Path, change: dict[str, str]) -> None:
    """A copy of the log ``src`` with valid CRCs whose ``vdrone`` metadata has ``change`` applied
    (what a tampering tool that recomputes checksums would write)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(out)
        w.start(profile=reader.get_header().profile, library="test")
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data)
                      for sid, s in summary.schemas.items()}
        channel_ids = {cid: w.register_channel(c.topic, c.message_encoding,
                                               schema_ids[c.schema_id], c.metadata)
                       for cid, c in summary.channels.items()}
        for _schema, channel, m in reader.iter_messages(log_time_order=False):
            w.add_message(channel_ids[channel.id], m.log_time, m.data, m.publish_time,
                          m.sequence)
        f.seek(0)
        for md in make_reader(f).iter_metadata():
            values = dict(md.metadata)
            if md.name == "vdrone":
                values.update(change)
            w.add_metadata(md.name, values)
        w.finish()


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"duration_s": "nan"}, "duration_s"),
        ({"duration_s": "-1"}, "duration_s"),
        ({"wall_time_s": "inf"}, "wall_time_s"),
        ({"controller_faults": "-3"}, "controller_faults"),
        ({"controller_faults": "many"}, "controller_faults"),
        ({"end_reason": "exploded"}, "end_reason"),
    ],
)
def test_tampered_metadata_is_refused(log: tuple[Path, vdrone.Flight], tmp_path: Path,
                                      change: dict[str, str], key: str) -> None:
    path, flight = log
    ok = tmp_path / "ok.mcap"
    _rewrite(path, ok, {})
    assert _same(vdrone.read_mcap(ok), flight)  # the rewrite itself is faithful
    bad = tmp_path / "bad.mcap"
    _rewrite(path, bad, change)
    with pytest.raises(vdrone.LogError, match=key):
        vdrone.read_mcap(bad)


# --- item 6: tables are tables -------------------------------------------------------------------


def test_a_table_given_as_a_list_is_a_config_error() -> None:
    with pytest.raises(vdrone.ConfigError, match="`battery`"):
        vdrone.Battery({"battery": [1, 2]})
    with pytest.raises(vdrone.ConfigError, match=r"scenario\.step"):
        vdrone.Config({"scenario": {"step": [1.0, 0.0, 0.0, 5.0]}}).validate()


# --- item 10: the battery's domain ---------------------------------------------------------------

# the paper pack at take-off (SoC 0.95, 25 °C, relaxed), by hand from docs/DESIGN.md §5
_OCV = 4.039 + (0.95 - 0.846) / (1.0 - 0.846) * (4.173 - 4.039)  # V per cell
_R0 = 0.008  # Ω per cell (above the knee, at the reference temperature)
_E, _R = 6 * _OCV, 6 * _R0 + 0.008  # pack EMF (V), series resistance (Ω)


def test_battery_rejects_values_outside_its_domain() -> None:
    bat = vdrone.Battery()
    for soc in (-0.1, 1.5):
        with pytest.raises(vdrone.InputError, match="soc"):
            bat.soc = soc
    for t in (-300.0, 1e4):
        with pytest.raises(vdrone.InputError, match="temperature"):
            bat.temperature = t
    with pytest.raises(vdrone.InputError, match=r"currents\[1\]"):
        bat.discharge([1.0, 1e300], 0.1)
    assert bat.soc == 0.95  # nothing was stepped
    bat.soc = 0.0
    bat.soc = 1.0
    bat.temperature = -20.0


def test_discharge_stops_at_the_cut_off_with_a_reason() -> None:
    bat = vdrone.Battery()
    # 1e4 A: OCV − I R0 is far below the 3.0 V cut-off before the first step
    assert _OCV - 1e4 * _R0 < 3.0
    out = bat.discharge([1e4], 0.1)
    assert out["end_reason"] == "cutoff" and len(out["soc"]) == 0
    # drain at 40 A: it stops at the cut-off, never past it, SoC within [0, 1]
    bat = vdrone.Battery()
    out = bat.discharge(np.full(100_000, 40.0), 1.0)
    assert out["end_reason"] == "cutoff"
    n = len(out["soc"])
    assert 0 < n < 100_000
    assert np.all((out["soc"] >= 0.0) & (out["soc"] <= 1.0))
    assert bat.cut_off
    # coulomb counting up to the stop
    assert out["soc"][-1] == pytest.approx(0.95 - 40.0 * n / (3600 * 3.3), abs=1e-9)
    # charging past full stops at the SoC limit
    out = vdrone.Battery().discharge(np.full(10_000, -20.0), 1.0)
    assert out["end_reason"] == "soc-limit"
    assert np.all(out["soc"] <= 1.0)
    assert vdrone.Battery().discharge([5.0, 5.0], 0.1)["end_reason"] == "completed"


def test_discharge_power_says_why_it_is_empty() -> None:
    p_max = _E**2 / (4 * _R)  # 2740.6 W
    bat = vdrone.Battery()
    out = bat.discharge_power([1.1 * p_max], 0.1)
    assert out["end_reason"] == "power-limit" and len(out["t"]) == 0
    # just below the maximum power the current is ~E/(2R): a cell far below the cut-off
    p = 0.99 * p_max
    i = 2 * p / (_E + np.sqrt(_E**2 - 4 * _R * p))
    assert _OCV - i * _R0 < 3.0
    out = bat.discharge_power([p], 0.1)
    assert out["end_reason"] == "cutoff" and len(out["t"]) == 0
    out = bat.discharge_power([600.0] * 10, 0.1)
    assert out["end_reason"] == "completed" and len(out["t"]) == 10


# --- item 11: arguments never raise OverflowError / RecursionError / OSError ---------------------


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: vdrone.simulate(seed=-1), "seed"),
        (lambda: vdrone.simulate(seed=2**64), "seed"),
        (lambda: vdrone.Plant(seed=-1), "seed"),
        (lambda: vdrone.Plant(seed=2**64), "seed"),
        (lambda: vdrone.simulate(duration=10**400), "duration"),
        (lambda: vdrone.simulate_many([None], workers=2**64), "workers"),
        (lambda: vdrone.simulate_many([None], workers=10**6), "workers"),
        (lambda: vdrone.simulate(duration=0.1, mcap=""), "mcap"),
    ],
)
def test_out_of_range_arguments_are_value_errors(call: Any, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        call()


def test_recursive_and_deep_configs_are_config_errors() -> None:
    d: dict[str, Any] = {}
    d["scenario"] = d
    with pytest.raises(vdrone.ConfigError, match="contains itself"):
        vdrone.Config(d)
    lst: list[Any] = []
    lst.append(lst)
    with pytest.raises(vdrone.ConfigError, match="contains itself"):
        vdrone.Config({"scenario": {"step": lst}})
    deep: dict[str, Any] = {}
    node = deep
    for _ in range(5000):
        node["x"] = {}
        node = node["x"]
    with pytest.raises(vdrone.ConfigError, match="nested deeper"):
        vdrone.Config(deep)
    with pytest.raises(vdrone.ConfigError, match="nested deeper"):
        vdrone.simulate({"scenario": deep}, duration=0.1)
    cfg = vdrone.Config()
    with pytest.raises(vdrone.ConfigError, match="nested deeper"):
        cfg["scenario"] = deep
