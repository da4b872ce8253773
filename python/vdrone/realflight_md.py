"""The figures and the Markdown of the real-flight report (:mod:`vdrone.realflight`): every
number printed here is read from the :class:`~vdrone.realflight.LogAnalysis` of the run."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ._optional import require
from .replay import Replay, _smooth

if TYPE_CHECKING:
    from .realflight import LogAnalysis

__all__ = ["PARAMS", "figures", "log_section", "report"]

#: The parameters the report quotes when the log has them.
PARAMS = ("SYS_AUTOSTART", "CA_AIRFRAME", "FRAME_CLASS", "FRAME_TYPE", "FRAME", "BAT_N_CELLS",
          "BAT1_N_CELLS", "BAT_CAPACITY", "BAT1_CAPACITY", "BATT_CAPACITY", "BAT_V_CHARGED",
          "BAT_V_EMPTY", "BAT_V_LOAD_DROP", "BAT_R_INTERNAL", "BAT1_R_INTERNAL",
          "MPC_THR_HOVER", "MPC_THR_MIN", "MPC_THR_MAX", "MC_BAT_SCALE_EN", "MOT_THST_HOVER",
          "MOT_BAT_VOLT_MAX", "MOT_BAT_VOLT_MIN", "MOT_THST_EXPO", "BATT_LOW_VOLT",
          "BATT_ARM_VOLT", "LOW_VOLT", "FS_BATT_VOLTAGE", "THR_MID")


def _f(x: Any, fmt: str = ".4f") -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def figures(a: LogAnalysis) -> dict[str, Any]:
    """Matplotlib figures of one log, by name (the caller saves and closes them)."""
    require("matplotlib", "logs", "the replay report")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out: dict[str, Any] = {}
    log, r, fit = a.log, a.hover, a.fit
    v = log.streams.get("battery_voltage")
    c = log.streams.get("battery_current")
    if v is not None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        ax[0].plot(v.t, v.values, lw=0.8)
        ax[0].set_ylabel("bus voltage (V)")
        if c is not None:
            ax[1].plot(c.t, c.values, lw=0.8, color="C1")
        ax[1].set_ylabel("current (A)")
        ax[1].set_xlabel("t (s)")
        if r is not None:
            for x in ax:
                x.axvspan(*r.window, color="0.9", zorder=0)
        ax[0].set_title("Battery, at its logged samples" + (" (hover shaded)" if r else ""))
        fig.tight_layout()
        out["battery"] = fig
    if r is not None:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(log.t, log.thrust_command, lw=0.8, label="thrust set-point")
        if log.hover_thrust_estimate is not None:
            ax.plot(log.t, log.hover_thrust_estimate, lw=1.0, label="hover thrust estimate")
        ax.axvspan(*r.window, color="0.9", zorder=0)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("normalised thrust")
        ax.legend(loc="lower center")
        ax.set_title("Thrust command (hover window shaded)")
        fig.tight_layout()
        out["thrust"] = fig
        out["lift_loss"] = _lift_loss_figure(plt, r, a.whole)
    if fit is not None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5),
                               gridspec_kw={"height_ratios": [2, 1]})
        ax[0].plot(fit.t, fit.voltage, lw=0.6, label="measured")
        ax[0].plot(fit.t, fit.model, lw=1.0, label="fitted pack")
        ax[0].plot(fit.t, fit.naive.voltage(_charge(fit), fit.current), lw=0.8, ls="--",
                   label="naive a − b q − R I")
        ax[1].plot(fit.t, fit.model - fit.voltage, lw=0.6, color="C1", label="fitted pack")
        if a.cross is not None:
            p = a.cross.prediction
            ax[0].plot(p.t, p.predicted, lw=1.0, label="cross-segment prediction")
            ax[1].plot(p.t, p.predicted - p.measured, lw=0.6, color="C3",
                       label="cross-segment prediction")
        ax[0].set_ylabel("V")
        ax[0].legend(fontsize=8)
        ax[1].set_ylabel("error (V)")
        ax[1].set_xlabel("t (s)")
        ax[1].legend(fontsize=8)
        for x in ax:
            x.axvspan(fit.split, fit.t[-1], color="0.9", zorder=0)
        ax[0].set_title("Battery fit (held-out tail shaded)")
        fig.tight_layout()
        out["battery_fit"] = fig
    return out


def _charge(fit: Any) -> Any:
    return np.cumsum(fit.current * np.diff(fit.t, prepend=fit.t[0])) / 3600.0


def _lift_loss_figure(plt: Any, r: Replay, whole: Replay | None) -> Any:
    fig, axes = plt.subplots(2 if whole is not None else 1, 1, figsize=(8, 7 if whole else 4),
                             squeeze=False)
    for ax, rr, what in ((axes[0, 0], r, "hover"), *(((axes[1, 0], whole, "whole flight"),)
                                                     if whole is not None else ())):
        for name, label in (("measured", "measured −f_z/T (1-s mean)"), ("vdo", "VDO"),
                            ("ndo", "NDO (Θᵀ ΔF̂)"), ("voltage", "voltage 1 − (V/V₀)² (1-s mean)")):
            e = getattr(rr, f"effectiveness_{name}")
            if e is None:
                continue
            y = 1 - e
            if name in ("measured", "voltage"):
                y = _smooth(y, rr.t, 1.0)
            ax.plot(rr.t, 100 * y, lw=1.0, label=label)
        ax.axvspan(rr.t[0], rr.t[0] + rr.reference, color="0.9", zorder=0)
        ax.set_ylabel("lift loss (%)")
        ax.set_title(f"Lift loss over the {what} (reference span shaded)")
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def _fit_lines(a: LogAnalysis, figs: dict[str, str], toml_name: str) -> list[str]:
    fit = a.fit
    if fit is None:
        return [f"No fit: {a.fit_error}", ""]
    br = "; ".join(f"R{k + 1} {r:.4f} Ω, τ{k + 1} {tau:.1f} s"
                   for k, (r, tau) in enumerate(fit.branches))
    lines = [
        "The simulator's pack model (`vdrone.fit_battery`: per-cell LiPo OCV table, SoC from "
        "the resting voltage, R₀ and RC branches), fitted on the samples before "
        f"{fit.split:.1f} s; the naive reference `V = a − b q − R I` fitted on the same "
        "samples.", "",
        "| quantity | value |", "|---|---|",
        f"| cells N | {fit.cells} |",
        f"| SoC₀ | {fit.soc0:.3f} ({fit.soc0_source}) |",
        f"| capacity Q (A h) | {fit.capacity_ah:.3f}"
        + (f" (log parameter {fit.capacity_param_ah:g})" if fit.capacity_param_ah else "")
        + " |",
        f"| R₀ ohmic (Ω) | {fit.r0:.4f} |", f"| RC branches | {br} |",
        f"| total R₀ + ΣRₖ (Ω) | {fit.resistance:.4f} |",
        f"| charge drawn (A h), SoC at the end | {fit.charge_ah:.3f}, {fit.soc_end:.3f} |",
        f"| RMS in-sample (V): model / naive | {fit.rms_fit:.4f} / {fit.rms_naive_fit:.4f} |",
        f"| RMS held-out tail (V): model / naive | {_f(fit.rms_holdout)} / "
        f"{_f(fit.rms_naive_holdout)} |",
    ]
    if a.cross is not None:
        p = a.cross.prediction
        lines.append(
            f"| RMS cross-segment (V): model / naive | {p.rms:.4f} / {p.rms_naive:.4f} "
            f"(fitted before {a.cross.fit.split:.1f} s, predicted {p.t[0]:.1f}–{p.t[-1]:.1f} s "
            f"from the rest at {p.rest_voltage:.3f} V, SoC₀ {p.soc0:.3f}) |")
    else:
        lines.append("| RMS cross-segment (V) | — (no rest followed by a flight inside the log) |")
    lines.append(f"| exported `[battery]` flown in `vdrone.Battery` vs the fit, RMS (V) | "
                 f"{_f(a.section_rms, '.1e')} |")
    lines.append(f"| voltage scatter at a steady load (V, the noise floor) | "
                 f"{_f(fit.noise_floor)} |")
    lines += ["", "Notes: " + "; ".join(fit.notes) + ".", "",
              f"The `[battery]` section the simulator accepts is in `{toml_name}`: "
              "`vd-sim compare --config` flies this pack.", ""]
    if "battery_fit" in figs:
        lines += [f"![battery fit]({figs['battery_fit']})", ""]
    return lines


def _suggestion_lines(a: LogAnalysis) -> list[str]:
    if not a.suggestions:
        return []
    lines = ["#### Parameters to set", "",
             "| stack | parameter | suggested | documented range | in the log | derivation | "
             "documentation |", "|---|---|---|---|---|---|---|"]
    for s in a.suggestions:
        val = "check" if s.value is None else f"{s.value:.4g} {s.unit}".strip()
        lines.append(f"| {s.stack} | `{s.name}` | {val} | {s.low:g}–{s.high:g} | "
                     f"{_f(s.logged, 'g')} | {s.derivation} | {s.doc} |")
    c = a.compensation
    lines += ["", f"Stack compensation: {c['detail']}"
              + ("" if c.get("active") is None else
                 f" — {'active' if c['active'] else 'configured off'} ({c['doc']})") + ".", ""]
    return lines


def _lift_lines(a: LogAnalysis, figs: dict[str, str]) -> list[str]:
    r = a.hover
    if r is None:
        return [f"No lift-loss replay: {a.replay_error}", ""]
    s = r.summary
    mode = "per unit mass (no vehicle given)" if r.thrust_max is None else "with the vehicle"
    lines = [f"Hover window {s['window_s'][0]:.2f}–{s['window_s'][1]:.2f} s (the longest span "
             "with vertical speed below 1 m/s, horizontal speed below 6 m/s, tilt below 25°, 2 m "
             "above take-off, trimmed 1 s). Ratios at the end (last "
             f"{r.reference:g} s) relative to the first {r.reference:g} s; observers {mode}, "
             f"unit {r.unit}.", "",
             "| estimate | lift loss at end of hover | correlation with the voltage prediction | "
             "lift loss at end of whole flight |", "|---|---|---|---|"]
    w = a.whole
    for name, label in (("measured", "measured −f_z/T (accelerometer)"), ("vdo", "VDO"),
                        ("ndo", "NDO"), ("voltage", "voltage 1 − (V/V₀)²")):
        e = s.get(f"effectiveness_end_{name}")
        corr = _f(s.get(f"correlation_{name}_voltage"), ".3f") if name != "voltage" else "1"
        ew = w.summary.get(f"effectiveness_end_{name}") if w is not None else None
        lines.append(f"| {label} | {_f(None if e is None else 100 * (1 - e), '.2f')} % | {corr} "
                     f"| {_f(None if ew is None else 100 * (1 - ew), '.2f')} % |")
    if w is not None:
        lines += ["", f"Whole flight: {w.window[0]:.2f}–{w.window[1]:.2f} s — from the start of "
                  "the hover (the reference span, so that the climb after take-off is not the "
                  "reference) to the end of the airborne span (1 m above take-off, tilt below "
                  "60°, trimmed 1 s), reference its first "
                  f"{w.reference:g} s."]
    lines += ["", f"The observers differentiate the velocity ({a.log.sources.get('velocity')}), "
              f"which changes {s['velocity_update_hz']:.1f} times a second ({s['rate_hz']:.1f} Hz "
              "samples); the direct measurement uses the accelerometer.", ""]
    if "lift_loss" in figs:
        lines += [f"![lift loss]({figs['lift_loss']})", ""]
    d = a.diagnosis
    if d is not None:
        lines += ["#### Why the VDO differs (`vdrone.replay_diagnosis.vdo_diagnosis`)", "",
                  "The same hover replayed with one ingredient changed at a time (lift loss at "
                  "the end, %):", "", "| run | VDO | NDO |", "|---|---|---|"]
        for name in ("as logged", "axis smoothed", "velocity smoothed", "vertical only",
                     "rate from the attitude", "literal VDO"):
            lines.append(f"| {name} | {d[name]['vdo']:.2f} | {d[name]['ndo']:.2f} |")
        pr, cr = d["projected residual"], d["ΔΘᵀ m Δv / Δt"]
        lines += ["", f"Without an observer: mean of Θᵀr {pr['mean of Θᵀr']:.2f} %, Θᵀ of the "
                  f"mean r {pr['Θᵀ of mean r']:.2f} %; measured {d['measured']:.2f} %. The "
                  f"discrete product term ΔΘᵀ m Δv / Δt averages {cr['end_mean']:.4f} N/kg over "
                  f"the last {r.reference:g} s and {cr['reference_mean']:.4f} N/kg over the "
                  f"first (thrust {cr['thrust_per_kg']:.2f} N/kg).", "",
                  "The corrected VDO's own drive `ζ̇ m v = λ Θ̇ᵀ m v` (Θ̇ from the gyro), filtered "
                  f"at its bandwidth, changes by {d['Θ̇ᵀv']['filtered_change_pct']:.2f} % of the "
                  "thrust between the reference span and the end (mean Θ̇ᵀv "
                  f"{d['Θ̇ᵀv']['reference_mean']:.3f} → {d['Θ̇ᵀv']['end_mean']:.3f} m/s²); the "
                  "literal VDO, which lacks that term, minus the corrected one is "
                  f"{d['literal VDO']['vdo'] - d['as logged']['vdo']:.2f} %.", ""]
    lines += _reading(a)
    return lines


def _reading(a: LogAnalysis) -> list[str]:
    """What the numbers say, from the numbers and the log's parameters only."""
    r = a.hover
    assert r is not None
    s = r.summary
    out = ["#### Reading", ""]
    c = a.compensation
    if c.get("active") is None:
        out.append("- No battery compensation of the thrust in this firmware's parameters: the "
                   "logged set-point is what the mixer turns into PWM, the whole voltage effect "
                   "is left to the controller.")
    else:
        out.append(f"- {c['detail']}: the stack's compensation is "
                   f"{'on' if c['active'] else 'off'}.")
    ev, em = s.get("effectiveness_end_voltage"), s.get("effectiveness_end_measured")
    if ev is not None and em is not None:
        out.append(f"- The voltage predicts {100 * (1 - ev):.2f} % for an open-loop ESC; the "
                   f"accelerometer shows {100 * (1 - em):.2f} % (VDO "
                   f"{100 * (1 - s['effectiveness_end_vdo']):.2f} %, NDO "
                   f"{100 * (1 - s['effectiveness_end_ndo']):.2f} %).")
        if 1 - em < 0.5 * (1 - ev):
            out.append("- The measured loss is well below what the sag predicts: ESCs that "
                       "regulate speed, a thrust curve not ∝ (duty·V)², or inflow changes; the log "
                       "cannot separate them (heating would add loss, not remove it).")
        elif 1 - em > 1.5 * (1 - ev):
            out.append("- The measured loss exceeds what the sag predicts: something besides the "
                       "voltage costs lift (heating, payload, inflow).")
        else:
            out.append("- The measured loss is of the size the sag predicts (within a factor "
                       "1.5).")
    return [*out, ""]


