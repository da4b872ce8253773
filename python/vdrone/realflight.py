"""The real-flight report of ``python -m vdrone replay LOG [LOG …]``: for every log, read it,
fit its pack (:func:`vdrone.fit_battery`) and predict a later part of it from a rest
(:func:`vdrone.battery_predict.cross_segment`), derive the flight-stack parameters to set
(:mod:`vdrone.pack_params`), and, when the log has the flight signals, find its hover, run the
VDO and the NDO over it and over the whole airborne span (:func:`vdrone.replay`) and explain
their difference (:func:`vdrone.replay_diagnosis.vdo_diagnosis`). One Markdown report with a
table over all logs, figures (PNG), a fitted ``[battery]`` TOML per log, a JSON summary and, on
request, the MCAP of each flight log and the paper's comparison flown with the first fitted pack.

Every number in the report comes from the run that writes it. The files are produced in memory
first and written by :func:`_write_outputs` alone.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from . import realflight_md as md
from ._files import NewFiles, check_dir
from ._vdrone import InputError, LogError
from .battery_fit import BatteryFit, fit_battery
from .battery_predict import CrossSegment, cross_segment
from .logs import FlightLog, MissingSignalError, read_log
from .logs._mcap import write_mcap_to
from .pack_params import Suggestion, compensated_share, parameters_to_set, stack_compensation
from .realflight_md import PARAMS
from .replay import Replay, hover_window, replay

__all__ = ["LogAnalysis", "analyse", "section_flight", "write_report"]

@dataclass
class LogAnalysis:
    """Everything the report says about one log (see the module doc)."""

    log: FlightLog
    fit: BatteryFit | None = None
    fit_error: str | None = None
    section_rms: float | None = None
    """RMS (V) between the exported ``[battery]`` flown in ``vdrone.Battery`` and the fit."""
    cross: CrossSegment | None = None
    suggestions: list[Suggestion] = field(default_factory=list)
    compensation: dict[str, Any] = field(default_factory=dict)
    hover: Replay | None = None
    whole: Replay | None = None
    replay_error: str | None = None
    diagnosis: dict[str, Any] | None = None

    @property
    def name(self) -> str:
        """The log's file name."""
        return os.path.basename(self.log.path)


def section_flight(fit: BatteryFit, base: Any = None) -> Any:
    """The fitted ``[battery]`` section flown in ``vdrone.Battery`` (the simulator's pack) over
    the fit's logged current, sample by sample with the log's own intervals (an interval longer
    than 0.5 s in equal steps of the same current, which the exact step makes no difference to):
    the bus voltage
    (V) at the fit's samples, to compare with :attr:`BatteryFit.model`."""
    from ._vdrone import Battery

    cfg = fit.config(base)
    bat = Battery(cfg.to_json())
    out = np.empty(fit.t.size)
    out[0] = bat.voltage - fit.current[0] * fit.r0 if fit.t.size else math.nan
    for k in range(1, fit.t.size):
        dt = float(fit.t[k] - fit.t[k - 1])
        parts = max(1, math.ceil(dt / 0.5))  # the pack's step takes dt ≤ 1 s; exact when split
        for _ in range(parts):
            bat.step(float(fit.current[k]), dt / parts)
        out[k] = bat.voltage
    return out


def analyse(path: str | os.PathLike[str], *, vehicle: Any = None, progress_bar: bool = False,
            step: Callable[[str], None] | None = None) -> LogAnalysis:
    """Read one log and compute every figure of its part of the report."""
    say = step or (lambda _s: None)
    say(f"reading {os.path.basename(os.fspath(path))}")
    log = read_log(path, progress=progress_bar, need="battery")
    a = LogAnalysis(log=log)
    say("fitting the battery")
    try:
        a.fit = fit_battery(log)
    except MissingSignalError as e:
        a.fit_error = str(e)
    a.compensation = stack_compensation(log)
    if a.fit is not None:
        a.section_rms = float(np.sqrt(np.mean((section_flight(a.fit) - a.fit.model) ** 2)))
        a.cross = cross_segment(log)
        a.suggestions = parameters_to_set(a.fit, log)
    if log.missing:
        a.replay_error = (f"the log has no {', '.join(f'`{m}`' for m in log.missing)} "
                          f"({log.format}): the observers cannot be replayed")
        return a
    say("replaying the observers")
    try:
        a.hover = replay(log, vehicle=vehicle)
    except MissingSignalError as e:
        a.replay_error = str(e)
        return a
    except LogError as e:  # no hover: the whole flight may still be replayed
        a.replay_error = str(e)
    try:  # airborne span; referenced to the hover's start when there is one (not the climb)
        span = hover_window(log, max_climb=50.0, max_speed=50.0, max_tilt_deg=60.0,
                            min_height=1.0, min_duration=10.0)
        start = a.hover.window[0] if a.hover is not None and a.hover.window[0] < span[1] \
            else span[0]
        a.whole = replay(log, vehicle=vehicle, window=(start, span[1]))
    except LogError:
        a.whole = None
    if a.hover is not None:
        from .replay_diagnosis import vdo_diagnosis

        say("diagnosing the VDO")
        a.diagnosis = vdo_diagnosis(a.hover)
    return a


