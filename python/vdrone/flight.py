"""Flights: running the closed loop (:func:`simulate`, :func:`simulate_many`, :func:`compare`) into
:class:`~vdrone.record.Flight` records (re-exported here with the record's schema and helpers).

Imports run one way: this module uses :mod:`vdrone.record`, which never imports it.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

from . import _vdrone
from ._files import check_new
from ._optional import require
from .config import Config, resolve
from .record import (
    ARRAYS,
    FIELDS,
    RECORD_MODES,
    Flight,
    copy_metrics,
    flatten_metrics,
    metrics_identical,
)

__all__ = [
    "ARRAYS",
    "CONTROLLERS",
    "FIELDS",
    "RECORD_MODES",
    "Comparison",
    "Flight",
    "compare",
    "copy_metrics",
    "flatten_metrics",
    "metrics_identical",
    "simulate",
    "simulate_many",
]

#: Every controller name, in table order.
CONTROLLERS: tuple[str, ...] = tuple(_vdrone.controllers())


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}` must be a number (s), got {type(value).__name__}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range, e.g. 10**400
        raise _vdrone.InputError(f"`{name}` = {value} s (expected finite and > 0)") from None
    if not (math.isfinite(v) and v > 0):
        raise _vdrone.InputError(f"`{name}` = {v} s (expected finite and > 0)")
    return v


def _prepare(
    config: Any,
    duration: Any = None,
    period: Any = None,
    seed: Any = None,
) -> Config:
    cfg = resolve(config)
    if duration is not None:
        cfg["scenario.duration"] = _positive("duration", duration)
    if period is not None:
        cfg["scenario.period"] = _positive("period", period)
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
            raise TypeError(f"`seed` must be an int, got {type(seed).__name__}")
        if not 0 <= int(seed) < 2**64:
            raise _vdrone.InputError(f"`seed` = {seed} (expected 0 <= seed < 2**64)")
        cfg["seed"] = int(seed)
    return cfg


def _controller(controller: Any) -> str:
    if not isinstance(controller, str):
        raise TypeError(f"`controller` must be a string, got {type(controller).__name__}")
    if controller not in CONTROLLERS:
        expected = ", ".join(CONTROLLERS)
        raise _vdrone.InputError(f"`controller` = {controller!r} (expected one of {expected})")
    return controller


def _mcap_path(mcap: Any) -> str | None:
    """``mcap=`` checked before the flight: a new file in an existing directory
    (:func:`vdrone._files.check_new`; the Rust writer checks the same again when it starts)."""
    if mcap is None:
        return None
    if not isinstance(mcap, str | os.PathLike):
        raise TypeError(f"`mcap` must be a path, got {type(mcap).__name__}")
    return os.fspath(check_new(mcap, "mcap"))


def _record(cfg: Config, record: Any, record_hz: Any) -> Config:
    """Apply ``record=`` / ``record_hz=`` to ``cfg`` (in place; returned)."""
    if record is not None:
        if not isinstance(record, str):
            raise TypeError(f"`record` must be a string, got {type(record).__name__}")
        if record not in RECORD_MODES:
            raise _vdrone.InputError(
                f"`record` = {record!r} (expected one of {', '.join(RECORD_MODES)})")
        cfg["run.record"] = record
    if record_hz is not None:
        if isinstance(record_hz, bool) or not isinstance(record_hz, numbers.Integral):
            raise TypeError(f"`record_hz` must be an int (Hz), got {type(record_hz).__name__}")
        if record_hz < 1:
            raise _vdrone.InputError(f"`record_hz` = {record_hz} (expected >= 1 Hz)")
        cfg["run.record_hz"] = int(record_hz)
    return cfg


def _fly_chunk(raw: list[tuple[str, str, str | None]]) -> list[dict[str, Any]]:
    """Fly one chunk of jobs ``(config_json, controller, mcap)`` on all the cores of the process
    it runs in (an executor's task): the flight dicts, as ``_vdrone.simulate_many`` returns them
    (numpy arrays, plain values: they pickle)."""
    out: list[dict[str, Any]] = _vdrone.simulate_many(raw, None, None)
    return out


def _chunk_size(chunk_size: Any, n: int) -> int:
    if chunk_size is None:
        return max(1, min(64, n))
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, numbers.Integral):
        raise TypeError(f"`chunk_size` must be an int, got {type(chunk_size).__name__}")
    if chunk_size < 1:
        raise _vdrone.InputError(f"`chunk_size` = {chunk_size} (expected >= 1)")
    return int(chunk_size)


def _check_executor(executor: Any) -> None:
    if not isinstance(executor, Executor):
        raise TypeError(
            "`executor` must be a concurrent.futures.Executor (e.g. a ProcessPoolExecutor, or "
            f"dask's Client.get_executor()), got {type(executor).__name__}")


def _run_executor(
    raw: list[tuple[str, str, str | None]], executor: Executor, chunk_size: int
) -> list[Flight]:
    futures = [executor.submit(_fly_chunk, raw[i:i + chunk_size])
               for i in range(0, len(raw), chunk_size)]
    try:
        return [Flight(d) for f in futures for d in f.result()]
    finally:
        for f in futures:
            f.cancel()


def _run(
    jobs: list[tuple[Config, str, str | None]],
    workers: int | None,
    progress: bool,
    desc: str = "simulating",
    executor: Executor | None = None,
    chunk_size: int | None = None,
) -> list[Flight]:
    if executor is not None:
        _check_executor(executor)
        raw = [(c.to_json(), k, m) for c, k, m in jobs]
        return _run_executor(raw, executor, _chunk_size(chunk_size, len(raw)))
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, numbers.Integral):
            raise TypeError(f"`workers` must be an int or None, got {type(workers).__name__}")
        if workers < 1:
            raise _vdrone.InputError(
                f"`workers` = {workers} (expected >= 1, or None for one per core)")
    raw = [(c.to_json(), k, m) for c, k, m in jobs]
    callback = None
    bar = None
    if progress:
        require("tqdm", "progress", "a progress bar (progress=True)")
        from tqdm.auto import tqdm

        total = sum(float(c["scenario"]["duration"]) for c, _, _ in jobs)
        bar = tqdm(total=round(total, 3), desc=desc, unit="sim-s")

        def callback(times: list[float]) -> None:
            assert bar is not None
            bar.n = round(min(sum(times), total), 3)
            bar.refresh()

    try:
        out = _vdrone.simulate_many(raw, None if workers is None else int(workers), callback)
    finally:
        if bar is not None:
            bar.close()
    return [Flight(d) for d in out]


def simulate(
    config: Any = None,
    *,
    controller: str = "vdo",
    duration: float | None = None,
    period: float | None = None,
    seed: int | None = None,
    mcap: str | os.PathLike[str] | None = None,
    progress: bool = False,
    record: str | None = None,
    record_hz: int | None = None,
) -> Flight:
    """Fly ``controller`` through the config's scenario and return the :class:`Flight`.

    ``config``: ``None`` (the ``paper`` preset), a preset name, a path to a TOML file, a dict or a
    :class:`~vdrone.Config`. ``controller``: one of :data:`CONTROLLERS` (the paper's
    ``"baseline"``, ``"ndo"``, ``"vdo"``, ``"vdo-literal"``, and the comparators). ``duration``
    (s) and ``period`` (s, of the circle) override ``scenario.duration`` / ``scenario.period``;
    ``seed`` overrides ``seed``. ``mcap``: also write the flight to this MCAP file (by a second
    thread while it flies; encoding ``run.log_encoding``; a path that exists is refused with an
    :class:`~vdrone.InputError`, never replaced). ``progress``: show a tqdm bar
    (simulated seconds). ``record``: ``"full"`` or ``"metrics"`` (keep no sample: the flight's
    :meth:`Flight.metrics` and :meth:`Flight.summary` are accumulated while flying, bit-identical
    to those of the full record, in memory independent of its length); ``record_hz``: keep every
    ``run.log_hz / record_hz``-th sample only (the metrics still use every sample). Both default
    to the config's ``run.record`` / ``run.record_hz``. The GIL is released while the Rust
    simulation runs; Ctrl-C interrupts it.
    """
    cfg = _record(_prepare(config, duration, period, seed), record, record_hz)
    return _run([(cfg, _controller(controller), _mcap_path(mcap))], 1, progress)[0]


def _jobs(
    configs: Iterable[Any], controller: Any, record: Any, record_hz: Any
) -> Iterator[tuple[Config, str]]:
    """``(config, controller name)`` of each item of ``configs`` (a config-like, or a
    ``(config-like, controller)`` pair), resolved with the record mode; an error names the item
    (``configs[i]: …``). Lazy: a sweep consumes it one config at a time."""
    if isinstance(configs, str | bytes | Mapping | Config):
        raise TypeError("`configs` must be an iterable of configs (wrap a single one in a list)")
    default = _controller(controller)
    for i, item in enumerate(configs):
        if isinstance(item, tuple) and len(item) == 2:
            cfg_like, kind = item
        else:
            cfg_like, kind = item, default
        try:
            yield _record(resolve(cfg_like), record, record_hz), _controller(kind)
        except (TypeError, ValueError) as e:
            raise type(e)(f"configs[{i}]: {e}") from None


def simulate_many(
    configs: Iterable[Any],
    workers: int | None = None,
    *,
    controller: str = "vdo",
    progress: bool = False,
    record: str | None = None,
    record_hz: int | None = None,
    executor: Executor | None = None,
    chunk_size: int | None = None,
) -> list[Flight]:
    """Run many flights in parallel in Rust (rayon, GIL released); results in input order.

    Each item of ``configs`` is a config-like (see :func:`simulate`, flown with ``controller``)
    or a ``(config, controller)`` pair. ``workers``: number of threads (default one per core).
    ``record`` / ``record_hz``: as :func:`simulate`, for every flight. Each flight is
    bit-identical to the same :func:`simulate` call.

    ``executor``: any :class:`concurrent.futures.Executor` (a ``ProcessPoolExecutor``, Dask's
    ``distributed.Client(...).get_executor()``, ...) to run the flights on: each task flies a
    chunk of ``chunk_size`` configs (default 64) on all the cores of the worker it lands on
    (``workers`` and ``progress`` then do not apply), and returns picklable flight dicts. The
    workers need ``vdrone`` installed. The results are bit-identical to a local run.
    """
    jobs: list[tuple[Config, str, str | None]] = [
        (cfg, name, None) for cfg, name in _jobs(configs, controller, record, record_hz)]
    if not jobs:
        return []
    return _run(jobs, workers, progress, executor=executor, chunk_size=chunk_size)


class Comparison:
    """Several controllers flown on one config: ``flights`` (name → :class:`Flight`) and the
    metrics table of :meth:`table`."""

    def __init__(self, flights: Mapping[str, Flight]) -> None:
        """Wrap ``flights`` (controller name → Flight)."""
        self.flights: dict[str, Flight] = dict(flights)

    def __getitem__(self, controller: str) -> Flight:
        """The flight of ``controller``."""
        return self.flights[controller]

    def __iter__(self) -> Any:
        """The controller names, in the order flown."""
        return iter(self.flights)

    def __len__(self) -> int:
        """Number of controllers."""
        return len(self.flights)

    def __repr__(self) -> str:
        return f"Comparison({list(self.flights)})"

    def table(self, window: Any = "auto") -> list[dict[str, Any]]:
        """One row per controller: RMSE/MAE (m) of e_x, e_y, e_z, of the 3-D error, the lift-loss
        estimate RMSE (N), end reason and battery at the end (V, SoC), over ``window`` (see
        :meth:`Flight.window`; default after the transient when the flights are longer)."""
        rows = []
        for name, f in self.flights.items():
            m = f.metrics(window)
            rows.append({
                "controller": name,
                "from_s": m["from"],
                "to_s": m["to"],
                "samples": m["samples"],
                **{f"{ax}_rmse_m": m[ax]["rmse"] for ax in ("x", "y", "z", "norm")},
                **{f"{ax}_mae_m": m[ax]["mae"] for ax in ("x", "y", "z", "norm")},
                "lift_loss_rmse_n": m["lift_loss"]["rmse"],
                "end_reason": f.end_reason,
                "duration_s": f.duration,
                "battery_v_end": float(f.battery["v_end"]),
                "soc_end": float(f.battery["soc_end"]),
            })
        return rows

    def improvements(self, window: Any = "auto") -> dict[str, dict[str, float]]:
        """Relative improvement (%) of e_z RMSE and MAE of ``vdo`` over the other controllers
        (the paper's claim: 8.08 % / 13.22 % over NDO, ~97 % over baseline)."""
        if "vdo" not in self.flights:
            return {}
        ref = self.flights["vdo"].metrics(window)["z"]
        out = {}
        for name, f in self.flights.items():
            if name == "vdo":
                continue
            z = f.metrics(window)["z"]
            out[name] = {
                k: _vdrone.improvement(z[k], ref[k]) if z[k] > 0 else float("nan")
                for k in ("rmse", "mae")
            }
        return out

    def to_markdown(self, window: Any = "auto") -> str:
        """The table as Markdown (e_z first, as the paper's Table II)."""
        rows = self.table(window)
        head = ("| controller | e_z RMSE (m) | e_z MAE (m) | e_x RMSE (m) | e_y RMSE (m) | "
                "‖e‖ RMSE (m) | Δf̂ RMSE (N) | end | V_end (V) | SoC_end |")
        lines = [head, "|" + "---|" * 10]
        def cell(x: float, digits: int = 4) -> str:
            # a window too short to score (or empty) has NaN figures: shown as such, not "nan"
            return "—" if math.isnan(x) else f"{x:.{digits}f}"

        for r in rows:
            lines.append(
                f"| {r['controller']} | {cell(r['z_rmse_m'])} | {cell(r['z_mae_m'])} | "
                f"{cell(r['x_rmse_m'])} | {cell(r['y_rmse_m'])} | {cell(r['norm_rmse_m'])} | "
                f"{cell(r['lift_loss_rmse_n'])} | {r['end_reason']} | "
                f"{cell(r['battery_v_end'], 2)} | {cell(r['soc_end'], 3)} |"
            )
        if rows:
            lines.append("")
            lines.append(f"Window: {rows[0]['from_s']:g}–{rows[0]['to_s']:g} s.")
        for name, imp in self.improvements(window).items():
            lines.append(
                f"VDO vs {name}: e_z RMSE {imp['rmse']:+.2f} %, MAE {imp['mae']:+.2f} % "
                "(positive = VDO better)."
            )
        return "\n".join(lines) + "\n"

    def report(self, label: str = "paper", with_paper: bool = True) -> tuple[str, str]:
        """``(table_text, json_text)``: the table ``vd-sim compare`` prints (``with_paper``: with
        the paper's Table II and VDO's improvements; ``label`` names the config in the header) and
        the document of ``vd-sim compare --json`` — the same Rust code (``vd_sim::report``)."""
        if not self.flights:
            raise _vdrone.InputError("the comparison has no flights")
        dicts = [f.to_dict() for f in self.flights.values()]
        table, doc = _vdrone.comparison_report(dicts, label, with_paper)
        return table, doc

    def to_text(self, label: str = "paper") -> str:
        """The comparison table of ``vd-sim compare``, with the paper's Table II (see
        :meth:`report`)."""
        return self.report(label)[0]

    def to_json(self, label: str = "paper") -> str:
        """The JSON document of ``vd-sim compare --json``: ``{"runs": [...]}``, one entry per
        flight with the whole-flight and after-transient metrics and the battery summary (see
        :meth:`report`)."""
        return self.report(label)[1]


def compare(
    config: Any = None,
    *,
    controllers: Sequence[str] = ("baseline", "ndo", "vdo"),
    duration: float | None = None,
    period: float | None = None,
    seed: int | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> Comparison:
    """Fly several controllers on the same config in parallel (Rust, GIL released) and return a
    :class:`Comparison` (flights + metrics table). Arguments as :func:`simulate`."""
    if isinstance(controllers, str):
        controllers = (controllers,)
    names = [_controller(c) for c in controllers]
    if not names:
        raise _vdrone.InputError("`controllers` is empty (expected at least one controller)")
    if len(set(names)) != len(names):
        raise _vdrone.InputError(f"`controllers` has duplicates: {names}")
    cfg = _prepare(config, duration, period, seed)
    flights = _run([(cfg, n, None) for n in names], workers, progress, desc="comparing")
    return Comparison(dict(zip(names, flights, strict=True)))
