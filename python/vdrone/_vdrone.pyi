"""Type stubs of the Rust extension module ``vdrone._vdrone`` (crate ``vd-py``).

Units: SI (m, m/s, rad, rad/s, N, N m, V, A, s), temperatures in °C; earth NED, body FRD;
quaternions ``[w, x, y, z]`` (body → earth).

The component classes take their config as JSON text (``config_json``; ``None`` = the ``paper``
preset); the public classes of :mod:`vdrone.components` subclass them and accept any ``config``.
Errors are chosen by the Rust error variant: :class:`ConfigError`, :class:`ConfigTypeError`,
:class:`InputError`, :class:`LogError` (all :class:`VdroneError`, a ``ValueError``).
"""

from collections.abc import Callable, Iterable
from typing import Any, Generic, Self, TypedDict, TypeVar, final

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

__all__ = [
    "FLIGHT_ARRAYS",
    "GIT_COMMIT",
    "MAX_TIME_STEP",
    "NDO",
    "PAPER_TABLE_II",
    "SMO",
    "VDO",
    "Allocator",
    "Battery",
    "CascadeController",
    "ConfigError",
    "ConfigTypeError",
    "HoverThrustEstimator",
    "InputError",
    "LogError",
    "Plant",
    "VdroneError",
    "__version__",
    "comparison_report",
    "controller_descriptions",
    "controllers",
    "end_reasons",
    "improvement",
    "json_to_toml",
    "metrics",
    "normalize_json",
    "preset_json",
    "read_config_file",
    "record_metrics",
    "simulate_many",
    "toml_to_json",
    "write_mcap",
]

__version__: str
#: The git commit the extension was built from (``"unknown"`` outside a git checkout).
GIT_COMMIT: str
MAX_TIME_STEP: float
#: The record schema: ``(name, per-sample shape, dtype, unit, MCAP topic, MCAP field)`` per field.
FLIGHT_ARRAYS: tuple[tuple[str, tuple[int, ...], str, str, str, str], ...]
PAPER_TABLE_II: dict[str, dict[str, float]]

_F64 = npt.NDArray[np.float64]
_ArrayLike = npt.ArrayLike

class VdroneError(ValueError):
    """Base of every error vdrone raises for a bad config, input or log (a ValueError)."""

class ConfigError(VdroneError):
    """A config key or value, or a component parameter, is invalid; names the key path and value."""

class ConfigTypeError(ConfigError, TypeError):
    """A config value has the wrong type (also a TypeError); names the key path."""

class InputError(VdroneError):
    """A run-time argument or measurement is invalid; names it and its value."""

class LogError(VdroneError):
    """A flight record or log cannot be read or written."""

def preset_json(name: str) -> str:
    """JSON text of the preset ``name`` (only ``paper``)."""

def read_config_file(path: str) -> str:
    """The text of a config file: a regular file of at most 1 MiB with at least one key (the rule
    of ``vd-sim --config``); else ``ConfigError`` naming the file (``OSError`` if unreadable)."""

def toml_to_json(text: str) -> str:
    """Parse and validate a TOML config; returns JSON text."""

def json_to_toml(json: str) -> str:
    """Validate a JSON config; returns TOML text."""

def normalize_json(json: str) -> str:
    """Validate a JSON config; returns it with every key present."""

def simulate_many(
    jobs: Iterable[tuple[str, str, str | None]],
    workers: int | None = None,
    progress: Callable[[list[float]], object] | None = None,
) -> list[dict[str, Any]]:
    """Run ``(config_json, controller, mcap_path)`` jobs in parallel; one flight dict each."""

def write_mcap(path: str, flight: dict[str, Any]) -> None:
    """Write a flight dict to an MCAP file."""

def metrics(
    t: _ArrayLike,
    position: _ArrayLike,
    position_ref: _ArrayLike,
    lift_loss: _ArrayLike,
    lift_loss_estimate: _ArrayLike,
    start: float,
    end: float,
) -> dict[str, Any]:
    """Paper metrics (RMSE, MAE, max per axis) over ``[start, end]`` s (NaN when empty)."""

