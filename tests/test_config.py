"""Config: pickling (for process pools), equality, and the JSON the Rust side is given."""

from __future__ import annotations

import copy
import json
import pickle
import subprocess
import sys

import pytest

import vdrone
from vdrone.config import to_json


def edited() -> vdrone.Config:
    cfg = vdrone.preset()
    cfg["scenario.duration"] = 7.5
    cfg["battery"]["soc0"] = 0.8
    cfg["controller.ndo.gain"] = [1.0, 2.0, 3.0]
    return cfg


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_config_pickles_to_an_equal_independent_copy(protocol: int) -> None:
    cfg = edited()
    back = pickle.loads(pickle.dumps(cfg, protocol=protocol))
    assert isinstance(back, vdrone.Config)
    assert back == cfg and back.to_dict() == cfg.to_dict()
    back["scenario.duration"] = 1.0
    assert cfg["scenario.duration"] == 7.5
    assert copy.deepcopy(cfg) == cfg


def test_config_survives_pickle_in_a_fresh_interpreter() -> None:
    cfg = edited()
    code = (
        "import pickle, sys\n"
        "cfg = pickle.loads(sys.stdin.buffer.read())\n"
        "print(type(cfg).__module__, cfg['scenario.duration'], cfg['controller.ndo.gain'],"
        " cfg.validate()['battery.soc0'])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(cfg),
                         capture_output=True, check=True).stdout.decode()
    assert out.split() == ["vdrone.config", "7.5", "[1.0,", "2.0,", "3.0]", "0.8"]


def test_configs_compare_by_content() -> None:
    assert vdrone.preset() == vdrone.preset()
    assert edited() != vdrone.preset()
    assert vdrone.preset() == vdrone.preset().to_dict()


def test_the_rust_side_is_given_validated_json() -> None:
    """`to_json` resolves any config argument in Python; the binding parses only JSON text."""
    text = to_json({"scenario": {"duration": 3.0}})
    data = json.loads(text)
    assert data["scenario"]["duration"] == 3.0 and "battery" in data  # normalised
    direct = vdrone._vdrone.Battery(text)
    assert direct.soc == vdrone.Battery({"scenario": {"duration": 3.0}}).soc
    with pytest.raises(vdrone.ConfigTypeError):
        vdrone._vdrone.Battery('{"seed": "x"}')


def test_errors_pickle() -> None:
    err = pickle.loads(pickle.dumps(vdrone.ConfigError("invalid config: `x` = 1")))
    assert type(err) is vdrone.ConfigError and str(err) == "invalid config: `x` = 1"


def test_with_values_sets_dotted_keys_on_a_copy() -> None:
    cfg = vdrone.preset()
    other = cfg.with_values({"scenario.duration": 3.0, "battery": {**cfg["battery"], "soc0": 0.5}})
    assert other["scenario"]["duration"] == 3.0 and other["battery.soc0"] == 0.5
    assert cfg == vdrone.preset()
