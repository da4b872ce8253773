"""The narrative sections of RESULTS.md that interpret the numbers (the paper's claims, why the
simulation differs, the observer gain, the caveats, the surprises): every sentence that compares
numbers is generated from them."""

from __future__ import annotations

from typing import Any

from .conclusions import conclusions, rows_of
from .format import img, m, median, mm, mm_opt, num, paper_pct, pct


def claims(results: dict[str, Any]) -> list[str]:
    L = ["## 2. The paper's claims, checked (on every preset)", ""]
    for name in results.get("headline", {"paper": None}):
        rows = rows_of(results, name)
        b, n, v = rows.get("baseline"), rows.get("ndo"), rows.get("vdo")
        L.append(f"On `{name}`:")
        L.append("")
        if b:
            sink = b["ez_late"] - b["ez_early"]
            L.append(
                f"* **Baseline descends, more the longer it flies** — mean e_z over the first "
                f"{b['window_s']:.0f} s after the transient {mm(b['ez_early'])} mm, over the "
                f"last {b['window_s']:.0f} s {mm(b['ez_late'])} mm (negative = below the "
                f"reference; the difference is {mm(sink)} mm while the bus fell from "
                f"{b['v_start']:.2f} V to {b['v_end']:.2f} V). "
                + ("**Agrees** with the paper." if sink < 0 else "**Does not agree**."))
        if b and v:
            r, m = pct(v["whole"]["z_rmse"], b["whole"]["z_rmse"]), pct(
                v["whole"]["z_mae"], b["whole"]["z_mae"])
            pr, pm = paper_pct("vdo", "baseline")
            L.append(f"* **VDO ≈ 97 % better than baseline** — simulation: RMSE {r:.2f} %, MAE "
                     f"{m:.2f} % (paper: {pr:.2f} % and {pm:.2f} %). "
                     + ("**Agrees.**" if r > 90 and m > 90 else "**Does not agree.**"))
        if n and v:
            r, m = pct(v["whole"]["z_rmse"], n["whole"]["z_rmse"]), pct(
                v["whole"]["z_mae"], n["whole"]["z_mae"])
            ra, ma = pct(v["after"]["z_rmse"], n["after"]["z_rmse"]), pct(
                v["after"]["z_mae"], n["after"]["z_mae"])
            pr, pm = paper_pct("vdo", "ndo")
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


def why(results: dict[str, Any], rows: dict[str, Any]) -> list[str]:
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
        ra = pct(v["after"]["z_rmse"], n["after"]["z_rmse"])
        L[-1] += (f" On the paper's 10 s circle (`paper`) the VDO's z RMSE after the transient is "
                  f"{ra:+.1f} % better than the NDO's"
                  + ("; the two estimates nearly coincide." if abs(ra) < 5 else "."))
    if v and lit:
        L.append(
            "* **The paper-literal VDO** (no `ζ̇ m v` term) scores z RMSE* "
            f"{m(lit['after']['z_rmse'])} m against {m(v['after']['z_rmse'])} m for the "
            "corrected form on the paper circle; its error is driven by `λΘ̇ᵀ m v`, speed × "
            "attitude rate, so it grows on faster circles (§4).")
    if n and v:
        L.append(
            f"* **Absolute level.** The observers hold z to {mm(v['after']['z_rmse'])} mm RMS "
            f"(VDO) and {mm(n['after']['z_rmse'])} mm (NDO) after the transient on `paper`, "
            "against the paper's ~24–26 mm (its Table II): that preset's state estimate is ideal "
            "and noise-free, and its lift loss changes smoothly.")
        real = rows_of(results, "realistic")
        if "vdo" in real and "ndo" in real:
            L[-1] += (f" On `realistic` (sensor noise and latency, ESC droop, rotor drag) they "
                      f"are {mm(real['vdo']['after']['z_rmse'])} mm and "
                      f"{mm(real['ndo']['after']['z_rmse'])} mm.")
    L.append("")
    return L


def gain(results: dict[str, Any]) -> list[str]:
    g = results["observer_gain"]
    L = ["## 5. Observer gain λ with sensor noise on", "",
         "Noise (1σ): position 2 mm, velocity 0.02 m/s, attitude 2 mrad, rate 0.01 rad/s. "
         "z RMSE after the transient (mm) / std of the sample-to-sample change of the thrust "
         "command (N, per logged sample).", "",
         img("observer_gain.png", "observer gain sweep with sensor noise"), "",
         "| λ (1/s) | " + " | ".join(g["result"]) + " |",
         "|---|" + "---|" * len(g["result"])]
    for i, lam in enumerate(g["gains"]):
        L.append(f"| {lam:g} | " + " | ".join(
            f"{mm(v['z'][i])} / {v['thrust_std'][i]:.3f}" for v in g["result"].values()) + " |")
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
              "before (mm) | after (mm) | max ρ (flights that stayed in their limit) |",
              "|---|---|---|---|---|---|---|---|---|"]
        rhos: dict[str, list[float]] = {}
        for c, r in g["result"].items():
            for i, lam in enumerate(g["gains"]):
                o = r["onset"][i]
                L.append(f"| {c} | {lam:g} | {r['end'][i]} | {r['duration'][i]:.0f} | "
                         f"{num(o['onset_s'])} | {num(o['rho'])} | {mm_opt(o['before_rmse'])} "
                         f"| {mm_opt(o['after_rmse'])} | "
                         f"{num(o['rho_max']) if o['onset_s'] is None else '—'} |")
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
                         f"{float(median(x)):.2f}), i.e. a lift loss of "
                         f"{100 * min(x) / (1 + min(x)):.0f}–{100 * max(x) / (1 + max(x)):.0f} % "
                         "of the allocated thrust (Δf/f = ρ/(1 + ρ))")
            L.append(sent + ".")
    L.append("")
    return L


def caveats(results: dict[str, Any]) -> list[str]:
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


def open_questions(results: dict[str, Any]) -> list[str]:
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
                          f"{mm_opt(t['paired']['mean_norm_rmse'])} mm against "
                          f"{mm_opt(v['paired']['mean_norm_rmse'])} mm for the VDO.")
    h = mc.get("px4-hover")
    if h:
        probed = [r for r in (results.get("divergences") or {}).get("rows", [])
                  if r["controller"] == "px4-hover"]
        ta = sum(r["probes"].get("torque-authority") == "completed" for r in probed)
        vi = sum(r["probes"].get("velocity-integral") == "completed" for r in probed)
        lines.append(
            f"* **The hover-thrust estimator** (`px4-hover`): self-caused Monte Carlo failures "
            f"{h['self_caused']['count']} ({h['self_caused']['kinds'] or 'none'})"
            + (f"; of its {len(probed)} probed failed flights (§14), {ta} complete with the "
               f"torque-authority gain ĝ = m̂/m and {vi} with the position integral of the PX4 "
               "stack's velocity PI." if probed else ".")
            + " docs/PX4_HOVER_THRUST.md has the earlier analyses.")
    vf = mc.get("vdo-vff")
    step = con.get("vff_best_voltage_step")
    if vf:
        lines.append(
            f"* **The measured-voltage feed-forward** (`vdo-vff`): paired mean 3-D RMSE "
            f"{mm_opt(vf['paired']['mean_norm_rmse'])} mm in the Monte Carlo; the smallest "
            f"peak after the 10 % voltage step is `{step['verdict'] if step else '?'}`'s "
            f"({num(step['value']) if step else '—'} mm)"
            + (", because it cancels the sag the moment the sensor sees it." if step
               and step["verdict"] == "vdo-vff" else "."))
    lines.append("")
    return lines
