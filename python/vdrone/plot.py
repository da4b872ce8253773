"""Plots of flights (matplotlib, backend-independent: figures are built with
``matplotlib.figure.Figure``, so they render with Agg and never open a window).

Analogues of the paper's figures: :func:`baseline_descent` (Fig. 1), :func:`trajectory_3d`
(Fig. 5), :func:`tracking` (Fig. 6), plus :func:`battery` (voltage and SoC over time) and
:func:`lift_loss` (Δf vs Δf̂). Heights are plotted as ``−z`` (m, up), NED positions otherwise.
Every function returns the ``Figure`` and, given ``path``, saves it there (PNG by extension).
This is the one figure API of vdrone: :mod:`vdrone.study` and :mod:`vdrone.analysis` build their
figures the same way and write them with :func:`save`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ._files import NewFiles
from ._optional import require

require("matplotlib", "plot", "vdrone.plot")

from matplotlib.figure import Figure  # noqa: E402

from .flight import Comparison, Flight  # noqa: E402

__all__ = [
    "COLORS",
    "PAPER_FIGURES",
    "baseline_descent",
    "battery",
    "lift_loss",
    "paper_figures",
    "save",
    "tracking",
    "trajectory_3d",
]

#: Line colour per controller.
COLORS = {"baseline": "tab:red", "ndo": "tab:blue", "vdo": "tab:green", "vdo-literal": "tab:olive"}
_LABELS = {"baseline": "baseline", "ndo": "NDO-based", "vdo": "VDO-based",
           "vdo-literal": "VDO (paper-literal)"}


def _flights(flights: Any) -> dict[str, Flight]:
    if isinstance(flights, Flight):
        return {flights.controller: flights}
    if isinstance(flights, Comparison):
        return dict(flights.flights)
    if isinstance(flights, Mapping):
        return dict(flights)
    if isinstance(flights, Iterable):
        return {f.controller: f for f in flights}
    raise TypeError(f"expected a Flight, Comparison, dict or list of flights, got {flights!r}")


def save(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (format by extension; parent directories are created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(os.fspath(path), dpi=dpi)
    return path


def _save(fig: Figure, path: str | os.PathLike[str] | None) -> Figure:
    if path is not None:
        save(fig, path)
    return fig


def baseline_descent(flight: Flight, path: str | os.PathLike[str] | None = None) -> Figure:
    """Fig. 1 analogue: height ``−z`` (m) against time (s), reference vs actual, with the bus
    voltage (V) on a second axis: the baseline sinks as the battery sags."""
    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(flight.t, -flight.position_ref[:, 2], "k--", lw=1, label="reference")
    ax.plot(flight.t, -flight.position[:, 2], color=COLORS.get(flight.controller, "tab:red"),
            lw=1.2, label=f"actual ({_LABELS.get(flight.controller, flight.controller)})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("height −z (m)")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(flight.t, flight.battery_voltage, color="tab:gray", lw=0.8, alpha=0.7)
    ax2.set_ylabel("bus voltage (V)", color="tab:gray")
    ax.legend(loc="lower left")
    ax.set_title("Height tracking while the battery sags")
    return _save(fig, path)


def trajectory_3d(flight: Flight, path: str | os.PathLike[str] | None = None) -> Figure:
    """Fig. 5 analogue: the 3-D trajectory (x north, y east, height −z; m), reference vs actual."""
    fig = Figure(figsize=(7, 6), layout="constrained")
    ax: Any = fig.add_subplot(projection="3d")
    r, p = flight.position_ref, flight.position
    ax.plot(r[:, 0], r[:, 1], -r[:, 2], "k--", lw=0.8, label="reference")
    ax.plot(p[:, 0], p[:, 1], -p[:, 2], color=COLORS.get(flight.controller, "tab:green"),
            lw=1.0, label=_LABELS.get(flight.controller, flight.controller))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("height −z (m)")
    ax.legend()
    ax.set_title(f"3-D trajectory, {_LABELS.get(flight.controller, flight.controller)}")
    return _save(fig, path)


def tracking(flights: Any, path: str | os.PathLike[str] | None = None) -> Figure:
    """Fig. 6 analogue: x, y (m) and height −z (m) against time (s) for each scheme, with the
    reference. ``flights``: a Comparison, a dict name → Flight, or a list of flights."""
    fl = _flights(flights)
    fig = Figure(figsize=(10, 8), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    first = next(iter(fl.values()))
    for i, (ax, lab) in enumerate(zip(axes, ("x (m)", "y (m)", "height −z (m)"), strict=True)):
        sign = -1.0 if i == 2 else 1.0
        ax.plot(first.t, sign * first.position_ref[:, i], "k--", lw=1, label="reference")
        for name, f in fl.items():
            ax.plot(f.t, sign * f.position[:, i], color=COLORS.get(name), lw=1,
                    label=_LABELS.get(name, name))
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", ncol=len(fl) + 1)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title("Position tracking of the schemes")
    return _save(fig, path)


def battery(flights: Any, path: str | os.PathLike[str] | None = None) -> Figure:
    """Bus voltage (V) and state of charge (0–1) against time (s), one line per flight."""
    fl = _flights(flights)
    fig = Figure(figsize=(9, 5), layout="constrained")
    ax_v, ax_s = fig.subplots(2, 1, sharex=True)
    for name, f in fl.items():
        ax_v.plot(f.t, f.battery_voltage, color=COLORS.get(name), lw=1,
                  label=_LABELS.get(name, name))
        ax_v.plot(f.t, f.battery_ocv, color=COLORS.get(name), lw=0.6, ls=":")
        ax_s.plot(f.t, f.soc, color=COLORS.get(name), lw=1)
    ax_v.set_ylabel("voltage (V)\n(dotted: OCV)")
    ax_s.set_ylabel("SoC")
    ax_s.set_xlabel("t (s)")
    for a in (ax_v, ax_s):
        a.grid(alpha=0.3)
    ax_v.legend()
    ax_v.set_title("Battery")
    return _save(fig, path)


def lift_loss(flights: Any, path: str | os.PathLike[str] | None = None) -> Figure:
    """True lift loss Δf (N) and its estimate Δf̂ (N) against time (s), per flight."""
    fl = _flights(flights)
    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.add_subplot()
    # the true Δf of the VDO flight (else the first observer flight): each flight has its own
    name0 = "vdo" if "vdo" in fl else next((n for n in fl if n != "baseline"), next(iter(fl)))
    truth = fl[name0]
    ax.plot(truth.t, truth.lift_loss, "k", lw=1, alpha=0.7,
            label=f"true Δf ({_LABELS.get(name0, name0)} flight)")
    for name, f in fl.items():
        if name == "baseline":
            continue
        ax.plot(f.t, f.lift_loss_estimate, color=COLORS.get(name), lw=1,
                label=f"Δf̂ ({_LABELS.get(name, name)})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("lift loss (N)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Lift loss and its estimate")
    return _save(fig, path)


#: The file names :func:`paper_figures` writes (those of flights the comparison has).
PAPER_FIGURES: tuple[str, ...] = ("fig1_baseline_descent.png", "fig5_vdo_trajectory_3d.png",
                                  "fig6_tracking.png", "battery.png", "lift_loss.png")


def paper_figures(comparison: Comparison, out: str | os.PathLike[str],
                  files: NewFiles | None = None) -> list[Path]:
    """Write every figure of a comparison as PNG into directory ``out``; returns the paths.

    ``files``: stage the figures there (as new files, committed by the caller with the rest of
    its report: :class:`vdrone._files.NewFiles`) instead of writing them at once."""
    out = Path(out)
    if files is None:
        out.mkdir(parents=True, exist_ok=True)
    fl = comparison.flights
    written: list[Path] = []

    def put(name: str, fn: Any, arg: Any) -> None:
        p = out / name
        fig = fn(arg)
        if files is None:
            save(fig, p)
        else:
            files.write_with(p, lambda f: fig.savefig(f, format="png", dpi=120), "--out")
        written.append(p)

    if "baseline" in fl:
        put("fig1_baseline_descent.png", baseline_descent, fl["baseline"])
    if "vdo" in fl:
        put("fig5_vdo_trajectory_3d.png", trajectory_3d, fl["vdo"])
    put("fig6_tracking.png", tracking, comparison)
    put("battery.png", battery, comparison)
    put("lift_loss.png", lift_loss, comparison)
    return written
