"""The real-flight report of ``python -m vdrone replay``: read a log, find its hover, run the VDO
and the NDO over it (:func:`vdrone.replay`), fit the pack (:func:`vdrone.fit_battery`), and write a
Markdown report with its figures (PNG), the fitted ``[battery]`` TOML, a JSON summary and, on
request, the MCAP (:func:`vdrone.logs.to_mcap`) and the paper's comparison flown in the
simulator with the fitted pack (:func:`vdrone.compare`, the table of ``vd-sim compare``).

Every number in the report comes from the run that writes it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._files import NewFiles, check_dir
from ._optional import require
from .battery_fit import BatteryFit, fit_battery
from .logs import FlightLog, MissingSignalError, read_log
from .logs._mcap import write_mcap_to
from .replay import Replay, _smooth, replay

__all__ = ["write_report"]

_PARAMS = ("SYS_AUTOSTART", "CA_AIRFRAME", "FRAME_CLASS", "FRAME_TYPE", "BAT_N_CELLS",
           "BAT1_N_CELLS", "BAT_CAPACITY", "BAT1_CAPACITY", "BAT_V_CHARGED", "BAT_V_EMPTY",
           "BAT_V_LOAD_DROP", "BAT_R_INTERNAL", "BAT1_R_INTERNAL", "MPC_THR_HOVER",
           "MPC_THR_MIN", "MPC_THR_MAX", "MC_BAT_SCALE_EN", "MOT_THST_HOVER", "MOT_BAT_VOLT_MAX",
           "MOT_BAT_VOLT_MIN", "MOT_THST_EXPO")


def _fig_paths(figdir: Path) -> dict[str, Path]:
    return {k: figdir / f"{k}.png" for k in ("battery", "thrust", "lift_loss", "battery_fit")}


def _save(files: NewFiles, fig: Any, path: Path) -> None:
    """Stage ``fig`` as the new PNG ``path`` of the report."""
    files.write_with(path, lambda f: fig.savefig(f, format="png", dpi=110), "--out")


def _figures(log: FlightLog, r: Replay, fit: BatteryFit | None, figdir: Path,
             files: NewFiles) -> dict[str, Path]:
    require("matplotlib", "logs", "the replay report")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = _fig_paths(figdir)
    a, b = r.window
    if log.battery_voltage is not None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        ax[0].plot(log.t, log.battery_voltage, lw=0.8)
        ax[0].set_ylabel("bus voltage (V)")
        if log.battery_current is not None:
            ax[1].plot(log.t, log.battery_current, lw=0.8, color="C1")
        ax[1].set_ylabel("current (A)")
        ax[1].set_xlabel("t (s)")
        for x in ax:
            x.axvspan(a, b, color="0.9", zorder=0)
        ax[0].set_title("Battery (hover window shaded)")
        fig.tight_layout()
        _save(files, fig, paths["battery"])
        plt.close(fig)
    else:
        paths.pop("battery")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(log.t, log.thrust_command, lw=0.8, label="thrust set-point")
    if log.hover_thrust_estimate is not None:
        ax.plot(log.t, log.hover_thrust_estimate, lw=1.0, label="hover thrust estimate")
    ax.axvspan(a, b, color="0.9", zorder=0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("normalised thrust")
    ax.legend(loc="lower center")
    ax.set_title("Thrust command (hover window shaded)")
    fig.tight_layout()
    _save(files, fig, paths["thrust"])
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, label in (("measured", "measured −f_z/T (1-s mean)"), ("vdo", "VDO"),
                        ("ndo", "NDO (Θᵀ ΔF̂)"), ("voltage", "voltage: 1 − (V/V₀)² (1-s mean)")):
        e = getattr(r, f"effectiveness_{name}")
        if e is None:
            continue
        y = 1 - e
        if name in ("measured", "voltage"):
            y = _smooth(y, r.t, 1.0)
        ax.plot(r.t, 100 * y, lw=1.0, label=label)
    ax.axvspan(r.t[0], r.t[0] + r.reference, color="0.9", zorder=0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("lift loss (% of start-of-hover thrust)")
    ax.set_title("Lift loss over the hover (reference span shaded)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(files, fig, paths["lift_loss"])
    plt.close(fig)
    if fit is not None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5),
                               gridspec_kw={"height_ratios": [2, 1]})
        ax[0].plot(fit.t, fit.voltage, lw=0.6, label="measured")
        ax[0].plot(fit.t, fit.model, lw=1.0, label="Thevenin fit")
        ax[0].set_ylabel("V")
        ax[0].legend()
        ax[1].plot(fit.t, fit.model - fit.voltage, lw=0.6, color="C2")
        ax[1].set_ylabel("residual (V)")
        ax[1].set_xlabel("t (s)")
        for x in ax:
            x.axvspan(fit.split, fit.t[-1], color="0.9", zorder=0)
        ax[0].set_title("Battery fit (held-out tail shaded)")
        fig.tight_layout()
        _save(files, fig, paths["battery_fit"])
        plt.close(fig)
    else:
        paths.pop("battery_fit")
    return paths


def _f(x: Any, fmt: str = ".4f") -> str:
    return "—" if x is None else format(x, fmt)


def write_report(log_path: str | os.PathLike[str], out: str | os.PathLike[str], *,
                 vehicle: Any = None, report_name: str = "report.md",
                 figures: str = "figures", mcap: bool = False,
                 compare_duration: float | None = None,
                 progress: Callable[[str], None] | None = None,
                 command: str | None = None, progress_bar: bool = False) -> dict[str, Any]:
    """Write the report of one log into directory ``out`` (see the module doc); returns the
    summary written as ``<figures>/<report stem>.json``. ``figures``: the directory (relative to
    ``out``) of the figures, the fitted config ``<report stem>_battery.toml`` and the summary;
    ``compare_duration``: fly the paper comparison (s) with the fitted pack;
    ``command``: the command line quoted in the report; ``progress_bar``: a bar while the log is
    read.

    Files: every file of the report must be new (anything at one of their paths, a symlink
    included, is an :class:`~vdrone.InputError` naming it, before the log is read); they are
    staged as exclusive temporary files and linked to their names with no clobber, all of them
    or none (:class:`vdrone._files.NewFiles`)."""
    step = progress or (lambda _s: None)
    out_dir = check_dir(out, "--out")
    stem = Path(report_name).stem
    assets = out_dir / figures
    files = NewFiles()
    toml_path = files.check(assets / f"{stem}_battery.toml", "--out")
    json_path = files.check(assets / f"{stem}.json", "--out")
    md_path = files.check(out_dir / report_name, "--out")
    mcap_path = files.check(out_dir / f"{stem}.mcap", "--out") if mcap else None
    for p in _fig_paths(assets).values():
        files.check(p, "--out")
    with files:
        summary = _write(files, log_path, out_dir, assets, stem, toml_path, json_path, md_path,
                         mcap_path, vehicle, compare_duration, step, command, progress_bar)
        files.commit()
    return summary


def _write(files: NewFiles, log_path: str | os.PathLike[str], out_dir: Path, assets: Path,
           stem: str, toml_path: Path, json_path: Path, md_path: Path, mcap_path: Path | None,
           vehicle: Any, compare_duration: float | None, step: Callable[[str], None],
           command: str | None, progress_bar: bool) -> dict[str, Any]:
    """:func:`write_report`'s work: every file staged in ``files``."""
    step("reading the log")
    log = read_log(log_path, progress=progress_bar)
    step("replaying the observers")
    r = replay(log, vehicle=vehicle)
    fit: BatteryFit | None = None
    fit_error = None
    step("fitting the battery")
    try:
        fit = fit_battery(log)
    except MissingSignalError as e:
        fit_error = str(e)
    step("figures")
    figs = _figures(log, r, fit, assets, files)
    summary: dict[str, Any] = {
        "log": os.path.basename(log.path), "format": log.format, "airframe": log.airframe,
        "duration_s": log.duration, "samples": len(log), "warnings": log.warnings,
        "params": {p: log.params[p] for p in _PARAMS if p in log.params},
        "replay": r.summary, "battery_fit": fit.to_dict() if fit else None,
        "battery_fit_error": fit_error,
    }

    toml_name = os.path.relpath(toml_path, out_dir)
    if fit is not None:
        cfg = fit.config(r.config)
        files.write_text(toml_path, cfg.to_toml(), "--out")
    table = None
    if compare_duration is not None and fit is not None:
        step(f"flying the paper comparison with the fitted pack ({compare_duration:g} s)")
        from .flight import compare

        cmp = compare(fit.config(r.config), duration=compare_duration)
        table, doc = cmp.report(f"{stem}_battery")
        summary["compare"] = {"duration_s": compare_duration, "table": table,
                              "json": json.loads(doc)}
    if mcap_path is not None:
        step("writing the MCAP")
        files.write_with(mcap_path, lambda f: write_mcap_to(
            log, f, r, directory=os.path.dirname(os.path.abspath(mcap_path))), "--out")
    md = _markdown(log, r, fit, fit_error, figs, out_dir, toml_name, table, compare_duration,
                   summary, command)
    files.write_text(md_path, md, "--out")
    files.write_text(json_path, json.dumps(summary, indent=1, default=str) + "\n", "--out")
    return summary


