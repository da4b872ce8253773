"""RESULTS.md's sections on the controller vdrone recommends (§0) and on every divergence
(§14), written from ``results["recommended"]``, the Monte Carlo rows and
``results["divergences"]``; every comparison is generated from the numbers."""

from __future__ import annotations

import math
from typing import Any

from .conclusions import classes
from .format import mm, mm_opt, num

#: What each part of a composition addresses (the mechanism, docs/VDO_AXIS_COUPLING.md and
#: docs/RECOMMENDED_CONTROLLER.md), by override key.
PARTS: dict[str, str] = {
    "controller.torque_authority.compensation": (
        "the torque-authority gain ĝ = f/(f − Δf̂) on α_d: gives the rate loop back the gain the "
        "lift loss takes from every differential thrust (the VDO's limit cycle from ρ ≈ 0.6)"),
    "controller.translational.ki": (
        "integral action on the position error (K_i = `controller.integral_gain`, anti-windup): "
        "removes what the scalar lift-loss estimate along the thrust axis does not see (rotor "
        "drag, the residue of the feed-forward's inexact inverse), as the stacks' integrators do"),
    "controller.vdo.gain": ("the VDO's bandwidth λ = {val} s⁻¹ (its estimation error is Δḟ/λ: a "
                            "lift loss that keeps changing with the sag and the circle's thrust "
                            "is followed with less lag)"),
}


def _ratio(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.2f}×"


def recommended(results: dict[str, Any]) -> list[str]:
    """§0: the recommended controller, the split, the verdict per preset, its cost."""
    rec = results.get("recommended")
    if not rec:
        return []
    name, comp, v = rec["name"], rec.get("composition"), rec["verdict"]
    sp = rec["split"]
    L = [f"## 0. The controller vdrone recommends: `{name}`", ""]
    if comp:
        kind, ov = comp
        parts = [PARTS[k].format(val=val) if k in PARTS else f"`{k}` = {val!r}"
                 for k, val in ov.items()]
        L.append(f"`{name}` = `{kind}` (corrected VDO + SMO + measured bus-voltage feed-forward "
                 "in the ESC map)" + ("" if not parts else " with " + "; ".join(parts)) + "."
                 + (" Flown here as that composition of config keys (this build has no "
                    f"`{name}` kind)." if not rec.get("built") else ""))
        L.append("")
    L += ["**Design set and test set** (`python/vdrone/study/splits.py`, committed before the "
          f"design started): the structure and gains were chosen on {sp['design_draws']} Monte "
          f"Carlo draws of seed {sp['design_seed']}, {sp['design_duration_s']:.0f} s each, on "
          + ", ".join(f"`{p}`" for p in sp["design_presets"])
          + " (docs/RECOMMENDED_CONTROLLER.md has the design round). Everything below is the "
          f"test set: the Monte Carlo draws of seed {sp['test_seed']} on each preset, the "
          f"endurance draws (seed {sp['endurance_seed']}), the faults, the Table II flights and "
          f"the sweeps. Design rounds: {len(sp['rounds'])}"
          + "".join(f"; round {r[0]}: {r[1]}, scored on seed {r[2]}" for r in sp["rounds"])
          + ".", ""]
    L += ["**Verdict: paired p95 of the 3-D RMSE after the transient (mm) against each industry "
          "row, over the draws both completed** (the intersection of every controller's "
          "completions beside it; ratio = industry / recommended, > 1: recommended better):", "",
          "| preset | against | n | recommended p95 | industry p95 | ratio | common n | common "
          "ratio |", "|---|---|---|---|---|---|---|---|"]
    for p, d in v["presets"].items():
        inter = d["intersection"] or {}
        for r in d["pairwise"]:
            L.append(f"| `{p}` | `{r['b']}` | {r['n']} | {mm_opt(r['p95_a'])} | "
                     f"{mm_opt(r['p95_b'])} | {_ratio(r['ratio'])} | {inter.get('n', '—')} | "
                     + (_ratio(inter.get("ratio")) if inter.get("reference") == r["b"] else "")
                     + " |")
    L.append("")
    for p, d in v["presets"].items():
        b = d["best"]
        sc = d["self_caused"]
        if not b:
            L.append(f"* `{p}`: fewer than {v['min_flights']} paired draws, no p95 verdict.")
            continue
        gap = v["goal"] / b["ratio"]
        L.append(
            f"* `{p}`: the best industry row is `{b['b']}` (p95 {mm(b['p95_b'])} mm over "
            f"n = {b['n']}); `{name}` {mm(b['p95_a'])} mm, **{b['ratio']:.2f}×** — "
            + (f"the {v['goal']:g}× goal is **met**." if d["met"] else
               f"the {v['goal']:g}× goal is **not met**: `{name}`'s p95 would have to fall "
               f"by {100 * (1 - 1 / gap):.0f} % more (to {mm(b['p95_b'] / v['goal'])} mm).")
            + f" Self-caused failures of `{name}`: {sc['count']}"
            + (f" ({sc['kinds']})." if sc["count"] else ".")
            + f" SITL row: {d['sitl']}.")
    L += ["", f"Overall: the {v['goal']:g}× goal on every preset is "
          + ("**met**." if v["met"] else "**not met**."), ""]
    L += _limits(results, name)
    L += _cost(results, name, comp)
    return L


