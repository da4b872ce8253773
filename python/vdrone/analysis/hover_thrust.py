"""Why the PX4-style hover-thrust estimator (HTE) diverges: estimate vs truth, and what fixes it.

Report: ``docs/PX4_HOVER_THRUST.md``. Figures: ``docs/figures/px4_hover_thrust_*.png``. Each
section prints its Markdown tables; :func:`main` is the command line
(``scripts/px4_hover_thrust.py``).

The HTE's state is not logged, so it is *replayed*: the wheel's
:class:`~vdrone.HoverThrustEstimator` (vd-core's estimator, with the flight's config) is run offline
on the logged collective thrust command (normalised by 8 × the rotor's maximum thrust at ``V_ref``)
and the vertical acceleration (``−dv_z/dt`` of the 100 Hz log). The replay is checked against the
flight: the position loop's hover term is ``T̂_h T_max``, so at a steady hover the logged thrust
command equals it.

The "true" normalised hover thrust in the controller's units is ``T_h = m g / (η T_max)`` with
``η = 1 − Δf/f`` the produced/allocated thrust ratio of the flight (``lift_loss`` array). ``T_h/cos
φ`` (φ the tilt) is what the estimator converges to when it is fed the collective *magnitude*
rather than its vertical component.

Usage::

    python scripts/px4_hover_thrust.py            # everything (~1-3 min on 2 cores)
    python scripts/px4_hover_thrust.py --quick    # step replay + 40 Monte Carlo draws
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..components import HoverThrustEstimator
from ..config import Config, preset
from ..flight import Flight, simulate_many
from ..plot import save
from ..study.catalogue import monte_carlo_draws

#: Where the figures go by default (``docs/figures`` of the repository).
FIG = Path("docs") / "figures"
HTE = "controller.hover_thrust_estimator"


def base(duration: float) -> Config:
    """The paper preset flying ``duration`` s, started at rest at ``p_d(0)``
    (``scenario.start = "rest"`` when the config has that key: this analysis was designed and
    measured with that start, whose launch transient the estimator has to ride out, and keeps it
    after the default became the start on the reference, issue 13 §2)."""
    cfg = preset("paper")
    if "scenario.start" in cfg:
        cfg["scenario.start"] = "rest"
    cfg["scenario.duration"] = duration
    return cfg


def replay(f: Flight, cfg: Config, *, vertical: bool = False) -> dict[str, Any]:
    """Run the wheel's hover-thrust estimator offline on the flight's logged thrust and
    acceleration: ``estimate`` (T̂_h) and ``accepted`` (the gate) per sample.

    ``vertical``: feed the vertical component of the thrust (PX4: ``−thrust_sp[2]``) instead of
    the magnitude."""
    hte = HoverThrustEstimator(cfg)
    t = f.t
    dt = np.diff(t, prepend=t[0] - 0.01)
    a_up = -np.gradient(f.velocity[:, 2], t)
    thrust = f.thrust_command / hte.thrust_max
    if vertical:
        thrust = thrust * tilt_cos(f)
    out = hte.run(thrust, a_up, dt)
    return {"estimate": out["estimate"], "accepted": out["accepted"]}


def tilt_cos(f: Flight) -> np.ndarray:
    """cos φ of the tilt φ of the body z axis from the vertical, per sample."""
    _, x, y, _ = f.attitude.T
    return np.asarray(1 - 2 * (x * x + y * y))


def truth(f: Flight, cfg: Config) -> dict[str, np.ndarray]:
    """η, ρ = 1/η − 1, the true T_h and T_h / cos φ per sample."""
    tm = HoverThrustEstimator(cfg).thrust_max
    eta = 1 - f.lift_loss / np.maximum(f.thrust_command, 1e-6)
    th = cfg["vehicle.mass"] * cfg["vehicle.gravity"] / tm / eta
    return {"eta": eta, "rho": 1 / eta - 1, "th": th, "th_cos": th / tilt_cos(f)}


def att_err_deg(f: Flight) -> np.ndarray:
    """The larger of the roll and pitch errors (°), per sample."""
    d = f.euler[:, :2] - f.euler_ref[:, :2]
    return np.asarray(np.degrees(np.abs(d).max(axis=1)))


def z_rmse(f: Flight, t0: float = 10.0) -> float:
    """RMS of e_z (m) from ``t0`` (s) on."""
    ez = f.position_ref[:, 2] - f.position[:, 2]
    w = f.t >= t0
    return float(np.sqrt(np.mean(ez[w] ** 2))) if w.any() else math.nan


def onset_time(f: Flight, t0: float, thr: float = 1.0) -> float:
    """First time after t0 at which the 1 s max attitude error exceeds `thr` degrees."""
    a = att_err_deg(f)
    idx = np.nonzero((f.t > t0) & (a > thr))[0]
    return float(f.t[idx[0]]) if idx.size else math.nan


# --------------------------------------------------------------------------- experiments

#: Config overrides per variant, or ``"rate×F"``: the rate-loop gains K_pp, K_ii times F.
VARIANTS: dict[str, dict[str, Any] | str] = {
    "default (gate 3, max 0.9)": {},
    "gate 1000 (gate off)": {f"{HTE}.gate": 1000.0},
    "gate 1.5": {f"{HTE}.gate": 1.5},
    "max 1.0": {f"{HTE}.max": 1.0},
    "process_noise ×10": {f"{HTE}.process_noise": 0.036},
    "process_noise ÷10": {f"{HTE}.process_noise": 0.00036},
    "noise_time_constant ×10": {f"{HTE}.noise_time_constant": 20.0},
    "K_pp, K_ii × 1.4": "rate×1.4",
    "K_pp, K_ii × 1.8": "rate×1.8",
    "torque authority ĝ = m̂/m": {"controller.torque_authority.compensation": "lift-loss-ratio"},
}


def variant_values(cfg: Config, v: dict[str, Any] | str) -> dict[str, Any]:
    """The config overrides of variant ``v`` on ``cfg``."""
    if isinstance(v, dict):
        return v
    factor = float(v.split("×")[1])
    r = "controller.rotational"
    return {f"{r}.kpp": [float(k) * factor for k in cfg[f"{r}.kpp"]],
            f"{r}.kii": [float(k) * factor for k in cfg[f"{r}.kii"]]}


def step_replay(workers: int, fig_dir: Path | None) -> None:
    """A: the voltage-step flight of RESULTS §7, replayed."""
    cfg = base(120.0).with_values({"faults.voltage_step_fraction": 0.10, "faults.time": 60.0})
    fs = simulate_many([(cfg, "px4-hover"), (cfg, "px4")], workers=workers)
    for f in fs:
        r = replay(f, cfg)
        tr = truth(f, cfg)
        att = att_err_deg(f)
        ez = f.position_ref[:, 2] - f.position[:, 2]
        print(f"\n### A. {f.controller}, 10 % voltage step at t = 60 s: end {f.end_reason} at "
              f"{f.duration:.1f} s")
        print("| t (s) | e_z (mm) | T̂_h (replay) | T_h true | T_h/cos φ | ρ "
              "| accepted (%, last 0.5 s) | max att. err (°, last 0.5 s) | tilt (°) "
              "| saturated (%) |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for tt in (59.9, 60.1, 60.3, 60.6, 61, 62, 64, 66, 68, 70, 72, 74, 76, 80, 84, 88, 95, 100):
            if tt > f.duration:
                break
            i = min(int(np.searchsorted(f.t, tt)), len(f.t) - 1)
            j = slice(max(i - 50, 0), i + 1)
            tilt = math.degrees(math.acos(min(1.0, max(-1.0, float(tilt_cos(f)[i])))))
            print(f"| {f.t[i]:.1f} | {ez[i] * 1e3:.1f} | {r['estimate'][i]:.3f} | "
                  f"{tr['th'][i]:.3f} | {tr['th_cos'][i]:.3f} | {tr['rho'][i]:.2f} | "
                  f"{100 * r['accepted'][j].mean():.0f} | {att[j].max():.2f} | {tilt:.1f} | "
                  f"{100 * f.saturated[j].mean():.0f} |")
        # replay check: at steady hover-like flight before the fault, thrust ≈ T̂_h T_max / cos
        w = (f.t > 40) & (f.t < 59)
        err = np.abs(r["estimate"][w] - tr["th"][w])
        print(f"replay vs truth, 40–59 s: max |T̂_h − T_h| = {err.max():.4f}; "
              f"minimum accepted fraction 60–61 s: "
              f"{r['accepted'][(f.t > 60) & (f.t < 61)].mean():.2f}")
        if fig_dir is not None and f.controller == "px4-hover":
            save(plot_step(f, r, tr, att), fig_dir / "px4_hover_thrust_step.png", dpi=110)


def plot_step(f: Flight, r: dict[str, Any], tr: dict[str, Any], att: np.ndarray) -> Figure:
    """T̂_h against the truth, attitude error and e_z around the voltage step."""
    fig = Figure(figsize=(8, 7))
    ax = fig.subplots(3, 1, sharex=True)
    w = f.t > 55
    ax[0].plot(f.t[w], r["estimate"][w], label="T̂_h (replayed estimator)")
    ax[0].plot(f.t[w], tr["th"][w], label="true T_h = m g/(η T_max)")
    ax[0].plot(f.t[w], np.clip(tr["th_cos"][w], 0, 1), ":", label="T_h / cos φ")
    ax[0].axhline(0.9, color="k", lw=0.5)
    ax[0].set_ylabel("normalised hover thrust")
    ax[0].legend(fontsize=8)
    ax[1].plot(f.t[w], att[w])
    ax[1].set_ylabel("attitude error (°)")
    ax[2].plot(f.t[w], 1e3 * (f.position_ref[w, 2] - f.position[w, 2]))
    ax[2].set_ylabel("e_z (mm)")
    ax[2].set_ylim(-1500, 500)
    ax[2].set_xlabel("t (s)")
    ax[0].set_title("px4-hover, 10 % voltage step at 60 s")
    fig.tight_layout()
    return fig


def step_variants(workers: int) -> None:
    """B: existing-key variants on the voltage-step flight."""
    cfg = base(180.0).with_values({"faults.voltage_step_fraction": 0.10, "faults.time": 60.0})
    jobs, keys = [], []
    for name, v in VARIANTS.items():
        for c in ("px4-hover", "px4"):
            jobs.append((cfg.with_values(variant_values(cfg, v)), c))
            keys.append((name, c))
    fs = simulate_many(jobs, workers=workers)
    print("\n### B. Voltage step −10 % at 60 s, 180 s flights, by variant")
    print("| variant | px4-hover: end, peak e_z after step (mm), z RMSE 70 s–end (mm), onset (s)"
          " | px4: end, peak e_z (mm), z RMSE 70 s–end (mm), onset (s) |")
    print("|---|---|---|")
    rows: dict[str, list[str]] = {}
    for (name, _c), f in zip(keys, fs, strict=True):
        ez = f.position_ref[:, 2] - f.position[:, 2]
        after = f.t > 60
        late = f.t > 70
        peak = float(np.max(np.abs(ez[after]))) * 1e3
        rm = float(np.sqrt(np.mean(ez[late] ** 2))) * 1e3
        on = onset_time(f, 60.0)
        rows.setdefault(name, []).append(
            f"{f.end_reason} {f.duration:.0f} s, {peak:.0f}, {rm:.1f}, {on:.1f}")
    for name, cells in rows.items():
        print(f"| {name} | {cells[0]} | {cells[1]} |")


def onset_rho(workers: int) -> None:
    """C: at which ρ does the oscillation start? Hover-like nominal circle, coaxial factor swept."""
    print("\n### C. Onset vs ρ (paper circle T = 10 s, 40 s, SoC0 0.95, κ swept); "
          "attitude error RMS over 10–40 s (°)")
    kappas = (0.75, 0.7, 0.66, 0.64, 0.62, 0.6, 0.58, 0.55)
    jobs = []
    for k in kappas:
        for c in ("px4-hover", "px4", "vdo"):
            jobs.append((base(40.0).with_values({"rotors.coaxial_factor": k}), c))
    fs = simulate_many(jobs, workers=workers)
    print("| κ | ρ (10–40 s) | px4-hover att. RMS / end | px4 att. RMS / end "
          "| vdo att. RMS / end |")
    print("|---|---|---|---|---|")
    for i, k in enumerate(kappas):
        cells = []
        rho = math.nan
        for f in fs[3 * i:3 * i + 3]:
            w = f.t > 10
            a = att_err_deg(f)
            cells.append(f"{np.sqrt(np.mean(a[w] ** 2)):.2f} / {f.end_reason}")
            if f.controller == "vdo":
                rho = float(np.median(truth(f, f.config)["rho"][w]))
        print(f"| {k} | {rho:.2f} | " + " | ".join(cells) + " |")


def tilt_bias(workers: int) -> None:
    """D: the magnitude-vs-vertical thrust bias on fast circles (replay only)."""
    print("\n### D. Tilt bias of the estimate on circles (60 s, SoC0 0.95; replay, t ≥ 20 s)")
    print("| T (s) | controller | end | mean tilt (°) | T̂_h (port: |T|) | T̂_h (PX4: T_z) "
          "| true T_h | z RMSE (mm) |")
    print("|---|---|---|---|---|---|---|---|")
    jobs = []
    for period in (10.0, 6.0, 5.0, 4.0):
        for c in ("px4-hover", "px4"):
            jobs.append((base(60.0).with_values({"scenario.period": period}), c))
    fs = simulate_many(jobs, workers=workers)
    for (cfg, c), f in zip(jobs, fs, strict=True):
        w = f.t > 20
        port = replay(f, cfg)["estimate"][w].mean()
        px4 = replay(f, cfg, vertical=True)["estimate"][w].mean()
        th = truth(f, cfg)["th"][w].mean()
        tilt = np.degrees(np.arccos(np.clip(tilt_cos(f)[w], -1, 1))).mean()
        print(f"| {cfg['scenario.period']:.0f} | {c} | {f.end_reason} | {tilt:.1f} | {port:.3f} | "
              f"{px4:.3f} | {th:.3f} | {z_rmse(f, 20) * 1e3:.1f} |")


def _med(v: list[float]) -> str:
    return f"{np.median(v):.2f}" if v else "–"


MC_VARIANTS = ("default (gate 3, max 0.9)", "gate 1000 (gate off)", "max 1.0",
               "process_noise ×10", "process_noise ÷10", "K_pp, K_ii × 1.4", "K_pp, K_ii × 1.8",
               "torque authority ĝ = m̂/m")


def monte_carlo(n: int, workers: int, fig_dir: Path | None) -> None:
    """E: the study's Monte Carlo draws, per variant, with ρ and T̂_h at divergence."""
    draws = monte_carlo_draws(n)  # exactly the study's draws (first n of 200)
    print(f"\n### E. Monte Carlo, first {n} of the study's 200 draws (seed 2026), 300 s")
    print("| variant | controller | completed | battery-cutoff | diverged | mean z RMSE* (mm, "
          "completed) | median ρ at onset | median T̂_h at onset | max T̂_h before onset |")
    print("|---|---|---|---|---|---|---|---|---|")
    onsets_rho: list[float] = []
    for name in MC_VARIANTS:
        for c in ("px4-hover", "px4"):
            jobs = []
            for d in draws:
                cfg = base(300.0).with_values(d)
                jobs.append((cfg.with_values(variant_values(cfg, VARIANTS[name])), c))
            ends: dict[str, int] = {}
            zs, rho_on, th_on, th_max = [], [], [], []
            for i in range(0, len(jobs), 16):
                chunk = jobs[i:i + 16]
                for (cfg, _), f in zip(chunk, simulate_many(chunk, workers=workers),
                                       strict=True):
                    ends[f.end_reason] = ends.get(f.end_reason, 0) + 1
                    if f.end_reason == "completed":
                        zs.append(z_rmse(f))
                    on = onset_time(f, 10.0, thr=2.0)
                    if f.end_reason == "diverged" and not math.isnan(on):
                        k = int(np.searchsorted(f.t, on))
                        pre = slice(max(k - 300, 0), k)
                        rho_on.append(float(np.median(truth(f, cfg)["rho"][pre])))
                        est = replay(f, cfg)["estimate"]
                        th_on.append(float(est[k]))
                        th_max.append(float(est[:k].max()))
            if name.startswith("default") and c == "px4-hover":
                onsets_rho = rho_on
            mz = f"{np.mean(zs) * 1e3:.1f}" if zs else "–"
            print(f"| {name} | {c} | {ends.get('completed', 0)} | "
                  f"{ends.get('battery-cutoff', 0)} | "
                  f"{ends.get('diverged', 0)} | {mz} | {_med(rho_on)} | {_med(th_on)} | "
                  f"{(f'{max(th_max):.3f}' if th_max else '–')} |")
    if fig_dir is not None and onsets_rho:
        fig = Figure(figsize=(6, 3.5))
        ax = fig.add_subplot()
        ax.hist(onsets_rho, bins=20)
        ax.set_xlabel("ρ = Δf/(f − Δf) in the 3 s before the attitude oscillation (px4-hover)")
        ax.set_ylabel("diverged flights")
        fig.tight_layout()
        save(fig, fig_dir / "px4_hover_thrust_mc_onset.png", dpi=110)


def main(argv: list[str] | None = None, *, figures: Path = FIG) -> int:
    """The command line; figures go to ``figures`` unless ``--no-figures``. Returns 0."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="A, B and 40 Monte Carlo draws only")
    ap.add_argument("--mc", type=int, default=200, help="Monte Carlo draws (of the study's 200)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--figures", type=Path, default=figures, help="figure directory")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--mc-only", action="store_true", help="only the Monte Carlo (section E)")
    a = ap.parse_args(argv)
    fig_dir: Path | None = None if a.no_figures else a.figures
    t0 = time.time()
    if a.mc_only:
        monte_carlo(a.mc, a.workers, None)
        print(f"\n(wall time {time.time() - t0:.0f} s)")
        return 0
    step_replay(a.workers, fig_dir)
    step_variants(a.workers)
    if not a.quick:
        onset_rho(a.workers)
        tilt_bias(a.workers)
    monte_carlo(40 if a.quick else a.mc, a.workers, fig_dir)
    print(f"\n(wall time {time.time() - t0:.0f} s)")
    return 0
