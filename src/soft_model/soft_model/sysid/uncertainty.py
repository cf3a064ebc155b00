"""Parameter uncertainty at a least-squares solution, and identifiability warnings in plain words.

``cov = s^2 (J^T J)^-1`` (s^2 = RSS/(N - p), inflated by (1 + rho)/(1 - rho) for the lag-1
autocorrelation rho of the residuals), the correlation matrix, and warnings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Uncertainty:
    """Standard errors (p,), correlation matrix (p, p) and plain-word warnings of fitted parameters."""

    stderr: np.ndarray
    corr: np.ndarray
    warnings: list[str]


def parameter_uncertainty(
    J: np.ndarray,
    scale: np.ndarray,
    r: np.ndarray,
    idx: np.ndarray,
    names: list[str],
    theta: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> Uncertainty:
    """Standard errors, correlations and plain-word warnings from the Jacobian in scaled coordinates."""
    p = len(idx)
    warns: list[str] = []
    if p == 0 or J.shape[1] == 0:
        return Uncertainty(np.zeros(0), np.zeros((0, 0)), warns)
    n = len(r)
    Jt = J / scale[None, :]  # d r / d theta
    dof = max(1, n - J.shape[1])
    s2 = float(np.sum(r**2)) / dof
    rc = r - np.mean(r)
    rho = float(np.sum(rc[1:] * rc[:-1]) / max(np.sum(rc * rc), 1e-300)) if n > 2 else 0.0
    rho = min(max(rho, 0.0), 0.99)
    inflate = (1 + rho) / (1 - rho)
    JtJ = Jt.T @ Jt
    # normalize before inverting (columns differ by orders of magnitude)
    d = np.sqrt(np.maximum(np.diag(JtJ), 1e-300))
    Jn = JtJ / d[:, None] / d[None, :]
    cov_n = np.linalg.pinv(Jn, rcond=1e-12)
    cov = cov_n / d[:, None] / d[None, :] * s2 * inflate
    cov = cov[np.ix_(idx, idx)]
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / se[:, None] / se[None, :]
    corr = np.clip(np.nan_to_num(corr), -1.0, 1.0)
    np.fill_diagonal(corr, 1.0)
    insens = np.diag(JtJ)[idx] <= 1e-20 * max(1e-300, float(np.max(np.diag(JtJ))))
    for i in range(p):
        if insens[i]:
            warns.append(
                f"{names[i]} does not change the simulated signals of these bags: it is not identifiable "
                "from them (kept at its start value)"
            )
    for i in range(p):
        for j in range(i + 1, p):
            c = corr[i, j]
            if abs(c) >= 0.95 and not (insens[i] or insens[j]):
                both_pos = theta[i] > 0 and theta[j] > 0
                what = (
                    ("only their ratio is identifiable" if c > 0 else "only their product is identifiable")
                    if both_pos
                    else "only a combination of them is identifiable"
                )
                warns.append(f"{names[i]} and {names[j]} are {abs(c):.2f} correlated: {what} from these bags")
    for i in range(p):
        if theta[i] != 0 and np.isfinite(se[i]) and se[i] > 0.5 * abs(theta[i]) and not insens[i]:
            warns.append(
                f"{names[i]} is poorly determined (+-{100 * se[i] / abs(theta[i]):.0f}%): "
                "these bags barely excite it"
            )
        span = hi[i] - lo[i]
        tol = 1e-6 * (span if np.isfinite(span) else abs(theta[i]))
        if (np.isfinite(lo[i]) and theta[i] - lo[i] <= tol) or (
            np.isfinite(hi[i]) and hi[i] - theta[i] <= tol
        ):
            warns.append(f"{names[i]} ended at its bound ({theta[i]:.3g})")
    return Uncertainty(se, corr, warns)
