"""The VDO's axis coupling under a large lift loss: the linear model of
:mod:`~vdrone.analysis.axis_coupling_model` against the simulator (``docs/VDO_AXIS_COUPLING.md``,
figures ``docs/figures/vdo_axis_coupling_*.png``).

Each section prints its Markdown tables; :func:`main` is the command line
(``scripts/vdo_axis_coupling.py``)::

    python scripts/vdo_axis_coupling.py            # everything (~2-3 min on 2 cores)
    python scripts/vdo_axis_coupling.py --quick    # model + short flights only
    python scripts/vdo_axis_coupling.py --no-stability   # without section F (the map)
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from scipy import signal

from ..config import Config, preset
from ..flight import Flight, simulate_many
from ..plot import save
from ..study.catalogue import SENSOR_NOISE as STUDY_NOISE
from ..study.catalogue import monte_carlo_draws
from .axis_coupling_model import (
    VARIANTS,
    dominant,
    eta_of,
    free_response,
    rho_critical,
    routh_rho_critical,
)

#: Where the figures go by default (``docs/figures`` of the repository).
FIG = Path("docs") / "figures"

#: The study's motion-capture noise (without its ``sensors.enabled`` switch).
SENSOR_NOISE = {k: v for k, v in STUDY_NOISE.items() if k != "sensors.enabled"}
NOISE_SETS = {
    "none": {},
    "all": SENSOR_NOISE,
    "attitude+rate": {k: v for k, v in SENSOR_NOISE.items() if "attitude" in k or "rate" in k},
    "position+velocity": {k: v for k, v in SENSOR_NOISE.items()
                          if "position" in k or "velocity" in k},
}


# --------------------------------------------------------------------------- linear model


def _median_not_diverged(rows: list[tuple[str, float, float]]) -> float:
    """Median of the largest ρ over the flights that did not diverge (a diverging flight's
    Δf/(f − Δf) has no meaning), NaN if every flight diverged."""
    r = [x for e, _, x in rows if e != "diverged" and math.isfinite(x)]
    return float(np.median(r)) if r else math.nan


def model_section(fig_dir: Path | None) -> dict[str, Any]:
    """A: the least-damped pole against ρ, the critical ρ per variant, the closed form."""
    rhos = [0.0, 0.2, 0.34, 0.5, 0.6, 0.7, 0.8, 1.0, 1.5]
    print("\n## A. Linear model: least-damped closed-loop pole (ζ, ω rad/s) against ρ = Δf̂/‖m a_d‖")
    for smo in ("none", "ideal"):
        label = "η = 1/(1+ρ) (SMO does not restore the torque)" if smo == "none" else \
            "η = 1 (torque effectiveness fully restored)"
        print(f"\n### {label}\n")
        print("| ρ | " + " | ".join(VARIANTS) + " |")
        print("|---" * (len(VARIANTS) + 1) + "|")
        for r in rhos:
            cells = []
            for name in VARIANTS:
                mode, gains = VARIANTS[name]
                _, z, w = dominant(r, mode, eta=eta_of(r, smo), gains=gains(r))
                cells.append(f"{z:+.3f} @ {w:4.1f}")
            print(f"| {r:.2f} | " + " | ".join(cells) + " |")
    print("\n### Critical ρ (first ζ < 0), lifted model with rotor lag and both holds\n")
    print("| variant | ρ_crit (η = 1/(1+ρ)) | ρ_crit (η = 1) |")
    print("|---|---|---|")
    crit = {}
    for name in VARIANTS:
        c0, c1 = rho_critical(name, "none"), rho_critical(name, "ideal")
        crit[name] = (c0, c1)
        print(f"| {name} | {c0:.3f} | {c1:.3f} |")
    print("\nClosed form (Routh–Hurwitz, continuous, no rotor lag, η = 1/(1+ρ)): ρ_crit "
          f"vdo = {routh_rho_critical('vdo'):.3f}, desired = {routh_rho_critical('desired'):.3f},"
          f" ndo (estimate frozen) = {routh_rho_critical('ndo'):.3f}")
    if fig_dir is not None:
        grid = np.linspace(0.0, 1.5, 61)
        fig = Figure(figsize=(11, 4))
        axes = fig.subplots(1, 2, sharey=True)
        for ax, smo in zip(axes, ("none", "ideal"), strict=True):
            for name in list(VARIANTS)[:5]:
                mode, gains = VARIANTS[name]
                ax.plot(grid, [dominant(r, mode, eta=eta_of(r, smo), gains=gains(r))[1]
                               for r in grid], label=name)
            ax.axhline(0, color="k", lw=0.8)
            ax.set_xlabel("ρ = Δf̂ / ‖m a_d‖")
            ax.set_title("η = 1/(1+ρ)" if smo == "none" else "η = 1")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("damping ζ of least-damped pole")
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        save(fig, fig_dir / "vdo_axis_coupling_model.png")
    return crit


# --------------------------------------------------------------------------- simulation helpers


def at_rest(c: Config) -> Config:
    """``c`` starting at rest at ``p_d(0)`` (``scenario.start = "rest"``, when the config has
    that key): these analyses were designed and measured with that start — the launch
    transient is part of what excites the limit cycle (§3 of the report) — so they keep it
    explicitly after the default became the start on the reference (issue 13 §2). In place;
    returned."""
    if "scenario.start" in c:
        c["scenario.start"] = "rest"
    return c


def cfg_for(soc: float = 0.95, period: float = 10.0, duration: float = 40.0,
            **overrides: Any) -> Config:
    """The paper preset started at rest (:func:`at_rest`) with the start of charge ``soc``, the
    circle period ``period`` (s), the length ``duration`` (s) and ``overrides`` (dotted keys)."""
    c = at_rest(preset("paper"))
    c["battery.soc0"] = soc
    c["scenario.period"] = period
    c["scenario.duration"] = duration
    for k, v in overrides.items():
        c[k] = v
    return c


def rho_series(f: Flight) -> np.ndarray:
    """ρ = Δf̂ / ‖m a_d‖, a_d rebuilt from the logged state and reference (no integral term)."""
    cfg = f.config
    m, g = cfg["vehicle.mass"], cfg["vehicle.gravity"]
    kp = np.asarray(cfg["controller.translational.kp"])
    kv = np.asarray(cfg["controller.translational.kv"])
    acc_ref = np.gradient(f.velocity_ref, f.t, axis=0)
    ad = kp * (f.position_ref - f.position) + kv * (f.velocity_ref - f.velocity) + acc_ref
    ad[:, 2] -= g
    est = f.lift_loss_estimate if f.controller != "baseline" else f.lift_loss
    return np.asarray(est / (m * np.linalg.norm(ad, axis=1)))


def rho_true(f: Flight) -> np.ndarray:
    """ρ from the true lift loss: Δf / (f_cmd − Δf)."""
    return f.lift_loss / np.maximum(f.thrust_command - f.lift_loss, 1e-6)


def summary(f: Flight, start: float = 10.0) -> dict[str, Any]:
    start = min(start, 0.5 * f.duration)
    w = f.t >= start
    att = np.degrees(np.sqrt(np.mean((f.euler[w, :2] - f.euler_ref[w, :2]) ** 2)))
    ez = f.position[w, 2] - f.position_ref[w, 2]
    e3 = np.linalg.norm(f.position[w] - f.position_ref[w], axis=1)
    rho = rho_true(f)
    return {
        "end": f.end_reason, "z": float(np.sqrt(np.mean(ez ** 2))),
        "norm": float(np.sqrt(np.mean(e3 ** 2))), "att": float(att),
        "sat": float(f.saturated[w].mean()),
        "rho": float(np.median(rho[(f.t >= start) & (f.t < start + 5.0)])) if w.any() else math.nan,
        "tilt": float(np.degrees(np.max(np.hypot(f.euler[w, 0], f.euler[w, 1])))),
    }


def osc_peak(f: Flight, start: float, end: float) -> float:
    """Frequency (rad/s) of the largest roll-error spectral peak above 3 rad/s."""
    w = (f.t >= start) & (f.t < end)
    e = f.euler[w, 0] - f.euler_ref[w, 0]
    e = signal.detrend(e)
    fr, p = signal.periodogram(e, fs=1.0 / (f.t[1] - f.t[0]), window="hann")
    band = 2 * np.pi * fr > 3.0
    return float(2 * np.pi * fr[band][np.argmax(p[band])])


def fly(jobs: list[tuple[Any, str]], workers: int) -> list[Flight]:
    return simulate_many(jobs, workers=workers)


def scaled(c: Config, factor: float, what: str) -> Config:
    c = c.copy()
    if "keta" in what:
        k = list(c["controller.rotational.k_eta"])
        c["controller.rotational.k_eta"] = [k[0] * factor, k[1] * factor, k[2]]
    if "kpp" in what:
        k = list(c["controller.rotational.kpp"])
        c["controller.rotational.kpp"] = [k[0] * factor, k[1] * factor, k[2]]
        k = list(c["controller.rotational.kii"])
        c["controller.rotational.kii"] = [k[0] * factor, k[1] * factor, k[2]]
    if "kpkv" in what:
        kp = list(c["controller.translational.kp"])
        kv = list(c["controller.translational.kv"])
        c["controller.translational.kp"] = [kp[0] / factor, kp[1] / factor, kp[2]]
        c["controller.translational.kv"] = [kv[0] / factor, kv[1] / factor, kv[2]]
    if "desired" in what:
        c["controller.lift_loss_axis"] = "desired"
    return c


# --------------------------------------------------------------------------- experiments


def cases_section(workers: int, fig_dir: Path | None) -> None:
    """B: remedies at a large lift loss, flown."""
    print("\n## B. Remedies at a large lift loss (40 s flights, metrics for t ≥ 10 s)")
    print("Factor 1 + ρ̄ with ρ̄ the true ρ = Δf/(f − Δf) of the plain NDO flight at 10–15 s.\n")
    scen = [(0.95, 10.0), (0.95, 5.0), (0.5, 10.0), (0.5, 5.0)]
    probe = fly([(cfg_for(s, p), "ndo") for s, p in scen], workers)
    rows = []
    for (soc, per), fp in zip(scen, probe, strict=True):
        rbar = summary(fp)["rho"]
        base = cfg_for(soc, per)
        u = 1.0 + rbar
        rows.append((soc, per, rbar, [
            ("vdo", base, "vdo"), ("ndo", base, "ndo"),
            ("vdo desired axis", scaled(base, 1, "desired"), "vdo"),
            ("vdo K_η·(1+ρ̄)", scaled(base, u, "keta"), "vdo"),
            ("vdo K_pp,K_ii·(1+ρ̄)", scaled(base, u, "kpp"), "vdo"),
            ("vdo K_η,K_pp,K_ii·(1+ρ̄)", scaled(base, u, "keta kpp"), "vdo"),
            ("vdo desired, K_pp,K_ii·(1+ρ̄)", scaled(base, u, "desired kpp"), "vdo"),
            ("vdo K_p,K_v(xy)/(1+ρ̄)", scaled(base, u, "kpkv"), "vdo"),
            ("ndo K_pp,K_ii·(1+ρ̄)", scaled(base, u, "kpp"), "ndo"),
        ]))
    jobs = [(c, ctrl) for *_, cases in rows for (_, c, ctrl) in cases]
    flights = iter(fly(jobs, workers))
    keep = {}
    print("| SoC0 | T (s) | ρ̄ | variant | end | z RMSE (mm) | 3-D RMSE (mm) | att. err RMS (°) "
          "| saturated | max tilt (°) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for soc, per, rbar, cases in rows:
        for name, _, _ in cases:
            f = next(flights)
            s = summary(f)
            if soc == 0.5 and per == 5.0:
                keep[name] = f
            print(f"| {soc} | {per:g} | {rbar:.2f} | {name} | {s['end']} | {1e3 * s['z']:.1f} | "
                  f"{1e3 * s['norm']:.1f} | {s['att']:.2f} | {s['sat']:.2f} | {s['tilt']:.0f} |")
    f = keep["vdo"]
    print(f"\nSoC0 0.5, T 5 s, plain VDO: roll-error spectral peak {osc_peak(f, 10, 25):.1f} rad/s "
          "(linear model's unstable VDO mode at ρ≈0.7, η=1/(1+ρ): "
          f"{dominant(0.7, 'vdo', eta=1 / 1.7)[2]:.1f} rad/s)")
    # torque effectiveness in the oscillation band: produced/commanded, and what the SMO restores
    w = (f.t >= 10) & (f.t < 20)
    b, a = signal.butter(2, [0.8, 2.5], btype="band", fs=100.0)
    td, te, tc = (signal.filtfilt(b, a, x[w, 0]) for x in
                  (f.torque_disturbance, f.torque_disturbance_estimate, f.torque_command))
    frac = float(np.mean(f.lift_loss[w] / f.thrust_command[w]))
    slope = np.dot(td, tc) / np.dot(tc, tc)
    print(f"Same flight, roll axis, 0.8–2.5 Hz band: τ_dis/τ_cmd = {slope:+.2f}"
          f" (lift-loss fraction Δf/f = {frac:.2f}); SMO τ̂_dis/τ_dis = "
          f"{np.dot(te, td) / np.dot(td, td):+.2f}")
    if fig_dir is not None:
        fig = Figure(figsize=(10, 8))
        axes = fig.subplots(3, 1, sharex=True)
        for ax, name in zip(axes, ("vdo", "vdo K_pp,K_ii·(1+ρ̄)", "ndo"), strict=True):
            g = keep[name]
            ax.plot(g.t, np.degrees(g.euler[:, 0]), lw=0.8, label="roll")
            ax.plot(g.t, np.degrees(g.euler_ref[:, 0]), lw=0.8, label="roll_ref")
            ax.plot(g.t, 100 * (g.position[:, 2] - g.position_ref[:, 2]), lw=0.8,
                    label="e_z (cm)")
            ax.set_title(f"SoC0 0.5, T 5 s: {name}")
            ax.set_ylim(-60, 60)
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("t (s)")
        fig.tight_layout()
        save(fig, fig_dir / "vdo_axis_coupling_flights.png")


def onset_section(workers: int, crit: dict[str, Any], fig_dir: Path | None) -> None:
    """C: the measured onset of the limit cycle against the predicted critical ρ."""
    print("\n## C. Onset: lift loss set by the coaxial factor κ (SoC0 0.95, 30 s, t ≥ 10 s)")
    print("κ is lowered only as a probe that sets ρ without draining the battery (κ ≤ 0.3 cannot"
          " hover at the start: the plant rejects the trim command).\n")
    kappas = [0.75, 0.7, 0.65, 0.6, 0.55, 0.5, 0.45, 0.4, 0.35]
    scen: dict[str, dict[str, Any]] = {
            "circle T=10 s": {"scenario.kind": "paper", "scenario.period": 10.0},
            "circle T=5 s": {"scenario.kind": "paper", "scenario.period": 5.0},
            "hover": {"scenario.kind": "hover"}}
    ctrls = [("vdo", "vdo", ""), ("vdo desired", "vdo", "desired"), ("ndo", "ndo", "")]
    jobs, keys = [], []
    for sname, over in scen.items():
        for k in kappas:
            for cname, ctrl, what in ctrls:
                c = cfg_for(0.95, 10.0, 30.0, **over)
                c["rotors.coaxial_factor"] = k
                jobs.append((scaled(c, 1, what), ctrl))
                keys.append((sname, k, cname))
    res = dict(zip(keys, (summary(f) for f in fly(jobs, workers)), strict=True))
    thr = 1.0  # degrees RMS attitude error: "limit cycle" (stable flights: < 0.7°)
    print("| scenario | κ | ρ (vdo) | vdo att. err (°) / z (mm) | desired | ndo |")
    print("|---|---|---|---|---|---|")
    onset: dict[tuple[str, str], float] = {}
    for sname in scen:
        for k in kappas:
            cells = []
            for cname, _, _ in ctrls:
                s = res[(sname, k, cname)]
                mark = "" if s["end"] == "completed" else f" {s['end']}"
                cells.append(f"{s['att']:.2f} / {1e3 * s['z']:.1f}{mark}")
                if (s["att"] > thr or s["end"] != "completed") and (sname, cname) not in onset:
                    onset[(sname, cname)] = res[(sname, k, "ndo")]["rho"]
            print(f"| {sname} | {k} | {res[(sname, k, 'vdo')]['rho']:.2f} | " + " | ".join(cells)
                  + " |")
    print(f"\nMeasured onset (first κ with attitude error > {thr}° RMS; ρ of the NDO flight there,"
          " the true Δf/(f − Δf)):")
    pred = {"vdo": crit["vdo (current axis)"], "vdo desired": crit["vdo, desired axis"],
            "ndo": crit["ndo"]}
    for cname, _, _ in ctrls:
        meas = ", ".join(f"{s}: {onset.get((s, cname), math.inf):.2f}" for s in scen)
        p = pred[cname]
        print(f"* {cname}: measured ρ_onset {meas}; predicted {p[0]:.2f} (η = 1/(1+ρ)) … "
              f"{p[1]:.2f} (η = 1)")
    if fig_dir is not None:
        fig = Figure(figsize=(13, 4))
        axes = fig.subplots(1, len(scen), sharey=True)
        for ax, sname in zip(axes, scen, strict=True):
            for cname, _, _ in ctrls:
                xs = [res[(sname, k, "ndo")]["rho"] for k in kappas]
                ys = [res[(sname, k, cname)]["att"] if res[(sname, k, cname)]["end"] ==
                      "completed" else 90.0 for k in kappas]
                ax.semilogy(xs, ys, "o-", label=cname)
            for cname, col in (("vdo", "C0"), ("vdo desired", "C1")):
                ax.axvline(pred[cname][0], color=col, ls="--", lw=0.8)
            ax.set_title(sname)
            ax.set_xlabel("ρ = Δf/(f − Δf)")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("attitude error RMS (°), 90 = diverged")
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        save(fig, fig_dir / "vdo_axis_coupling_onset.png")


def step_section(workers: int, fig_dir: Path | None) -> None:
    """C2: step responses, the lifted model against the simulator."""
    print("\n## C2. Step response: linear model against the simulator (0.1 m step in x at hover,"
          " SoC0 0.95, κ set for ρ)")
    kappas = [0.75, 0.55, 0.5]
    ctrls = [("vdo", "vdo", ""), ("vdo desired", "vdo", "desired"), ("ndo", "ndo", "")]
    jobs, keys = [], []
    for k in kappas:
        for cname, ctrl, what in ctrls:
            c = cfg_for(0.95, 10.0, 16.0, **{"scenario.kind": "step",
                                             "scenario.step": [0.1, 0.0, 0.0],
                                             "scenario.step_time": 12.0})
            c["rotors.coaxial_factor"] = k
            jobs.append((scaled(c, 1, what), ctrl))
            keys.append((k, cname))
    flights = dict(zip(keys, fly(jobs, workers), strict=True))
    n = 300
    print("\n| κ | ρ | controller | RMS(sim − model) x error, first 3 s (mm): η = 1/(1+ρ) | η = 1 |"
          " sim overshoot (mm) | model overshoot η = 1/(1+ρ) / η = 1 (mm) |")
    print("|---|---|---|---|---|---|---|")
    curves = {}
    for k in kappas:
        for cname, _, _ in ctrls:
            f = flights[(k, cname)]
            rho = float(np.median(rho_true(f)[(f.t > 8) & (f.t < 12)]))
            i0 = int(np.searchsorted(f.t, 12.0 - 1e-9))
            xs = (f.position[i0:i0 + n, 0] - f.position_ref[i0:i0 + n, 0])
            xs = xs - float(np.mean(f.position[i0 - 100:i0, 0] - f.position_ref[i0 - 100:i0, 0]))
            # the step itself: error jumps to −0.1 at the first sample after the step
            mode = "desired" if "desired" in cname else cname
            m0 = free_response(rho, mode, xs[0], n, eta=1 / (1 + rho))
            m1 = free_response(rho, mode, xs[0], n, eta=1.0)
            curves[(k, cname)] = (rho, xs, m0, m1)
            d0 = 1e3 * np.sqrt(np.mean((xs - m0) ** 2))
            d1 = 1e3 * np.sqrt(np.mean((xs - m1) ** 2))
            print(f"| {k} | {rho:.2f} | {cname} | {d0:.1f} | {d1:.1f} | {1e3 * xs.max():.1f} | "
                  f"{1e3 * m0.max():.1f} / {1e3 * m1.max():.1f} |")
    if fig_dir is not None:
        fig = Figure(figsize=(13, 8))
        axes = fig.subplots(len(kappas), len(ctrls), sharex=True, sharey=True)
        t = 0.01 * np.arange(n)
        for i, k in enumerate(kappas):
            for j, (cname, _, _) in enumerate(ctrls):
                rho, xs, m0, m1 = curves[(k, cname)]
                ax = axes[i, j]
                ax.plot(t, 1e3 * xs, "k", lw=1.2, label="simulator")
                ax.plot(t, 1e3 * m0, "C3--", lw=1, label="model η = 1/(1+ρ)")
                ax.plot(t, 1e3 * m1, "C0:", lw=1, label="model η = 1")
                ax.set_title(f"{cname}, ρ = {rho:.2f}", fontsize=9)
                ax.set_ylim(-150, 100)
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel("t after step (s)")
        for ax in axes[:, 0]:
            ax.set_ylabel("x − x_ref (mm)")
        fig.tight_layout()
        save(fig, fig_dir / "vdo_axis_coupling_step.png")


def noise_section(workers: int, duration: float, fig_dir: Path | None) -> None:
    """D: sensor-noise sweep."""
    print(f"\n## D. Noise sweep (paper circle T = 10 s, {duration:g} s, SoC0 0.95): z RMSE (mm)"
          " over windows, and ρ at the end")
    lams = [1.0, 5.0]
    wins = [(10.0, 100.0), (100.0, 200.0), (200.0, duration)]
    variants = [("vdo", "vdo", ""), ("ndo", "ndo", ""), ("vdo K_pp,K_ii·1.7", "vdo", "kpp")]
    jobs, keys = [], []
    for nname, nset in NOISE_SETS.items():
        for lam in lams:
            for vname, ctrl, what in variants:
                c = cfg_for(0.95, 10.0, duration)
                c["sensors.enabled"] = bool(nset)
                for k, v in nset.items():
                    c[k] = v
                c["controller.vdo.gain"] = lam
                c["controller.ndo.gain"] = [lam] * 3
                jobs.append((scaled(c, 1.7, what) if what else c, ctrl))
                keys.append((nname, lam, vname))
    out: dict[tuple[str, float, str], dict[Any, Any]] = {}

    def reduce(f: Flight) -> dict[Any, Any]:
        ez = f.position[:, 2] - f.position_ref[:, 2]
        r = rho_true(f)
        d: dict[Any, Any] = {"end": f.end_reason,
                             "rho_end": float(np.median(r[f.t > f.duration - 10.0]))}
        for a, b in wins:
            w = (f.t >= a) & (f.t < b)
            d[(a, b)] = float(np.sqrt(np.mean(ez[w] ** 2))) if w.any() else math.nan
        w = f.t >= 10.0
        d["all"] = float(np.sqrt(np.mean(ez[w] ** 2)))
        d["thr"] = float(np.std(np.diff(f.thrust_command)))
        d["tq"] = float(np.std(np.diff(f.torque_command[:, 0])))
        return d

    for i in range(0, len(jobs), 8):
        for key, f in zip(keys[i:i + 8], fly(jobs[i:i + 8], workers), strict=True):
            out[key] = reduce(f)
    head = " | ".join(f"{a:g}–{b:g} s" for a, b in wins)
    print(f"\n| noise | λ | variant | z RMSE* | {head} | ρ at end | std Δf_cmd (N) | "
          "std Δτ_x (N m) | end |")
    print("|---" * (8 + len(wins)) + "|")
    for nname in NOISE_SETS:
        for lam in lams:
            for vname, _, _ in variants:
                d = out[(nname, lam, vname)]
                ws = " | ".join(f"{1e3 * d[w]:.1f}" for w in wins)
                print(f"| {nname} | {lam:g} | {vname} | {1e3 * d['all']:.1f} | {ws} | "
                      f"{d['rho_end']:.2f} | {d['thr']:.3f} | {d['tq']:.4f} | {d['end']} |")
    if fig_dir is not None:
        fig = Figure(figsize=(8, 4))
        ax = fig.add_subplot()
        xs = np.arange(len(wins))
        for j, (vname, _, _) in enumerate(variants):
            for lam, ls in zip(lams, ("-", "--"), strict=True):
                ax.plot(xs, [1e3 * out[("all", lam, vname)][w] for w in wins], ls, marker="o",
                        color=f"C{j}", label=f"{vname}, λ={lam:g}")
        ax.set_xticks(xs, [f"{a:g}–{b:g} s" for a, b in wins])
        ax.set_ylabel("z RMSE (mm), all noise on")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        save(fig, fig_dir / "vdo_axis_coupling_noise.png")


def monte_carlo_section(workers: int, n: int, duration: float) -> None:
    """The study's draws (vdrone.study.monte_carlo, seed 2026), fewer if asked."""
    print(f"\n## E. Monte Carlo (the study's draws, first {n}, {duration:g} s)")
    base = cfg_for(0.95, 10.0, duration)
    draws = monte_carlo_draws(n)
    variants = [("vdo", "vdo", "", 1.0), ("ndo", "ndo", "", 1.0),
                ("vdo desired axis", "vdo", "desired", 1.0),
                ("vdo K_pp,K_ii·1.5", "vdo", "kpp", 1.5), ("vdo K_pp,K_ii·2", "vdo", "kpp", 2.0)]
    res: dict[str, list[tuple[str, float, float]]] = {v[0]: [] for v in variants}
    for i in range(0, n, 16):
        jobs, names = [], []
        for d in draws[i:min(i + 16, n)]:
            c = base.copy()
            for k, v in d.items():
                c[k] = v
            for vname, ctrl, what, fac in variants:
                jobs.append((scaled(c, fac, what) if what else c, ctrl))
                names.append(vname)
        for vname, f in zip(names, fly(jobs, workers), strict=True):
            w = f.t >= 10.0
            ez = f.position[w, 2] - f.position_ref[w, 2]
            r = rho_true(f)
            res[vname].append((f.end_reason, float(np.sqrt(np.mean(ez ** 2))) if w.any()
                               else math.nan, float(np.nanmax(r[w])) if w.any() else math.nan))
    print("\n| variant | completed | battery-cutoff | diverged/other | mean z RMSE* (mm) of "
          "completed | max ρ reached (median over the flights that did not diverge) |")
    print("|---|---|---|---|---|---|")
    for vname, rows in res.items():
        ends = [e for e, _, _ in rows]
        done = [z for e, z, _ in rows if e == "completed"]
        cut = ends.count("battery-cutoff")
        other = len(ends) - len(done) - cut
        print(f"| {vname} | {len(done)} | {cut} | {other} | "
              f"{1e3 * np.mean(done) if done else math.nan:.1f} | "
              f"{_median_not_diverged(rows):.2f} |")


