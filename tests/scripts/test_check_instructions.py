"""scripts/check_instructions.py: the +5 % rule on tick and whole-flight instruction counts."""

from __future__ import annotations

import pathlib
import types

import pytest
import script_loader

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "check_instructions.py"


def load() -> types.ModuleType:
    return script_loader.load("check_instructions")


def test_counts_above_the_tolerance_fail_and_others_pass(
    capsys: pytest.CaptureFixture[str],
) -> None:
    ci = load()
    base = {"a": 1000, "b": 1000, "c": 1000}
    # +4.9 % and -30 % are accepted; +5.1 % is a regression
    assert ci.compare(base, {"a": 1049, "b": 700, "c": 1000}, 0.05)
    assert not ci.compare(base, {"a": 1051, "b": 700, "c": 1000}, 0.05)
    assert "REGRESSED" in capsys.readouterr().out
    # a baseline entry that was not measured fails too
    assert not ci.compare(base, {"a": 1000, "b": 1000}, 0.05)


def test_the_whole_process_total_is_read_from_valgrinds_report() -> None:
    ci = load()
    stderr = (
        "==123== Callgrind, a call-graph generating cache profiler\n"
        "==123== Events    : Ir\n"
        "==123== Collected : 37247664\n"
        "==123== \n"
        "==123== I   refs:      37,247,664\n"
    )
    assert ci.parse_callgrind_total(stderr) == 37_247_664
    with pytest.raises(ValueError, match="Collected"):
        ci.parse_callgrind_total("==1== I   refs: 5\n")


def test_gungraun_output_is_parsed_per_benchmark() -> None:
    ci = load()
    text = (
        "instructions::ticks::rotational_tick_f64 f64:fixture::<f64>()\n"
        "  Instructions:                        1448|1448                 (No change)\n"
        "instructions::ticks::translational_tick_f32 f32:fixture::<f32>()\n"
        "  Instructions:                        1900|1899                 (+0.05%)\n"
    )
    assert ci.parse(text) == {"rotational_tick_f64": 1448, "translational_tick_f32": 1900}
