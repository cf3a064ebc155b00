"""How the error grows with the operating regime (bending, heading, elongation, speed, steps)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from .findings import signature_findings
from .signals import (
    SignalSet,
    bending_angles,
    headings,
    normalized_error,
    pressure_rate,
    pressure_steps,
    smooth_derivative,
    time_since_step,
)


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