def _loss(r: Replay | None, name: str) -> float | None:
    if r is None:
        return None
    e = r.summary.get(f"effectiveness_end_{name}")
    return None if e is None else 100.0 * (1.0 - e)


def summary(a: LogAnalysis) -> dict[str, Any]:
    """The JSON summary of one log."""
    log = a.log
    out: dict[str, Any] = {
        "log": a.name, "format": log.format, "firmware": log.firmware,
        "airframe": log.airframe, "duration_s": log.duration, "samples": len(log),
        "missing": log.missing, "warnings": log.warnings,
        "reader": log.sources.get("reader"), "time_source": log.sources.get("time"),
        "params": {p: log.params[p] for p in PARAMS if p in log.params},
        "battery_fit": a.fit.to_dict() if a.fit else None, "battery_fit_error": a.fit_error,
        "section_vs_fit_rms_v": a.section_rms,
        "cross_segment": None if a.cross is None else a.cross.prediction.to_dict(),
        "parameters_to_set": [s.to_dict() for s in a.suggestions],
        "stack_compensation": a.compensation,
        "replay": None if a.hover is None else a.hover.summary,
        "replay_whole_flight": None if a.whole is None else a.whole.summary,
        "replay_error": a.replay_error, "vdo_diagnosis": a.diagnosis,
    }
    if a.hover is not None and a.hover.voltage is not None:
        s = a.hover.summary
        share = compensated_share(log, s["voltage_start"], s["voltage_end"]) \
            if s.get("voltage_start") is not None else None
        out["compensated_share"] = share
    return out


def _vehicle(log: FlightLog, fit: BatteryFit | None) -> str:
    frame = next((f"{k} {log.params[k]:g}" for k in ("SYS_AUTOSTART", "FRAME_CLASS", "FRAME")
                  if k in log.params), "airframe ?")
    motors = log.actuator_outputs.shape[1] if log.actuator_outputs is not None else None
    return frame + (f", {motors} outputs" if motors else "") + (f", {fit.cells}S" if fit else "")


def table_row(a: LogAnalysis) -> list[str]:
    """The log's row of the report's table (see :data:`TABLE_HEADER`)."""
    f = a.fit

    def v(x: float | None, fmt: str = ".3f") -> str:
        return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)

    sag = "—"
    if f is not None:
        top = f.rest_voltage if f.rest_voltage is not None else float(np.max(f.voltage))
        sag = f"{top:.2f} → {float(np.min(f.voltage)):.2f}"
    cross = a.cross.prediction if a.cross is not None else None
    losses = "—"
    if a.hover is not None:
        losses = " / ".join(v(_loss(a.hover, n), ".2f") for n in ("measured", "vdo", "ndo"))
    return [f"`{a.name}`", a.log.format, a.log.firmware or "—", _vehicle(a.log, f),
            f"{a.log.duration:.0f}", sag, v(f.resistance if f else None, ".4f"),
            f"{v(f.rms_fit if f else None)} ({v(f.rms_naive_fit if f else None)})",
            f"{v(f.rms_holdout if f else None)} ({v(f.rms_naive_holdout if f else None)})",
            f"{v(cross.rms if cross else None)} ({v(cross.rms_naive if cross else None)})",
            losses]


TABLE_HEADER = ["log", "format", "firmware", "vehicle", "duration s", "sag V (rest → min)",
                "R₀+ΣRₖ Ω", "RMS in-sample V (naive)", "RMS held-out tail V (naive)",
                "RMS cross-segment V (naive)", "hover lift loss % measured / VDO / NDO"]


def _figure_bytes(fig: Any) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _write_outputs(files: dict[Path, bytes], mcaps: dict[Path, Any]) -> None:
    """Write every file of the report, the only place that writes: each staged as an exclusive
    temporary file and linked to its name with no clobber, all of them or none
    (:class:`vdrone._files.NewFiles`; anything at a path, a symlink included, is refused).
    ``mcaps``: the MCAP logs to write, path → ``(log, replay)``."""
    with NewFiles() as staged:
        for path, data in files.items():
            staged.write_bytes(path, data, "--out")
        for path, (log, estimates) in mcaps.items():
            staged.write_with(path, _mcap_writer(log, estimates, path), "--out")
        staged.commit()


