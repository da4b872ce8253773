"""vdrone.study.sitl: the study's section of the stored ArduCopter SITL runs and its 20 % rule."""

from __future__ import annotations

import json
import math
from pathlib import Path

from vdrone.study import sitl


def doc() -> dict:
    return {
        "flights": [
            {"name": "hover", "compensation": True, "tune": "default",
             "rmse_m": {"z": 0.010, "3d": 0.020}, "descent_m": {"max": 0.004},
             "hover_throttle": {"start": 0.48, "end": 0.48},
             "lift_max": {"start": 0.95, "end": 0.9}},
            {"name": "hover", "compensation": False, "tune": "default",
             "rmse_m": {"z": 0.010, "3d": 0.020}, "descent_m": {"max": 0.004}},
        ],
        "port": [{"name": "hover", "compensation": True, "controller": "ardupilot",
                  "rmse_m": {"z": 0.0119, "3d": 0.0300}, "descent_m": {"max": 0.004},
                  "hover_throttle": {"end": 0.24}, "lift_max": {"end": 0.95}}],
        "paired": [{"name": "hover", "compensation": True, "controller": "vdrone",
                    "rmse_m": {"z": 0.001, "3d": 0.002}, "descent_m": {"max": 0.0}}],
    }


def test_the_20_percent_rule_is_relative_to_the_firmware() -> None:
    v = {(r["compensation"], r["metric"]): r for r in sitl.verdicts(doc())}
    z = v[(True, "z RMSE* (m)")]
    assert math.isclose(z["relative"], 0.19) and z["within"] is True
    d3 = v[(True, "3-D RMSE* (m)")]
    assert math.isclose(d3["relative"], 0.5) and d3["within"] is False
    ht = v[(True, "learnt hover throttle T̂_h at the end")]
    assert math.isclose(ht["relative"], -0.5) and ht["within"] is False
    # a firmware flight without its port flight is not judged
    assert all(r["within"] is None for (c, _), r in v.items() if not c)


def test_the_section_shows_the_firmware_beside_the_controllers() -> None:
    text = "\n".join(sitl.markdown(doc()))
    assert "| hover | 3-D RMSE* (m) | 0.0200 | 0.0300 | 0.0020 |" in text
    assert "**differs by more than 20 %**" in text and "within 20 %" in text
    assert "no port figure" in text
    assert sitl.markdown(None)[-2].startswith("No stored SITL runs")


def test_the_stored_document_reads(tmp_path: Path) -> None:
    assert sitl.read(tmp_path) is None
    (tmp_path / "docs" / "sitl").mkdir(parents=True)
    (tmp_path / "docs" / "sitl" / "results.json").write_text(json.dumps(doc()))
    d = sitl.read(tmp_path)
    assert d is not None and len(d["flights"]) == 2
    name, rows, why = sitl.load(tmp_path, "paper", 2026, 180.0, 200)
    assert name is None and rows is None and "not the 200 Monte Carlo draws" in why
