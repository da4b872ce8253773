"""``vdrone.read_mcap`` on files that are not vdrone logs: a :class:`vdrone.LogError` naming the
file, never the ``mcap`` package's own exceptions, ``KeyError`` or ``struct.error``."""

from __future__ import annotations

from pathlib import Path

import pytest

import vdrone


def _raises_log_error(path: Path) -> vdrone.LogError:
    with pytest.raises(vdrone.LogError) as info:
        vdrone.read_mcap(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, ValueError)
    return info.value


def test_garbage_is_a_log_error(tmp_path: Path) -> None:
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(b"not an mcap file")
    _raises_log_error(bad)


def test_truncated_log_is_a_log_error(tmp_path: Path) -> None:
    path = tmp_path / "whole.mcap"
    vdrone.simulate(duration=1.0, controller="vdo", mcap=path)
    data = path.read_bytes()
    assert vdrone.read_mcap(path).duration > 0  # the whole file reads
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    _raises_log_error(cut)


def test_foreign_mcap_is_a_log_error(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        schema = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        channel = w.register_channel(topic="/state", message_encoding="json", schema_id=schema)
        w.add_message(channel, log_time=0, data=b"{}", publish_time=0)
        w.finish()
    err = _raises_log_error(path)
    assert "not a vdrone flight log" in str(err)


def test_missing_file_stays_an_os_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        vdrone.read_mcap(tmp_path / "nowhere.mcap")
