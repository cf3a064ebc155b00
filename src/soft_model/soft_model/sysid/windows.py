"""Failure windows: when the error is large, which signals, and what the robot did then."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .signals import (
    SignalSet,
    bending_angles,
    noise_std,
    pressure_rate,
    pressure_steps,
    running_rms,
    sample_interval,
)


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
    n = max(3, int(round(window_s / sample_interval(t))))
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
        sev = float(np.nansum(np.maximum(tot[sel] - thr, 0.0)) * sample_interval(t))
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
