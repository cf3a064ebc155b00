"""Signal helpers: smoothing and derivatives, noise, scales, steps, bending angles and headings.

Conventions: times ``t`` (T,) [s]; configurations ``q`` (T, nq) link by link (eps, kappa_x,
kappa_y) with NaN where a joint is not measured; pressures (T, n_bellows) [Pa]. The "normalized
error" of a signal is its error divided by the measured signal's standard deviation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_filter


def sample_interval(t: np.ndarray) -> float:
    """Median sample interval [s] of a time base (T,)."""
    if len(t) < 2:
        return 1.0
    return float(np.median(np.diff(t)))


def _odd(n: int) -> int:
    return n if n % 2 == 1 else n + 1


def smooth_derivative(t: np.ndarray, y: np.ndarray, window_s: float = 0.15, deriv: int = 1) -> np.ndarray:
    """Savitzky-Golay smoothed signal (deriv=0) or derivative (deriv=1, 2) of ``y`` (T,) or (T, k).

    NaN columns stay NaN. ``window_s`` is the filter window [s]; the result has the unit of y per s^deriv.
    """
    y = np.asarray(y, dtype=float)
    out = np.full_like(y, np.nan)
    dt = sample_interval(t)
    n = len(t)
    win = _odd(max(5, int(round(window_s / dt))))
    if win > n:
        win = _odd(n - 2) if n >= 7 else 0
    cols = y.reshape(n, -1)
    res = out.reshape(n, -1)
    for j in range(cols.shape[1]):
        c = cols[:, j]
        if not np.all(np.isfinite(c)):
            good = np.isfinite(c)
            if good.sum() < max(7, n // 2):
                continue
            c = np.interp(t, t[good], c[good])
        if win < 5:
            res[:, j] = (
                np.gradient(c, t) if deriv == 1 else (c if deriv == 0 else np.gradient(np.gradient(c, t), t))
            )
            continue
        res[:, j] = savgol_filter(c, win, 3 if deriv < 3 else deriv + 1, deriv=deriv, delta=dt, mode="interp")
    return out


def noise_std(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Measurement noise estimate per column of ``y`` (T, k): robust std of the second difference / sqrt(6).

    White noise of std s gives a second difference of std s sqrt(6); a smooth signal sampled fast
    contributes little. Returns (k,) in the unit of y (NaN for unmeasured columns).
    """
    y = np.asarray(y, dtype=float).reshape(len(t), -1)
    out = np.full(y.shape[1], np.nan)
    for j in range(y.shape[1]):
        c = y[:, j]
        c = c[np.isfinite(c)]
        if len(c) < 10:
            continue
        d2 = c[2:] - 2 * c[1:-1] + c[:-2]
        mad = np.median(np.abs(d2 - np.median(d2)))
        out[j] = 1.4826 * mad / math.sqrt(6.0)
    return out


def running_rms(e: np.ndarray, n: int) -> np.ndarray:
    """Centered running RMS of ``e`` (T,) over ``n`` samples (NaN ignored)."""
    e = np.asarray(e, dtype=float)
    good = np.isfinite(e)
    e2 = np.where(good, e * e, 0.0)
    k = np.ones(max(1, n))
    num = np.convolve(e2, k, mode="same")
    den = np.convolve(good.astype(float), k, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(num / np.maximum(den, 1e-12))


@dataclass
class SignalSet:
    """Measured and simulated signals of one experiment on the measurement time base.

    Attributes:
        name: experiment name (bag name).
        t: (T,) times [s] from the bag's first message.
        q_meas: (T, nq) measured configuration, NaN where not measured.
        q_sim: (T, nq) model output (after measurement effects) at the same times.
        names: nq joint names (CONTRACT section 2).
        t_u: (Tu,) pressure times [s]; U: (Tu, n_bellows) measured pressures [Pa].
        t_tip: (Tt,) tip times [s] or None; tip_meas, tip_sim: (Tt, 3) [m] or None.
        length: total rest length [m] (for tip % of length).
        lengths: (n_links,) rest lengths [m] (for bending angles).
        n_bellows_per_link: bellows per link (for heading periodicity).
    """

    name: str
    t: np.ndarray
    q_meas: np.ndarray
    q_sim: np.ndarray
    names: list[str]
    t_u: np.ndarray
    U: np.ndarray
    t_tip: np.ndarray | None = None
    tip_meas: np.ndarray | None = None
    tip_sim: np.ndarray | None = None
    length: float = 1.0
    lengths: np.ndarray = field(default_factory=lambda: np.ones(1))
    n_bellows_per_link: tuple[int, ...] = (3,)

    @property
    def measured(self) -> np.ndarray:
        """(nq,) bool: joints with at least a few measured samples."""
        return np.isfinite(self.q_meas).sum(axis=0) >= 3

    def error(self) -> np.ndarray:
        """(T, nq) measured minus simulated (NaN where not measured)."""
        return self.q_meas - self.q_sim


def signal_scales(q_meas: np.ndarray, floor: float = 1e-9) -> np.ndarray:
    """(nq,) standard deviation of each measured signal (NaN-aware), floored; NaN columns get 1."""
    out = np.ones(q_meas.shape[1])
    for j in range(q_meas.shape[1]):
        c = q_meas[:, j]
        c = c[np.isfinite(c)]
        if len(c) >= 3:
            out[j] = max(float(np.std(c)), floor)
    return out


def normalized_error(s: SignalSet, scales: np.ndarray) -> np.ndarray:
    """(T,) RMS over measured joints of the normalized error at each sample."""
    e = s.error()[:, s.measured] / scales[s.measured]
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.nanmean(e * e, axis=1))