def log_section(a: LogAnalysis, figs: dict[str, str], toml_name: str, many: bool) -> str:
    """The Markdown section of one log."""
    log = a.log
    reader = log.sources.get("reader", "the binary reader")
    clock = log.sources.get("time", "each message's own time")
    lines = [f"## `{a.name}`", "",
             f"{log.format}, firmware {log.firmware or 'not named in the log'}, airframe id "
             f"{log.airframe}, {log.duration:.1f} s. Reader: {reader}; time base: {clock}.", ""]
    params = {k: log.params[k] for k in PARAMS if k in log.params}
    lines += ["Parameters that bear on the analysis: "
              + (", ".join(f"`{k}` = {v:g}" for k, v in params.items()) or "none") + ".", ""]
    if log.warnings:
        lines += ["Reader warnings: " + "; ".join(log.warnings) + ".", ""]
    if "battery" in figs:
        lines += [f"![battery]({figs['battery']})", ""]
    lines += ["### Fitted pack", "", *_fit_lines(a, figs, toml_name), *_suggestion_lines(a)]
    lines += ["### Lift loss", "", *_lift_lines(a, figs)]
    if "thrust" in figs:
        lines += [f"![thrust]({figs['thrust']})", ""]
    return "\n".join(lines)


def report(analyses: list[LogAnalysis], sections: list[str], rows: list[list[str]],
           header: list[str], command: str | None, table: str | None,
           compare_duration: float | None, first: LogAnalysis | None, toml_name: str) -> str:
    """The whole report: the table over all logs, each log's section, the paper's comparison."""
    lines = ["# Real flights" if len(analyses) > 1 else
             f"# Real flight: `{analyses[0].name}`", ""]
    if command:
        lines += [f"Generated by `{command}` — every number below comes from that run.", ""]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines += ["", "RMS figures are of the bus voltage; in brackets the naive reference "
              "`V = a − b q − R I` fitted on the same samples (cross-segment: started at the same "
              "resting voltage). In-sample: the fitted part; held-out tail: the last 25 % of "
              "the log, continued from the fit; cross-segment: fitted before a rest, predicted "
              "from that rest on. No two shipped logs share an aircraft, so there is no "
              "cross-flight figure.", ""]
    worse = [a for a in analyses if a.fit is not None and not math.isnan(a.fit.rms_holdout)
             and a.fit.rms_holdout >= a.fit.rms_naive_holdout]
    if worse:
        lines += ["Where the model does not beat the naive reference on the held-out tail: "
                  + "; ".join(f"`{a.name}` ({a.fit.rms_holdout:.3f} V against "
                              f"{a.fit.rms_naive_holdout:.3f} V, in-sample "
                              f"{a.fit.rms_fit:.3f} / {a.fit.rms_naive_fit:.3f} V; voltage "
                              f"scatter at a steady load {a.fit.noise_floor:.3f} V, samples every "
                              f"{float(np.median(np.diff(a.fit.t))):.1f} s)"
                              for a in worse if a.fit is not None)
                  + ". See the notes of each log's fit.", ""]
    lines += sections
    if table is not None and first is not None and first.fit is not None:
        lines += ["", "## The paper's Table II with the fitted pack", "",
                  f"`vdrone.compare(\"{toml_name}\", duration={compare_duration:g})` — the same "
                  "Rust report as `vd-sim compare --config <that file>`: the simulator with the "
                  f"paper's vehicle and scenario, flown with the pack fitted to `{first.name}` "
                  f"({first.fit.cells} cells, Q {first.fit.capacity_ah:.2f} A h, SoC₀ "
                  f"{first.fit.soc0:.3f}).", "", "```text", table.rstrip(), "```"]
    elif compare_duration is not None:
        lines += ["", "## The paper's Table II with the fitted pack", "",
                  "Not flown: no log has a battery fit."]
    return "\n".join(lines) + "\n"