def record_metrics(flight: dict[str, Any]) -> dict[str, Any]:
    """``{"whole", "after_transient", "battery"}`` metrics of a flight dict's arrays."""

def controllers() -> tuple[str, ...]:
    """Every controller name."""

def end_reasons() -> tuple[str, ...]:
    """Every flight end reason."""

def controller_descriptions() -> dict[str, str]:
    """Controller name → what it is (``ControllerKind::description``)."""

def improvement(reference: float, value: float) -> float:
    """Relative improvement (%) of ``value`` over ``reference`` (``report::improvement``)."""

def comparison_report(
    flights: list[dict[str, Any]], label: str = "paper", with_paper: bool = True
) -> tuple[str, str]:
    """``(table_text, json_text)`` of ``vd-sim compare`` for flight dicts flown on one config."""

_Estimate = TypeVar("_Estimate", float, _F64)

class _ForceObserver(Generic[_Estimate]):
    """The step methods VDO and NDO share (stub only: the runtime classes have no common base).
    ``update`` returns the new estimate, ``run`` the estimate after every sample."""

    def update(
        self,
        velocity: _ArrayLike,
        attitude: _ArrayLike,
        body_rate: _ArrayLike,
        applied_thrust: float,
        dt: float,
    ) -> _Estimate: ...
    def run(
        self,
        velocity: _ArrayLike,
        attitude: _ArrayLike,
        body_rate: _ArrayLike,
        applied_thrust: _ArrayLike,
        dt: _ArrayLike,
    ) -> _F64: ...

@final
class VDO(_ForceObserver[float]):
    """Voltage drop observer: lift-loss estimate Δf̂ (N)."""

    def __new__(
        cls,
        gain: float | None = None,
        initial_estimate: float | None = None,
        *,
        mass: float | None = None,
        gravity: float | None = None,
        variant: str = "corrected",
    ) -> VDO: ...
    @property
    def lift_loss(self) -> float: ...
    @property
    def gain(self) -> float: ...
    def reset(self) -> None: ...

@final
class NDO(_ForceObserver[_F64]):
    """Nonlinear disturbance observer: force-disturbance estimate ΔF̂ (N, NED)."""

    def __new__(
        cls,
        gain: _ArrayLike | None = None,
        initial_estimate: _ArrayLike | None = None,
        *,
        mass: float | None = None,
        gravity: float | None = None,
    ) -> NDO: ...
    @property
    def force(self) -> _F64: ...
    def reset(self) -> None: ...

@final
class SMO:
    """Fixed-time sliding mode observer: torque-disturbance estimate τ̂_dis (N m, FRD)."""

    def __new__(
        cls,
        l1: float | None = None,
        l2: float | None = None,
        l3: float | None = None,
        *,
        inertia: _ArrayLike | None = None,
    ) -> SMO: ...
    @property
    def torque(self) -> _F64: ...
    def reset(self) -> None: ...
    def update(self, body_rate: _ArrayLike, applied_torque: _ArrayLike, dt: float) -> _F64: ...
    def run(self, body_rate: _ArrayLike, applied_torque: _ArrayLike, dt: _ArrayLike) -> _F64: ...

@disjoint_base
class HoverThrustEstimator:
    """PX4-style hover-thrust estimator: normalised hover thrust T̂_h (dimensionless)."""

    def __new__(cls, config_json: str | None = None) -> Self: ...
    @property
    def estimate(self) -> float: ...
    @property
    def thrust_max(self) -> float: ...
    def reset(self) -> None: ...
    def update(self, thrust: float, up_acceleration: float, dt: float) -> dict[str, Any]: ...
    def run(
        self, thrust: _ArrayLike, up_acceleration: _ArrayLike, dt: _ArrayLike
    ) -> dict[str, npt.NDArray[Any]]: ...

