"""The :class:`Flight` record of one run: per-sample numpy arrays (SI units, NED earth frame, FRD
body frame), its metadata and config, and its metrics (computed by the Rust ``vd_sim::metrics``).

This module knows nothing of running flights (:mod:`vdrone.flight` flies them and imports it, never
the other way round); :func:`vdrone.read_mcap` builds the same record from a log.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _vdrone
from ._optional import require
from .config import Config, resolve

if TYPE_CHECKING:
    import pandas

__all__ = [
    "ARRAYS",
    "FIELDS",
    "RECORD_MODES",
    "Flight",
    "copy_metrics",
    "flatten_metrics",
    "metrics_identical",
]

#: The record schema, from the Rust core (``vd_sim::record::FIELDS``): one
#: ``(name, per-sample shape, dtype, unit, MCAP topic, MCAP field)`` per array, in record order.
FIELDS: tuple[tuple[str, tuple[int, ...], str, str, str, str], ...] = _vdrone.FLIGHT_ARRAYS

#: The per-sample arrays of a :class:`Flight` with their unit and shape (N samples).
ARRAYS: dict[str, tuple[str, str]] = {
    name: (unit, "N" + "".join(f"×{w}" for w in shape))
    for name, shape, _dtype, unit, _topic, _key in FIELDS
}

_DTYPES: dict[str, type[np.generic]] = {
    name: (np.bool_ if dtype == "bool" else np.float64) for name, _, dtype, *_ in FIELDS
}

_META = ("controller", "end_reason", "duration", "controller_faults", "wall_time")

#: Values of ``record=`` / ``run.record``: ``"full"`` keeps every sample (at ``run.log_hz``, or
#: ``run.record_hz``), ``"metrics"`` none (the metrics are computed while flying either way).
RECORD_MODES: tuple[str, ...] = ("full", "metrics")


def copy_metrics(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of a (nested) metrics dict."""
    return {k: copy_metrics(v) if isinstance(v, Mapping) else v for k, v in metrics.items()}


def metrics_identical(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    """``True`` if two (nested) metrics dicts have the same keys and bit-identical values (NaN
    equals NaN, ``0.0`` differs from ``-0.0``)."""
    fa, fb = flatten_metrics(a), flatten_metrics(b)
    if fa.keys() != fb.keys():
        return False
    for k, x in fa.items():
        y = fb[k]
        if isinstance(x, float) or isinstance(y, float):
            if np.float64(x).tobytes() != np.float64(y).tobytes():
                return False
        elif x != y:
            return False
    return True


def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"whole": {"z": {"rmse": ...}}}`` → ``{"whole.z.rmse": ...}`` (dotted keys)."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_metrics(v, key + "."))
        else:
            out[key] = v
    return out


def _seconds(value: Any, key: str) -> float:
    """A flight's ``duration`` / ``wall_time``: a finite number of seconds >= 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"flight data `{key}` must be a number (s), got {type(value).__name__}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range
        v = math.inf
    if not (math.isfinite(v) and v >= 0):
        raise _vdrone.InputError(f"flight data `{key}` = {value!r} (expected a finite time >= 0 s)")
    return v


def _count(value: Any, key: str) -> int:
    """A flight's ``controller_faults``: an int in ``[0, 2**64)`` (the simulator's ``u64``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"flight data `{key}` must be an int, got {type(value).__name__}")
    if not 0 <= int(value) < 2**64:
        raise _vdrone.InputError(f"flight data `{key}` = {value} (expected 0 <= {key} < 2**64)")
    return int(value)