def _markdown(log: FlightLog, r: Replay, fit: BatteryFit | None, fit_error: str | None,
              figs: dict[str, Path], out_dir: Path, toml_name: str, table: str | None,
              compare_duration: float | None, summary: dict[str, Any],
              command: str | None) -> str:
    s = r.summary
    rel = {k: os.path.relpath(p, out_dir) for k, p in figs.items()}
    lines = [f"# Real flight: `{os.path.basename(log.path)}`", ""]
    if command:
        lines += [f"Generated by `{command}` — every number below comes from that run.", ""]
    lines += [
        f"Log: {log.format}, airframe id {log.airframe}, {log.duration:.1f} s, {len(log)} samples "
        f"on the thrust set-point's time base ({s['rate_hz']:.1f} Hz in the hover).",
        "",
        "Parameters of the log that bear on the analysis: "
        + (", ".join(f"`{k}` = {v:g}" for k, v in summary["params"].items()) or "none") + ".",
        "",
    ]
    if log.warnings:
        lines += ["Reader warnings: " + "; ".join(log.warnings) + ".", ""]
    a, b = s["window_s"]
    lines += [
        "## Hover window", "",
        f"{a:.2f}–{b:.2f} s ({b - a:.1f} s, {s['samples']} samples): the longest span with "
        "vertical speed below 1 m/s, horizontal speed below 6 m/s, tilt below 25° and at least "
        "2 m above the take-off point, trimmed by 1 s at each end (`vdrone.replay.hover_window`).",
        f"Mean thrust set-point {s['thrust_start']:.4f} over the first {r.reference:g} s, "
        f"{s['thrust_end']:.4f} over the last {r.reference:g} s"
        + (f"; bus voltage {s['voltage_start']:.3f} V → {s['voltage_end']:.3f} V."
           if s.get("voltage_start") is not None else "."),
        "",
    ]
    if "battery" in rel:
        lines += [f"![battery]({rel['battery']})", ""]
    lines += [f"![thrust]({rel['thrust']})", ""]
    lines += ["## Fitted pack", ""]
    if fit is None:
        lines += [f"No fit: {fit_error}", ""]
    else:
        d = fit.to_dict()
        lines += [
            "Thevenin model `V = E₀ − k q − R₀ I − v₁`, `v̇₁ = −v₁/τ + I/C₁` "
            "(`vdrone.fit_battery`), fitted on the first 75 % of the battery samples, "
            f"held-out tail from {fit.split:.1f} s.", "",
            "| quantity | value |", "|---|---|",
            f"| cells N | {fit.cells} |",
            f"| E₀ (V) | {fit.e0:.3f} |",
            "| OCV slope k (V/A h) | "
            + (f"{fit.ocv_slope:.4g}" if fit.ocv_slope / fit.cells >= 1e-9 else
               "≈ 0 (at its bound 0: not identified)") + " |",
            f"| R₀ ohmic (Ω) | {fit.r0:.4f} |",
            f"| R₁ (Ω), τ (s), C₁ (F) | {fit.r1:.4f}, {fit.tau:.2f}, {fit.c1:.0f} |",
            f"| total R₀ + R₁ (Ω) | {fit.resistance:.4f} |",
            f"| charge drawn (A h) | {fit.charge_ah:.3f} |",
            f"| RMS residual, fitted part (V) | {fit.rms_fit:.4f} |",
            f"| RMS residual, held-out tail (V) | {fit.rms_holdout:.4f} |",
            "",
        ]
        if d["notes"]:
            lines += ["Notes: " + "; ".join(d["notes"]) + ".", ""]
        lines += [f"The `[battery]` section the simulator accepts is in `{toml_name}`.", "",
                  f"![battery fit]({rel['battery_fit']})", ""]
    mode = "per unit mass (no vehicle given)" if r.thrust_max is None else "with the vehicle"
    lines += ["## Lift loss over the hover", "",
              f"Thrust-effectiveness ratios at the end of the hover (mean over the last "
              f"{r.reference:g} s), relative to the first {r.reference:g} s; observers run "
              f"{mode}, lift loss unit {r.unit}:", "",
              "| estimate | effectiveness at end | lift loss at end | correlation with the "
              "voltage prediction | slope vs the voltage prediction |", "|---|---|---|---|---|"]
    for name, label in (("measured", "measured −f_z/T"), ("vdo", "VDO"), ("ndo", "NDO"),
                        ("voltage", "voltage 1 − (V/V₀)²")):
        e = s.get(f"effectiveness_end_{name}")
        loss = None if e is None else 100 * (1 - e)
        corr = _f(s.get(f"correlation_{name}_voltage"), ".3f") if name != "voltage" else "1"
        slope = _f(s.get(f"slope_{name}_voltage"), ".3f") if name != "voltage" else "1"
        lines.append(f"| {label} | {_f(e)} | {_f(loss, '.2f')} % | {corr} | {slope} |")
    lines += ["", "Correlation and slope: of the 1-s averaged lift losses after the reference span "
              "against the voltage prediction's (slope 1 = all the loss is what the sag predicts "
              "for an open-loop ESC, 0 = none of it).", "",
              f"The observers differentiate the velocity estimate ({log.sources.get('velocity')}"
              f"), which changes {s['velocity_update_hz']:.1f} times a second in the window "
              f"(samples at {s['rate_hz']:.1f} Hz); the direct measurement uses the "
              "accelerometer instead, so the two see different noise.", "",
              f"![lift loss]({rel['lift_loss']})", ""]
    lines += _reading(log, r)
    cap_note = ""
    cap = 0.0
    if fit is not None and table is not None:
        cap = float(fit.battery_section(r.config)["capacity_ah"])
        if any("not identified" in n for n in fit.notes):
            cap_note = ("the flight does not identify the OCV slope, so this is "
                        + ("the log's BAT_CAPACITY" if fit.capacity_param_ah else
                           "the base config's value, an assumption")
                        + "; the end SoC and voltage of the table depend on it")
    if table is not None:
        lines += [
            "## The paper's Table II with the fitted pack", "",
            f"`vdrone.compare(\"{toml_name}\", duration={compare_duration:g})` (path relative to "
            "this report) — the same Rust report as `vd-sim compare --config <that file> "
            f"--duration {compare_duration:g}`. This is the simulator, not the real flight: the "
            "paper's vehicle, rotor model and scenario, flown with the pack fitted above "
            f"({fit.cells if fit else '?'} cells, R₀ and the RC branch as fitted, soc0 from E₀). "
            "The vehicle is the paper's because the log gives neither the mass nor the rotor "
            "model of this X8." + (f" Capacity {cap:g} A h: {cap_note}." if cap_note else ""),
            "", "```text", table.rstrip(), "```", ""]
    elif compare_duration is not None:
        lines += ["## The paper's Table II with the fitted pack", "",
                  "Not flown: the log has no battery fit.", ""]
    return "\n".join(lines) + "\n"


