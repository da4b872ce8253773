"""Formatting shared by the Markdown writers of :mod:`vdrone.study` (numbers, images, the
Table II rows)."""

from __future__ import annotations

import math
from typing import Any

from .. import _vdrone
from .catalogue import DESCRIPTIONS, PAPER_TABLE_II

__all__ = ["img", "m", "median", "mm", "mm_opt", "num", "paper_pct", "pct", "table_ii"]


def pct(better: float, worse: float) -> float:
    """Improvement of ``better`` over ``worse`` in percent (positive = smaller error), by
    ``vd_sim::report::improvement``."""
    return _vdrone.improvement(worse, better) if worse else math.nan


def paper_pct(better: str, worse: str) -> tuple[float, float]:
    """The paper's RMSE and MAE improvements of ``better`` over ``worse``, from its Table II."""
    b, w = PAPER_TABLE_II[better], PAPER_TABLE_II[worse]
    return pct(b["rmse"], w["rmse"]), pct(b["mae"], w["mae"])


def mm(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{1000 * x:.1f}"


def m(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.4f}"



def table_ii(rows: list[dict[str, Any]]) -> list[str]:
    lines = [
        "| controller | what it is | end | z RMSE | z MAE | z RMSE* | z MAE* | 3-D RMSE | 3-D MAE"
        " | 3-D RMSE* | 3-D MAE* | paper z RMSE | paper z MAE |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c = r["controller"]
        p = PAPER_TABLE_II.get(c)
        w, a = r["whole"], r["after"]
        lines.append(
            f"| {c} | {DESCRIPTIONS.get(c, '')} | {r['end_reason']} | {m(w['z_rmse'])} | "
            f"{m(w['z_mae'])} | {m(a['z_rmse'])} | {m(a['z_mae'])} | {m(w['norm_rmse'])} | "
            f"{m(w['norm_mae'])} | {m(a['norm_rmse'])} | {m(a['norm_mae'])} | "
            f"{m(p['rmse']) if p else ''} | {m(p['mae']) if p else ''} |"
        )
    return lines


def num(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def img(name: str, caption: str) -> str:
    return f"![{caption}](figures/{name})"


def median(x: list[float]) -> float:
    y = sorted(x)
    k = len(y) // 2
    return y[k] if len(y) % 2 else (y[k - 1] + y[k]) / 2


def mm_opt(x: float | None) -> str:
    return "—" if x is None else mm(x)
