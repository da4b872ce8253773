"""The study's own figures (aggressiveness, observer gain, Monte Carlo, faults) as PNG, built as
:mod:`vdrone.plot` builds every figure: a ``matplotlib.figure.Figure`` without pyplot state."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..plot import save

__all__ = ["write"]


def _side_by_side(x: list[float], curves: dict[str, tuple[list[float], list[float]]]
                  ) -> tuple[Figure, Any]:
    """Two panels side by side with one ``o-`` line per controller in each:
    ``curves[controller] = (left values, right values)`` over ``x``."""
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
    for c, (left, right) in curves.items():
        axes[0].plot(x, left, "o-", label=c)
        axes[1].plot(x, right, "o-", label=c)
    return fig, axes


def aggressiveness(results: dict[str, Any]) -> Figure:
    """z and 3-D RMSE after the transient (mm) against the circle period (s)."""
    agg = results["aggressiveness"]
    fig, axes = _side_by_side(agg["periods"], {
        c: ([1000 * x for x in v["z"]], [1000 * x for x in v["norm"]])
        for c, v in agg["rmse"].items()})
    for ax, what in zip(axes, ("z", "3-D"), strict=True):
        ax.set_xlabel("circle period T (s)")
        ax.set_ylabel(f"{what} RMSE after transient (mm)")
        ax.set_yscale("log")
        ax.invert_xaxis()
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Aggressiveness: faster circles to the right")
    return fig


def observer_gain(results: dict[str, Any]) -> Figure:
    """z RMSE (mm) and thrust-command noise (N) against the observer bandwidth λ (1/s)."""
    og = results["observer_gain"]
    fig, axes = _side_by_side(og["gains"], {
        c: ([1000 * x for x in v["z"]], v["thrust_std"]) for c, v in og["result"].items()})
    axes[0].set_ylabel("z RMSE after transient (mm)")
    axes[1].set_ylabel("std of Δf_cmd per tick (N)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("observer bandwidth λ (1/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("Observer gain with sensor noise on: accuracy vs noise passed to the rotors")
    return fig


def _wide() -> tuple[Figure, Axes]:
    """A wide figure with one axes (the per-controller bar and box plots)."""
    fig = Figure(figsize=(11, 4.5))
    return fig, fig.add_subplot()


def monte_carlo(results: dict[str, Any]) -> Figure:
    """Box plot of the 3-D RMSE after the transient (mm) over the common draws (every controller
    completed them), per controller; all completed flights when there is no common draw."""
    m = results["monte_carlo"]
    mc = m["per_flight"]
    common = m.get("common_draws")
    fig, ax = _wide()
    names = list(mc)
    key = "norm" if all("norm" in mc[c] for c in names) else "z"

    def pick(c: str) -> list[float]:
        idx = common if common else [i for i, e in enumerate(mc[c].get("end", [])) if
                                     e == "completed"] or range(len(mc[c][key]))
        return [1000 * mc[c][key][i] for i in idx]

    ax.boxplot([pick(c) for c in names], showfliers=True)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
    ax.set_yscale("log")
    ax.set_ylabel(f"{'3-D' if key == 'norm' else 'z'} RMSE after transient (mm)")
    n = len(common) if common else None
    ax.set_title("Monte Carlo: " + (f"the {n} draws every controller completed" if n else
                                    "each controller's completed flights"))
    ax.grid(True, which="both", alpha=0.3)
    return fig


def endurance(results: dict[str, Any]) -> Figure:
    """Mean time to cut-off (s) and mean electrical power (W) per controller, paired draws."""
    s = results.get("endurance", {}).get("summary", {})
    names = [c for c in s if s[c].get("mean_endurance_s") is not None]
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
    axes[0].bar(range(len(names)), [s[c]["mean_endurance_s"] for c in names])
    axes[1].bar(range(len(names)), [s[c]["mean_power_w"] for c in names])
    for ax, label in zip(axes, ("mean time to cut-off (s)", "mean electrical power (W)"),
                         strict=True):
        ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
    if names:
        lo = min(s[c]["mean_endurance_s"] for c in names)
        axes[0].set_ylim(0.95 * lo, None)
        plo = min(s[c]["mean_power_w"] for c in names)
        axes[1].set_ylim(0.95 * plo, None)
    fig.suptitle("Endurance: flown until the battery cut-off (same draws for every controller)")
    return fig


def faults(results: dict[str, Any]) -> Figure:
    """Peak |e_z| after each fault (mm), per controller."""
    fl = results["faults"]["result"]
    fig, ax = _wide()
    names = list(fl)
    ctrls = list(next(iter(fl.values())))
    width = 0.8 / len(ctrls)
    for j, c in enumerate(ctrls):
        ax.bar([i + j * width for i in range(len(names))],
               [1000 * fl[f][c]["peak_ez"] for f in names], width, label=c)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(names))], names)
    ax.set_yscale("log")
    ax.set_ylabel("peak |e_z| after the fault (mm)")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(True, which="both", axis="y", alpha=0.3)
    return fig


def write(results: dict[str, Any], out: Path) -> list[Path]:
    """Every figure of this module as PNG into directory ``out``; returns the paths."""
    written = []
    for name, build in (("aggressiveness.png", aggressiveness),
                        ("observer_gain.png", observer_gain),
                        ("monte_carlo.png", monte_carlo), ("faults.png", faults),
                        ("endurance.png", endurance)):
        if name == "endurance.png" and "endurance" not in results:
            continue
        fig = build(results)
        fig.tight_layout()
        written.append(save(fig, out / name))
    return written
