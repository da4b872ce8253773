"""The linear model of the cascade on one horizontal axis (``docs/VDO_AXIS_COUPLING.md``).

One horizontal axis, small angles, lifted over the translational period: position PD at the
translational rate with zero-order hold, desired tilt ``θ_d = (θ* + ρ s)/(1 + ρ)`` with ``s = θ``
(VDO, current axis), ``s = n̂`` (NDO, ``n̂̇ = λ(θ − n̂)``) or no ``s`` term (VDO, desired axis),
attitude P ``K_η`` and rate P+I (``K_pp``, ``K_ii``) at the rotational rate with zero-order hold,
rotor lag ``τ_m``, torque effectiveness ``η`` (produced / commanded differential thrust).

Every gain and rate comes from a config (:meth:`Gains.from_config`; :data:`PAPER` is the
``paper`` preset's).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..config import Config, preset

__all__ = [
    "PAPER",
    "VARIANTS",
    "Gains",
    "critical_rho",
    "dominant",
    "eta_of",
    "free_response",
    "monodromy",
    "rho_critical",
    "routh_rho_critical",
]


@dataclass(frozen=True)
class Gains:
    """The loop gains and rates of the model (x axis of the config)."""

    kp: float  #: position gain K_p (s⁻²)
    kv: float  #: velocity gain K_v (s⁻¹)
    keta: float  #: attitude gain K_η (s⁻¹)
    kpp: float  #: rate gain K_pp (s⁻¹)
    kii: float  #: rate integral gain K_ii (s⁻²)
    tau: float  #: rotor time constant τ_m (s)
    lam: float  #: observer bandwidth λ (s⁻¹)
    period: float  #: translational period (s)
    nrot: int  #: rotational ticks per translational tick

    @classmethod
    def from_config(cls, cfg: Config) -> Gains:
        """The x-axis gains, the VDO bandwidth, the rotor lag and the loop rates of ``cfg``."""
        run = cfg["run"]
        return cls(
            kp=float(cfg["controller.translational.kp"][0]),
            kv=float(cfg["controller.translational.kv"][0]),
            keta=float(cfg["controller.rotational.k_eta"][0]),
            kpp=float(cfg["controller.rotational.kpp"][0]),
            kii=float(cfg["controller.rotational.kii"][0]),
            tau=float(cfg["rotors.time_constant"]),
            lam=float(cfg["controller.vdo.gain"]),
            period=1.0 / run["translational_hz"],
            nrot=int(run["rotational_hz"] // run["translational_hz"]),
        )


#: The gains of the ``paper`` preset.
PAPER = Gains.from_config(preset("paper"))


def _expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring a degree-16 Taylor polynomial (pure numpy
    products: ``scipy.linalg.expm`` calls LAPACK, whose threads made it ~10× slower on a loaded
    machine for these 9×9 matrices). The scaled norm is ≤ 1/2, where the truncation error
    ``0.5¹⁷/17! < 1e-19`` is below double precision."""
    norm = float(np.max(np.sum(np.abs(m), axis=0)))
    k = max(0, math.ceil(math.log2(norm)) + 1) if norm > 0.5 else 0
    x = m / 2.0**k
    out = np.eye(m.shape[0])
    term = np.eye(m.shape[0])
    for j in range(1, 17):
        term = term @ x / j
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def monodromy(rho: float, mode: str, *, eta: float = 1.0, gains: Gains = PAPER) -> np.ndarray:
    """State transition over one translational period.

    State [x, v, θ, ω, α_p, n̂, I, θ_d, α_cmd]; x in units where the produced horizontal
    acceleration per rad of tilt is 1 (it cancels against the controller's ‖F_d‖ division).
    ``mode``: "vdo" (Δf̂ Θ on the current axis), "desired" (on the demanded axis), "ndo".
    """
    g = gains
    n = 9
    a = np.zeros((n, n))
    a[0, 1] = a[1, 2] = a[2, 3] = a[3, 4] = 1.0
    a[4, 4], a[4, 8] = -1.0 / g.tau, eta / g.tau
    a[5, 5] = -g.lam
    a[5, 2] = g.lam if mode == "ndo" else 0.0
    dt = g.period / g.nrot
    phi = _expm(a * dt)
    tr = np.eye(n)
    tr[7, :] = 0.0
    if mode == "desired":
        tr[7, 0], tr[7, 1] = -g.kp, -g.kv
    else:
        tr[7, 0], tr[7, 1] = -g.kp / (1 + rho), -g.kv / (1 + rho)
        tr[7, 2 if mode == "vdo" else 5] = rho / (1 + rho)
    rot = np.eye(n)
    rot[8, :] = 0.0
    rot[8, 7], rot[8, 2], rot[8, 3], rot[8, 6] = g.kpp * g.keta, -g.kpp * g.keta, -g.kpp, g.kii
    integ = np.eye(n)
    integ[6, 7] += g.keta * dt
    integ[6, 2] -= g.keta * dt
    integ[6, 3] -= dt
    m = tr
    for _ in range(g.nrot):
        m = phi @ integ @ rot @ m
    if mode != "ndo":  # n̂ is unused: drop it
        keep = [i for i in range(n) if i != 5]
        m = m[np.ix_(keep, keep)]
    return m