def _limits(results: dict[str, Any], name: str) -> list[str]:
    """Where the recommended controller's remaining error is: its z share per preset."""
    out = []
    for key, p in (("monte_carlo", "paper"), ("monte_carlo_realistic", "realistic")):
        m = results.get(key)
        if not m or name not in m["per_flight"]:
            continue
        per = m["per_flight"][name]
        ok = [i for i, e in enumerate(per["end"]) if e == "completed"]
        if not ok:
            continue
        z2 = sum(per["z"][i] ** 2 for i in ok)
        n2 = sum(per["norm"][i] ** 2 for i in ok)
        out.append(f"`{p}`: z carries {100 * z2 / n2:.0f} % of the mean-square 3-D error "
                   "(the rest is horizontal)")
    if not out:
        return []
    return ["**Where the remaining error is** (over the recommended controller's completed "
            "Monte Carlo draws): " + "; ".join(out) + ".", ""]


def _cost(results: dict[str, Any], name: str, comp: Any) -> list[str]:
    rec = results["recommended"]
    tc = rec["tick_cost"]
    ref, own = tc["reference"], tc["recommended"]
    L = ["**Cost.** Instructions per tick (callgrind, x86-64 release, `benches/instructions.json`; "
         "the same warmed-up state and reference as the paper's VDO + SMO cascade beside it): "]
    if all(own.get(k) is not None for k in own):
        L[0] += ", ".join(
            f"{k.replace('_tick', '')} {own[k]} (VDO + SMO {ref[k]}, "
            f"{100.0 * (own[k] - ref[k]) / ref[k]:+.1f} %)" if ref.get(k) else
            f"{k.replace('_tick', '')} {own[k]}" for k in own) + "."
    else:
        L[0] += ("not measured for this composition in this build (reference fixture: "
                 + ", ".join(f"{k.replace('_tick', '')} {num(ref[k])}" for k in ref) + ").")
    ov = comp[1] if comp else {}
    sensors = ["the bus voltage (the feed-forward)"] if comp and comp[0] == "vdo-vff" else []
    L[0] += (" Extra sensors beyond the state estimate: " + (", ".join(sensors) or "none")
             + "; no current sensor (the VDO estimates the lift loss from the state)."
             + (" The integral needs nothing more." if "controller.translational.ki" in ov
                else ""))
    sf = results.get("sensor_failures")
    if sf:
        ctrls = list(next(iter(sf["result"].values())))
        L += ["", "When the voltage reading fails (paper circle, motion-capture noise, "
              "z / 3-D RMSE after the transient, mm):", "",
              "| reading | " + " | ".join(f"`{c}`" for c in ctrls) + " |",
              "|---|" + "---|" * len(ctrls)]
        for case, by_c in sf["result"].items():
            L.append(f"| {case} | " + " | ".join(
                f"{mm(by_c[c]['z_rmse'])} / {mm(by_c[c]['norm_rmse'])} ({by_c[c]['end_reason']})"
                for c in ctrls) + " |")
        nom = sf["result"].get("nominal", {}).get(name)
        worst = max(((k, r[name]) for k, r in sf["result"].items() if k != "nominal"),
                    key=lambda kr: kr[1]["norm_rmse"], default=None)
        if nom and worst:
            L += ["", f"The worst reading failure (*{worst[0]}*) takes `{name}` from "
                  f"{mm(nom['norm_rmse'])} to {mm(worst[1]['norm_rmse'])} mm 3-D RMSE* "
                  f"({worst[1]['norm_rmse'] / nom['norm_rmse']:.1f}×), flight "
                  f"{worst[1]['end_reason']}: the VDO takes over the sag the feed-forward no "
                  "longer cancels." if worst[1]["end_reason"] == "completed" else
                  f"flight {worst[1]['end_reason']}."]
    L.append("")
    return L


