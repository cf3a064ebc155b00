"""sysid.metrics, windows, regimes, analysis: figures of hand-made signals with known errors."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.sysid.analysis import analyze
from soft_model.sysid.metrics import compute_metrics
from soft_model.sysid.regimes import regime_analysis
from soft_model.sysid.signals import SignalSet, signal_scales
from soft_model.sysid.windows import failure_windows

NAMES = ["link1_elongation", "link1_curvature_x", "link1_curvature_y"]


def _set(q_sim_shift: np.ndarray | float = 0.0, burst: bool = False) -> SignalSet:
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 20.0, 0.01)
    qm = np.stack([0.01 * np.sin(t), 5 * np.sin(0.5 * t), 5 * np.cos(0.5 * t)], axis=1)
    qm = qm + rng.normal(0, 1e-3, qm.shape) * [1e-3, 1, 1]
    qs = qm - q_sim_shift
    if burst:
        qs = qs.copy()
        qs[(t > 8) & (t < 10), 1] += 3.0
    U = np.zeros((len(t), 3))
    return SignalSet("e", t, qm, qs, NAMES, t, U, lengths=np.array([0.064]))


def test_metrics_of_a_constant_error() -> None:
    s = _set(np.array([0.0, 0.5, 0.0]))
    m = compute_metrics([s])
    assert m["q_rms"]["link1_curvature_x"] == pytest.approx(0.5)
    assert m["q_rms"]["link1_curvature_y"] == pytest.approx(0.0, abs=1e-12)
    sc = signal_scales(s.q_meas)
    assert m["nrmse_per_joint"]["link1_curvature_x"] == pytest.approx(0.5 / sc[1])
    assert m["nrmse"] == pytest.approx(np.mean(list(m["nrmse_per_joint"].values())))
    assert m["tip_rms_mm"] is None


def test_failure_window_brackets_an_error_burst() -> None:
    s = _set(burst=True)
    w = failure_windows(s, signal_scales(s.q_meas), unit={"link1_curvature_x": "1/m"})
    assert len(w) == 1
    assert 7.0 <= w[0]["t_start"] <= 8.6 and 9.4 <= w[0]["t_end"] <= 11.0
    assert w[0]["signals"] == ["link1_curvature_x"] and "measurement below model" in w[0]["note"]
    assert failure_windows(_set(), signal_scales(s.q_meas)) == []  # the noise alone fails nowhere


def test_offset_is_found_and_the_analysis_has_every_part() -> None:
    s = _set(np.array([0.0, 1.0, 0.0]))
    _, findings = regime_analysis([s], signal_scales(s.q_meas), {"link1_curvature_x": "1/m"})
    assert any("constant offset of 1 1/m in link1_curvature_x" in f for f in findings)
    a = analyze([s])
    assert set(a) == {"metrics", "failures", "regimes", "findings", "scales"}
