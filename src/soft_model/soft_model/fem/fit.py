"""Weighted fits of the stiffness laws of seed eq. 3.45-3.47 to recovered load cases.

PCC statics of one link under chamber pressures (CONTRACT sections 1 and 5, gravity off):

    elongation (all m chambers at p):   k_e(eps) eps              = a_eps m p
    bending (chamber 1 at p):           k_b(beta) beta L (1+eps)  = a_kappa |p|

with k(x) = k0 + a_nl tanh(a_rate x)^2, i.e. alpha = (k0 + a_nl, a_nl, a_rate) of eq. 3.45
(k0 = k(0) > 0, a_nl >= 0: stiffening, CONTRACT bounds). For each rate on a log grid k0 and a_nl
follow from a bounded linear least-squares (equation error in generalized force, scaled by the
largest applied force); the best rate is refined by a bounded scalar search. Weights: 1 for load
cases at positive pressure, ``negative_weight`` for the others (the seed's bias to positive strain).

Asymmetry: with the bending law fixed, the gain of eq. 3.47 enters the bending force linearly,
grad_kappa(alpha_phi U_bend) = grad U_bend + gain grad(w U_bend), w = 1/2 beta (sin(m phi) + 1);
it follows from the heading sweep by linear least squares (clipped at 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear, minimize_scalar

from ..core.effects.hyperelastic_stiffening import stiffness_terms

RATES = np.logspace(-2, 3, 61)


@dataclass(frozen=True)
class SweepData:
    """Recovered load cases of one sweep.

    Attributes:
        pressure: (n,) gauge pressure of the loaded chamber(s) [Pa].
        strain: (n,) eps (elongation sweep) or beta [rad] (bending sweep) recovered by eq. 3.44.
        force: (n,) applied generalized force: a_eps m p [J] or a_kappa |p| [N m^2].
        lever: (n,) factor between k(x) x and the force: 1 (elongation) or L (1 + eps) [m] (bending).
    """

    pressure: np.ndarray
    strain: np.ndarray
    force: np.ndarray
    lever: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.pressure).shape
        for f in ("strain", "force", "lever"):
            if np.asarray(getattr(self, f)).shape != n:
                raise ValueError(
                    f"SweepData.{f}: got shape {np.asarray(getattr(self, f)).shape}, expected {n}"
                )
        if n[0] < 3:
            raise ValueError(f"SweepData.pressure: got {n[0]} load cases, expected at least 3")


@dataclass(frozen=True)
class LawFit:
    """A fitted stiffness law k(x) = a_lin + a_nl (tanh(a_rate x)^2 - 1).

    Attributes:
        a_lin, a_nl, a_rate: the three numbers of eq. 3.45 (or a4..a6 of eq. 3.46).
        rms_force: weighted RMS of the force residual, relative to the largest applied force [-].
    """

    a_lin: float
    a_nl: float
    a_rate: float
    rms_force: float

    def stiffness(self, x: np.ndarray) -> np.ndarray:
        """k(x) at strains x."""
        return self.a_lin + self.a_nl * (np.tanh(self.a_rate * np.asarray(x)) ** 2 - 1.0)


def _weights(pressure: np.ndarray, negative_weight: float) -> np.ndarray:
    return np.where(np.asarray(pressure) > 0.0, 1.0, negative_weight)


def _solve_linear(d: SweepData, rate: float, w: np.ndarray) -> tuple[np.ndarray, float]:
    """(k0, a_nl) >= 0 for one rate, and the weighted RMS residual."""
    x = np.asarray(d.strain, dtype=float)
    lev = np.asarray(d.lever, dtype=float)
    f = np.asarray(d.force, dtype=float)
    scale = max(float(np.max(np.abs(f))), 1e-300)
    cols = np.stack([x * lev, np.tanh(rate * x) ** 2 * x * lev], axis=1) * w[:, None] / scale
    sol = lsq_linear(cols, w * f / scale, bounds=(0.0, np.inf))
    r = cols @ sol.x - w * f / scale
    return sol.x, float(np.sqrt(np.sum(r * r) / np.sum(w * w)))


def fit_law(data: SweepData, negative_weight: float = 0.2) -> LawFit:
    """Weighted fit of k(x) x lever = force (eq. 3.45 or the bracket of eq. 3.46)."""
    w = _weights(data.pressure, negative_weight)
    scores = [_solve_linear(data, r, w)[1] for r in RATES]
    i = int(np.argmin(scores))
    lo, hi = RATES[max(i - 1, 0)], RATES[min(i + 1, len(RATES) - 1)]
    best = minimize_scalar(lambda lr: _solve_linear(data, math.exp(lr), w)[1],
                           bounds=(math.log(lo), math.log(hi)), method="bounded")  # fmt: skip
    rate = math.exp(best.x) if best.fun < scores[i] else float(RATES[i])
    (k0, a_nl), rms = _solve_linear(data, rate, w)
    k0 = max(k0, 1e-12)
    return LawFit(a_lin=float(k0 + a_nl), a_nl=float(a_nl), a_rate=float(rate), rms_force=float(rms))


@dataclass(frozen=True)
class HeadingData:
    """Recovered load cases of the heading sweep.

    Attributes:
        q: (n, 3) recovered (eps, kx, ky).
        tau: (n, 2) applied bending forces (tau_kx, tau_ky) [N m^2] (CONTRACT eq. 3.27 map).
        length: rest length L [m].
        m: chambers.
    """

    q: np.ndarray
    tau: np.ndarray
    length: float
    m: int


def _bend_grad(law: LawFit, q: np.ndarray, length: float) -> tuple[float, np.ndarray]:
    """U_bend and its gradient in (kx, ky) for one q."""
    eps, kx, ky = q
    e1 = 1.0 + eps
    beta = math.hypot(kx, ky) * length * e1
    U, k, _, _ = stiffness_terms(np.array([beta]), np.array([law.a_lin]), np.array([law.a_nl]),
                                 np.array([law.a_rate]))  # fmt: skip
    g = float(k[0]) * length * length * e1 * e1 * np.array([kx, ky])
    return float(U[0]), g


def _w_grad(q: np.ndarray, length: float, m: int) -> tuple[float, np.ndarray]:
    """w = 1/2 beta (sin(m phi) + 1) and its gradient in (kx, ky)."""
    eps, kx, ky = q
    e1 = 1.0 + eps
    r = math.hypot(kx, ky)
    phi = math.atan2(ky, kx)
    s, c = math.sin(m * phi), math.cos(m * phi)
    w = 0.5 * length * e1 * r * (s + 1.0)
    if r < 1e-12:
        return w, np.zeros(2)
    g = 0.5 * length * e1 * np.array([kx * (s + 1.0) - m * c * ky, ky * (s + 1.0) + m * c * kx]) / r
    return w, g


@dataclass(frozen=True)
class GainFit:
    """Fitted gain of eq. 3.47.

    Attributes:
        gain: [-] (>= 0).
        rms_before, rms_after: RMS bending-force residual without and with the gain, relative to the
            applied force [-].
        harmonic_cos, harmonic_sin: relative amplitudes of cos(m phi) and sin(m phi) in the recovered
            bending compliance beta/|tau| over the sweep [-] (what the body's symmetry puts where).
    """

    gain: float
    rms_before: float
    rms_after: float
    harmonic_cos: float
    harmonic_sin: float


def fit_gain(data: HeadingData, law: LawFit) -> GainFit:
    """Least-squares gain of eq. 3.47 from the heading sweep, the bending law held fixed."""
    r0, b = [], []
    for q, tau in zip(np.asarray(data.q), np.asarray(data.tau), strict=True):
        U, gU = _bend_grad(law, q, data.length)
        w, gw = _w_grad(q, data.length, data.m)
        scale = max(float(np.linalg.norm(tau)), 1e-300)
        r0.append((gU - tau) / scale)
        b.append((w * gU + U * gw) / scale)
    r0a, ba = np.concatenate(r0), np.concatenate(b)
    gain = max(0.0, float(-(ba @ r0a) / max(ba @ ba, 1e-300)))
    before = float(np.sqrt(np.mean(r0a**2)))
    after = float(np.sqrt(np.mean((r0a + gain * ba) ** 2)))
    q = np.asarray(data.q)
    beta = np.hypot(q[:, 1], q[:, 2]) * data.length * (1.0 + q[:, 0])
    comp = beta / np.maximum(np.linalg.norm(np.asarray(data.tau), axis=1), 1e-300)
    phi = np.arctan2(q[:, 2], q[:, 1])
    mean = float(np.mean(comp))
    hc = float(2.0 * np.mean(comp * np.cos(data.m * phi)) / mean)
    hs = float(2.0 * np.mean(comp * np.sin(data.m * phi)) / mean)
    return GainFit(gain=gain, rms_before=before, rms_after=after, harmonic_cos=hc, harmonic_sin=hs)