def divergences(results: dict[str, Any]) -> list[str]:
    """§14: every divergence class with its measurement and mechanism."""
    d = results.get("divergences")
    if not d:
        return []
    cl = classes(d)
    L = ["## 14. Every divergence, with its mechanism", "",
         "Every flight of the sections above that did not complete by its own doing (at most "
         f"{d['cap']} per section and controller) was flown again unchanged with a 5 Hz record "
         f"(onset: the first roll/pitch error above {d['onset_tilt_error_deg']:.0f}° after the "
         "transient; ρ = Δf/(f − Δf) there; the saturated share of the 10 s before it), and once "
         "per probe with one change: **torque authority** (ĝ on α_d, "
         "`controller.torque_authority.compensation = \"lift-loss-ratio\"`; for `px4-hover` "
         "ĝ = m̂/m from its hover-thrust estimate) and **velocity integral** (the position "
         "integral the PX4 stack's velocity PI adds; controllers without one). A class is "
         "*torque authority* when the first probe completes its flights, *saturation* when a "
         f"rotor was saturated ≥ {100 * d['saturation_share']:.0f} % of the 10 s before the "
         "onset, else *not explained by these probes*.", "",
         "| section | controller | n | ends | reproduced | ρ at onset, median (range) | "
         "saturated share | probes completed | mechanism |",
         "|---|---|---|---|---|---|---|---|---|"]
    for c in sorted(cl, key=lambda c: (c["controller"], c["section"], c["mechanism"])):
        rho = ("—" if not c["rho"] else f"{c['rho'][0]:.2f} ({c['rho'][1]:.2f}–{c['rho'][2]:.2f})")
        sat = "—" if not c["saturated"] else f"{c['saturated'][0]:.2f}"
        pr = ", ".join(f"{p} {k}/{c['n']}" for p, k in c["probes_completed"].items())
        L.append(f"| {c['section']} | `{c['controller']}` | {c['n']} | {', '.join(c['ends'])} | "
                 f"{c['reproduced']}/{c['n']} | {rho} | {sat} | {pr} | {c['mechanism']} |")
    L.append("")
    by_c: dict[str, dict[str, int]] = {}
    for c in cl:
        by_c.setdefault(c["controller"], {}).setdefault(c["mechanism"], 0)
        by_c[c["controller"]][c["mechanism"]] += c["n"]
    for ctrl, mech in sorted(by_c.items()):
        total = sum(mech.values())
        L.append(f"* `{ctrl}`: {total} failed flight(s) probed; "
                 + ", ".join(f"{k} {n}" for k, n in sorted(mech.items(), key=lambda x: -x[1]))
                 + ".")
    if not cl:
        L.append("* No flight of the study failed by its own doing.")
    L.append("")
    return L