def dominant(rho: float, mode: str, *, eta: float = 1.0,
             gains: Gains = PAPER) -> tuple[float, float, float]:
    """(max Re s, damping ζ, frequency ω in rad/s) of the least damped oscillatory pole."""
    z = np.linalg.eigvals(monodromy(rho, mode, eta=eta, gains=gains)).astype(complex)
    z = z[np.abs(z) > 1e-12]
    s = np.log(z) / gains.period
    osc = s[np.abs(s.imag) > 0.5]
    if osc.size == 0:  # no oscillatory pole: report the fastest growth with ζ = 1, ω = 0
        return float(s.real.max()), 1.0, 0.0
    zeta = -osc.real / np.abs(osc)
    j = int(np.argmin(zeta))
    return float(s.real.max()), float(zeta[j]), float(abs(osc[j].imag))


def _times_one_plus_rho(*names: str) -> Callable[[float], Gains]:
    """The paper gains with each named gain multiplied by 1 + ρ."""
    def at(rho: float) -> Gains:
        return replace(PAPER, **{k: getattr(PAPER, k) * (1 + rho) for k in names})
    return at


def _over_one_plus_rho(*names: str) -> Callable[[float], Gains]:
    """The paper gains with each named gain divided by 1 + ρ."""
    def at(rho: float) -> Gains:
        return replace(PAPER, **{k: getattr(PAPER, k) / (1 + rho) for k in names})
    return at


def _same(rho: float) -> Gains:
    return PAPER


#: name: (mode, gains as a function of ρ).
VARIANTS: dict[str, tuple[str, Callable[[float], Gains]]] = {
    "vdo (current axis)": ("vdo", _same),
    "vdo, desired axis": ("desired", _same),
    "ndo": ("ndo", _same),
    "vdo, K_η·(1+ρ)": ("vdo", _times_one_plus_rho("keta")),
    "vdo, K_pp,K_ii·(1+ρ)": ("vdo", _times_one_plus_rho("kpp", "kii")),
    "vdo, desired, K_pp,K_ii·(1+ρ)": ("desired", _times_one_plus_rho("kpp", "kii")),
    "vdo, K_p,K_v/(1+ρ)": ("vdo", _over_one_plus_rho("kp", "kv")),
}


def eta_of(rho: float, smo: str) -> float:
    """Torque effectiveness: 1 if the SMO restored it, 1/(1+ρ) if not (multiplicative loss)."""
    return 1.0 if smo == "ideal" else 1.0 / (1.0 + rho)


def _first_unstable(unstable: Callable[[float], bool], hi: float, points: int = 61,
                    halvings: int = 30) -> float:
    """The smallest ρ in [0, hi] with ``unstable(ρ)``: the first unstable point of a grid of
    ``points``, refined by bisection against the stable point before it; ``inf`` if none is
    unstable, 0 if ρ = 0 already is."""
    grid = np.linspace(0.0, hi, points)
    bad = next((float(r) for r in grid if unstable(float(r))), None)
    if bad is None:
        return math.inf
    lo_, hi_ = max([float(r) for r in grid if r < bad], default=0.0), bad
    if hi_ == 0.0:
        return 0.0
    for _ in range(halvings):
        mid = 0.5 * (lo_ + hi_)
        lo_, hi_ = (lo_, mid) if unstable(mid) else (mid, hi_)
    return float(0.5 * (lo_ + hi_))


