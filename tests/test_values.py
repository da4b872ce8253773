"""Issue 26 through the Python API: one domain for the battery, one rule for config files, config
messages that say what they found, configs refused before flying, and no crash scored as perfect
(docs/RELIABILITY.md rows 22-25). Everything happens in pytest's ``tmp_path``."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

import vdrone


def test_battery_step_keeps_the_domain_of_discharge() -> None:
    b = vdrone.Battery()
    with pytest.raises(vdrone.InputError, match="`current` = 100000"):
        b.step(1e5, 0.01)  # before: −778 V
    soc0 = b.soc
    assert soc0 == pytest.approx(0.95)
    errors = 0
    for _ in range(5):  # before: SoC −3.26 and 11 612 °C
        before = (b.soc, b.temperature)
        try:
            b.step(9999.0, 1.0)
        except vdrone.InputError as e:
            errors += 1
            assert "`current` = 9999" in str(e)
            assert (b.soc, b.temperature) == before  # an error changes nothing
        assert 0.0 <= b.soc <= 1.0 and b.temperature <= 1000.0
    assert errors >= 4
    empty = vdrone.Battery()
    empty.soc = 0.0
    with pytest.raises(vdrone.InputError, match="state of charge"):
        empty.step(1.0, 0.01)  # before: below 0
    assert empty.soc == 0.0


def test_config_files_follow_the_clis_rule(tmp_path: Path) -> None:
    empty = tmp_path / "empty.toml"
    empty.write_text("# nothing but a comment\n")
    with pytest.raises(vdrone.ConfigError, match=r"empty\.toml.*empty"):
        vdrone.Config.from_file(empty)  # before: the paper preset, silently
    big = tmp_path / "big.toml"
    big.write_text("seed = 1\n" + "# padding\n" * 200_000)  # 2 MB
    with pytest.raises(vdrone.ConfigError, match=r"big\.toml.*bytes"):
        vdrone.Config.from_file(big)  # before: accepted
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    with pytest.raises(vdrone.ConfigError, match="not a regular file"):
        vdrone.Config.from_file(fifo)  # before: blocked on the FIFO
    with pytest.raises(FileNotFoundError):
        vdrone.Config.from_file(tmp_path / "missing.toml")
    with pytest.raises(vdrone.ConfigError, match="empty"):
        vdrone.simulate(str(empty), duration=0.1)  # the same rule through `config=`
    ok = tmp_path / "ok.toml"
    ok.write_text("[scenario]\nduration = 0.5\n")
    assert vdrone.Config.from_file(ok)["scenario"]["duration"] == 0.5


def test_config_messages_say_what_they_found() -> None:
    # before: "trailing characters" (a too-long array from a dict)
    with pytest.raises(vdrone.ConfigError, match=r"scenario\.step.*exactly 3.*found 4"):
        vdrone.Config({"scenario": {"step": [1.0, 0.0, 0.0, 9.0]}}).validate()
    with pytest.raises(vdrone.ConfigError, match=r"vehicle\.inertia\[0\].*found 4"):
        vdrone.Config({"vehicle": {"inertia": [[1, 0, 0, 0], [0, 1, 0], [0, 0, 1]]}}).validate()
    # before: "duplicate key" with no key and no line
    with pytest.raises(vdrone.ConfigError, match=r"duration.*line 3"):
        vdrone.Config.from_toml("[scenario]\nduration = 1.0\nduration = 2.0\n")
    # before: "missing field velocity_p"
    cfg = vdrone.Config.from_toml("[controller.px4_gains]\nposition_p = [1.0, 1.0, 2.0]\n")
    assert cfg["controller"]["px4_gains"]["velocity_p"] == \
        vdrone.preset()["controller"]["px4_gains"]["velocity_p"]


def test_a_config_that_cannot_fly_is_refused_naming_its_keys() -> None:
    # before: validated, then "core error: parameter `allocation.arm_length`" at take-off
    cfg = vdrone.preset().with_values({"rotors.thrust_coefficient": 1e300})
    with pytest.raises(vdrone.ConfigError, match=r"rotors\.thrust_coefficient"):
        cfg.validate()


@pytest.mark.parametrize("values,end", [
    ({"run.abort_distance": 1e-9}, "diverged"),
    ({"scenario.settle_duration": 0.0, "battery.soc0": 0.04}, "battery-cutoff"),
])
def test_a_flight_that_ends_at_once_is_not_a_perfect_score(values: dict[str, float],
                                                           end: str) -> None:
    cfg = vdrone.preset().with_values({"scenario.duration": 2.0, **values})
    cmp = vdrone.compare(cfg, controllers=["baseline", "vdo"])
    for name, f in cmp.flights.items():
        assert f.end_reason == end, name
        m = f.metrics()
        assert math.isnan(m["norm"]["rmse"]) and math.isnan(m["z"]["mae"])  # before: 0.0
        assert f.summary()["whole.samples"] == m["samples"]
    assert "| — |" in cmp.to_markdown()
    assert " 0.0000 " not in cmp.to_text()
