"""The whole analysis of one model on experiments: metrics, failure windows, regimes, findings."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .metrics import compute_metrics
from .regimes import regime_analysis
from .signals import SignalSet, joint_units, signal_scales
from .windows import failure_windows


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