def _mcap_writer(log: FlightLog, estimates: Replay, path: Path) -> Callable[[IO[bytes]], None]:
    """The writer of ``log``'s MCAP (with ``estimates``) into an open file staged for ``path``."""
    directory = os.path.dirname(os.path.abspath(path))

    def write(f: IO[bytes]) -> None:
        write_mcap_to(log, f, estimates, directory=directory)

    return write


def write_report(log_path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
                 out: str | os.PathLike[str], *, vehicle: Any = None,
                 report_name: str = "report.md", figures: str = "figures", mcap: bool = False,
                 compare_duration: float | None = None,
                 progress: Callable[[str], None] | None = None,
                 command: str | None = None, progress_bar: bool = False) -> dict[str, Any]:
    """Write the report of one log or several into directory ``out`` (see the module doc);
    returns the summary written as ``<figures>/<report stem>.json``. ``figures``: the directory
    (relative to ``out``) of the figures, the fitted configs ``<report stem>[_<log>]_battery.toml``
    and the summary; ``compare_duration``: fly the paper comparison (s) with the first fitted
    pack; ``command``: the command line quoted in the report; ``progress_bar``: a bar while a
    log is read."""

    step = progress or (lambda _s: None)
    paths = [log_path] if isinstance(log_path, str | os.PathLike) else list(log_path)
    if not paths:
        raise InputError("`log_path`: no log given")
    out_dir = check_dir(out, "--out")
    stem = Path(report_name).stem
    assets = out_dir / figures
    many = len(paths) > 1
    names = [Path(os.fspath(p)).stem for p in paths]
    if len(set(names)) != len(names):
        raise InputError("two logs have the same file name: their figures would collide")
    # every fixed name checked before the logs are read (the figures' are checked when staged)
    precheck = NewFiles()
    for p in [out_dir / report_name, assets / f"{stem}.json"] + (
            [out_dir / (f"{stem}_{n}.mcap" if many else f"{stem}.mcap") for n in names]
            if mcap else []):
        precheck.check(p, "--out")
    analyses = [analyse(p, vehicle=vehicle, progress_bar=progress_bar, step=step) for p in paths]
    files: dict[Path, bytes] = {}
    sections: list[str] = []
    table = doc = None
    for a, name in zip(analyses, names, strict=True):
        figdir = assets / name if many else assets
        tag = f"{stem}_{name}" if many else stem
        step(f"figures of {a.name}")
        figs = {figdir / f"{k}.png": _figure_bytes(fig) for k, fig in md.figures(a).items()}
        files.update(figs)
        toml_path = assets / f"{tag}_battery.toml"
        if a.fit is not None:
            cfg = a.fit.config(a.hover.config if a.hover is not None else None)
            files[toml_path] = cfg.to_toml().encode()
        sections.append(md.log_section(a, {p.stem: os.path.relpath(p, out_dir) for p in figs},
                                       os.path.relpath(toml_path, out_dir), many))
    summaries = [summary(a) for a in analyses]
    result: dict[str, Any] = {"logs": summaries, "table": {"header": TABLE_HEADER,
                                                           "rows": [table_row(a)
                                                                    for a in analyses]}}
    if not many:
        result.update(summaries[0])
    first = next((a for a in analyses if a.fit is not None), None)
    if compare_duration is not None and first is not None and first.fit is not None:
        step(f"flying the paper comparison with the fitted pack ({compare_duration:g} s)")
        from .flight import compare

        cmp = compare(first.fit.config(first.hover.config if first.hover else None),
                      duration=compare_duration)
        table, doc = cmp.report(f"{stem}_battery")
        result["compare"] = {"duration_s": compare_duration, "log": first.name, "table": table,
                             "json": json.loads(doc)}
    text = md.report(analyses, sections, [table_row(a) for a in analyses], TABLE_HEADER,
                     command, table, compare_duration, first,
                     os.path.relpath(assets / (f"{stem}_{Path(first.name).stem}_battery.toml"
                                               if many else f"{stem}_battery.toml"), out_dir)
                     if first else "")
    files[out_dir / report_name] = text.encode()
    files[assets / f"{stem}.json"] = (json.dumps(_clean(result), indent=1, default=_json)
                                      + "\n").encode()
    mcaps = {out_dir / (f"{stem}_{names[i]}.mcap" if many else f"{stem}.mcap"): (a.log, a.hover)
             for i, a in enumerate(analyses) if mcap and a.hover is not None}
    step("writing the report")
    _write_outputs(files, mcaps)
    return result


def _clean(x: Any) -> Any:
    """``x`` with non-finite floats as ``None`` (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(float(x)) else None
    return x


def _json(x: Any) -> Any:
    if isinstance(x, np.generic):
        return _clean(x.item())
    return str(x)
