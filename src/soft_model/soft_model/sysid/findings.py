"""Error signatures in plain words: offsets, rotated axes, lag, creep after steps, large-bending gain."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .signals import SignalSet, bending_angles, noise_std, pressure_steps, sample_interval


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

    pseudo = [SimpleNamespace(t_q=s.t, q=s.q_meas, t_p=s.t_u, pressures=s.U) for s in sets if len(s.t_u) > 10]
    if pseudo and np.nanmax(np.abs(np.concatenate([p.pressures for p in pseudo]))) > 0:
        from soft_model.core.description import LinkDescription, RobotDescription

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
            rot = actuation_rotation(pseudo, desc, i)
            ang, frac = rot.angle, rot.explained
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
        dt = sample_interval(s.t)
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


@dataclass(frozen=True)
class ActuationRotation:
    """A rotated static gain from pressures to the measured curvature of one link.

    Attributes:
        angle: rotation about z of the measured bending relative to the pushed direction [rad].
        gain: static gain [1/m per Pa].
        explained: fraction of the curvature variance the rotated static gain explains.
    """

    angle: float
    gain: float
    explained: float


def actuation_rotation(exps: Sequence[Any], desc: Any, link: int = 0) -> ActuationRotation:
    """Rotation about z between the bending direction the pressures push (CONTRACT sec. 1 map) and
    the measured curvature vector of ``link``, by least squares on mean-free signals.

    ``exps``: objects with ``t_q``, ``q``, ``t_p``, ``pressures`` (experiments).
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
        U = np.stack([np.interp(e.t_q[g], e.t_p, e.pressures[:, off + k]) for k in range(lk.bellows)], axis=1)
        tx = -(U * np.cos(phi)).sum(axis=1)
        ty = (U * np.sin(phi)).sum(axis=1)
        rows.append((mx[g] - mx[g].mean(), my[g] - my[g].mean(), tx - tx.mean(), ty - ty.mean()))
    if not rows:
        return ActuationRotation(0.0, 0.0, 0.0)
    mx, my, tx, ty = (np.concatenate([r[k] for r in rows]) for k in range(4))
    num, den = float(np.sum(tx * my - ty * mx)), float(np.sum(tx * mx + ty * my))
    ang = math.atan2(num, den)
    c, s_ = math.cos(ang), math.sin(ang)
    rx, ry = c * tx - s_ * ty, s_ * tx + c * ty
    gain_num, gain_den = float(np.sum(rx * mx + ry * my)), float(np.sum(rx * rx + ry * ry))
    gain = gain_num / gain_den if gain_den > 0 else 0.0
    var = float(np.sum(mx**2 + my**2))
    res = float(np.sum((mx - gain * rx) ** 2 + (my - gain * ry) ** 2))
    return ActuationRotation(ang, gain, (1.0 - res / var) if var > 0 else 0.0)
