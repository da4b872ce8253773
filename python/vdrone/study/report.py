"""The Markdown report of :mod:`vdrone.study` (``RESULTS.md``): the results in, text out."""

from __future__ import annotations

import math
from typing import Any

from .. import _vdrone
from .catalogue import DESCRIPTIONS, FAULTS, PAPER_TABLE_II


def _pct(better: float, worse: float) -> float:
    """Improvement of ``better`` over ``worse`` in percent (positive = smaller error), by
    ``vd_sim::report::improvement``."""
    return _vdrone.improvement(worse, better) if worse else math.nan


def _paper_pct(better: str, worse: str) -> tuple[float, float]:
    """The paper's RMSE and MAE improvements of ``better`` over ``worse``, from its Table II."""
    b, w = PAPER_TABLE_II[better], PAPER_TABLE_II[worse]
    return _pct(b["rmse"], w["rmse"]), _pct(b["mae"], w["mae"])


def _mm(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{1000 * x:.1f}"


def _m(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.4f}"


def _table_ii(rows: list[dict[str, Any]]) -> list[str]:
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
            f"| {c} | {DESCRIPTIONS.get(c, '')} | {r['end_reason']} | {_m(w['z_rmse'])} | "
            f"{_m(w['z_mae'])} | {_m(a['z_rmse'])} | {_m(a['z_mae'])} | {_m(w['norm_rmse'])} | "
            f"{_m(w['norm_mae'])} | {_m(a['norm_rmse'])} | {_m(a['norm_mae'])} | "
            f"{_m(p['rmse']) if p else ''} | {_m(p['mae']) if p else ''} |"
        )
    return lines


#: Fewest flights a 95th percentile is reported over (as ``sections.MIN_FLIGHTS_FOR_P95``).
MIN_P95 = 30

#: The comparators a scheme's Monte Carlo ratio is taken over (issue 13 §4).
REFERENCE_SCHEMES = ("pid", "ndo", "vdo", "px4", "ardupilot")

#: Why a conclusion may have changed since the previous version: conclusion id → the changes of
#: this version that bear on it. Printed only for a conclusion whose verdict actually changed.
CAUSES: dict[str, str] = {
    "baseline_descends": (
        "the plant changed (ESC droop `ω = K_v(u V − I_m R_m)` and the coaxial lower rotor's "
        "torque factor change the current and so the sag) and the flight now starts on the "
        "reference, so the first window after the transient no longer contains the launch."),
    "vdo_vs_baseline": (
        "the start on the reference removes the launch transient from the whole-flight numbers "
        "of both schemes, and the plant's ESC droop adds a load-dependent lift loss."),
    "vdo_vs_ndo": (
        "the whole-flight numbers no longer contain the launch transient (start on the "
        "reference with the observers at their hover estimate), where the two observers "
        "differed most; the plant's ESC droop and lower-rotor torque change the lift loss both "
        "observe."),
    "most_accurate_nominal": (
        "the comparators were made faithful: the PX4 hover-thrust estimator's predict step now "
        "adds `q dt²` (it was `q dt`, 100× the process noise at 100 Hz) and its accelerometer "
        "noise is floored at 1 (m/s²)², so it adapts in seconds instead of ~1 s (§9 gives its "
        "63 % time against the replay's); PX4's battery "
        "scaling follows `THR_MDL_FAC`; ArduPilot's lift compensation nets `curve⁻¹(t)/v`; the "
        "`px4`/`ardupilot` rows are whole stacks with integrators."),
    "mc_lowest": (
        "the Monte Carlo statistics are now paired (over the draws every controller completed, "
        "not each controller's own survivors), the ranges were chosen so that the pack lasts, "
        "the pack protector acts on a filtered voltage, and the comparators changed as above."),
    "vdo_self_caused_more_than_ndo": (
        "the Monte Carlo draws no longer run the pack down (§6 gives the ranges and their "
        "energy budget): the high lift-loss ratios at which the VDO's limit cycle sets in "
        "(docs/VDO_AXIS_COUPLING.md) are rarely reached; self-caused failures are now counted "
        "against a pack that another controller flew to the end."),
    "px4_hover_self_caused": (
        "the hover-thrust estimator's process noise is now PX4's (`P += q dt²`): the estimate "
        "moves ~10× more slowly, which changes how it interacts with the rate loop's lost "
        "authority (docs/PX4_HOVER_THRUST.md)."),
    "vff_goal_2x": (
        "the plant is no longer the exact inverse of the voltage feed-forward (ESC droop with "
        "the winding resistance), the comparators were made faithful, and the statistic is the "
        "paired p95 over the common draws."),
    "gain_vdo_worse": (
        "the sweep flights now start on the reference, and the plant's lift loss changed (ESC "
        "droop, lower-rotor torque); the sweep reports each flight's end and limit onset."),
    "vff_best_voltage_step": (
        "the comparators facing the voltage step changed (PX4 scaling with `THR_MDL_FAC`, "
        "ArduPilot's net `curve⁻¹(t)/v`, whole stacks with integrators) and the plant's ESC "
        "droop makes the feed-forward's cancellation inexact."),
}


