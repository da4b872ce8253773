"""The report's conclusions and answers, computed from a ``results.json`` (any version that has
the data): :func:`questions`, :func:`conclusions`, :func:`what_changed`. Text-free data; the
Markdown writers read them."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .format import paper_pct, pct

#: Fewest flights a 95th percentile is reported over (as ``montecarlo.MIN_FLIGHTS_FOR_P95``).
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


def rows_of(results: dict[str, Any], preset_name: str = "paper") -> dict[str, Any]:
    h = results.get("headline", {}).get(preset_name)
    rows = h["rows"] if h else (results.get("table_ii") if preset_name == "paper" else None)
    return {r["controller"]: r for r in rows or []}


def mc_metric(s: dict[str, Any]) -> tuple[float | None, str]:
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
    vals = {c: mc_metric(s) for c, s in mc.items()}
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
    real = rows_of(results, "realistic")
    if "vdo" in real and "ndo" in real:
        v, n = real["vdo"]["after"], real["ndo"]["after"]
        out["realistic"] = {
            "rmse_pct": pct(v["z_rmse"], n["z_rmse"]), "mae_pct": pct(v["z_mae"], n["z_mae"]),
            "paper_rmse_pct": paper_pct("vdo", "ndo")[0],
            "paper_mae_pct": paper_pct("vdo", "ndo")[1],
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
    rows = rows_of(results)
    b, n, v = rows.get("baseline"), rows.get("ndo"), rows.get("vdo")
    if b:
        sink = b["ez_late"] - b["ez_early"]
        out["baseline_descends"] = {"verdict": "agrees" if sink < 0 else "does not agree",
                                    "value": 1000 * sink, "unit": "mm",
                                    "text": "the baseline sinks further the longer it flies"}
    # the VDO against another scheme: (key, other, threshold %, verdicts if above / not, text)
    for key, other, limit, yes, no, text in (
            ("vdo_vs_baseline", b, 90, "agrees", "does not agree",
             "VDO ≈ 97 % better than the baseline (z RMSE)"),
            ("vdo_vs_ndo", n, 5, "reproduces", "does not reproduce",
             "VDO 8 % better than NDO in z RMSE (paper preset)")):
        if other and v:
            r, m = pct(v["whole"]["z_rmse"], other["whole"]["z_rmse"]), pct(
                v["whole"]["z_mae"], other["whole"]["z_mae"])
            out[key] = {"verdict": yes if r > limit and m > limit else no,
                        "value": r, "unit": "%", "text": text}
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
        x = mc_metric(s)[0]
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
    rv = (results.get("recommended") or {}).get("verdict") or {}
    for p, d in rv.get("presets", {}).items():
        if d.get("best"):
            out[f"recommended_goal_2x[{p}]"] = {
                "verdict": "met" if d["met"] else "not met", "value": d["best"]["ratio"],
                "unit": "×", "text": f"the recommended controller ≥ {rv['goal']:g}× better than "
                f"the best industry row (pairwise p95, Monte Carlo on `{p}`)"}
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


def classes(section_result: dict[str, Any]) -> list[dict[str, Any]]:
    """The cases grouped by (section, controller, mechanism): count, the probes' completions,
    the median and range of ρ at the onset and of the saturated share."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in section_result["rows"]:
        groups.setdefault((r["section"], r["controller"], r["mechanism"]), []).append(r)
    out = []
    for (sec, c, mech), rs in groups.items():
        rho = [r["measured"]["rho"] for r in rs if r["measured"]["rho"] is not None]
        sat = [r["measured"]["saturated_share"] for r in rs
               if r["measured"]["saturated_share"] is not None]
        probes = {p: sum(r["probes"].get(p) == "completed" for r in rs)
                  for p in section_result.get("probes", {}) if any(p in r["probes"] for r in rs)}
        out.append({"section": sec, "controller": c, "mechanism": mech, "n": len(rs),
                    "ends": sorted({r["end"] for r in rs}),
                    "reproduced": sum(r["measured"]["end"] == r["end"] for r in rs),
                    "probes_completed": probes,
                    "rho": (float(np.median(rho)), min(rho), max(rho)) if rho else None,
                    "saturated": (float(np.median(sat)), min(sat), max(sat)) if sat else None,
                    "labels": [r["label"] for r in rs][:6]})
    return out