def stability_section(workers: int, fig_dir: Path | None) -> None:
    """F: the study's stability map (:mod:`vdrone.study.stability`, full grid): ρ at the onset
    of the limit cycle against K_η and τ_m for vdo, ndo and vdo-torque, beside the lifted
    model's critical ρ. Its flights use the config's default start (not :func:`at_rest`)."""
    from ..study import stability
    from ..study.flying import Settings

    res = stability.section(Settings(workers=workers, progress=False))
    print("\n" + stability.markdown(res).replace("## Stability map", "## F. Stability map", 1))
    if fig_dir is not None:
        for p in stability.figure(res, fig_dir):
            p.replace(fig_dir / "vdo_axis_coupling_stability.png")


def main(argv: list[str] | None = None, *, figures: Path = FIG) -> int:
    """The command line; figures go to ``figures`` unless ``--no-figures``. Returns 0."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="simulation threads (default 2)")
    ap.add_argument("--quick", action="store_true", help="model + sections B, C only")
    ap.add_argument("--noise-duration", type=float, default=300.0)
    ap.add_argument("--mc", type=int, default=200, help="Monte Carlo draws (0 = skip)")
    ap.add_argument("--mc-duration", type=float, default=300.0)
    ap.add_argument("--figures", type=Path, default=figures, help="figure directory")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--no-stability", action="store_true",
                    help="skip section F (the stability map of vdrone.study.stability)")
    args = ap.parse_args(argv)
    fig_dir: Path | None = None if args.no_figures else args.figures
    t0 = time.time()
    crit = model_section(fig_dir)
    cases_section(args.workers, fig_dir)
    onset_section(args.workers, crit, fig_dir)
    step_section(args.workers, fig_dir)
    if not args.quick:
        noise_section(args.workers, args.noise_duration, fig_dir)
        if args.mc > 0:
            monte_carlo_section(args.workers, args.mc, args.mc_duration)
        if not args.no_stability:
            stability_section(args.workers, fig_dir)
    print(f"\n(wall time {time.time() - t0:.0f} s)")
    return 0
