"""The components of the simulator and the controller, usable alone.

Each class is the Rust class of ``vdrone._vdrone`` with a constructor that takes any ``config``
argument (``None`` = the ``paper`` preset, a preset name, a TOML path, a dict or a
:class:`~vdrone.Config`): the config is resolved and turned into JSON text here, in Python, and
the Rust side only parses it. Units are SI (see ``vdrone._vdrone``'s stubs for every method).
"""

from __future__ import annotations

from typing import Any, Self

from . import _vdrone
from .config import to_json

__all__ = ["Allocator", "Battery", "CascadeController", "HoverThrustEstimator", "Plant"]


def _json(config: Any) -> str | None:
    return None if config is None else to_json(config)


class CascadeController(_vdrone.CascadeController):
    """The vd-core cascade controller with the gains and nominal airframe of ``config``.

    ``controller`` is one of :data:`vdrone.CONTROLLERS`. The flight-stack comparators need
    measurements besides the state: pass ``acceleration=`` (m/s², NED) to
    :meth:`translational_tick` for the hover-thrust estimator (``px4-hover``, ``px4``) and
    ``bus_voltage=`` (V) with ``current=`` (A) for the battery compensations (``px4-battery``,
    ``px4``, ``ardupilot-battery``); ``bus_voltage=`` of :meth:`rotational_tick` for the voltage
    feed-forward (``vdo-vff``). A missing one raises :class:`vdrone.InputError`.
    """

    def __new__(cls, config: Any = None, *, controller: str = "vdo") -> Self:
        return super().__new__(cls, _json(config), controller=controller)


class Allocator(_vdrone.Allocator):
    """The coaxial X8 allocator with the nominal rotor model of ``config``."""

    def __new__(cls, config: Any = None) -> Self:
        return super().__new__(cls, _json(config))


class Battery(_vdrone.Battery):
    """The Thevenin battery pack of ``config`` (section ``battery``)."""

    def __new__(cls, config: Any = None) -> Self:
        return super().__new__(cls, _json(config))


class Plant(_vdrone.Plant):
    """The simulated vehicle of ``config`` (rigid body, 8 rotors, battery); ``seed`` (default: the
    config's) draws the motor mismatch."""

    def __new__(cls, config: Any = None, *, seed: int | None = None) -> Self:
        return super().__new__(cls, _json(config), seed=seed)


class HoverThrustEstimator(_vdrone.HoverThrustEstimator):
    """The PX4-style hover-thrust estimator of vd-core with the parameters
    (``controller.hover_thrust_estimator``), vehicle and rotor model of ``config``."""

    def __new__(cls, config: Any = None) -> Self:
        return super().__new__(cls, _json(config))
