"""Where and how a model fails, and which physical effect it most likely lacks.

Pure numpy/scipy: every function takes arrays (measured and simulated signals on the same
time base) and returns plain data (dicts, lists, dataclasses) that the tools print, write as
JSON (CONTRACT section 6) or draw.

Conventions: times ``t`` (T,) in seconds from the bag's first message; configurations
``q`` (T, nq) link by link (eps, kappa_x, kappa_y) with NaN where a joint is not measured;
pressures (T, n_bellows) in Pa. "Normalized error" of a signal is its error divided by the
measured signal's standard deviation, so that ``nrmse`` (CONTRACT section 6) is the mean over
measured signals of the RMS of the normalized error.

The three layers:

* :func:`compute_metrics` - q_rms per measured joint, tip RMS [mm] and [% of length], nrmse.
* :func:`failure_windows`, :func:`regime_analysis` - when the error is large, and what it
  grows with, in plain words.
* :func:`rank_candidates` - every effect of the registry the model lacks is added, fitted on
  training data (time split or leave-one-bag-out) and scored on held-out data, with a
  significance verdict that accounts for the extra parameters.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy import stats
from scipy.signal import savgol_filter

# ----------------------------------------------------------------------------------------------
# small signal helpers
# ----------------------------------------------------------------------------------------------


def _dt(t: np.ndarray) -> float:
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
    dt = _dt(t)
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


# ----------------------------------------------------------------------------------------------
# metrics (CONTRACT section 6)
# ----------------------------------------------------------------------------------------------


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


def compute_metrics(sets: Sequence[SignalSet], scales: np.ndarray | None = None) -> dict[str, Any]:
    """CONTRACT section 6 metrics pooled over experiments.

    Args:
        sets: one or more experiments of the same robot.
        scales: optional (nq,) signal standard deviations to normalize with (default: std of
            the measured signals pooled over ``sets``).

    Returns:
        ``{"q_rms": {joint: rms}, "tip_rms_mm": float|None, "tip_rms_percent": float|None,
        "nrmse": float, "nrmse_per_joint": {joint: value}}``; q_rms in the joint's own unit.
    """
    names = sets[0].names
    nq = len(names)
    e_all = np.concatenate([s.error() for s in sets], axis=0)
    m_all = np.concatenate([s.q_meas for s in sets], axis=0)
    if scales is None:
        scales = signal_scales(m_all)
    q_rms: dict[str, float] = {}
    per: dict[str, float] = {}
    for j in range(nq):
        ej = e_all[:, j]
        ej = ej[np.isfinite(ej)]
        if len(ej) < 3:
            continue
        r = float(np.sqrt(np.mean(ej * ej)))
        q_rms[names[j]] = r
        per[names[j]] = r / float(scales[j])
    nrmse = float(np.mean(list(per.values()))) if per else float("nan")
    tip_rms_mm = None
    tip_pct = None
    tips = [(s.tip_meas, s.tip_sim) for s in sets if s.tip_meas is not None and s.tip_sim is not None]
    if tips:
        d = np.concatenate([np.linalg.norm(a - b, axis=1) for a, b in tips])
        d = d[np.isfinite(d)]
        if len(d):
            tip_rms = float(np.sqrt(np.mean(d * d)))
            tip_rms_mm = 1000.0 * tip_rms
            tip_pct = 100.0 * tip_rms / float(sets[0].length)
    return {
        "q_rms": q_rms,
        "tip_rms_mm": tip_rms_mm,
        "tip_rms_percent": tip_pct,
        "nrmse": nrmse,
        "nrmse_per_joint": per,
    }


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


# ----------------------------------------------------------------------------------------------
# failure windows
# ----------------------------------------------------------------------------------------------


def failure_windows(
    s: SignalSet,
    scales: np.ndarray,
    window_s: float = 1.0,
    factor: float = 1.5,
    min_len_s: float = 0.3,
    merge_gap_s: float = 0.5,
    max_windows: int = 8,
    unit: Mapping[str, str] | None = None,
) -> list[dict[str, Any]]:
    """Time windows where the error is large, merged, with the signals concerned and a note.

    A sample is "failing" where the running RMS (over ``window_s``) of the normalized error
    exceeds ``factor`` times its overall RMS and also three times the normalized measurement
    noise (so that a model that only misses the noise has no failure windows). Windows closer
    than ``merge_gap_s`` are merged, shorter than ``min_len_s`` dropped; the ``max_windows``
    worst (by integrated excess error) are kept, returned in time order.

    Returns a list of ``{"t_start", "t_end", "signals", "note", "experiment", "severity"}``
    with times in seconds from the bag's first message.
    """
    unit = unit or {}
    t = s.t
    n = max(3, int(round(window_s / _dt(t))))
    meas = np.where(s.measured)[0]
    if len(meas) == 0 or len(t) < 5:
        return []
    e = s.error()
    en = e[:, meas] / scales[meas]
    noise = noise_std(t, s.q_meas[:, meas]) / scales[meas]
    per_rr = np.stack([running_rms(en[:, k], n) for k in range(len(meas))], axis=1)
    tot = np.sqrt(np.nanmean(per_rr**2, axis=1))
    overall = float(np.sqrt(np.nanmean(en**2)))
    noise_level = float(np.sqrt(np.nanmean(np.nan_to_num(noise) ** 2)))
    thr = max(factor * overall, 3.0 * noise_level)
    bad = tot > thr
    windows = _runs(t, bad, merge_gap_s, min_len_s)
    scored = []
    for a, b in windows:
        sel = (t >= a) & (t <= b)
        sev = float(np.nansum(np.maximum(tot[sel] - thr, 0.0)) * _dt(t))
        sigs = []
        parts = []
        for k, j in enumerate(meas):
            rr = per_rr[sel, k]
            thr_k = max(
                factor * float(np.sqrt(np.nanmean(en[:, k] ** 2))), 3.0 * float(np.nan_to_num(noise[k]))
            )
            if np.nanmax(rr) > thr_k:
                sigs.append(s.names[j])
                ej = e[sel, j]
                mean = float(np.nanmean(ej))
                peak_i = int(np.nanargmax(np.abs(ej)))
                u_ = unit.get(s.names[j], "")
                word = "measurement above model" if mean > 0 else "measurement below model"
                parts.append(
                    f"{s.names[j]}: {word} by {abs(mean):.3g} {u_} on average, "
                    f"peak error {abs(ej[peak_i]):.3g} {u_} at t={t[sel][peak_i]:.1f} s".replace("  ", " ")
                )
        if not sigs:
            k = int(np.nanargmax(np.nanmax(per_rr[sel], axis=0)))
            sigs = [s.names[meas[k]]]
        ctx = _window_context(s, a, b)
        note = "; ".join(parts) if parts else "error above the threshold"
        if ctx:
            note += f" ({ctx})"
        scored.append(
            {
                "t_start": round(float(a), 3),
                "t_end": round(float(b), 3),
                "signals": sigs,
                "note": note,
                "experiment": s.name,
                "severity": sev,
            }
        )
    scored.sort(key=lambda w: -w["severity"])
    keep = sorted(scored[:max_windows], key=lambda w: w["t_start"])
    return keep


def _runs(t: np.ndarray, bad: np.ndarray, merge_gap_s: float, min_len_s: float) -> list[tuple[float, float]]:
    """Intervals [t_a, t_b] of consecutive True samples, merged over gaps and length-filtered."""
    runs: list[list[float]] = []
    i = 0
    n = len(bad)
    while i < n:
        if bad[i]:
            j = i
            while j + 1 < n and bad[j + 1]:
                j += 1
            runs.append([float(t[i]), float(t[j])])
            i = j + 1
        else:
            i += 1
    merged: list[list[float]] = []
    for r in runs:
        if merged and r[0] - merged[-1][1] <= merge_gap_s:
            merged[-1][1] = r[1]
        else:
            merged.append(r)
    return [(a, b) for a, b in merged if b - a >= min_len_s]


def _window_context(s: SignalSet, a: float, b: float) -> str:
    """Plain words on what the robot did in [a, b]: pressure step, large bending, moving."""
    words = []
    steps = pressure_steps(s.t_u, s.U)
    if any(a - 0.5 <= ts <= b for ts in steps):
        words.append("after a pressure step")
    sel = (s.t >= a) & (s.t <= b)
    beta = bending_angles(s.q_meas, s.q_sim, s.lengths)
    if beta.size and np.any(sel):
        bmax = float(np.nanmax(beta[sel]))
        bq = float(np.nanpercentile(beta, 75))
        if bmax > bq:
            words.append(f"bending up to {bmax:.2f} rad")
    pr = pressure_rate(s.t_u, s.U)
    if len(s.t_u) > 3:
        su = (s.t_u >= a) & (s.t_u <= b)
        if np.any(su) and float(np.max(s.U[su])) < 1e-3 * max(1.0, float(np.max(np.abs(s.U)))) + 50.0:
            words.append("pressures near zero (free motion)")
        elif np.any(su) and float(np.mean(pr[su])) > 2.0 * float(np.mean(pr)):
            words.append("fast pressure change")
    return ", ".join(words)


# ----------------------------------------------------------------------------------------------
# regime variables
# ----------------------------------------------------------------------------------------------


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
    dt = _dt(t_u)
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


# ----------------------------------------------------------------------------------------------
# regime analysis -> plain-word findings
# ----------------------------------------------------------------------------------------------


@dataclass
class Regime:
    """Error against one regime variable: bin centres, RMS normalized error per bin, a finding."""

    key: str
    label: str
    unit: str
    centers: list[float]
    err: list[float]
    counts: list[int]
    rho: float
    finding: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "label": self.label,
            "unit": self.unit,
            "centers": self.centers,
            "error": self.err,
            "counts": self.counts,
            "spearman": self.rho,
            "finding": self.finding,
        }


def _binned(
    x: np.ndarray, e2: np.ndarray, n_bins: int = 8, edges: np.ndarray | None = None
) -> tuple[list[float], list[float], list[int], np.ndarray]:
    good = np.isfinite(x) & np.isfinite(e2)
    x, e2 = x[good], e2[good]
    if len(x) < 2 * n_bins:
        return [], [], [], np.array([])
    if edges is None:
        edges = np.unique(np.quantile(x, np.linspace(0, 1, n_bins + 1)))
    if len(edges) < 3:
        return [], [], [], np.array([])
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    centers, err, counts = [], [], []
    for b in range(len(edges) - 1):
        sel = idx == b
        if sel.sum() < 5:
            continue
        centers.append(float(np.median(x[sel])))
        err.append(float(np.sqrt(np.mean(e2[sel]))))
        counts.append(int(sel.sum()))
    return centers, err, counts, edges


def _growth_finding(
    label: str, unit: str, centers: list[float], err: list[float], rho: float, fmt: str = "{:.2g}"
) -> str | None:
    """ "the error grows with X above V" when the upper bins are clearly worse than the lower ones."""
    if len(err) < 3 or abs(rho) < 0.25:
        return None
    e = np.asarray(err)
    c = np.asarray(centers)
    low = float(np.median(e[: max(1, len(e) // 3)]))
    high = float(np.median(e[-max(1, len(e) // 3) :]))
    if rho > 0 and high > 1.6 * low:
        above = np.where(e > 1.5 * low)[0]
        # first bin from which on the error stays high
        start = None
        for i in above:
            if np.all(e[i:] > 1.3 * low):
                start = i
                break
        v = c[start] if start is not None else c[len(c) // 2]
        return (
            f"the error grows with {label} above {fmt.format(v)} {unit}".rstrip()
            + f" ({high / max(low, 1e-12):.1f}x larger than at small {label})"
        )
    if rho < 0 and low > 1.6 * high:
        ratio = low / max(high, 1e-12)
        return f"the error is largest at small {label} ({ratio:.1f}x larger than at large {label})"
    return None


def regime_analysis(
    sets: Sequence[SignalSet], scales: np.ndarray, unit: Mapping[str, str] | None = None
) -> tuple[list[Regime], list[str]]:
    """How the error grows with the operating regime, plus specific signatures, in plain words.

    Regimes (pooled over experiments): bending angle and heading per link, elongation, speed
    |qd| (normalized), time since a pressure step, pressure rate, at rest vs moving.
    Signatures: constant offsets, rotation of the measured curvature vector, a time lag
    between model and measurement, creep after pressure steps, amplitude too large/small at
    large bending.

    Returns (regimes, findings): findings are sentences, most telling first.
    """
    unit = unit or {}
    regimes: list[Regime] = []
    findings: list[tuple[float, str]] = []
    names = sets[0].names
    nq = len(names)
    n_links = nq // 3

    cols: dict[str, list[np.ndarray]] = {}
    e2s = []
    for s in sets:
        en = normalized_error(s, scales)
        e2s.append(en**2)
        beta = bending_angles(s.q_meas, s.q_sim, s.lengths)
        head = headings(s.q_meas, s.q_sim)
        q = np.where(np.isfinite(s.q_meas), s.q_meas, s.q_sim)
        qd = smooth_derivative(s.t, q, window_s=0.3)
        speed = np.sqrt(np.nanmean((np.nan_to_num(qd) / scales) ** 2, axis=1))
        steps = pressure_steps(s.t_u, s.U)
        tss = time_since_step(s.t, steps)
        pr = np.interp(s.t, s.t_u, pressure_rate(s.t_u, s.U)) if len(s.t_u) > 1 else np.zeros(len(s.t))
        for i in range(n_links):
            cols.setdefault(f"beta{i}", []).append(beta[:, i])
            cols.setdefault(f"phi{i}", []).append(head[:, i])
            cols.setdefault(f"eps{i}", []).append(q[:, 3 * i])
        cols.setdefault("speed", []).append(speed)
        cols.setdefault("tss", []).append(tss)
        cols.setdefault("prate", []).append(pr)
    e2 = np.concatenate(e2s)
    X = {k: np.concatenate(v) for k, v in cols.items()}
    sub = slice(None, None, max(1, len(e2) // 20000))

    def spearman(x: np.ndarray) -> float:
        g = np.isfinite(x) & np.isfinite(e2)
        if g.sum() < 20 or np.std(x[g]) == 0:
            return 0.0
        r = stats.spearmanr(x[g][sub], e2[g][sub]).statistic
        return float(r) if np.isfinite(r) else 0.0

    for i in range(n_links):
        L = f"link{i + 1}"
        x = X[f"beta{i}"]
        c, e, n, _ = _binned(x, e2)
        rho = spearman(x)
        f = _growth_finding(f"{L} bending angle", "rad", c, e, rho)
        regimes.append(Regime(f"bending_angle_{L}", f"{L} bending angle", "rad", c, e, n, rho, f))
        if f:
            findings.append((abs(rho) + 0.2, f))
        # heading: circular, test the m-periodic modulation
        ph = X[f"phi{i}"]
        edges = np.linspace(-math.pi, math.pi, 13)
        c, e, n, _ = _binned(ph, e2, edges=edges)
        m = sets[0].n_bellows_per_link[i] if i < len(sets[0].n_bellows_per_link) else 3
        big = x > np.nanpercentile(x, 50) if np.any(np.isfinite(x)) else np.ones(len(x), bool)
        fh = None
        rho_h = 0.0
        g = np.isfinite(ph) & np.isfinite(e2) & big
        if g.sum() > 50 and len(e) >= 6:
            A = np.stack([np.ones(g.sum()), np.cos(m * ph[g]), np.sin(m * ph[g])], axis=1)
            coef, *_ = np.linalg.lstsq(A, e2[g], rcond=None)
            amp = float(np.hypot(coef[1], coef[2]))
            rho_h = amp / max(float(coef[0]), 1e-12)
            if rho_h > 0.5:
                peak = math.degrees(math.atan2(coef[2], coef[1]) / m)
                fh = (
                    f"the error depends on the {L} heading with a period of {360 // m} deg "
                    "(the bellow spacing): "
                    f"largest near {peak % (360 / m):.0f} deg + k*{360 // m} deg, at large bending"
                )
                findings.append((rho_h, fh))
        regimes.append(Regime(f"heading_{L}", f"{L} heading", "rad", c, e, n, rho_h, fh))
        xe = X[f"eps{i}"]
        if np.nanstd(xe) > 1e-6:
            c, e, n, _ = _binned(xe, e2)
            rho = spearman(xe)
            f = _growth_finding(f"{L} elongation", "", c, e, rho, fmt="{:.3g}")
            regimes.append(Regime(f"elongation_{L}", f"{L} elongation", "-", c, e, n, rho, f))
            if f:
                findings.append((abs(rho), f))
    x = X["speed"]
    c, e, n, _ = _binned(x, e2)
    rho = spearman(x)
    f = _growth_finding("speed", "signal std/s", c, e, rho)
    regimes.append(Regime("speed", "speed |qd| (normalized)", "1/s", c, e, n, rho, f))
    if f:
        findings.append((abs(rho), f))
    # at rest vs moving
    thr = np.nanpercentile(x, 30) * 1.5 if np.any(np.isfinite(x)) else 0.0
    rest = x <= thr
    if rest.sum() > 20 and (~rest).sum() > 20:
        er, em = float(np.sqrt(np.mean(e2[rest]))), float(np.sqrt(np.mean(e2[~rest])))
        regimes.append(
            Regime(
                "rest_vs_moving",
                "at rest / moving",
                "",
                [0.0, 1.0],
                [er, em],
                [int(rest.sum()), int((~rest).sum())],
                0.0,
                None,
            )
        )
        if er > 1.5 * em:
            findings.append(
                (
                    0.5,
                    f"the error is larger at rest than while moving ({er / em:.1f}x): "
                    "a static error (offset, stiffness or gain)",
                )
            )
        elif em > 2.0 * er:
            findings.append(
                (
                    0.5,
                    f"the error is larger while moving than at rest ({em / er:.1f}x): "
                    "a dynamic error (damping, inertia, lag)",
                )
            )
    # time since step
    x = X["tss"]
    finite = np.isfinite(x)
    if finite.sum() > 50:
        edges = np.array([0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 1e9])
        c, e, n, _ = _binned(np.where(finite, x, np.nan), e2, edges=edges)
        rho = spearman(np.where(finite, x, np.nan))
        regimes.append(Regime("time_since_step", "time since a pressure step", "s", c, e, n, rho, None))
    x = X["prate"]
    c, e, n, _ = _binned(x, e2)
    rho = spearman(x)
    f = _growth_finding("pressure rate", "Pa/s", c, e, rho)
    regimes.append(Regime("pressure_rate", "pressure rate", "Pa/s", c, e, n, rho, f))
    if f:
        findings.append((abs(rho), f))

    for score, sentence in signature_findings(sets, scales, unit):
        findings.append((score, sentence))
    findings.sort(key=lambda p: -p[0])
    out: list[str] = []
    for _, sentence in findings:
        if sentence not in out:
            out.append(sentence)
    return regimes, out


def signature_findings(
    sets: Sequence[SignalSet], scales: np.ndarray, unit: Mapping[str, str]
) -> list[tuple[float, str]]:
    """Specific error signatures: offset, rotation, lag, creep after steps, amplitude at large bending.

    Returns (score, sentence) pairs; score ~ fraction of the error the signature explains.
    """
    out: list[tuple[float, str]] = []
    names = sets[0].names
    nq = len(names)
    e = np.concatenate([s.error() for s in sets])
    qm = np.concatenate([s.q_meas for s in sets])
    qs = np.concatenate([s.q_sim for s in sets])
    # offsets
    for j in range(nq):
        ej = e[:, j]
        ej = ej[np.isfinite(ej)]
        if len(ej) < 30:
            continue
        mean, rms = float(np.mean(ej)), float(np.sqrt(np.mean(ej**2)))
        n_eff = max(2.0, len(ej) / 50.0)
        sem = float(np.std(ej)) / math.sqrt(n_eff)
        if rms > 0 and abs(mean) > 0.5 * rms and abs(mean) > 3 * sem:
            out.append(
                (
                    (mean / rms) ** 2,
                    f"a constant offset of {mean:.3g} {unit.get(names[j], '')} in "
                    f"{names[j]} (measured minus model; "
                    f"{100 * (mean / rms) ** 2:.0f}% of its squared error)".replace("  ", " "),
                )
            )
    # rotation of the curvature vector, per link
    for i in range(nq // 3):
        jx, jy = 3 * i + 1, 3 * i + 2
        g = np.isfinite(qm[:, jx]) & np.isfinite(qm[:, jy])
        if g.sum() < 50:
            continue
        mx, my, sx, sy = qm[g, jx], qm[g, jy], qs[g, jx], qs[g, jy]
        mx, my = mx - np.mean(mx - sx), my - np.mean(my - sy)  # offsets are reported separately
        ang = math.atan2(float(np.sum(sx * my - sy * mx)), float(np.sum(sx * mx + sy * my)))
        rx = math.cos(ang) * sx - math.sin(ang) * sy
        ry = math.sin(ang) * sx + math.cos(ang) * sy
        before = float(np.sum((mx - sx) ** 2 + (my - sy) ** 2))
        after = float(np.sum((mx - rx) ** 2 + (my - ry) ** 2))
        if before > 0 and abs(ang) > math.radians(2) and after < 0.7 * before:
            out.append(
                (
                    1 - after / before,
                    f"the measured curvature vector of link{i + 1} is rotated by {math.degrees(ang):.1f} deg "
                    f"about z relative to the model (rotating the model would remove "
                    f"{100 * (1 - after / before):.0f}% of the curvature error): sensor axes misaligned?",
                )
            )
    # bending direction vs the direction the pressures push (catches rotated axes even when the
    # fitted model hardly bends)
    from types import SimpleNamespace

    pseudo = [SimpleNamespace(t=s.t, q=s.q_meas, t_u=s.t_u, U=s.U) for s in sets if len(s.t_u) > 10]
    if pseudo and np.nanmax(np.abs(np.concatenate([p.U for p in pseudo]))) > 0:
        from .description import LinkDescription, RobotDescription

        n_links = nq // 3
        links = tuple(
            LinkDescription(
                length=float(sets[0].lengths[i]),
                mass=1.0,
                radius=1.0,
                bellows=int(sets[0].n_bellows_per_link[i]),
            )
            for i in range(n_links)
        )
        desc = RobotDescription(name="x", gravity=(0.0, 0.0, 0.0), links=links)
        for i in range(n_links):
            ang, gain, frac = actuation_rotation(pseudo, desc, i)
            if frac > 0.5 and abs(ang) > math.radians(20):
                out.append(
                    (
                        frac,
                        f"the measured bending of link{i + 1} is rotated by {math.degrees(ang):.0f} deg "
                        f"about z from the direction the pressures push it (a rotated static gain explains "
                        f"{100 * frac:.0f}% of the curvature variance): bellow numbering or sensor axes "
                        "differ from the contract (sensor_misalignment)",
                    )
                )
    # time lag (per experiment, pooled): shift the simulation
    lags = []
    gains = []
    for s in sets:
        meas = np.where(s.measured)[0]
        if len(meas) == 0 or len(s.t) < 50:
            continue
        dt = _dt(s.t)
        best = (0.0, None)
        m = s.q_meas[:, meas] / scales[meas]
        sm = s.q_sim[:, meas] / scales[meas]
        base = float(np.nanmean((m - sm) ** 2))
        kmax = int(round(0.4 / dt))
        step = max(1, kmax // 40)
        for k in range(-kmax, kmax + 1, step):
            if k == 0:
                continue
            if k > 0:
                val = float(np.nanmean((m[k:] - sm[:-k]) ** 2))
            else:
                val = float(np.nanmean((m[:k] - sm[-k:]) ** 2))
            if best[1] is None or val < best[1]:
                best = (k * dt, val)
        if best[1] is not None and base > 0:
            lags.append((best[0], 1 - best[1] / base, len(s.t)))
        # amplitude at large bending
        beta = bending_angles(s.q_meas, s.q_sim, s.lengths)
        big = beta[:, 0] > np.nanpercentile(beta[:, 0], 75)
        for j in meas:
            if j % 3 == 0:
                continue
            mm, ss = s.q_meas[big, j], s.q_sim[big, j]
            g = np.isfinite(mm) & np.isfinite(ss)
            if g.sum() > 20 and float(np.sum(ss[g] ** 2)) > 0.01 * float(np.sum(mm[g] ** 2)):
                gains.append(float(np.sum(mm[g] * ss[g]) / np.sum(ss[g] ** 2)))
    if lags:
        w = np.array([n for *_, n in lags], float)
        lag = float(np.average([a for a, *_ in lags], weights=w))
        gain = float(np.average([b for _, b, _ in lags], weights=w))
        if abs(lag) > 0.015 and gain > 0.3:
            who = "the measurement lags the model" if lag > 0 else "the model lags the measurement"
            out.append(
                (
                    gain,
                    f"{who} by ~{1000 * abs(lag):.0f} ms (shifting removes {100 * gain:.0f}% of the "
                    "squared error)",
                )
            )
    if gains:
        g = float(np.median(gains))
        if g < 0.85:
            out.append(
                (
                    1 - g,
                    f"at large bending the model bends too far: the measured curvature is {100 * g:.0f}% "
                    "of the simulated one (the robot stiffens at large deformation?)",
                )
            )
        elif g > 1.15:
            out.append(
                (
                    g - 1,
                    f"at large bending the model bends too little: the measured curvature is "
                    f"{100 * g:.0f}% of the simulated one",
                )
            )
    # creep after steps: the measurement keeps moving during holds while the model has settled
    creep = _creep_after_steps(sets, scales)
    if creep is not None:
        out.append(creep)
    return out


def _creep_after_steps(sets: Sequence[SignalSet], scales: np.ndarray) -> tuple[float, str] | None:
    """Detect slow drift of the error after pressure steps (holds of >= 2 s)."""
    profiles = []
    drift_n: list[float] = []
    drift_raw: list[float] = []
    for s in sets:
        steps = pressure_steps(s.t_u, s.U)
        meas = np.where(s.measured)[0]
        if not steps or len(meas) == 0:
            continue
        e = s.error()[:, meas] / scales[meas]
        noise = np.nan_to_num(noise_std(s.t, s.q_meas[:, meas]) / scales[meas])
        bounds = list(steps) + [float(s.t[-1])]
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            if b - a < 2.0:
                continue
            sel = (s.t >= a + 0.3) & (s.t < b)
            if sel.sum() < 20:
                continue
            su = (s.t_u >= a + 0.3) & (s.t_u < b)
            rng_u = float(np.nanmax(s.U) - np.nanmin(s.U)) or 1.0
            if su.sum() < 5 or float(np.max(np.ptp(s.U[su], axis=0))) > 0.05 * rng_u + 600.0:
                continue  # not a hold: the pressures keep changing
            tt = s.t[sel] - a
            ee = e[sel]
            # error relative to its end value, signed per signal so that it starts positive
            end = np.nanmean(ee[-max(3, len(ee) // 10) :], axis=0)
            d = ee - end
            sign = np.sign(np.nan_to_num(np.nanmean(d[: max(3, len(d) // 10)], axis=0)))
            d = d * sign
            start_amp = np.nanmean(d[: max(3, len(d) // 10)], axis=0)
            k_avg = max(3, len(d) // 10)
            # drift in units of the noise of a k_avg-sample mean, and in units of the per-sample noise
            drift_n.append(float(np.nanmax(start_amp / np.maximum(noise, 1e-9) * math.sqrt(k_avg))))
            drift_raw.append(float(np.nanmax(start_amp / np.maximum(noise, 1e-9))))
            profiles.append((tt, np.nanmax(d, axis=1) if d.ndim > 1 else d))
    if len(profiles) < 2:
        return None
    if float(np.median(drift_n)) < 5.0 or float(np.median(drift_raw)) < 1.0:
        return None
    grid = np.linspace(0.3, 6.0, 58)
    stack = []
    for tt, d in profiles:
        v = np.interp(grid, tt, d, right=np.nan)
        stack.append(v)
    with warnings.catch_warnings():  # grid points past every profile's end are all-NaN columns
        warnings.simplefilter("ignore", RuntimeWarning)
        prof = np.nanmedian(np.array(stack), axis=0)
    if not np.isfinite(prof[0]) or prof[0] <= 0:
        return None
    below = np.where(prof < prof[0] / math.e)[0]
    tau = float(grid[below[0]]) if len(below) else float(grid[np.isfinite(prof)][-1])
    return (
        0.6,
        f"after each pressure step the measurement keeps creeping for ~{tau:.1f} s while the model has "
        f"settled (drift {np.median(drift_raw):.1f}x the per-sample noise)",
    )


# ----------------------------------------------------------------------------------------------
# candidate ranking: significance of an added effect
# ----------------------------------------------------------------------------------------------


@dataclass
class CandidateResult:
    """One candidate effect refitted on training data and scored on held-out data."""

    effect: str
    error_reduction: float
    significant: bool
    nrmse_train: float
    nrmse_test: float
    n_params_added: int
    evidence: dict[str, Any]
    params: dict[str, Any] = field(default_factory=dict)
    replaces: list[str] = field(default_factory=list)
    error: str | None = None
    elapsed_s: float = 0.0

    def to_json(self, full: bool = True) -> dict[str, Any]:
        d: dict[str, Any] = {
            "effect": self.effect,
            "error_reduction": round(float(self.error_reduction), 4),
            "significant": bool(self.significant),
        }
        if full:
            d.update(
                {
                    "nrmse_train": self.nrmse_train,
                    "nrmse_heldout": self.nrmse_test,
                    "n_params_added": self.n_params_added,
                    "replaces": self.replaces,
                    "evidence": self.evidence,
                    "params": self.params,
                    "elapsed_s": round(float(self.elapsed_s), 2),
                }
            )
            if self.error:
                d["error"] = self.error
        return d


def significance(
    r0_train: np.ndarray,
    r1_train: np.ndarray,
    p0: int,
    p1: int,
    e0_test: np.ndarray,
    e1_test: np.ndarray,
    block: int,
    min_reduction: float = 0.05,
    alpha: float = 1e-3,
    t_min: float = 3.0,
) -> tuple[bool, dict[str, Any]]:
    """Verdict whether an added effect really lowers the error, accounting for its parameters.

    Three tests, all must pass:

    1. held-out error reduction (of the nrmse) of at least ``min_reduction``;
    2. held-out improvement beyond noise: the per-sample squared normalized error difference
       e0^2 - e1^2, averaged over blocks of ``block`` samples (to respect autocorrelation), has
       a t statistic above ``t_min``;
    3. training residuals: an F-test of the nested models with an effective sample size
       N_eff = N (1 - rho) / (1 + rho) (rho = lag-1 autocorrelation of the baseline residuals),
       p < ``alpha``; also reports the BIC difference with N_eff.

    Args:
        r0_train, r1_train: (N,) stacked normalized training residuals without / with the effect.
        p0, p1: number of fitted parameters without / with the effect.
        e0_test, e1_test: (M,) per-sample squared normalized held-out error without / with.
        block: samples per block for the held-out test.

    Returns (significant, evidence dict).
    """
    ev: dict[str, Any] = {}
    n = len(r0_train)
    rss0 = float(np.sum(r0_train**2))
    rss1 = float(np.sum(r1_train**2))
    r = r0_train - np.mean(r0_train)
    rho = float(np.sum(r[1:] * r[:-1]) / max(np.sum(r * r), 1e-300)) if n > 2 else 0.0
    rho = min(max(rho, 0.0), 0.995)
    n_eff = max(float(p1 + 2), n * (1 - rho) / (1 + rho))
    dp = max(1, p1 - p0)
    if rss1 > 0 and n_eff > p1 + 1:
        F = ((rss0 - rss1) / dp) / (rss1 / (n_eff - p1))
        p_val = float(stats.f.sf(F, dp, n_eff - p1)) if F > 0 else 1.0
    else:
        F, p_val = 0.0, 1.0
    dbic = float(n_eff * math.log(max(rss1, 1e-300) / max(rss0, 1e-300)) + dp * math.log(n_eff))
    ev.update(
        {
            "train_rss_ratio": rss1 / rss0 if rss0 > 0 else 1.0,
            "n_eff": n_eff,
            "residual_autocorr": rho,
            "F": float(F),
            "p_value": p_val,
            "delta_bic": dbic,
            "extra_params": dp,
        }
    )
    nrm0 = float(np.sqrt(np.mean(e0_test)))
    nrm1 = float(np.sqrt(np.mean(e1_test)))
    red = 1.0 - nrm1 / nrm0 if nrm0 > 0 else 0.0
    d = e0_test - e1_test
    nb = len(d) // max(1, block)
    if nb >= 3:
        db = d[: nb * block].reshape(nb, block).mean(axis=1)
        sd = float(np.std(db, ddof=1))
        t_stat = (
            float(np.mean(db) / (sd / math.sqrt(nb))) if sd > 0 else (math.inf if np.mean(db) > 0 else 0.0)
        )
    else:
        t_stat = 0.0
    ev.update({"heldout_reduction": red, "heldout_t": t_stat, "heldout_blocks": nb})
    ok = bool(red >= min_reduction and t_stat >= t_min and p_val < alpha and dbic < 0)
    reasons = []
    if red < min_reduction:
        reasons.append(f"held-out nrmse falls by {100 * red:.1f}% (< {100 * min_reduction:.0f}%)")
    if t_stat < t_min:
        reasons.append(f"held-out improvement not beyond noise (t={t_stat:.1f} < {t_min:g})")
    if p_val >= alpha:
        reasons.append(f"training F-test p={p_val:.2g} for {dp} extra parameter(s)")
    if dbic >= 0:
        reasons.append(f"BIC does not improve ({dbic:+.1f})")
    ev["verdict"] = "significant" if ok else "not significant: " + "; ".join(reasons)
    return ok, ev


ProgressFn = Callable[[str, float], None]


def _noop(_msg: str, _frac: float) -> None:
    pass


def now() -> float:
    """Monotonic time [s] (for elapsed figures)."""
    return time.perf_counter()


# ----------------------------------------------------------------------------------------------
# whole analysis of one model on experiments
# ----------------------------------------------------------------------------------------------


def signal_sets(
    model: Any, exps: Sequence[Any], f_s: float = 100.0, estimate_x0: bool = True
) -> list[SignalSet]:
    """Simulate ``model`` on each experiment (as soft-sim does) and pair with the measurements.

    Args:
        model: SoftModel.
        exps: ``identify.Experiment`` list.
        f_s: integrator rate [Hz].
        estimate_x0: start with the filtered measured velocity when an experiment starts moving
            (a bag that starts at rest is simulated from rest, exactly like soft-sim).
    """
    from .identify import simulate_experiment

    desc = model.description
    out = []
    for e in exps:
        qd0 = None
        if estimate_x0 and len(e.t) > 10:
            qd = smooth_derivative(e.t, e.q, window_s=min(0.1, e.duration / 10))
            qd0v = np.where(e.measured, np.nan_to_num(qd[0]), 0.0)
            sc = signal_scales(e.q)
            if np.any(np.abs(qd0v[e.measured]) / sc[e.measured] > 2.0):
                qd0 = qd0v
        y, tip = simulate_experiment(model, e, f_s=f_s, qd0=qd0)
        out.append(
            SignalSet(
                e.name,
                e.t,
                e.q,
                y,
                desc.joint_names(),
                e.t_u,
                e.U,
                e.t_tip,
                e.tip,
                tip,
                desc.total_length,
                np.array([lk.length for lk in desc.links]),
                tuple(lk.bellows for lk in desc.links),
            )
        )
    return out


JOINT_UNITS = {"elongation": "", "curvature_x": "1/m", "curvature_y": "1/m"}


def joint_units(names: Sequence[str]) -> dict[str, str]:
    """Unit of each joint name (CONTRACT section 1)."""
    return {n: JOINT_UNITS.get(n.split("_", 1)[1], "") for n in names}


def analyze(sets: Sequence[SignalSet]) -> dict[str, Any]:
    """Metrics, failure windows, regimes and findings of one model on experiments.

    Returns ``{"metrics", "failures", "regimes", "findings", "scales"}``.
    """
    scales = signal_scales(np.concatenate([s.q_meas for s in sets]))
    units = joint_units(sets[0].names)
    metrics = compute_metrics(sets, scales)
    fails: list[dict[str, Any]] = []
    for s in sets:
        fails += failure_windows(s, scales, unit=units)
    regimes, findings = regime_analysis(sets, scales, units)
    return {"metrics": metrics, "failures": fails, "regimes": regimes, "findings": findings, "scales": scales}


# ----------------------------------------------------------------------------------------------
# candidate ranking
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RankSettings:
    """Settings of :func:`rank_candidates`.

    Attributes:
        base_nfev, cand_nfev: output-error budget per parameter for the baseline refit and for
            each candidate's full refit (identify.FitSettings.max_nfev).
        pre_nfev: budget per parameter of the candidate-only pre-fit.
        f_s, out_hz: integrator rate and output-error sampling [Hz].
        n_workers: processes over which candidates are fitted.
        min_reduction, alpha, t_min: significance thresholds (see :func:`significance`).
        block_s: block length [s] of the held-out test.
        train_frac: time split fraction when there is a single experiment.
        n_refine: the best candidates (by training cost of the candidate-only fit) whose fit is
            refined with all parameters free.
        restart: refine the leaders also from the start values of ``model`` (candidate at its
            initial guess, equation error first) and keep the fit with the lower training cost.
        pre_f_s: integrator rate [Hz] of the candidate-only pre-fit (at most ``f_s``; None:
            ``f_s``). The pre-fit ranks the candidates (the leaders are refitted at ``f_s``), and
            every held-out score is simulated at ``f_s`` or the bag's rate; at 50 Hz the
            trapezoid costs half as much. Used only if it changes the refitted baseline's training
            cost (the sum of squared residuals) by at most ``pre_tol``; candidates fitted at it get
            their training residuals (F-test, training cost) recomputed at ``f_s``.
        pre_tol: see ``pre_f_s`` (fast steps or chirps of 10 Hz need the full rate).
        broyden: Broyden updates between finite-difference Jacobians in the refinements of the
            leaders (identify.FitSettings.broyden); their budget ``cand_nfev`` then buys more
            iterations.
        n_contest: besides the ``n_refine`` leaders, up to ``n_contest`` further candidates whose
            pre-fit is significant too are refined like the leaders: two effects that both
            explain the failure (creep and friction both leave slow after-effects) are told
            apart by their full refits, not by the pre-fits' training costs.
        suspect_p, n_suspect: besides the leaders, up to ``n_suspect`` candidates whose pre-fit
            the training data support (F-test p < ``suspect_p``) but that are not significant are
            refitted from the start values: the training data say the effect matters, the
            held-out check says its pre-fit does not help, the signature of a pre-fit stopped in a
            poor minimum (e.g. a tip mass collapsed to zero while the sag was absorbed elsewhere).
    """

    base_nfev: int = 10
    cand_nfev: int = 15
    pre_nfev: int = 5
    f_s: float = 100.0
    out_hz: float = 50.0
    n_workers: int = 2
    min_reduction: float = 0.05
    alpha: float = 1e-3
    t_min: float = 3.0
    block_s: float = 1.0
    train_frac: float = 0.6
    n_refine: int = 1
    restart: bool = True
    pre_f_s: float | None = 50.0
    pre_tol: float = 0.02
    broyden: int = 2
    suspect_p: float = 0.05
    n_suspect: int = 1
    n_contest: int = 1


def candidate_names(model: Any, registry: Mapping[str, Any] | None = None) -> list[str]:
    """Every registry effect the model lacks (effects it would replace count as lacking too)."""
    from .effects import REGISTRY
    from .identify import model_effects

    reg = registry or REGISTRY
    have = set(model_effects(model))
    return [n for n in reg if n not in have]


def split_train_test(exps: Sequence[Any], train_frac: float = 0.6) -> tuple[list[Any], list[Any], str]:
    """Leave-the-last-bag-out with several experiments, else a time split of each.

    Returns (train, test, description of the split).
    """
    from .identify import split_in_time

    if len(exps) >= 2:
        return (
            list(exps[:-1]),
            [exps[-1]],
            f"fitted on {', '.join(e.name for e in exps[:-1])}; held out {exps[-1].name}",
        )
    tr, te = split_in_time(exps, train_frac)
    return tr, te, f"time split: first {100 * train_frac:.0f}% of each bag fitted, the rest held out"


def heldout_errors(
    model: Any, exps: Sequence[Any], scales: np.ndarray, f_s: float
) -> tuple[np.ndarray, float]:
    """Per-sample squared normalized error (M,) on held-out experiments and their nrmse."""
    sets = signal_sets(model, exps, f_s=f_s)
    e2 = []
    for s in sets:
        en = s.error()[:, s.measured] / scales[s.measured]
        e2.append(np.nanmean(en * en, axis=1))
    met = compute_metrics(sets, scales)
    return np.concatenate(e2), float(met["nrmse"])


def _data_seed(base_model: Any, name: str, train: Sequence[Any], f_s: float) -> dict[str, Any] | None:
    """Data-based start values: sensor offsets = mean error, misalignment = LS rotation angle."""
    from .identify import seed_candidate

    params = seed_candidate(base_model, name)
    if name not in ("sensor_bias", "sensor_misalignment"):
        return params
    sets = signal_sets(base_model, train, f_s=f_s)
    e = np.concatenate([s.error() for s in sets])
    names = sets[0].names
    if name == "sensor_bias":
        off = {}
        for j, n in enumerate(names):
            col = e[:, j]
            col = col[np.isfinite(col)]
            if len(col) > 3:
                off[n] = float(np.mean(col))
        return {"offset": off}
    qm = np.concatenate([s.q_meas for s in sets])
    qs = np.concatenate([s.q_sim for s in sets])
    angles = []
    for i in range(len(names) // 3):
        jx, jy = 3 * i + 1, 3 * i + 2
        g = np.isfinite(qm[:, jx]) & np.isfinite(qm[:, jy])
        if g.sum() < 10:
            angles.append(0.0)
            continue
        mx, my, sx, sy = qm[g, jx], qm[g, jy], qs[g, jx], qs[g, jy]
        if float(np.sum(sx**2 + sy**2)) < 0.01 * float(np.sum(mx**2 + my**2)):
            # the model hardly bends (e.g. its gain collapsed because the axes are rotated):
            # compare with the direction the pressures push instead
            angles.append(actuation_rotation(train, base_model.description, i)[0])
            continue
        angles.append(math.atan2(float(np.sum(sx * my - sy * mx)), float(np.sum(sx * mx + sy * my))))
    return {"angle": angles}


def actuation_rotation(exps: Sequence[Any], desc: Any, link: int = 0) -> tuple[float, float, float]:
    """Rotation about z between the bending direction the pressures push (CONTRACT sec. 1 map) and
    the measured curvature vector of ``link``, by least squares on mean-free signals.

    Returns (angle [rad] measured relative to pushed, static gain [1/m per Pa], fraction of the
    curvature variance a rotated static gain explains).
    """
    lk = desc.links[link]
    off = sum(x.bellows for x in desc.links[:link])
    phi = lk.bellow_angles
    num = den = gain_num = gain_den = 0.0
    rows = []
    for e in exps:
        mx, my = e.q[:, 3 * link + 1], e.q[:, 3 * link + 2]
        g = np.isfinite(mx) & np.isfinite(my)
        if g.sum() < 20:
            continue
        U = np.stack([np.interp(e.t[g], e.t_u, e.U[:, off + k]) for k in range(lk.bellows)], axis=1)
        tx = -(U * np.cos(phi)).sum(axis=1)
        ty = (U * np.sin(phi)).sum(axis=1)
        rows.append((mx[g] - mx[g].mean(), my[g] - my[g].mean(), tx - tx.mean(), ty - ty.mean()))
    if not rows:
        return 0.0, 0.0, 0.0
    mx, my, tx, ty = (np.concatenate([r[k] for r in rows]) for k in range(4))
    num, den = float(np.sum(tx * my - ty * mx)), float(np.sum(tx * mx + ty * my))
    ang = math.atan2(num, den)
    c, s_ = math.cos(ang), math.sin(ang)
    rx, ry = c * tx - s_ * ty, s_ * tx + c * ty
    gain_num, gain_den = float(np.sum(rx * mx + ry * my)), float(np.sum(rx * rx + ry * ry))
    gain = gain_num / gain_den if gain_den > 0 else 0.0
    var = float(np.sum(mx**2 + my**2))
    res = float(np.sum((mx - gain * rx) ** 2 + (my - gain * ry) ** 2))
    return ang, gain, (1.0 - res / var) if var > 0 else 0.0


def reseed_collapsed_bending(model: Any, exps: Sequence[Any]) -> Any:
    """If a link's bending gain a_kappa collapsed (< 1 % of the geometric value), restart it at the
    geometric value and set k_b so that the static gain matches the data (rotation allowed)."""
    from .identify import model_effect_params, rebuild_params

    eff = model_effect_params(model)
    if "pneumatic_actuation" not in eff or "linear_elasticity" not in eff:
        return model
    desc = model.description
    changed = False
    pa = {k: list(v) for k, v in eff["pneumatic_actuation"].items()}
    le = {k: list(v) for k, v in eff["linear_elasticity"].items()}
    for i, lk in enumerate(desc.links):
        if float(pa["a_kappa"][i]) < 0.01 * lk.a_kappa_geometric:
            _, gain, frac = actuation_rotation(exps, desc, i)
            if gain <= 0 or frac < 0.3:
                continue
            pa["a_kappa"][i] = lk.a_kappa_geometric
            le["k_b"][i] = lk.a_kappa_geometric / (gain * lk.length**2)
            changed = True
    if not changed:
        return model
    eff["pneumatic_actuation"], eff["linear_elasticity"] = pa, le
    return rebuild_params(model, eff)


def model_spec(model: Any) -> tuple[Any, dict[str, Any], Any]:
    """Picklable recipe of a model: (description, effect parameters, spatial settings)."""
    from .identify import model_effect_params

    return (model.description, model_effect_params(model), model.spatial)


def model_from_spec(spec: tuple[Any, dict[str, Any], Any]) -> Any:
    """Inverse of :func:`model_spec`."""
    from .model import build_model

    return build_model(spec[0], spec[1], spec[2])


def _fit_candidate(args: tuple, n_workers: int = 1) -> dict[str, Any]:
    """Worker: add one candidate to the fitted baseline, fit it on train, score on test.

    ``stage`` "pre": only the candidate's parameters are fitted (baseline held); "full": all
    parameters, starting from ``start`` (the pre-fit's parameters).
    """
    (name, base_spec, train, test, scales_test, rs, base_train_res, p0, e0_test, stage, start) = args
    from .identify import FitSettings, fit, fit_residuals, model_effect_params, switched_off, with_effect

    t0 = time.perf_counter()
    try:
        base_model = model_from_spec(base_spec)
        typical: dict[str, float] = {}
        if stage == "restart":
            # second start of the refinement: the fitted baseline may have absorbed the effect
            # (e.g. a pressure lag taken up by a large damping), a local minimum that a fit
            # started from it does not leave. Restart from the caller's start values with the
            # candidate at its own initial guess; the equation-error stage re-estimates the
            # linear parameters with the candidate present.
            m0 = model_from_spec(start)
            m = with_effect(m0, name, _data_seed(m0, name, train, rs.f_s))
        elif start is not None:
            m = model_from_spec(start[0])
            typical = start[1]
        else:
            params, typical = switched_off(base_model, name, _data_seed(base_model, name, train, rs.f_s))
            m = with_effect(base_model, name, params)
            if name == "sensor_misalignment":
                m = reseed_collapsed_bending(m, train)
        fixed = ("viscoelastic_creep.a2",) if name == "viscoelastic_creep" else ()
        fixed_names = tuple(n for n in _param_names(m) if any(n.startswith(f) for f in fixed))
        if stage == "pre":
            best = fit(
                m,
                train,
                FitSettings(
                    f_s=min(rs.pre_f_s, rs.f_s) if rs.pre_f_s else rs.f_s,
                    out_hz=rs.out_hz,
                    max_nfev=rs.pre_nfev,
                    equation_error=False,
                    free_effects=(name,),
                    fixed=fixed_names,
                    typical=tuple(typical.items()),
                ),
            )
        else:
            best = fit(
                m,
                train,
                FitSettings(
                    f_s=rs.f_s,
                    out_hz=rs.out_hz,
                    max_nfev=rs.cand_nfev,
                    equation_error=stage == "restart",
                    fixed=fixed_names,
                    typical=tuple(typical.items()),
                    n_workers=n_workers,
                    broyden=rs.broyden,
                    # the pre-fit searched the start grid already; the restart searches it again
                    start_grid=stage == "restart",
                ),
            )
        e1_test, nr1 = heldout_errors(best.model, test, scales_test, rs.f_s)
        r1 = best.residuals
        train_cost = best.cost
        if stage == "pre" and rs.pre_f_s and rs.pre_f_s < rs.f_s:
            # fitted at the coarse rate: its training residuals at the full rate, like the
            # baseline's, for the F-test and for comparing training costs with the refinements
            r1 = fit_residuals(best.model, train, FitSettings(f_s=rs.f_s, out_hz=rs.out_hz), best.x0)
            train_cost = 0.5 * float(np.sum(r1**2))
        r0 = base_train_res
        if len(r1) != len(r0):
            n = min(len(r1), len(r0))
            r0, r1 = r0[:n], r1[:n]
        # parameters of the candidate model = baseline's + the candidate's - those of what it replaces
        n_cand = sum(1 for n in _param_names(best.model) if n.startswith(name + ".") and n not in fixed_names)
        n_gone = sum(1 for n in _param_names(base_model) if n.split(".")[0] not in best.model.effects)
        p1 = p0 + n_cand - n_gone
        n_block = max(3, int(round(rs.block_s * rs.out_hz)))
        ok, ev = significance(
            r0, r1, p0, p1 + 0, e0_test, e1_test, n_block, rs.min_reduction, rs.alpha, rs.t_min
        )
        red = ev["heldout_reduction"]
        ev["fit_warnings"] = best.warnings
        ev["simulations"] = int(best.n_sims)
        eff = model_effect_params(best.model)
        ev["stage"] = {
            "pre": "candidate parameters only",
            "full": "all parameters refitted",
            "restart": "all parameters refitted from the start values",
        }[stage]
        return {
            "effect": name,
            "error_reduction": red,
            "significant": ok,
            "nrmse_train": best.nrmse,
            "nrmse_test": nr1,
            "n_params_added": p1 - p0,
            "evidence": ev,
            "params": eff,
            "replaces": [r for r in model_effect_params(base_model) if r not in eff],
            "error": None,
            "elapsed_s": time.perf_counter() - t0,
            "train_cost": train_cost,
            "spec": (model_spec(best.model), typical),
        }
    except Exception as exc:  # noqa: BLE001 - one failing candidate must not stop the ranking
        return {
            "effect": name,
            "error_reduction": 0.0,
            "significant": False,
            "nrmse_train": float("nan"),
            "nrmse_test": float("nan"),
            "n_params_added": 0,
            "evidence": {"verdict": f"fit failed: {exc}"},
            "params": {},
            "replaces": [],
            "error": f"{type(exc).__name__}: {exc}",
            "elapsed_s": time.perf_counter() - t0,
        }


def _job_cost(job: tuple) -> float:
    """Rough relative cost of a candidate job: parameters x (20 on the Python path, else 1)."""
    name, base_spec, stage = job[0], job[1], job[-2]
    try:
        from . import fast
        from .identify import with_effect

        m = with_effect(model_from_spec(base_spec), name)
        slow = fast.pack(m) is None
        n_p = sum(int(np.asarray(e.theta()).size) for e in m.effects.values())
    except Exception:  # noqa: BLE001 - an estimate only
        slow, n_p = False, 1
    return (20.0 if slow else 1.0) * (n_p + 1) * (1.0 if stage == "pre" else 3.0)


def _run_jobs(
    jobs: list[tuple], n_workers: int, progress: ProgressFn, f0: float, df: float
) -> list[dict[str, Any]]:
    """Run candidate jobs on a process pool (or serially); results in job order."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    out: list[dict[str, Any]] = []
    if n_workers > 1 and len(jobs) > 1:
        # longest first (a candidate without a compiled fast path simulates many times slower),
        # so that the long jobs do not start last while the other workers are idle
        order = sorted(range(len(jobs)), key=lambda i: -_job_cost(jobs[i]))
        done: dict[int, dict[str, Any]] = {}
        with ProcessPoolExecutor(max_workers=min(n_workers, len(jobs))) as ex:
            futs = {ex.submit(_fit_candidate, jobs[i]): i for i in order}
            for fu in as_completed(futs):
                r = fu.result()
                done[futs[fu]] = r
                progress(f"candidate {r['effect']}", f0 + df * len(done) / len(jobs))
        out = [done[i] for i in range(len(jobs))]
    else:
        # a single job (the refined leader): its finite-difference Jacobian uses the processes instead
        for j in jobs:
            out.append(_fit_candidate(j, n_workers))
            progress(f"candidate {out[-1]['effect']}", f0 + df * len(out) / len(jobs))
    return out


def _param_names(model: Any) -> list[str]:
    from .identify import param_spec

    return param_spec(model).names


def rank_candidates(
    model: Any,
    exps: Sequence[Any],
    candidates: Sequence[str] | None = None,
    settings: RankSettings = RankSettings(),
    progress: ProgressFn = _noop,
    split: tuple[Sequence[Any], Sequence[Any]] | None = None,
) -> tuple[list[CandidateResult], dict[str, Any]]:
    """Rank the effects the model lacks by how much each lowers the held-out error.

    The model is first refitted on the training part (so that baseline and candidates are
    compared on equal terms); each candidate is then added (seeded from the fitted baseline and
    the data), fitted on the training part (its own parameters first, then all) and scored on
    the held-out part. See :func:`significance` for the verdict.

    Args:
        model: SoftModel (its parameters are the start values).
        exps: ``identify.Experiment`` list; with several, the last one is held out.
        candidates: effect names (default: :func:`candidate_names`).
        settings: :class:`RankSettings`.
        progress: progress(message, fraction).
        split: explicit (train, test) experiments instead of the default split of ``exps``.

    Returns (candidates sorted best first, info dict with the split, baseline figures, timing).
    """
    from .identify import FitSettings, fit

    t0 = time.perf_counter()
    names = list(candidates) if candidates is not None else candidate_names(model)
    if split is not None:
        train, test = list(split[0]), list(split[1])
        split_text = (
            f"fitted on {', '.join(e.name for e in train)}; held out {', '.join(e.name for e in test)}"
        )
    else:
        train, test, split_text = split_train_test(exps, settings.train_frac)
    scales_test = signal_scales(np.concatenate([e.q for e in test]))
    progress("refitting the model on the training part", 0.0)
    base = fit(
        model,
        train,
        FitSettings(
            f_s=settings.f_s,
            out_hz=settings.out_hz,
            max_nfev=settings.base_nfev,
            n_workers=settings.n_workers,
        ),
        progress=lambda m, f: progress(f"baseline: {m}", 0.25 * f),
    )
    e0_test, nr0 = heldout_errors(base.model, test, scales_test, settings.f_s)
    # the coarse pre-fit rate only where it hardly changes the baseline's training residuals
    pre_note = "full rate"
    if settings.pre_f_s and settings.pre_f_s < settings.f_s:
        from .identify import fit_residuals

        fs_c = FitSettings(f_s=settings.pre_f_s, out_hz=settings.out_hz)
        r_c = fit_residuals(base.model, train, fs_c, base.x0)
        c_f = float(np.sum(base.residuals**2))
        dc = abs(float(np.sum(r_c**2)) - c_f) / max(c_f, 1e-300)
        if dc <= settings.pre_tol:
            pre_note = f"{settings.pre_f_s:g} Hz (baseline training cost {100 * dc:.1f}% off the full rate)"
        else:
            pre_note = f"full rate ({settings.pre_f_s:g} Hz: baseline training cost {100 * dc:.0f}% off)"
            settings = replace(settings, pre_f_s=None)
    t_base = time.perf_counter()
    p0 = base.n_params + base.n_x0
    base_spec = model_spec(base.model)
    common = (train, test, scales_test, settings, base.residuals, p0, e0_test)
    jobs = [(n, base_spec, *common, "pre", None) for n in names]
    results = _run_jobs(jobs, settings.n_workers, progress, 0.25, 0.5)
    t_pre = time.perf_counter()
    # refine the leaders: all parameters refitted for the best few (by training cost)
    ranked = sorted([r for r in results if r["error"] is None], key=lambda r: r["train_cost"])
    lead = [r for r in ranked[: settings.n_refine]]
    lead += [r for r in ranked[settings.n_refine :] if r["significant"]][: settings.n_contest]
    suspects = [
        r for r in ranked[settings.n_refine :]
        if not r["significant"] and r["evidence"].get("p_value", 1.0) < settings.suspect_p
    ][: settings.n_suspect]
    if lead or suspects:
        start_spec = model_spec(model)
        jobs2 = [(r["effect"], base_spec, *common, "full", r["spec"]) for r in lead]
        if settings.restart:
            jobs2 += [(r["effect"], base_spec, *common, "restart", start_spec) for r in lead]
        jobs2 += [(r["effect"], base_spec, *common, "restart", start_spec) for r in suspects]
        refined = _run_jobs(jobs2, settings.n_workers, progress, 0.75, 0.25)
        by: dict[str, dict[str, Any]] = {}
        for r in refined:
            prev = by.get(r["effect"])
            if r["error"] is None and (prev is None or r["train_cost"] < prev["train_cost"]):
                by[r["effect"]] = r
        for i, r in enumerate(results):
            nr = by.get(r["effect"])
            if nr is not None and nr["train_cost"] <= r["train_cost"]:
                nr["elapsed_s"] += r["elapsed_s"]
                results[i] = nr
    out = [
        CandidateResult(
            r["effect"],
            r["error_reduction"],
            r["significant"],
            r["nrmse_train"],
            r["nrmse_test"],
            r["n_params_added"],
            r["evidence"],
            r["params"],
            r["replaces"],
            r["error"],
            r["elapsed_s"],
        )
        for r in results
    ]
    out.sort(key=lambda c: (-int(c.significant), -c.error_reduction))
    info = {
        "split": split_text,
        "baseline_nrmse_train": base.nrmse,
        "baseline_nrmse_heldout": nr0,
        "baseline_params": base.n_params,
        "baseline_fit_warnings": base.warnings,
        "elapsed_s": time.perf_counter() - t0,
        "prefit_rate": pre_note,
        "timing_s": {
            "baseline_refit": t_base - t0,
            "candidate_prefits": t_pre - t_base,
            "leader_refinements": time.perf_counter() - t_pre,
        },
        "baseline_model": base.model,
    }
    return out, info