def rho_critical(variant: str, smo: str, hi: float = 3.0) -> float:
    """The smallest ρ at which the variant's least-damped pole has ζ < 0 (bisection on a grid)."""
    mode, gains = VARIANTS[variant]

    def unstable(r: float) -> bool:
        return dominant(r, mode, eta=eta_of(r, smo), gains=gains(r))[1] < 0.0

    return _first_unstable(unstable, hi)


def critical_rho(mode: str, base: Gains = PAPER, *, smo: str = "none",
                 rate_gain_cap: float | None = None, hi: float = 3.0, points: int = 61,
                 halvings: int = 30) -> float:
    """:func:`rho_critical` for any gains: the smallest ρ in [0, ``hi``] at which the
    least-damped pole of ``mode`` ("vdo", "desired", "ndo") with the gains ``base`` has ζ < 0
    (``inf`` if none, 0 if unstable without lift loss). Unstable means any pole in the right
    half-plane (max Re s > 0), oscillatory or not.

    ``rate_gain_cap``: ``None`` for the paper law; a number ``g_max`` for the VDO's torque
    authority (``vdo-torque``, docs/VDO_AXIS_COUPLING.md §4b): K_pp, K_ii × min(1 + ρ, g_max),
    i.e. ``ĝ = f/(f − Δf̂)`` clamped to [1, g_max] with an accurate estimate. ``points``,
    ``halvings``: the search grid over [0, ``hi``] and the bisection steps after it.
    """

    def gains(r: float) -> Gains:
        if rate_gain_cap is None:
            return base
        k = min(1.0 + r, rate_gain_cap)
        return replace(base, kpp=base.kpp * k, kii=base.kii * k)

    def unstable(r: float) -> bool:
        return dominant(r, mode, eta=eta_of(r, smo), gains=gains(r))[0] > 1e-9

    return _first_unstable(unstable, hi, points, halvings)


def routh_rho_critical(mode: str, gains: Gains = PAPER) -> float:
    """Closed form, continuous time, no rotor lag, η = 1/(1+ρ), u = 1 + ρ.

    Quartic s⁴ + b s³ + c s² + c K_v' s + c K_p' with b = K_pp/u, c = b K_η' (primes: the gains
    the loop actually sees). Hurwitz: b > K_v' and c K_v' (b − K_v') > b² K_p'. Closed forms:
    vdo (K_η' = K_η/u): u < K_η K_v K_pp / (K_pp K_p + K_η K_v²);
    desired (no primes): u < K_pp (K_η K_v − K_p) / (K_η K_v²);
    ndo, estimate frozen (K_p' = K_p/u, K_v' = K_v/u): K_η K_v (K_pp − K_v) > K_pp K_p, any u.
    Evaluated by scanning u so that the three cases share one code path.
    """
    g = gains

    def ok(u: float) -> bool:
        b = g.kpp / u
        keta, kp, kv = g.keta, g.kp, g.kv
        if mode == "vdo":
            keta = g.keta / u
        elif mode == "ndo":
            kp, kv = g.kp / u, g.kv / u
        c = b * keta
        return bool(b > kv and c * kv * (b - kv) > b * b * kp)

    us = np.linspace(1.0, 10.0, 90001)
    bad = [u for u in us if not ok(u)]
    return float(bad[0] - 1.0) if bad else math.inf


def free_response(rho: float, mode: str, x0: float, steps: int, **kw: Any) -> np.ndarray:
    """x(t_k) of the lifted model released from x = x0 (a position step of −x0), one
    translational period apart."""
    m = monodromy(rho, mode, **kw)
    state = np.zeros(m.shape[0])
    state[0] = x0
    out = []
    for _ in range(steps):
        out.append(state[0])
        state = m @ state
    return np.asarray(out)