def _time(value: Any, what: str) -> float:
    """One end of a ``window`` (s): a real number (finite or not; the caller checks)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`window`: the {what} must be a number (s), got {value!r}")
    try:
        return float(value)
    except OverflowError:  # an int beyond the float range, e.g. 10**400
        raise _vdrone.InputError(f"`window`: the {what} = {value} (expected a finite time in s)"
                                 ) from None


class Flight:
    """One flight: per-sample numpy arrays (see :data:`ARRAYS` for units and shapes) plus
    ``controller``, ``end_reason``, ``duration`` (s), ``controller_faults``, ``wall_time`` (s)
    and ``config`` (the :class:`~vdrone.Config` flown).

    Returned by :func:`simulate` and :func:`vdrone.read_mcap`; both are interchangeable.
    """

    t: npt.NDArray[np.float64]
    position: npt.NDArray[np.float64]
    position_ref: npt.NDArray[np.float64]
    velocity: npt.NDArray[np.float64]
    velocity_ref: npt.NDArray[np.float64]
    attitude: npt.NDArray[np.float64]
    euler: npt.NDArray[np.float64]
    euler_ref: npt.NDArray[np.float64]
    body_rate: npt.NDArray[np.float64]
    thrust_command: npt.NDArray[np.float64]
    torque_command: npt.NDArray[np.float64]
    throttle: npt.NDArray[np.float64]
    rotor_speed: npt.NDArray[np.float64]
    battery_voltage: npt.NDArray[np.float64]
    battery_current: npt.NDArray[np.float64]
    soc: npt.NDArray[np.float64]
    battery_temperature: npt.NDArray[np.float64]
    battery_ocv: npt.NDArray[np.float64]
    lift_loss: npt.NDArray[np.float64]
    lift_loss_estimate: npt.NDArray[np.float64]
    force_estimate: npt.NDArray[np.float64]
    torque_disturbance: npt.NDArray[np.float64]
    torque_disturbance_estimate: npt.NDArray[np.float64]
    hover_throttle: npt.NDArray[np.float64]
    battery_scale: npt.NDArray[np.float64]
    saturated: npt.NDArray[np.bool_]
    controller: str
    end_reason: str
    duration: float
    controller_faults: int
    wall_time: float
    config: Config
    _flight_metrics: dict[str, Any] | None

    def __init__(self, data: Mapping[str, Any]) -> None:
        """Build from a mapping with every array of :data:`ARRAYS`, the metadata fields and
        ``config`` (a config-like) or ``config_json`` (JSON text)."""
        for name in ARRAYS:
            if name not in data:
                raise _vdrone.LogError(f"flight data has no `{name}`")
            arr: npt.NDArray[Any] = np.ascontiguousarray(
                np.asarray(data[name], dtype=_DTYPES[name]))
            arr.setflags(write=False)
            setattr(self, name, arr)
        for key in _META:
            if key not in data:
                raise _vdrone.LogError(f"flight data has no `{key}`")
        self.controller = str(data["controller"])
        self.end_reason = str(data["end_reason"])
        self.duration = _seconds(data["duration"], "duration")
        self.controller_faults = _count(data["controller_faults"], "controller_faults")
        self.wall_time = _seconds(data["wall_time"], "wall_time")
        if "config_json" in data:
            self.config = Config(json.loads(data["config_json"]))
        else:
            self.config = resolve(data.get("config"))
        metrics = data.get("metrics")
        # a flight read from a log has no metrics yet: they are computed from its samples when
        # first asked for (a real flight converted to MCAP has NaN where it has no signal, e.g.
        # no reference, and then has no tracking metrics, but it can still be read)
        self._flight_metrics = None if metrics is None else copy_metrics(metrics)

    @property
    def flight_metrics(self) -> dict[str, Any]:
        """The flight's metrics (whole flight, after the transient, battery), as computed while
        flying (``vd_sim::metrics``), or from the samples for a flight read from a log. Raises
        :class:`~vdrone.InputError` naming the field if the samples are not finite (a real
        flight without a reference)."""
        if self._flight_metrics is None:
            d = {name: getattr(self, name) for name in ARRAYS}
            d.update({k: getattr(self, k) for k in _META})
            d["config_json"] = self.config.to_json()
            self._flight_metrics = copy_metrics(_vdrone.record_metrics(d))
        return self._flight_metrics

    def __len__(self) -> int:
        """Number of samples N."""
        return int(self.t.shape[0])

    def __repr__(self) -> str:
        return (
            f"Flight(controller={self.controller!r}, end_reason={self.end_reason!r}, "
            f"duration={self.duration:.3f} s, samples={len(self)})"
        )

    def __reduce__(self) -> tuple[type[Flight], tuple[dict[str, Any]]]:
        """Pickle as :meth:`to_dict` (arrays, metadata and the config as JSON text)."""
        return (Flight, (self.to_dict(),))

    def to_dict(self) -> dict[str, Any]:
        """Every array and metadata field as a dict, the config as ``config_json`` (JSON text),
        the flight's metrics as ``metrics`` (once computed: a flight read from a log computes them
        when first asked for)."""
        d: dict[str, Any] = {name: getattr(self, name) for name in ARRAYS}
        for k in _META:
            d[k] = getattr(self, k)
        d["config_json"] = self.config.to_json()
        if self._flight_metrics is not None:
            d["metrics"] = copy_metrics(self._flight_metrics)
        return d

    def equals(self, other: Flight) -> bool:
        """``True`` if every array is bit-identical and the metadata (except wall time) and the
        metrics agree (bit for bit; NaN equals NaN)."""
        return (
            all(np.array_equal(getattr(self, n), getattr(other, n)) for n in ARRAYS)
            and all(getattr(self, k) == getattr(other, k) for k in _META if k != "wall_time")
            and self.config == other.config
            and (
                # metrics not yet computed are a function of the identical samples above
                self._flight_metrics is None
                or other._flight_metrics is None
                or metrics_identical(self._flight_metrics, other._flight_metrics)
            )
        )

    @property
    def record_mode(self) -> str:
        """``run.record`` of the flight: ``"full"`` or ``"metrics"`` (no sample kept)."""
        return str(self.config["run"].get("record", "full"))

    @property
    def endurance_s(self) -> float | None:
        """Endurance (s): the time of the battery cut-off if the flight ended ``battery-cutoff``
        (the pack protector, ``battery.cutoff_filter_s``), else ``None`` (the flight did not run
        the pack down). As ``endurance_s`` of ``vd-sim run --json``."""
        return self.duration if self.end_reason == "battery-cutoff" else None

    def summary(self) -> dict[str, Any]:
        """One flat row: ``controller``, ``end_reason``, ``duration`` (s), ``endurance_s`` (s, or
        ``None``: :attr:`endurance_s`), ``controller_faults``, ``seed`` and every metric
        accumulated while flying under a dotted name
        (``whole.z.rmse`` in m, ``after_transient.samples``, ``battery.v_end`` in V, ...; see
        :meth:`metrics`). Figures of an empty window are NaN, its ``samples`` 0; so are those of
        a window whose samples span less than 0.1 s (``vd_sim::metrics::MIN_WINDOW_SPAN``: a
        flight that ended at its first samples), with its true ``samples``."""
        row: dict[str, Any] = {
            "controller": self.controller,
            "end_reason": self.end_reason,
            "duration": self.duration,
            "endurance_s": self.endurance_s,
            "controller_faults": self.controller_faults,
            "seed": int(self.config["seed"]),
        }
        row.update(flatten_metrics(self.flight_metrics))
        return row

    @property
    def battery(self) -> dict[str, float]:
        """Battery summary accumulated while flying: ``samples``, ``v_start``, ``v_end`` (V),
        ``soc_end`` (0–1), ``temperature_end`` (°C), ``mean_current`` (A); NaN without samples."""
        return dict(self.flight_metrics["battery"])

    def window(self, window: Any = None) -> tuple[float, float]:
        """Resolve a metrics window (s): ``None`` (or ``"whole"``) = whole flight,
        ``"transient"`` = after ``scenario.transient`` (an error if the flight is not longer),
        ``"auto"`` = after the transient if the flight is longer, else whole, a number = from
        that time to the end, or ``(start, end)``."""
        end = self.duration
        if window is None:
            return (0.0, end)
        if isinstance(window, str):
            if window == "transient":
                start = float(self.config["scenario"]["transient"])
                if start >= end:
                    raise _vdrone.InputError(
                        f'`window` = "transient": the flight ({end:g} s) is not longer than '
                        f"scenario.transient ({start:g} s); use window=None"
                    )
                return (start, end)
            if window == "auto":
                start = float(self.config["scenario"]["transient"])
                return (start if start < end else 0.0, end)
            if window == "whole":
                return (0.0, end)
            raise _vdrone.InputError(
                f'`window` = {window!r} (expected None, "whole", "transient" or "auto")'
            )
        if isinstance(window, numbers.Real) and not isinstance(window, bool):
            return (_time(window, "start"), end)
        if isinstance(window, Sequence):
            if len(window) != 2:
                raise TypeError(
                    f"`window` = {window!r}: {len(window)} values (expected (start, end) in s)")
            a, b = window
            return (_time(a, "start"), _time(b, "end"))
        raise TypeError(
            f"`window` must be None, 'transient', a start time or (start, end), got {window!r}"
        )

    def metrics(self, window: Any = None) -> dict[str, Any]:
        """The paper's tracking metrics over a window (see :meth:`window`), computed by the Rust
        ``vd_sim::metrics`` (as the CLI): ``{"from", "to" (s), "samples", "x", "y", "z", "norm"
        (position error, m), "lift_loss" (Δf̂ − Δf, N)}``, each ``{"rmse", "mae", "max"}``.

        The whole flight and the window after the transient (``None``, ``"whole"``,
        ``"transient"``, ``"auto"``) are the metrics accumulated while flying from every sample
        at ``run.log_hz`` (so also for ``record="metrics"`` or a decimated ``record_hz``); other
        windows are computed from the stored samples. An empty window has NaN figures and
        ``samples`` 0 (it is not a perfect score); so has a window whose samples span less than
        0.1 s (``vd_sim::metrics::MIN_WINDOW_SPAN``), with its true ``samples``."""
        start, end = self.window(window)
        fm = self.flight_metrics
        for key in ("whole", "after_transient"):
            if (start, end) == (fm[key]["from"], fm[key]["to"]):
                return copy_metrics(fm[key])
        for name, v in (("window start", start), ("window end", end)):
            if not math.isfinite(v):
                raise _vdrone.InputError(f"`window`: {name} = {v} (expected a finite time in s)")
        result: dict[str, Any] = _vdrone.metrics(
            self.t, self.position, self.position_ref, self.lift_loss,
            self.lift_loss_estimate, start, end,
        )
        return result

    def to_pandas(self) -> pandas.DataFrame:
        """The samples as a ``pandas.DataFrame`` indexed by ``t`` (s); vector arrays become one
        column per component (``position_x``, ``throttle_0``, ``attitude_w``, ...)."""
        try:
            require("pandas", "pandas", "Flight.to_pandas")
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Flight.to_pandas() needs pandas: pip install vdrone[pandas]") from e
        cols: dict[str, Any] = {}
        for name in ARRAYS:
            if name == "t":
                continue
            a = getattr(self, name)
            if a.ndim == 1:
                cols[name] = a
            else:
                names = {3: "xyz", 4: "wxyz"}.get(a.shape[1])
                for i in range(a.shape[1]):
                    suffix = names[i] if names else str(i)
                    cols[f"{name}_{suffix}"] = a[:, i]
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t"))

    def to_mcap(self, path: str | os.PathLike[str]) -> None:
        """Write the flight as an MCAP log (Foxglove-readable; written by the Rust writer).

        Never replaces anything: if ``path`` exists (a file, a symlink, a FIFO, a directory) it is
        an :class:`~vdrone.InputError` naming it, and nothing is written."""
        _vdrone.write_mcap(os.fspath(path), self.to_dict())