def pressure_rate(t_u: np.ndarray, U: np.ndarray) -> np.ndarray:
    """(Tu,) norm of the smoothed pressure rate [Pa/s]."""
    if len(t_u) < 5:
        return np.zeros(len(t_u))
    d = smooth_derivative(t_u, U, window_s=0.25)
    return np.linalg.norm(np.nan_to_num(d), axis=1)


def pressure_steps(
    t_u: np.ndarray, U: np.ndarray, min_jump_frac: float = 0.08, min_sep_s: float = 0.5
) -> list[float]:
    """Times [s] of pressure steps: a change of at least ``min_jump_frac`` of the pressure range
    within 0.1 s, following a calm period (one time per step, separated by ``min_sep_s``)."""
    if len(t_u) < 5:
        return []
    rng = float(np.nanmax(U) - np.nanmin(U))
    if rng <= 0:
        return []
    dt = sample_interval(t_u)
    k = max(1, int(round(0.1 / dt)))
    jump = np.max(np.abs(U[k:] - U[:-k]), axis=1)
    cand = np.where(jump > min_jump_frac * rng)[0]
    steps: list[float] = []
    # a step is abrupt: the change within 0.1 s is most of the change within 0.5 s
    k5 = max(k + 1, int(round(0.5 / dt)))
    for i in cand:
        ts = float(t_u[i])
        if steps and ts - steps[-1] < min_sep_s:
            continue
        j5 = min(len(t_u) - 1, i + k5)
        big = float(np.max(np.abs(U[j5] - U[i])))
        if jump[i] >= 0.6 * big:
            steps.append(ts)
    return steps


def time_since_step(t: np.ndarray, steps: Sequence[float]) -> np.ndarray:
    """(T,) time since the last pressure step [s] (inf before the first)."""
    out = np.full(len(t), np.inf)
    st = np.asarray(sorted(steps))
    if len(st) == 0:
        return out
    idx = np.searchsorted(st, t, side="right") - 1
    ok = idx >= 0
    out[ok] = t[ok] - st[idx[ok]]
    return out


def bending_angles(q_meas: np.ndarray, q_sim: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(T, n_links) bending angle beta = |kappa| L (1 + eps) [rad] (CONTRACT section 1).

    Uses the measured joints where available, else the simulated ones.
    """
    q = np.where(np.isfinite(q_meas), q_meas, q_sim)
    n_links = q.shape[1] // 3
    out = np.empty((q.shape[0], n_links))
    for i in range(n_links):
        eps, kx, ky = q[:, 3 * i], q[:, 3 * i + 1], q[:, 3 * i + 2]
        out[:, i] = np.hypot(kx, ky) * float(lengths[i]) * (1.0 + eps)
    return out


def headings(q_meas: np.ndarray, q_sim: np.ndarray) -> np.ndarray:
    """(T, n_links) heading phi = atan2(kappa_y, kappa_x) [rad]."""
    q = np.where(np.isfinite(q_meas), q_meas, q_sim)
    n_links = q.shape[1] // 3
    return np.stack([np.arctan2(q[:, 3 * i + 2], q[:, 3 * i + 1]) for i in range(n_links)], axis=1)


JOINT_UNITS = {"elongation": "", "curvature_x": "1/m", "curvature_y": "1/m"}


def joint_units(names: Sequence[str]) -> dict[str, str]:
    """Unit of each joint name (CONTRACT section 1)."""
    return {n: JOINT_UNITS.get(n.split("_", 1)[1], "") for n in names}
