"""Whether an added effect really lowers the error, accounting for its extra parameters."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats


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
