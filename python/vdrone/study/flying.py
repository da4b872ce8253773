"""What every section of the study shares: :class:`Settings` (how much to fly), the configs of
its flights, flying them in batches that keep only a reduction of each, and the metrics a table
row takes from a flight. Imported by :mod:`~vdrone.study.sections` and
:mod:`~vdrone.study.montecarlo`; imports neither."""


from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .. import _vdrone
from ..config import PRESETS, Config, preset
from ..flight import Flight, simulate_many
from .catalogue import BUILT_CONTROLLERS, COMPOSITIONS, CONTROLLERS, RECOMMENDED

__all__ = [
    "Settings",
    "apply_overrides",
    "available_presets",
    "base_config",
    "endurance_of",
    "fly",
    "fly_reduced",
    "has_key",
    "resolve",
    "start_of",
    "stats",
    "window_of",
    "with_start",
]


@dataclass
class Settings:
    """How much to fly. :meth:`quick` is the short version the tests run."""

    duration: float = 300.0
    periods: tuple[float, ...] = (20.0, 10.0, 6.0, 5.0, 4.0)
    gains: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0)
    monte_carlo: int = 200
    #: Duration of every Monte Carlo flight (s); chosen with the energy budget of
    #: :func:`energy_budget` so that a cut-off is the exception.
    monte_carlo_duration: float = 180.0
    fault_time: float = 60.0
    fault_duration: float = 120.0
    workers: int | None = None
    progress: bool = True
    controllers: tuple[str, ...] = CONTROLLERS
    #: Presets of the headline Table II (each flown if it exists in this build).
    presets: tuple[str, ...] = ("paper", "realistic")
    #: Duration of the "from rest" Table II (s).
    rest_duration: float = 60.0
    #: Draws of the endurance experiment, and its longest flight (s).
    endurance_draws: int = 4
    endurance_duration: float = 1800.0
    #: Monte Carlo draws on ``realistic`` (the same draws as on ``paper``, the first ones) and
    #: the controllers flown there (the recommended one against the industry stacks).
    monte_carlo_realistic: int = 100
    realistic_controllers: tuple[str, ...] = (RECOMMENDED, "vdo-vff", "px4", "ardupilot")
    #: Sample rate (Hz) of the records the sections that need time series keep.
    record_hz: int = 20
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def quick(cls) -> Settings:
        """A few seconds of flying per section (for tests and smoke runs)."""
        return cls(
            duration=14.0, periods=(10.0, 5.0), gains=(1.0, 5.0), monte_carlo=3,
            monte_carlo_duration=12.0, fault_time=11.0, fault_duration=13.0, progress=False,
            controllers=(RECOMMENDED, "baseline", "ndo", "vdo", "px4", "ardupilot", "vdo-vff"),
            monte_carlo_realistic=3,
            rest_duration=12.0, endurance_draws=1, endurance_duration=20.0,
        )


def available_presets(names: tuple[str, ...]) -> list[str]:
    """The names of ``names`` that are presets of this build (``realistic`` may be missing)."""
    return [n for n in names if n in PRESETS]


def base_config(duration: float, preset_name: str = "paper", **overrides: Any) -> Config:
    cfg = preset(preset_name)
    cfg["scenario.duration"] = duration
    for key, value in overrides.items():
        cfg[key.replace("__", ".")] = value
    return cfg


def has_key(cfg: Config, dotted: str) -> bool:
    """``True`` if the dotted key exists in ``cfg`` (a key of a merge still to come may not)."""
    node: Any = cfg.to_dict()
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def apply_overrides(cfg: Config, overrides: dict[str, Any]) -> Config:
    """A copy of ``cfg`` with ``overrides`` (a value ``"@key"`` is copied from ``cfg[key]``)."""
    out = cfg.copy()
    for k, v in overrides.items():
        out[k] = cfg[v[1:]] if isinstance(v, str) and v.startswith("@") else v
    return out


def resolve(cfg: Config, controller: str) -> tuple[Config, str]:
    """The (config, built controller kind) that flies ``controller``: a controller of
    :data:`~vdrone.study.catalogue.COMPOSITIONS` that this build has no kind of is flown as its
    base kind with its overrides; every other name as it is."""
    if controller in COMPOSITIONS and controller not in BUILT_CONTROLLERS:
        kind, overrides = COMPOSITIONS[controller]
        return apply_overrides(cfg, overrides), kind
    return cfg, controller


def fly(jobs: list[tuple[Config, str]], settings: Settings, record: str | None = None,
        record_hz: int | None = None) -> list[Flight]:
    """Fly ``jobs`` (config, controller name; compositions resolved by :func:`resolve`)."""
    return simulate_many([resolve(c, k) for c, k in jobs], workers=settings.workers,
                         progress=settings.progress, record=record, record_hz=record_hz)


def fly_reduced(
    jobs: list[tuple[Config, str]], settings: Settings, reduce: Any, batch: int = 32,
    record: str | None = None, record_hz: int | None = None,
) -> list[Any]:
    """Fly ``jobs`` in batches and keep only ``reduce(flight)`` of each: a 300 s flight's record
    is ~24 MB, so thousands of them must not be held at once."""
    out: list[Any] = []
    for i in range(0, len(jobs), batch):
        out.extend(reduce(f) for f in fly(jobs[i:i + batch], settings, record, record_hz))
    return out


def stats(flight: Flight, window: Any) -> dict[str, float]:
    m = flight.metrics(window)
    return {
        "z_rmse": m["z"]["rmse"], "z_mae": m["z"]["mae"],
        "norm_rmse": m["norm"]["rmse"], "norm_mae": m["norm"]["mae"],
        "z_max": m["z"]["max"], "lift_loss_rmse": m["lift_loss"]["rmse"],
    }


def window_of(flight: Flight) -> Any:
    """After the transient when the flight is long enough, else the whole flight."""
    return "transient" if flight.duration > float(flight.config["scenario.transient"]) else None


def endurance_of(flight: Flight) -> float | None:
    """Time of the battery cut-off (s), or ``None`` if the flight did not end by it: the
    summary's ``endurance_s`` where the build has it, else the duration of a flight whose end
    reason is ``battery-cutoff``."""
    summary = flight.summary()
    if "endurance_s" in summary:
        e = summary["endurance_s"]
        return None if e is None or (isinstance(e, float) and math.isnan(e)) else float(e)
    return flight.duration if flight.end_reason == "battery-cutoff" else None


def with_start(cfg: Config, start: str | None) -> Config:
    """``cfg`` with ``scenario.start`` = ``start`` (``None``: the preset's default). A build
    without the key flies from rest, which is only allowed for ``start = "rest"``."""
    if start is None:
        return cfg
    if has_key(cfg, "scenario.start"):
        cfg["scenario.start"] = start
    elif start != "rest":
        raise _vdrone.InputError(f"scenario.start = {start!r}: this build has no such key")
    return cfg


def start_of(cfg: Config) -> str:
    """The start of a flight of ``cfg``: ``scenario.start``, or ``"rest"`` in a build without."""
    return str(cfg["scenario.start"]) if has_key(cfg, "scenario.start") else "rest"


