"""vdrone — accurate multirotor control under battery voltage drop.

A Rust implementation of "Accurate Control under Voltage Drop for Rotor Drones" (Liu et al.,
arXiv 2503.09017): the cascade controller with the voltage drop observer (VDO), the NDO it is
compared with and the fixed-time sliding mode observer (SMO), a coaxial-octocopter simulator with
a sagging Thevenin battery, and analysis tools.

Units are SI everywhere (temperatures °C, capacity A h); earth frame NED, body frame FRD.

Errors: every error vdrone raises for a bad config, argument or log is a :class:`VdroneError`, a
``ValueError``: :class:`ConfigError` (a config key or value, or a component parameter;
:class:`ConfigTypeError` when the value has the wrong type, also a ``TypeError``),
:class:`InputError` (a run-time argument or measurement: non-finite, wrong shape, bad ``dt``,
missing measurement) and :class:`LogError` (a flight record or log). Each message names the key or
argument and its value. A Python argument of the wrong type is a ``TypeError``, a failed file
operation an ``OSError``.

Quick start::

    import vdrone
    flight = vdrone.simulate("paper", controller="vdo", duration=20.0)
    print(flight.metrics("transient")["z"])
    cmp = vdrone.compare(duration=20.0)
    print(cmp.to_markdown())

Real flights (``pip install vdrone[logs]``)::

    log = vdrone.logs.read_log("flight.ulg")       # PX4 ULog/sdlog2, ArduPilot DataFlash
    r = vdrone.replay(log)                          # VDO and NDO over the hover
    fit = vdrone.fit_battery(log)                   # the simulator's pack, [battery] section
    p = vdrone.predict_voltage(fit, other_log)      # that pack over another flight, RMS
"""

from __future__ import annotations

from typing import Any

from . import logs
from ._vdrone import (
    NDO,
    SMO,
    VDO,
    ConfigError,
    ConfigTypeError,
    InputError,
    LogError,
    VdroneError,
    __version__,
)
from .battery_fit import BatteryFit, fit_battery
from .battery_predict import Prediction, predict_voltage
from .components import Allocator, Battery, CascadeController, HoverThrustEstimator, Plant
from .config import Config, preset
from .flight import (
    ARRAYS,
    CONTROLLERS,
    Comparison,
    Flight,
    compare,
    simulate,
    simulate_many,
)
from .mcap_io import read_mcap
from .replay import Replay, replay
from .sweep import sweep

__all__ = [
    "ARRAYS",
    "CONTROLLERS",
    "NDO",
    "SMO",
    "VDO",
    "Allocator",
    "Battery",
    "BatteryFit",
    "CascadeController",
    "Comparison",
    "Config",
    "ConfigError",
    "ConfigTypeError",
    "Flight",
    "HoverThrustEstimator",
    "InputError",
    "LogError",
    "Plant",
    "Prediction",
    "Replay",
    "VdroneError",
    "__version__",
    "compare",
    "fit_battery",
    "logs",
    "plot",
    "predict_voltage",
    "preset",
    "read_mcap",
    "replay",
    "simulate",
    "simulate_many",
    "sweep",
]


def __getattr__(name: str) -> Any:
    """Import ``vdrone.plot`` (matplotlib) lazily."""
    if name == "plot":
        import importlib

        return importlib.import_module(".plot", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