@disjoint_base
class CascadeController:
    """The vd-core cascade controller with the gains of a simulation config."""

    def __new__(cls, config_json: str | None = None, *, controller: str = "vdo") -> Self: ...
    @property
    def controller(self) -> str: ...
    @property
    def setpoint(self) -> dict[str, Any]: ...
    def translational_tick(
        self,
        position: _ArrayLike,
        velocity: _ArrayLike,
        attitude: _ArrayLike,
        body_rate: _ArrayLike,
        position_ref: _ArrayLike,
        dt: float,
        *,
        velocity_ref: _ArrayLike | None = None,
        acceleration_ref: _ArrayLike | None = None,
        jerk_ref: _ArrayLike | None = None,
        yaw_ref: float = 0.0,
        yaw_rate_ref: float = 0.0,
        acceleration: _ArrayLike | None = None,
        bus_voltage: float | None = None,
        current: float | None = None,
    ) -> dict[str, Any]:
        """One translational tick; ``acceleration`` (m/s², NED), ``bus_voltage`` (V) and
        ``current`` (A) are the measurements the flight-stack comparators need."""
    def rotational_tick(
        self,
        attitude: _ArrayLike,
        body_rate: _ArrayLike,
        dt: float,
        *,
        bus_voltage: float | None = None,
    ) -> dict[str, Any]: ...

@disjoint_base
class Allocator:
    """The coaxial X8 allocator with the nominal rotor model of a simulation config."""

    def __new__(cls, config_json: str | None = None) -> Self: ...
    @property
    def thrust_limits(self) -> tuple[float, float]: ...
    @property
    def effectiveness(self) -> _F64: ...
    def allocate(
        self, collective: float, torque: _ArrayLike, *, voltage: float | None = None
    ) -> dict[str, Any]: ...

class _Discharge(TypedDict):
    """What ``Battery.discharge`` / ``discharge_power`` return: ``(N,)`` arrays, one sample per
    step taken, and why the discharge stopped."""

    t: _F64
    current: _F64
    voltage: _F64
    cell_voltage: _F64
    soc: _F64
    temperature: _F64
    end_reason: str

@disjoint_base
class Battery:
    """Thevenin battery pack of a simulation config."""

    def __new__(cls, config_json: str | None = None) -> Self: ...
    @property
    def soc(self) -> float: ...
    @soc.setter
    def soc(self, soc: float) -> None: ...
    @property
    def temperature(self) -> float: ...
    @temperature.setter
    def temperature(self, temperature: float) -> None: ...
    @property
    def voltage(self) -> float: ...
    @property
    def cell_voltage(self) -> float: ...
    @property
    def ocv(self) -> float: ...
    @property
    def emf(self) -> float: ...
    @property
    def current(self) -> float: ...
    @property
    def capacity_ah(self) -> float: ...
    @property
    def cut_off(self) -> bool: ...
    def step(self, current: float, dt: float) -> float: ...
    def discharge(self, currents: _ArrayLike, dt: float) -> _Discharge: ...
    def discharge_power(self, powers: _ArrayLike, dt: float) -> _Discharge: ...

@disjoint_base
class Plant:
    """The simulated vehicle: rigid body, 8 rotors, battery."""

    def __new__(cls, config_json: str | None = None, *, seed: int | None = None) -> Self: ...
    @property
    def position(self) -> _F64: ...
    @property
    def velocity(self) -> _F64: ...
    @property
    def attitude(self) -> _F64: ...
    @property
    def body_rate(self) -> _F64: ...
    @property
    def rotor_speeds(self) -> _F64: ...
    @property
    def time(self) -> float: ...
    @property
    def soc(self) -> float: ...
    @property
    def speed_constants(self) -> _F64: ...
    def set_state(
        self,
        *,
        position: _ArrayLike | None = None,
        velocity: _ArrayLike | None = None,
        attitude: _ArrayLike | None = None,
        body_rate: _ArrayLike | None = None,
        rotor_speeds: _ArrayLike | None = None,
        time: float | None = None,
    ) -> None: ...
    def hover_speeds(self) -> _F64: ...
    def set_hover(self, position: _ArrayLike) -> _F64: ...
    def step(self, commands: _ArrayLike, dt: float) -> dict[str, Any]: ...
    def step_rotor_speeds(self, rotor_speeds: _ArrayLike, dt: float) -> dict[str, Any]: ...
    def run_rotor_speeds(self, rotor_speeds: _ArrayLike, dt: float) -> dict[str, Any]: ...