def _num(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _rows(results: dict[str, Any], preset_name: str = "paper") -> dict[str, Any]:
    h = results.get("headline", {}).get(preset_name)
    rows = h["rows"] if h else (results.get("table_ii") if preset_name == "paper" else None)
    return {r["controller"]: r for r in rows or []}


def _mc_metric(s: dict[str, Any]) -> tuple[float | None, str]:
    """The paired p95 of the 3-D RMSE, or its mean when n < 30 (named in the second value)."""
    p = s.get("paired") or {}
    if p.get("p95_norm_rmse") is not None:
        return p["p95_norm_rmse"], "p95"
    return p.get("mean_norm_rmse"), "mean"


def questions(results: dict[str, Any]) -> dict[str, Any]:
    """The answers to issue 13 §4 from the numbers: the Monte Carlo's best scheme and its ratio
    over the best of :data:`REFERENCE_SCHEMES` (and ``vdo-vff``'s), and VDO vs NDO under
    ``realistic`` with the ablation's effect on the ratio."""
    out: dict[str, Any] = {}
    mc = results.get("monte_carlo", {}).get("summary", {})
    vals = {c: _mc_metric(s) for c, s in mc.items()}
    scored = {c: v for c, (v, _) in vals.items() if v is not None}
    if scored:
        best = min(scored, key=lambda c: scored[c])
        kind = vals[best][1]
        refs = {c: scored[c] for c in REFERENCE_SCHEMES if c in scored and c != best}
        ref = min(refs, key=lambda c: refs[c]) if refs else None
        vff_refs = {c: scored[c] for c in REFERENCE_SCHEMES if c in scored and c != "vdo-vff"}
        vff_ref = min(vff_refs, key=lambda c: vff_refs[c]) if vff_refs else None
        out["mc"] = {
            "statistic": f"paired {kind} of the 3-D RMSE after the transient",
            "n": (mc[best].get("paired") or {}).get("n"), "best": best,
            "best_value": scored[best], "reference": ref,
            "reference_value": refs.get(ref) if ref else None,
            "ratio": refs[ref] / scored[best] if ref and scored[best] > 0 else None,
            "vdo_vff_value": scored.get("vdo-vff"), "vdo_vff_reference": vff_ref,
            "vdo_vff_ratio": (vff_refs[vff_ref] / scored["vdo-vff"]
                              if vff_ref and scored.get("vdo-vff") else None),
        }
    real = _rows(results, "realistic")
    if "vdo" in real and "ndo" in real:
        v, n = real["vdo"]["after"], real["ndo"]["after"]
        out["realistic"] = {
            "rmse_pct": _pct(v["z_rmse"], n["z_rmse"]), "mae_pct": _pct(v["z_mae"], n["z_mae"]),
            "paper_rmse_pct": _paper_pct("vdo", "ndo")[0],
            "paper_mae_pct": _paper_pct("vdo", "ndo")[1],
        }
    ab = results.get("ablation") or {}
    if ab.get("available") and ab.get("rows"):
        full = ab["rows"][0]
        moves = []
        for r in ab["rows"][1:]:
            moves.append({"effect": r["variant"].removeprefix("without "),
                          "rmse_ratio": r["rmse_ratio"], "mae_ratio": r["mae_ratio"],
                          "delta_rmse_ratio": r["rmse_ratio"] - full["rmse_ratio"]})
        moves.sort(key=lambda m: -abs(m["delta_rmse_ratio"]))
        out["ablation"] = {"full_rmse_ratio": full["rmse_ratio"],
                           "full_mae_ratio": full["mae_ratio"], "moves": moves}
    return out


def conclusions(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each conclusion of the report as ``{"verdict": str, "value": number, "text": str}``,
    computed from any version of ``results.json`` that has the data (the previous version's are
    recomputed with this function to find what changed)."""
    out: dict[str, dict[str, Any]] = {}
    rows = _rows(results)
    b, n, v = rows.get("baseline"), rows.get("ndo"), rows.get("vdo")
    if b:
        sink = b["ez_late"] - b["ez_early"]
        out["baseline_descends"] = {"verdict": "agrees" if sink < 0 else "does not agree",
                                    "value": 1000 * sink, "unit": "mm",
                                    "text": "the baseline sinks further the longer it flies"}
    if b and v:
        r, m = _pct(v["whole"]["z_rmse"], b["whole"]["z_rmse"]), _pct(
            v["whole"]["z_mae"], b["whole"]["z_mae"])
        out["vdo_vs_baseline"] = {"verdict": "agrees" if r > 90 and m > 90 else "does not agree",
                                  "value": r, "unit": "%",
                                  "text": "VDO ≈ 97 % better than the baseline (z RMSE)"}
    if n and v:
        r, m = _pct(v["whole"]["z_rmse"], n["whole"]["z_rmse"]), _pct(
            v["whole"]["z_mae"], n["whole"]["z_mae"])
        out["vdo_vs_ndo"] = {"verdict": "reproduces" if r > 5 and m > 5 else "does not reproduce",
                             "value": r, "unit": "%",
                             "text": "VDO 8 % better than NDO in z RMSE (paper preset)"}
    scored = {c: r["after"]["norm_rmse"] for c, r in rows.items()
              if r["end_reason"] == "completed" and math.isfinite(r["after"]["norm_rmse"])}
    if scored:
        best = min(scored, key=lambda c: scored[c])
        out["most_accurate_nominal"] = {"verdict": best, "value": 1000 * scored[best],
                                        "unit": "mm", "text": "the most accurate scheme on the "
                                        "nominal flight (3-D RMSE after the transient)"}
    mc = results.get("monte_carlo", {}).get("summary", {})
    vals: dict[str, float] = {}
    for c, s in mc.items():
        x = _mc_metric(s)[0]
        if x is not None:
            vals[c] = x
    if vals:
        best = min(vals, key=lambda c: vals[c])
        out["mc_lowest"] = {"verdict": best, "value": 1000 * vals[best], "unit": "mm",
                            "text": "the lowest paired 3-D RMSE statistic of the Monte Carlo"}
        refs = {c: vals[c] for c in REFERENCE_SCHEMES if c in vals}
        if "vdo-vff" in vals and refs and vals["vdo-vff"] > 0:
            ratio = min(refs.values()) / vals["vdo-vff"]
            out["vff_goal_2x"] = {"verdict": "met" if ratio >= 2 else "not met", "value": ratio,
                                  "unit": "×", "text": "`vdo-vff` ≥ 2× better than the best of "
                                  + "/".join(REFERENCE_SCHEMES) + " in the Monte Carlo"}
    if "vdo" in mc and "ndo" in mc and "self_caused" in mc["vdo"]:
        a, c = mc["vdo"]["self_caused"]["count"], mc["ndo"]["self_caused"]["count"]
        out["vdo_self_caused_more_than_ndo"] = {
            "verdict": "yes" if a > c else "no", "value": a - c, "unit": "flights",
            "text": "the VDO fails more Monte Carlo flights by itself than the NDO"}
    if "px4-hover" in mc and "self_caused" in mc["px4-hover"]:
        a = mc["px4-hover"]["self_caused"]["count"]
        out["px4_hover_self_caused"] = {
            "verdict": "fails some" if a > 0 else "fails none", "value": a, "unit": "flights",
            "text": "the PX4 hover-thrust estimator fails Monte Carlo flights by itself"}
    g = results.get("observer_gain", {}).get("result", {})
    if "vdo" in g and "ndo" in g:
        gap = [y / x for x, y in zip(g["ndo"]["z"], g["vdo"]["z"], strict=True) if x]
        if gap:
            out["gain_vdo_worse"] = {"verdict": "yes" if max(gap) > 1.5 else "no",
                                     "value": max(gap), "unit": "×",
                                     "text": "with sensor noise, the VDO's z RMSE is > 1.5× the "
                                     "NDO's at some observer gain"}
    f = results.get("faults", {}).get("result", {})
    step = next((k for k in f if k.startswith("voltage step")), None)
    if step:
        peaks = {c: r["peak_ez"] for c, r in f[step].items() if math.isfinite(r["peak_ez"])}
        if peaks:
            best = min(peaks, key=lambda c: peaks[c])
            out["vff_best_voltage_step"] = {
                "verdict": best, "value": 1000 * peaks[best], "unit": "mm",
                "text": "the scheme with the smallest peak |e_z| after the 10 % voltage step"}
    return out


def what_changed(previous: dict[str, Any] | None, results: dict[str, Any]
                 ) -> list[dict[str, Any]]:
    """One entry per conclusion whose verdict differs from the previous ``results.json``
    (``previous``, any version): ``id``, ``text``, old and new verdict and value, and the cause
    from :data:`CAUSES`. Empty without a previous version."""
    if not previous:
        return []
    try:
        old = conclusions(previous)
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        return [{"id": "unreadable", "text": "the previous results.json could not be read as a "
                 "study result", "old": None, "new": None, "cause": ""}]
    new = results.get("conclusions") or conclusions(results)
    out = []
    for cid, c in new.items():
        o = old.get(cid)
        if o is None or o["verdict"] == c["verdict"]:
            continue
        out.append({"id": cid, "text": c["text"], "old": o["verdict"], "old_value": o["value"],
                    "new": c["verdict"], "new_value": c["value"], "unit": c.get("unit", ""),
                    "cause": CAUSES.get(cid, "")})
    return out


def _img(name: str, caption: str) -> str:
    return f"![{caption}](figures/{name})"


def markdown(results: dict[str, Any], flown: dict[str, str] | None = None) -> str:
    """RESULTS.md. ``flown`` holds the Markdown of sections written by the modules that fly
    (``"stability_map"``: :func:`vdrone.study.stability.markdown`), so that this module stays
    independent of the flying."""
    meta = results["meta"]
    s = meta["settings"]
    rows = _rows(results)
    head = results.get("headline", {"paper": {"rows": results["table_ii"], "start": "rest",
                                              "duration": s["duration"]}})
    L: list[str] = [
        "# vdrone study: the paper in simulation, beside PX4 and ArduPilot",
        "",
        "Generated by `python -m vdrone study --out docs/` from commit "
        f"`{meta['commit']}` in {meta['wall_time_s']:.0f} s of wall time"
        + (f" ({meta['cpu_time_s']:.0f} s of CPU time)" if "cpu_time_s" in meta else "")
        + ". Every number below comes "
        "from that run (raw data: `docs/results.json`); the sentences that compare numbers are "
        "generated from them too, and so is every verdict. Nothing here is tuned to agree with "
        "the paper: the plants are the presets of [docs/DESIGN.md §5](DESIGN.md).",
        "",
        f"Settings: {s['duration']:.0f} s flights on {', '.join(f'`{p}`' for p in head)}, "
        f"circle periods {list(s['periods'])} s, observer gains {list(s['gains'])} 1/s, "
        f"{s['monte_carlo']} Monte Carlo draws per controller of "
        f"{s['monte_carlo_duration']:.0f} s, {s.get('endurance_draws', 0)} endurance draws of up "
        f"to {s.get('endurance_duration', 0):.0f} s, faults at t = {s['fault_time']:.0f} s in "
        f"{s['fault_duration']:.0f} s flights. `*` = after the initial transient (t ≥ 10 s). "
        "Errors in metres unless stated; RMSE = ‖e‖/√n and MAE = ‖e‖₁/n as in the paper.",
        "",
    ]
    L += _changes(results)
    for i, (name, h) in enumerate(head.items()):
        L += [f"## 1.{i + 1} Table II analogue on `{name}` (circle, T = 10 s, start: "
              f"{h['start']}, {h['duration']:.0f} s)", "", *_table_ii(h["rows"]), ""]
        if name == "paper":
            L += [_img("fig1_baseline_descent.png", "Fig. 1 analogue: the baseline's descent"),
                  _img("fig5_vdo_trajectory_3d.png", "Fig. 5 analogue: VDO trajectory"),
                  _img("fig6_tracking.png", "Fig. 6 analogue: tracking of baseline, NDO, VDO"),
                  _img("battery.png", "battery voltage, current and SoC"),
                  _img("lift_loss.png", "true lift loss Δf against the estimates Δf̂"), ""]
    rest = results.get("table_ii_rest")
    if rest:
        L += [f"### From rest (`scenario.start = \"{rest['start']}\"`, {rest['duration']:.0f} s), "
              "reported separately", "",
              "The vehicle starts at rest while the reference already moves, and the observers "
              "at Δf̂ = 0: the whole-flight columns mostly measure the launch.", "",
              *_table_ii(rest["rows"]), ""]
    L += _claims(results)
    L += _why(results, rows)
    L += _aggressiveness(results)
    L += _gain(results)
    L += _monte_carlo(results)
    L += _endurance(results)
    L += _questions(results)
    L += _stability((flown or {}).get("stability_map"))
    L += _upstream(results)
    L += _faults(results)
    L += _feed_forward(results)
    L += _caveats(results)
    L += _open_questions(results)
    return "\n".join(L) + "\n"


def _changes(results: dict[str, Any]) -> list[str]:
    changes = results.get("what_changed")
    prev = results["meta"].get("previous_commit")
    L = ["## What changed since the previous version", ""]
    if changes is None or (not changes and not prev):
        return [*L, "No previous `results.json` was found in the output directory: nothing "
                "to compare with.", ""]
    if not changes:
        return [*L, f"Against the previous version (commit `{prev}`), no conclusion changed "
                "its verdict.", ""]
    L.append(f"Against the previous version (commit `{prev}`), {len(changes)} conclusion(s) "
             "changed their verdict:")
    L.append("")
    for c in changes:
        if c["id"] == "unreadable":
            L += [f"* {c['text']}.", ""]
            continue
        L += [f"* **{c['text']}** — was *{c['old']}* ({_num(c['old_value'])} {c['unit']}), now "
              f"*{c['new']}* ({_num(c['new_value'])} {c['unit']}). Why: {c['cause']}", ""]
    return L


def _claims(results: dict[str, Any]) -> list[str]:
    L = ["## 2. The paper's claims, checked (on every preset)", ""]
    for name in results.get("headline", {"paper": None}):
        rows = _rows(results, name)
        b, n, v = rows.get("baseline"), rows.get("ndo"), rows.get("vdo")
        L.append(f"On `{name}`:")
        L.append("")
        if b:
            sink = b["ez_late"] - b["ez_early"]
            L.append(
                f"* **Baseline descends, more the longer it flies** — mean e_z over the first "
                f"{b['window_s']:.0f} s after the transient {_mm(b['ez_early'])} mm, over the "
                f"last {b['window_s']:.0f} s {_mm(b['ez_late'])} mm (negative = below the "
                f"reference; the difference is {_mm(sink)} mm while the bus fell from "
                f"{b['v_start']:.2f} V to {b['v_end']:.2f} V). "
                + ("**Agrees** with the paper." if sink < 0 else "**Does not agree**."))
        if b and v:
            r, m = _pct(v["whole"]["z_rmse"], b["whole"]["z_rmse"]), _pct(
                v["whole"]["z_mae"], b["whole"]["z_mae"])
            pr, pm = _paper_pct("vdo", "baseline")
            L.append(f"* **VDO ≈ 97 % better than baseline** — simulation: RMSE {r:.2f} %, MAE "
                     f"{m:.2f} % (paper: {pr:.2f} % and {pm:.2f} %). "
                     + ("**Agrees.**" if r > 90 and m > 90 else "**Does not agree.**"))
        if n and v:
            r, m = _pct(v["whole"]["z_rmse"], n["whole"]["z_rmse"]), _pct(
                v["whole"]["z_mae"], n["whole"]["z_mae"])
            ra, ma = _pct(v["after"]["z_rmse"], n["after"]["z_rmse"]), _pct(
                v["after"]["z_mae"], n["after"]["z_mae"])
            pr, pm = _paper_pct("vdo", "ndo")
            L.append(
                f"* **VDO 8 % better than NDO** — simulation: RMSE {r:+.2f} %, MAE {m:+.2f} % "
                f"over the whole flight, {ra:+.2f} % / {ma:+.2f} % after the transient (paper: "
                f"{pr:.2f} % and {pm:.2f}%). "
                + ("**Reproduces.**" if r > 5 and m > 5 else
                   "**Does not reproduce**" + (
                       " (the VDO is worse)." if r < 0 else
                       f": the VDO is ahead by less than 5 % in {'RMSE' if r <= 5 else 'MAE'}.")))
        L.append("")
    return L


def _why(results: dict[str, Any], rows: dict[str, Any]) -> list[str]:
    n, v, lit = rows.get("ndo"), rows.get("vdo"), rows.get("vdo-literal")
    L = ["## 3. Why the simulation and the paper differ where they do", ""]
    L.append(
        "* **VDO vs NDO.** Both observers have the same bandwidth (ζ = λΘᵀ and L = λI, λ = 1 s⁻¹); "
        "with the corrected VDO both have first-order error dynamics driven by the *rate* of the "
        "disturbance: `Δf̃̇ = −λΔf̃ − Δḟ` for the VDO, `ΔF̃̇ = −λΔF̃ − ΔḞ` for the NDO, with "
        "`ΔḞ = Δḟ Θ + Δf Θ̇`. The NDO's extra drive `Δf Θ̇` is what the VDO's structure removes; "
        "it grows with the lift loss and the attitude rate, so the gap between them should grow "
        "on faster circles (§4 measures it).")
    if n and v:
        ra = _pct(v["after"]["z_rmse"], n["after"]["z_rmse"])
        L[-1] += (f" On the paper's 10 s circle (`paper`) the VDO's z RMSE after the transient is "
                  f"{ra:+.1f} % better than the NDO's"
                  + ("; the two estimates nearly coincide." if abs(ra) < 5 else "."))
    if v and lit:
        L.append(
            "* **The paper-literal VDO** (no `ζ̇ m v` term) scores z RMSE* "
            f"{_m(lit['after']['z_rmse'])} m against {_m(v['after']['z_rmse'])} m for the "
            "corrected form on the paper circle; its error is driven by `λΘ̇ᵀ m v`, speed × "
            "attitude rate, so it grows on faster circles (§4).")
    if n and v:
        L.append(
            f"* **Absolute level.** The observers hold z to {_mm(v['after']['z_rmse'])} mm RMS "
            f"(VDO) and {_mm(n['after']['z_rmse'])} mm (NDO) after the transient on `paper`, "
            "against the paper's ~24–26 mm (its Table II): that preset's state estimate is ideal "
            "and noise-free, and its lift loss changes smoothly.")
        real = _rows(results, "realistic")
        if "vdo" in real and "ndo" in real:
            L[-1] += (f" On `realistic` (sensor noise and latency, ESC droop, rotor drag) they "
                      f"are {_mm(real['vdo']['after']['z_rmse'])} mm and "
                      f"{_mm(real['ndo']['after']['z_rmse'])} mm.")
    L.append("")
    return L


def _gain(results: dict[str, Any]) -> list[str]:
    g = results["observer_gain"]
    L = ["## 5. Observer gain λ with sensor noise on", "",
         "Noise (1σ): position 2 mm, velocity 0.02 m/s, attitude 2 mrad, rate 0.01 rad/s. "
         "z RMSE after the transient (mm) / std of the sample-to-sample change of the thrust "
         "command (N, per logged sample).", "",
         _img("observer_gain.png", "observer gain sweep with sensor noise"), "",
         "| λ (1/s) | " + " | ".join(g["result"]) + " |",
         "|---|" + "---|" * len(g["result"])]
    for i, lam in enumerate(g["gains"]):
        L.append(f"| {lam:g} | " + " | ".join(
            f"{_mm(v['z'][i])} / {v['thrust_std'][i]:.3f}" for v in g["result"].values()) + " |")
    n, v = g["result"].get("ndo"), g["result"].get("vdo")
    if n and v:
        gap = [b / a for a, b in zip(n["z"], v["z"], strict=True)]
        L.append(f"\nVDO / NDO z RMSE ratio per λ: {', '.join(f'{x:.2f}' for x in gap)}.")
    for c, r in g["result"].items():
        best = min(range(len(g["gains"])), key=lambda i: r["z"][i])
        L.append(f"\n{c}: lowest z RMSE at λ = {g['gains'][best]:g} s⁻¹; the thrust noise grows "
                 f"{r['thrust_std'][-1] / r['thrust_std'][0]:.1f}× from λ = {g['gains'][0]:g} to "
                 f"{g['gains'][-1]:g}.")
    rule = g.get("onset_rule")
    if rule and all("onset" in r for r in g["result"].values()):
        L += ["", "**Where each flight left its limit.** Definition: the first time at which the "
              f"trailing {rule['window_s']:g} s RMS of e_z exceeds {rule['factor']:g}× its own "
              f"median over the {rule['reference_s']:g} s that ended {rule.get('gap_s', 0):g} s "
              "earlier — a sudden rise against the flight's recent level (an oscillation setting "
              "in, a divergence), not the slow growth of the error with the sag. "
              "ρ = Δf/(f − Δf) there (true lift loss over "
              "the thrust produced, f the collective command; the ratio of "
              "docs/VDO_AXIS_COUPLING.md). Windows: z RMSE over the "
              f"{rule['span_s']:g} s before and after that time (mm).", "",
              "| controller | λ (1/s) | end | flown (s) | left its limit at (s) | ρ there | "
              "before (mm) | after (mm) | max ρ of the flight |",
              "|---|---|---|---|---|---|---|---|---|"]
        rhos: dict[str, list[float]] = {}
        for c, r in g["result"].items():
            for i, lam in enumerate(g["gains"]):
                o = r["onset"][i]
                L.append(f"| {c} | {lam:g} | {r['end'][i]} | {r['duration'][i]:.0f} | "
                         f"{_num(o['onset_s'])} | {_num(o['rho'])} | {_mm_opt(o['before_rmse'])} "
                         f"| {_mm_opt(o['after_rmse'])} | {_num(o['rho_max'])} |")
                if o["rho"] is not None:
                    rhos.setdefault(c, []).append(o["rho"])
        L.append("")
        for c, r in g["result"].items():
            left = [i for i, o in enumerate(r["onset"]) if o["onset_s"] is not None]
            ended = [i for i, e in enumerate(r["end"]) if e != "completed"]
            sent = (f"* {c}: {len(left)} of {len(r['onset'])} flights left their limit, "
                    f"{len(ended)} ended early")
            if rhos.get(c):
                x = rhos[c]
                sent += (f"; ρ at the onset {min(x):.2f}–{max(x):.2f} (median "
                         f"{float(_median(x)):.2f}), i.e. a lift loss of "
                         f"{100 * min(x) / (1 + min(x)):.0f}–{100 * max(x) / (1 + max(x)):.0f} % "
                         "of the allocated thrust (Δf/f = ρ/(1 + ρ))")
            L.append(sent + ".")
    L.append("")
    return L


def _median(x: list[float]) -> float:
    y = sorted(x)
    k = len(y) // 2
    return y[k] if len(y) % 2 else (y[k - 1] + y[k]) / 2


def _monte_carlo(results: dict[str, Any]) -> list[str]:
    m = results["monte_carlo"]
    mc = m["summary"]
    ranges = m.get("ranges", {})
    rng_text = ", ".join(f"{k.replace(' ×', '')} {'× ' if k.endswith('×') else ''}"
                         f"U({lo:g}, {hi:g})" for k, (lo, hi) in ranges.items())
    L = ["## 6. Monte Carlo (paired)", "",
         f"Draws: {rng_text or 'see results.json'}, and a random motor-mismatch seed per draw; "
         f"the same draws for every controller, {m.get('duration', 0):.0f} s each, metrics only "
         "(`run.record = \"metrics\"`). z and 3-D RMSE after the transient (mm).", ""]
    eb = results.get("energy_budget")
    if eb:
        wd = eb["worst_draw"]
        L += ["**Why these ranges (energy budget).** The worst corner of the ranges "
              f"(R0 = {1000 * wd.get('battery.r0_per_cell', math.nan):.1f} mΩ/cell, capacity "
              f"{wd.get('battery.capacity_ah', math.nan):.3f} Ah, SoC₀ "
              f"{wd.get('battery.soc0', math.nan):.2f}, "
              f"{wd.get('battery.ambient_temperature_c', math.nan):.0f} °C), discharged by the "
              f"pack model at the highest mean electrical power of §1 ({eb['power_w']:.0f} W, "
              f"`{eb['power_controller']}`), reaches its cut-off after "
              f"{_num(eb['time_to_cutoff_s'])} s, delivering {_num(eb['usable_wh'])} Wh; the "
              f"Monte Carlo flight needs {eb['power_w']:.0f} W × {eb['duration_s']:.0f} s = "
              f"{eb['needed_wh']:.1f} Wh, a margin of {eb['margin']:.2f}× in time. "
              + ("So a nominal controller should finish every draw; a cut-off flags a current "
                 "peak of the controller's own." if eb["margin"] > 1.2 else
                 "The margin is thin: some draws may end at the cut-off."), ""]
    n = next(iter(mc.values()))["paired"]["n"] if mc else 0
    total = next(iter(mc.values()))["flights"] if mc else 0
    L += [f"**Paired** over the {n} of {total} draws that every controller completed (no p95 "
          f"over fewer than {MIN_P95} flights), and the flights each controller failed to "
          "complete because of itself (divergence, controller fault, or a cut-off on a draw "
          "that another controller completed):", "",
          _img("monte_carlo.png", "Monte Carlo: 3-D RMSE over the common draws"), "",
          *_common_set_note(m), "",
          "| controller | n | mean z | p95 z | mean 3-D | p95 3-D | completed | self-caused "
          "| all ends |", "|---|---|---|---|---|---|---|---|---|"]
    order = sorted(mc, key=lambda c: (_mc_metric(mc[c])[0] is None, _mc_metric(mc[c])[0] or 0))
    for c in order:
        p, sc = mc[c]["paired"], mc[c]["self_caused"]
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(sc["kinds"].items())) or "—"
        ends = ", ".join(f"{k} {v}" for k, v in sorted(mc[c]["end_reasons"].items()))
        L.append(f"| {c} | {p['n']} | {_mm_opt(p['mean_z_rmse'])} | "
                 f"{_mm_opt(p['p95_z_rmse'])} | {_mm_opt(p['mean_norm_rmse'])} | "
                 f"{_mm_opt(p['p95_norm_rmse'])} | {mc[c]['completed']} | {sc['count']} "
                 f"({kinds}) | {ends} |")
    L += [""]
    return L


def _common_set_note(m: dict[str, Any]) -> list[str]:
    """Which controllers' own failures shrink the common set, and by how much (from the
    per-flight ends)."""
    per = m.get("per_flight", {})
    mc = m["summary"]
    failing = sorted((c for c in mc if mc[c]["self_caused"]["count"]),
                     key=lambda c: -mc[c]["self_caused"]["count"])
    if not failing or not per:
        return []
    draws = len(next(iter(per.values()))["end"])
    rest = [c for c in per if c not in failing]
    n_rest = sum(all(per[c]["end"][i] == "completed" for c in rest) for i in range(draws))
    return ["The common set is limited by the controllers that fail by themselves: "
            + ", ".join(f"`{c}` {mc[c]['self_caused']['count']}" for c in failing)
            + f" flights. Without them, the other {len(rest)} controllers completed "
            f"{n_rest} of {draws} draws together."]


def _endurance(results: dict[str, Any]) -> list[str]:
    e = results.get("endurance")
    if not e:
        return []
    summ = e["summary"]
    n = len(e["common_draws"])
    unpaired = [c for c, s in summ.items() if not s.get("paired", True)]
    L = ["## 7. Endurance: flown until the pack is down", "",
         f"{len(e['draws'])} draws (same ranges as §6, another seed), every controller on the "
         f"same draws, up to {e['duration']:.0f} s or the battery cut-off. The controllers that "
         f"reached the cut-off on every draw are compared over all {n} draws; "
         + (f"{', '.join(f'`{c}`' for c in unpaired)} did not (their ends and mean flight time "
            "are listed; no average is taken over a subset). " if unpaired else
            "every controller did. ")
         + "Tracking error after the transient, until the cut-off.", "",
         _img("endurance.png", "endurance: time to cut-off and mean electrical power"), "",
         "| controller | n | time to cut-off (s) | mean flown (s) | mean power (W) | energy (Wh) "
         "| z RMSE (mm) | 3-D RMSE (mm) | ends |", "|---|---|---|---|---|---|---|---|---|"]
    order = sorted(summ, key=lambda c: -(summ[c]["mean_endurance_s"] or 0))
    for c in order:
        s = summ[c]
        ends = ", ".join(f"{k} {v}" for k, v in s["ends"].items())
        L.append(f"| {c} | {s['n']} | {_num(s['mean_endurance_s'])} | "
                 f"{_num(s.get('mean_flown_s'))} | "
                 f"{_num(s['mean_power_w'])} | {_num(s['mean_energy_wh'])} | "
                 f"{_mm_opt(s['mean_z_rmse'])} | {_mm_opt(s['mean_norm_rmse'])} | {ends} |")
    have = {c: s["mean_endurance_s"] for c, s in summ.items() if s["mean_endurance_s"]}
    if len(have) > 1:
        hi, lo = max(have, key=lambda c: have[c]), min(have, key=lambda c: have[c])
        spread = 100 * (have[hi] - have[lo]) / have[hi]
        L += ["", f"Longest: `{hi}` ({have[hi]:.0f} s); shortest: `{lo}` ({have[lo]:.0f} s), "
              f"{spread:.1f} % less. "
              + ("The endurance is set by the pack, not by the controller: the paired "
                 "controllers draw the same power within 1 %." if spread < 1 else
                 "The schemes that hold their altitude keep the thrust up as the pack sags and "
                 "pay for it in endurance.")]
    L.append("")
    return L


def _questions(results: dict[str, Any]) -> list[str]:
    q = results.get("questions") or questions(results)
    L = ["## 8. The questions of issue 13 §4, answered from the numbers", ""]
    mcq = q.get("mc")
    if mcq:
        L.append(
            f"* **Lowest Monte Carlo error.** By the {mcq['statistic']} (n = {mcq['n']}): "
            f"`{mcq['best']}` ({_mm(mcq['best_value'])} mm)"
            + (f", {mcq['ratio']:.2f}× better than the best of "
               f"{'/'.join(REFERENCE_SCHEMES)} (`{mcq['reference']}`, "
               f"{_mm(mcq['reference_value'])} mm)." if mcq.get("ratio") else "."))
        if mcq.get("vdo_vff_ratio") is not None:
            r = mcq["vdo_vff_ratio"]
            L.append(f"* **The project's goal, `vdo-vff` ≥ 2× the best of those**: `vdo-vff` "
                     f"{_mm(mcq['vdo_vff_value'])} mm against `{mcq['vdo_vff_reference']}`, "
                     f"a ratio of {r:.2f}× — " + ("**met**." if r >= 2 else "**not met**."))
    rq = q.get("realistic")
    if rq:
        beats = rq["rmse_pct"] > 0 and rq["mae_pct"] > 0
        L.append(f"* **Under `realistic`, does VDO beat NDO?** After the transient, z RMSE "
                 f"{rq['rmse_pct']:+.1f} %, MAE {rq['mae_pct']:+.1f} % (positive = VDO better; "
                 f"paper: {rq['paper_rmse_pct']:.1f} % and {rq['paper_mae_pct']:.1f} %). "
                 + ("**Yes**" if beats else "**No**")
                 + (", and by at least the paper's margins." if beats and rq["rmse_pct"] >= 8
                    and rq["mae_pct"] >= 13 else "."))
    ab = q.get("ablation")
    res_ab = results.get("ablation") or {}
    if ab:
        L += ["", "Ablation (VDO/NDO z RMSE and MAE after the transient; < 1 = VDO better), "
              "`realistic` with one effect switched off at a time (the keys listed set to 0):",
              "",
              "| variant | VDO/NDO RMSE | VDO/NDO MAE | VDO z RMSE (mm) | NDO z RMSE (mm) | "
              "ends | keys set to 0 |", "|---|---|---|---|---|---|---|"]
        for r in res_ab.get("rows", []):
            keys = ", ".join(f"`{k}`" for k in r["removed"]) or "—"
            L.append(f"| {r['variant']} | {r['rmse_ratio']:.3f} | {r['mae_ratio']:.3f} | "
                     f"{_mm(r['vdo']['z_rmse'])} | {_mm(r['ndo']['z_rmse'])} | "
                     f"{r['vdo']['end_reason']}/{r['ndo']['end_reason']} | {keys} |")
        top = ab["moves"][0] if ab["moves"] else None
        if top:
            d = top["delta_rmse_ratio"]
            L += ["", f"The effect that moves the VDO/NDO RMSE ratio most is **{top['effect']}**: "
                  f"removing it takes the ratio from {ab['full_rmse_ratio']:.3f} to "
                  f"{top['rmse_ratio']:.3f} ({d:+.3f}), so that effect "
                  + ("works against the VDO (without it the VDO gains on the NDO)." if d < 0
                     else "works for the VDO (without it the VDO loses ground).")
                  + " The others: " + "; ".join(
                      f"{m['effect']} {m['delta_rmse_ratio']:+.3f}" for m in ab["moves"][1:])
                  + "."]
            left = [r["variant"] for r in res_ab.get("rows", [])
                    if r["rmse_ratio"] > 2 or r["vdo"]["end_reason"] != "completed"]
            if left:
                L.append(f"In {len(left)} of {len(res_ab['rows'])} variants ("
                         + ", ".join(left) + ") the VDO flight left its limit (a VDO/NDO ratio "
                         "above 2 or an early end): there the ratio measures the VDO's limit "
                         "cycle or divergence (§5, docs/VDO_AXIS_COUPLING.md), not a difference "
                         "of estimation accuracy, and the ratio's movement between such variants "
                         "is not a fine-grained attribution.")
    elif not res_ab.get("available", True):
        L.append("* The ablation needs the `realistic` preset, which this build does not have.")
    L.append("")
    return L


def _stability(text: str | None) -> list[str]:
    """The K_η × τ_m stability map (its Markdown from :mod:`vdrone.study.stability`), with its
    figure."""
    if not text:
        return []
    return [*text.rstrip("\n").split("\n"), "",
            "![ρ at the onset of the limit cycle against K_η and τ_m](figures/stability_map.png)",
            ""]


def _upstream(results: dict[str, Any]) -> list[str]:
    up = results.get("upstream")
    if not up:
        return []
    L = ["## 9. The ports against independent replays of the upstream equations", "",
         "Each check drives the wheel's component (`vdrone.HoverThrustEstimator`, "
         "`vdrone.CascadeController` with a bus voltage, open loop) and a replay written in "
         "`vdrone/study/upstream.py` from the upstream facts (issue 13 §1, the module docs of "
         "`crates/vd-core/src/compensation/*.rs`), not by calling the port.", "",
         "| check | port | replay | tolerance | passed |", "|---|---|---|---|---|"]
    for c in up:
        tol = (f"{100 * c['tolerance']:g} % rel." if c["tolerance_kind"] == "relative"
               else f"{c['tolerance']:g} abs.")
        L.append(f"| {c['check']} | {c['port']:.6g} | {c['replay']:.6g} | {tol} | "
                 f"{'yes' if c['passed'] else '**no**'} |")
    failed = [c["check"] for c in up if not c["passed"]]
    L += ["", f"{len(up) - len(failed)} of {len(up)} checks pass"
          + (f"; failed: {'; '.join(failed)}." if failed else "."), ""]
    return L


def _caveats(results: dict[str, Any]) -> list[str]:
    L = [
        "## 12. Fairness and caveats",
        "",
        "Where each port is still simplified (DESIGN §4.9 and the module docs of "
        "`crates/vd-core/src/compensation/*.rs`), and what that does to its numbers:",
        "",
        "* **PX4 hover-thrust estimator** (`px4-hover`, `px4`): the estimate is used from the "
        "start (PX4 flies `MPC_THR_HOVER` until the variance is below 0.001 for 2 s) and starts "
        "at the nominal `m g / f_max` — on this simulator that is a correct prior, so it "
        "flatters the estimator early in the flight; no in-air gating; fixed bounds [0.1, 0.9] "
        "instead of `MPC_THR_HOVER ± HTE_THR_RANGE` (wider: it can follow a larger loss than "
        "upstream would allow); the variance bump multiplies by `dt` as in the cited upstream "
        "revision (the latest multiplies by `dt²`, a smaller bump: slower recovery after long "
        "rejections). Its accelerometer input is the plant's kinematic acceleration, noise-free "
        "unless a section switches noise on (it favours the estimator).",
        "* **PX4 battery scaling** (`px4-battery`, `px4`): the unscaled command is the nominal "
        "allocation's (the cascade's thrust model is the plant's at `V_ref`, as if identified); "
        "PX4's mixer desaturation sees the scaled set-point while ours clamps each rotor after "
        "the map (slightly different saturation behaviour); `BAT_V_CHARGED` is 4.2 V (PX4 "
        "default 4.05 V) so the scale is 1 at `V_ref`. The study flies PX4's default "
        "`THR_MDL_FAC = 0`, which on this plant (thrust ∝ u²) over-corrects the command by "
        "`s` where `√s` would be exact; §9 checks both factors.",
        "* **ArduPilot lift compensation** (`ardupilot-battery`, `ardupilot`): the thrust before "
        "compensation is ArduPilot's thrust of the nominal command, `t = curve(u)`, so the net "
        "command is `u/v` and `MOT_THST_EXPO` only matters through the clamp; "
        "`MOT_SPIN_MIN/MAX` = [0, 1]; no air-density factor. It compensates the *resting* "
        "voltage drop, not the sag under load: the sag stays for the integrator.",
        "* **Whole stacks** (`px4`, `ardupilot`): their default gains are scaled by one time "
        "scale per axis to this airframe (DESIGN §4.9); not modelled: the velocity-derivative "
        "terms (less damping than upstream), velocity, acceleration and tilt limits (large "
        "transients are tracked harder than upstream would), and the rate loops are the "
        "paper's. See DESIGN §4.9 for the ArduCopter acceleration loop and `MOT_THST_HOVER` "
        "as built in this version.",
        "* The battery compensations get ideal voltage and current measurements on `paper`; "
        "the VDO and NDO use only the state estimate. On `realistic` every measurement has "
        "noise (power-sensor noise included), which is the fairer comparison.",
    ]
    plant = results.get("plant", {})
    for name, keys in plant.items():
        drag = keys.get("rotors.drag_coefficient")
        droop = keys.get("rotors.winding_resistance")
        noise = keys.get("sensors.enabled")
        parts = [
            "no rotor drag" if not drag else f"rotor drag (`rotors.drag_coefficient` = {drag:g})",
            "no ESC droop (`ω = K_v u V` exactly: the voltage feed-forward's exact inverse, a "
            "best case for `vdo-vff`)" if not droop else
            f"ESC droop (`rotors.winding_resistance` = {droop:g} Ω)",
            "ideal sensors" if not noise else "sensor noise",
        ]
        L.append(f"* The `{name}` plant has {'; '.join(parts)}."
                 + (" Without drag its lift loss is exactly along the thrust axis except for "
                    "motor mismatch — the VDO's modelling assumption, a best case for it."
                    if not drag else ""))
    L.append("")
    return L


def _open_questions(results: dict[str, Any]) -> list[str]:
    mc = results["monte_carlo"]["summary"]
    con = results.get("conclusions") or conclusions(results)
    lines = ["## 13. Surprises, and what is not yet explained", ""]
    v, n = mc.get("vdo"), mc.get("ndo")
    if v and n:
        a, b = v["self_caused"], n["self_caused"]
        if a["count"] > b["count"]:
            lines.append(
                f"* **The VDO fails where the NDO does not**: {a['count']} self-caused Monte "
                f"Carlo failures ({a['kinds']}) against {b['count']} for the NDO ({b['kinds']}). "
                "The mechanism (docs/VDO_AXIS_COUPLING.md): sag and coaxial loss scale every "
                "rotor's thrust by one factor, so the rate loop's gain falls to K_pp (f − Δf)/f; "
                "the VDO restores the full position-loop gain on top of it and the cascade loses "
                "its damping as ρ = Δf/(f − Δf) grows (§5 gives ρ at the onset of each sweep "
                "flight).")
        else:
            lines.append(
                f"* **The VDO fails no more often than the NDO here**: self-caused Monte Carlo "
                f"failures VDO {a['count']}, NDO {b['count']}. With these ranges the lift-loss "
                "ratio stays below where docs/VDO_AXIS_COUPLING.md puts the VDO's limit cycle; "
                "§5 shows the sweep flights that reach higher ratios.")
        t = mc.get("vdo-torque")
        if t:
            lines[-1] += (f" `vdo-torque` (α_d × ĝ = f/(f − Δf̂)): {t['self_caused']['count']} "
                          f"self-caused, paired mean 3-D RMSE "
                          f"{_mm_opt(t['paired']['mean_norm_rmse'])} mm against "
                          f"{_mm_opt(v['paired']['mean_norm_rmse'])} mm for the VDO.")
    h = mc.get("px4-hover")
    best = con.get("most_accurate_nominal")
    if h:
        lines.append(
            f"* **The hover-thrust estimator**: self-caused Monte Carlo failures "
            f"{h['self_caused']['count']} ({h['self_caused']['kinds'] or 'none'}); on the "
            f"nominal flight the most accurate scheme is `{best['verdict'] if best else '?'}`"
            + (" (the estimator itself)." if best and best["verdict"] == "px4-hover" else ".")
            + " docs/PX4_HOVER_THRUST.md has the torque-authority mechanism it shares with the "
            "VDO.")
    vf = mc.get("vdo-vff")
    step = con.get("vff_best_voltage_step")
    if vf:
        lines.append(
            f"* **The measured-voltage feed-forward** (`vdo-vff`): paired mean 3-D RMSE "
            f"{_mm_opt(vf['paired']['mean_norm_rmse'])} mm in the Monte Carlo; the smallest "
            f"peak after the 10 % voltage step is `{step['verdict'] if step else '?'}`'s "
            f"({_num(step['value']) if step else '—'} mm)"
            + (", because it cancels the sag the moment the sensor sees it." if step
               and step["verdict"] == "vdo-vff" else "."))
    lines.append("")
    return lines


def _aggressiveness(results: dict[str, Any]) -> list[str]:
    a = results["aggressiveness"]
    L = ["## 4. Aggressiveness (circle period T)", "",
         "z RMSE after the transient (mm).", "",
         "![aggressiveness: error against the circle period](figures/aggressiveness.png)", ""]
    ctrls = list(a["rmse"])
    L.append("| T (s) | " + " | ".join(ctrls) + " |")
    L.append("|---|" + "---|" * len(ctrls))
    for i, T in enumerate(a["periods"]):
        cells = []
        for c in ctrls:
            end = a["end_reasons"][c][i]
            cells.append(_mm(a["rmse"][c]["z"][i]) + ("" if end == "completed" else f" ({end})"))
        L.append(f"| {T:g} | " + " | ".join(cells) + " |")
    if "vdo" in a["rmse"] and "ndo" in a["rmse"]:
        ratios = [_pct(v, n) for v, n in zip(a["rmse"]["vdo"]["z"], a["rmse"]["ndo"]["z"],
                                             strict=True)]
        L += ["", "VDO vs NDO in z (positive = VDO better): " + ", ".join(
            f"T = {T:g} s: {r:+.1f} %" for T, r in zip(a["periods"], ratios, strict=True)) + "."]
        best = max(range(len(ratios)), key=lambda i: ratios[i])
        L.append(f"The VDO's structural advantage is largest at T = {a['periods'][best]:g} s "
                 f"({ratios[best]:+.1f} %).")
    if "vdo-literal" in a["rmse"] and "vdo" in a["rmse"]:
        lit = [_pct(v, x) for v, x in zip(a["rmse"]["vdo"]["z"], a["rmse"]["vdo-literal"]["z"],
                                          strict=True)]
        L.append("Corrected vs paper-literal VDO (positive = corrected better): " + ", ".join(
            f"T = {T:g} s: {r:+.1f} %" for T, r in zip(a["periods"], lit, strict=True)) + ".")
    L.append("")
    return L


def _faults(results: dict[str, Any]) -> list[str]:
    f = results["faults"]
    L = ["## 10. Faults", "",
         f"Applied at t = {f['fault_time']:g} s (latency: the whole flight). Peak |e_z| after "
         "the fault (mm) / time until |e_z| stays inside 2 cm (s; ∞ = never).", "",
         "![peak error after each fault](figures/faults.png)", ""]
    names = list(f["result"])
    ctrls = list(next(iter(f["result"].values())))
    L.append("| controller | " + " | ".join(names) + " |")
    L.append("|---|" + "---|" * len(names))
    for c in ctrls:
        cells = []
        for n in names:
            r = f["result"][n][c]
            t = r["time_outside_band"]
            cells.append(f"{_mm(r['peak_ez'])} / {'∞' if math.isinf(t) else f'{t:.1f}'}"
                         + ("" if r["end_reason"] == "completed" else f" ({r['end_reason']})"))
        L.append(f"| {c} | " + " | ".join(cells) + " |")
    L += ["", "Fault definitions: " + "; ".join(
        f"{k}: `{v}`" for k, v in FAULTS.items()) + ".", ""]
    return L


def _feed_forward(results: dict[str, Any]) -> list[str]:
    ff = results["feed_forward_loop"]
    L = ["## 11. Is the throttle → sag → throttle loop of the voltage feed-forward a real risk?",
         "",
         "Derivation (module docs of `vdrone.study.feed_forward_loop`): with `ρ = R I / V` the "
         "loop gain is `3ρ/(1 + 2ρ) · H(s)`, `|H| ≤ 1` for any filter and latency, so the loop is "
         "stable while `ρ < 1` — i.e. whenever the pack runs below its maximum-power point, which "
         "it must to fly at all.", "",
         f"Pack resistance R = {ff['r_pack'] * 1000:.0f} mΩ. Measured in flight (voltage sensor "
         "noise 0.1 V, motion-capture noise on):", "",
         "| filter τ (s) | latency (s) | ρ | loop gain | std ΔV per step (V) | z RMSE* (mm) "
         "| end |",
         "|---|---|---|---|---|---|---|"]
    for r in ff["rows"]:
        tau = "— (VDO, no feed-forward)" if r["tau"] is None else f"{r['tau']:g}"
        L.append(f"| {tau} | {r['latency']:g} | {r['rho']:.3f} | {r['loop_gain']:.3f} | "
                 f"{r['voltage_std']:.4f} | {_mm(r['z_rmse'])} | {r['end_reason']} |")
    margin = 1 / ff["worst_loop_gain"] if ff["worst_loop_gain"] > 0 else math.inf
    nominal = ff["rows"][0]["loop_gain"] if ff["rows"] else math.nan
    vff = [r for r in ff["rows"] if r["tau"] is not None]
    zs = [r["z_rmse"] for r in vff if math.isfinite(r["z_rmse"])]
    same = (bool(zs) and all(r["end_reason"] == "completed" for r in vff)
            and max(zs) <= 1.2 * min(zs))
    L += ["", f"On the nominal pack the loop gain is {nominal:.2f} (gain margin "
          f"{1 / nominal:.1f}×); "
          + (f"no filter or latency in the table changes the flight much (z RMSE* "
             f"{_mm(min(zs))}–{_mm(max(zs))} mm, every flight completed). " if same else
             f"the filter and latency do change the flight: z RMSE* "
             f"{_mm(min(zs) if zs else math.nan)}–{_mm(max(zs) if zs else math.nan)} mm, ends "
             f"{sorted({r['end_reason'] for r in vff})}. ")
          +
          f"On the worst pack of the Monte Carlo range (pack resistance × "
          f"{ff.get('worst_r0_factor', 3):g}, at the peak current and lowest "
          f"voltage of the flight) ρ = {ff['worst_rho']:.3f}, loop gain "
          f"{ff['worst_loop_gain']:.3f}: a gain margin of {margin:.1f}× "
          f"({20 * math.log10(margin):.1f} dB). "
          + ("So PX4's caution (scale by the resting voltage) is not needed on a healthy pack, "
             "but the margin shrinks fast with an aged pack at high current and vanishes at the "
             "maximum-power point (ρ = 1): the feed-forward should be limited (as here, to "
             "V ≥ 0.7 V_ref) and is best paired with a health check of the pack's resistance."
             if margin < 3 else
             "PX4's caution guards against a loop that has a large margin on this airframe.")
          + " What the feed-forward does pass on is the voltage sensor's noise, reduced by its "
          "filter.", ""]
    return L


def _mm_opt(x: float | None) -> str:
    return "—" if x is None else _mm(x)


