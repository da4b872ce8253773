"""The study's catalogue: every controller is described, the draws are one seeded sequence."""

from __future__ import annotations

import vdrone
from vdrone.study import catalogue


def test_every_controller_of_the_wheel_is_in_the_study_and_described() -> None:
    # a composition (the recommended controller) is flown from config keys by a build without
    # its kind
    assert set(catalogue.CONTROLLERS) == set(vdrone.CONTROLLERS) | set(catalogue.COMPOSITIONS)
    assert catalogue.CONTROLLERS[0] == catalogue.RECOMMENDED
    assert set(catalogue.DESCRIPTIONS) == set(catalogue.CONTROLLERS)
    assert set(catalogue.PAPER_TABLE_II) <= set(catalogue.CONTROLLERS)
    assert all(catalogue.DESCRIPTIONS[c] for c in catalogue.CONTROLLERS)


def test_paper_table_ii_is_the_papers_and_gives_its_claimed_improvements() -> None:
    # the paper's Table II, as printed (e_z, real flight, > 280 s)
    assert catalogue.PAPER_TABLE_II == {
        "baseline": {"rmse": 0.7436, "mae": 0.6388},
        "ndo": {"rmse": 0.0260, "mae": 0.0227},
        "vdo": {"rmse": 0.0239, "mae": 0.0197},
    }
    p = catalogue.PAPER_TABLE_II
    # the paper's claim: VDO improves e_z RMSE by 8.08 % and MAE by 13.22 % over NDO
    assert abs(vdrone._vdrone.improvement(p["ndo"]["rmse"], p["vdo"]["rmse"]) - 8.08) < 0.01
    assert abs(vdrone._vdrone.improvement(p["ndo"]["mae"], p["vdo"]["mae"]) - 13.22) < 0.01
    assert vdrone._vdrone.improvement(2.0, 1.0) == 50.0


def test_monte_carlo_draws_are_a_prefix_of_one_sequence_within_their_ranges() -> None:
    short, long = catalogue.monte_carlo_draws(3), catalogue.monte_carlo_draws(50)
    assert long[:3] == short
    assert catalogue.monte_carlo_draws(3, seed=1) != short
    base = vdrone.preset()
    for d in long:
        assert 1 <= d["seed"] < 2**31
        r = catalogue.MONTE_CARLO_RANGES
        lo, hi = r["battery.r0_per_cell ×"]
        assert lo <= d["battery.r0_per_cell"] / base["battery.r0_per_cell"] <= hi
        lo, hi = r["battery.capacity_ah ×"]
        assert lo <= d["battery.capacity_ah"] / base["battery.capacity_ah"] <= hi
        lo, hi = r["battery.soc0"]
        assert lo <= d["battery.soc0"] <= hi
        lo, hi = r["battery.ambient_temperature_c"]
        assert lo <= d["battery.ambient_temperature_c"] <= hi
        cfg = base.copy()
        for k, v in d.items():
            cfg[k] = v
        cfg.validate()


def test_faults_and_noise_are_valid_config_keys() -> None:
    for values in [catalogue.SENSOR_NOISE, *catalogue.FAULTS.values()]:
        cfg = vdrone.preset()
        for k, v in values.items():
            cfg[k] = v
        cfg.validate()
