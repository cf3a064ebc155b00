"""CONTRACT section 6 metrics: q_rms per measured joint, tip RMS [mm] and [% of length], nrmse."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .signals import SignalSet, signal_scales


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