def _reading(log: FlightLog, r: Replay) -> list[str]:
    """What the figures say, from the numbers and the log's parameters only."""
    s = r.summary
    out = ["## Reading", ""]
    p = log.params
    scale = p.get("MC_BAT_SCALE_EN")
    if scale is None and "MOT_BAT_VOLT_MAX" not in p:
        out.append("- The log has no battery-scaling parameter (`MC_BAT_SCALE_EN` on PX4, "
                   "`MOT_BAT_VOLT_MAX` on ArduPilot), so no battery compensation of the thrust is "
                   "configured in this firmware (its parameter set would list it): the logged "
                   "set-point is what the mixer turns into PWM, and PX4's own scaling is not in "
                   "the loop.")
    elif scale is not None:
        state = ("on — the logged set-point is before the scaling, so the measured "
                 "effectiveness includes it") if scale else "off"
        out.append(f"- `MC_BAT_SCALE_EN` = {scale:g}: PX4's battery scaling of the thrust is "
                   f"{state}.")
    ev, em = s.get("effectiveness_end_voltage"), s.get("effectiveness_end_measured")
    if ev is not None and em is not None:
        out.append(
            f"- At the end of the hover the voltage predicts a lift loss of {100 * (1 - ev):.2f} %"
            f" for an open-loop ESC; the accelerometer and thrust set-point show "
            f"{100 * (1 - em):.2f} % (VDO {100 * (1 - s['effectiveness_end_vdo']):.2f} %, NDO "
            f"{100 * (1 - s['effectiveness_end_ndo']):.2f} %).")
        c = s.get("correlation_vdo_voltage")
        if c is not None:
            out.append(f"- The VDO's lift loss correlates with the voltage prediction at r = "
                       f"{c:.3f} (NDO {s['correlation_ndo_voltage']:.3f}, direct measurement "
                       f"{s['correlation_measured_voltage']:.3f}).")
        if 1 - em < 0.5 * (1 - ev):
            out.append(
                "- The measured loss is well below what the sag predicts. Possible causes the "
                "log cannot separate: ESCs that regulate speed rather than duty (closed-loop "
                "ESCs lose no speed with voltage until they saturate), a thrust curve that is "
                "not ∝ (duty·V)², or thrust changes from horizontal flight (inflow) within the "
                "window. Motor heating (winding resistance rising) would add loss, not remove "
                "it, so it cannot explain a smaller loss than the sag predicts.")
        elif 1 - em > 1.5 * (1 - ev):
            out.append(
                "- The measured loss exceeds what the sag predicts: something besides the "
                "voltage costs lift (motor or rotor heating, a changing payload or inflow); the "
                "log cannot say which.")
        else:
            out.append("- The measured loss is of the size the sag predicts for an open-loop "
                       "ESC (within a factor 1.5).")
    else:
        out.append("- The log has no battery voltage: the voltage prediction cannot be made.")
    return [*out, ""]
