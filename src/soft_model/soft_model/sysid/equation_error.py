"""Equation error: the linear parameters from the equation of motion in one bounded least-squares solve.

With Savitzky-Golay filtered q, qd, qdd of the measured joints (unmeasured joints and extra
states taken from a simulation of the current model), ``(M + M_a) qdd + C qd = sum force`` is
linear in the parameters that enter the generalized forces linearly (``Effect.regressor`` /
``Effect.linear_mask``), so ``scipy.optimize.lsq_linear`` gives start values in one shot.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import lsq_linear

from .experiment import Experiment
from .models import model_effects, rebuild
from .signals import smooth_derivative


@dataclass(frozen=True)
class _Linear:
    """The free linear parameters of one effect: indices in its theta, their regressor columns."""

    name: str
    effect: Any
    ix: np.ndarray
    cols: np.ndarray


def _linear_entries(effs: dict[str, Any], skipped: set[str], free: Collection[str] | None) -> list[_Linear]:
    """Effects with free linear parameters (those with states left to the output error skipped)."""
    lin = []
    for n, e in effs.items():
        if n in skipped:
            continue
        mask = np.asarray(e.linear_mask(), bool)
        if mask.size and mask.any():
            ix = np.where(mask)[0]
            if free is not None:
                tn = e.theta_names()
                cols = np.array([c for c, i in enumerate(ix) if f"{n}.{tn[i]}" in free], int)
            else:
                cols = np.arange(len(ix))
            if len(cols):
                lin.append(_Linear(n, e, ix[cols], cols))
    return lin


@dataclass(frozen=True)
class _Rows:
    """Equation-error rows of one experiment: A (R, p), b (R,) and each row's joint index."""

    A: np.ndarray
    b: np.ndarray
    joint: np.ndarray


def _experiment_rows(
    model: Any,
    e: Experiment,
    fill: np.ndarray,
    lin: list[_Linear],
    skipped: set[str],
    on_path: set[str],
    opts: dict[str, Any],
) -> _Rows | None:
    """The rows ``(M + M_a) qdd + C qd - sum(non-linear forces) = R theta_lin`` of one experiment."""
    from soft_model.core.dynamics import Body, Workspace, lagrangian
    from soft_model.core.effects.base import EvalContext

    effs = model_effects(model)
    meas = e.measured
    if not meas.any() or len(e.t_q) < 11:
        return None
    nq = model.description.nq
    body = getattr(model, "body", None) or Body.from_description(model.description, model.spatial)
    ws = Workspace(body)
    rate = 1.0 / float(np.median(np.diff(e.t_q)))
    w = min(opts["window_s"], e.duration / 4)
    q = np.where(meas, smooth_derivative(e.t_q, e.q, window_s=w, deriv=0), fill)
    fill_d = smooth_derivative(e.t_q, fill, window_s=w, deriv=1)
    qd = np.where(meas, smooth_derivative(e.t_q, e.q, window_s=w, deriv=1), fill_d)
    qdd = np.where(
        meas,
        smooth_derivative(e.t_q, e.q, window_s=w, deriv=2),
        smooth_derivative(e.t_q, fill, window_s=w, deriv=2),
    )
    edge = max(1, int(round(w * rate)))
    idx = np.arange(edge, len(e.t_q) - edge)
    if opts["quasi_static"]:
        # rows where the robot is nearly at rest: the balance of elastic, actuation and gravity
        # forces is then free of the (poorly filtered) inertia terms
        sc = np.ones(q.shape[1])
        sc[meas] = np.nanstd(q[:, meas], axis=0)  # measured joints only (no all-NaN columns)
        sc = np.where(np.isfinite(sc) & (sc > 0), sc, 1.0)
        speed = np.sqrt(np.mean((qd[:, meas] / sc[meas]) ** 2, axis=1))
        idx = idx[speed[idx] <= np.quantile(speed[idx], 0.35)]
    idx = idx[:: max(1, len(idx) // opts["max_rows"])]
    U = np.stack([np.interp(e.t_q[idx], e.t_p, e.pressures[:, b]) for b in range(e.n_bellows)], axis=1)
    # the states of motion-driven effects along a more strongly filtered path
    path_z: dict[str, np.ndarray] = {}
    if on_path:
        wp = min(opts["path_window_s"], e.duration / 4)
        qp = np.where(meas, smooth_derivative(e.t_q, e.q, window_s=wp, deriv=0), fill)
        qdp = np.where(meas, smooth_derivative(e.t_q, e.q, window_s=wp, deriv=1), fill_d)
        path_z = {n: effs[n].path_states(e.t_q, qp, qdp) for n in on_path}
    by_name = {x.name: x for x in lin}
    rows_A, rows_b = [], []
    for r, i in enumerate(idx):
        lagrangian(body, ws, q[i], qd[i])
        ctx = EvalContext(
            body=body, ws=ws, t=float(e.t_q[i]), q=q[i], qd=qd[i], u=U[r], p=U[r], z=np.zeros(0)
        )
        lhs = np.array(ws.M, float) @ qdd[i] + np.asarray(ws.C) @ qd[i]
        cols = []
        for n, eff in effs.items():
            if n in skipped:
                continue
            ctx.z = path_z[n][i] if n in on_path else np.zeros(0)
            am = eff.added_mass(ctx)
            if am is not None:
                lhs = lhs + np.asarray(am) @ qdd[i]
            f = np.asarray(eff.force(ctx), float)
            entry = by_name.get(n)
            if entry is not None:
                R = np.asarray(eff.regressor(ctx), float)[:, entry.cols]
                lhs = lhs - (f - R @ np.asarray(eff.theta(), float)[entry.ix])
                cols.append(R)
            else:
                lhs = lhs - f
        A = np.concatenate(cols, axis=1) if cols else np.zeros((nq, 0))
        rows_A.append(A[meas])
        rows_b.append(lhs[meas])
    joints = np.where(meas)[0]
    return _Rows(np.concatenate(rows_A), np.concatenate(rows_b), np.tile(joints, len(idx)))


def equation_error(
    model: Any,
    exps: Sequence[Experiment],
    sim_q: Sequence[np.ndarray] | None = None,
    max_rows: int = 4000,
    window_s: float = 0.12,
    quasi_static: bool = True,
    ridge: float = 1e-2,
    free: Collection[str] | None = None,
    path_window_s: float = 0.5,
) -> tuple[Any, dict[str, Any]]:
    """Weighted bounded linear least squares of the linear parameters on the equation of motion.

    Args:
        model: SoftModel with start values (the nonlinear parameters stay as they are).
        exps: experiments; measured joints are filtered with Savitzky-Golay (q, qd, qdd).
        sim_q: per experiment (T, nq) simulated configuration at exp.t_q used for unmeasured joints.
        max_rows: samples used per experiment (evenly spread).
        window_s: Savitzky-Golay window [s].
        quasi_static: use only the slowest 35 % of the samples (inertia terms are then small, so
            noisy or under-resolved accelerations do not bias the stiffness and gains).
        ridge: Tikhonov weight pulling each scaled parameter towards its start value (keeps
            parameters the rows do not determine, e.g. damping at rest, where they were).
        free: full parameter names (``effect.theta_name``) that may change (None: every linear
            parameter); the other linear parameters are held at their values.
        path_window_s: Savitzky-Golay window [s] of the path along which the states of effects
            with ``path_states`` (friction) are integrated: a hysteresis reacts to every small
            reversal, so measurement noise must be smoothed well below its pre-sliding width.

    Returns (model with the fitted linear parameters, info dict).
    """
    effs = model_effects(model)
    # effects with states: those driven by the motion alone (friction) are integrated along the
    # measured path; the others (creep, lag) need the simulation and are left to the output error
    stateful = {n for n, e in effs.items() if e.n_states()}
    on_path = {n for n in stateful if effs[n].has_path_states}
    skipped = stateful - on_path
    lin = _linear_entries(effs, skipped, free)
    if not lin:
        return model, {"rows": 0, "note": "no linear parameters"}
    opts = {
        "window_s": window_s,
        "quasi_static": quasi_static,
        "max_rows": max_rows,
        "path_window_s": path_window_s,
    }
    rows = []
    for k, e in enumerate(exps):
        fill = sim_q[k] if sim_q is not None else np.zeros_like(e.q)
        r = _experiment_rows(model, e, fill, lin, skipped, on_path, opts)
        if r is not None:
            rows.append(r)
    if not rows:
        return model, {"rows": 0, "note": "no usable samples"}
    return _solve(model, lin, rows, ridge)


def _solve(model: Any, lin: list[_Linear], rows: list[_Rows], ridge: float) -> tuple[Any, dict[str, Any]]:
    """Bounded ridge least squares of the stacked rows (weighted joint-wise: different units)."""
    A = np.concatenate([r.A for r in rows])
    b = np.concatenate([r.b for r in rows])
    J = np.concatenate([r.joint for r in rows])
    w = np.ones(len(b))
    for j in np.unique(J):
        s_j = float(np.std(b[J == j])) or 1.0
        w[J == j] = 1.0 / s_j
    theta_lin0 = np.concatenate([np.asarray(x.effect.theta(), float)[x.ix] for x in lin])
    lo = np.concatenate([np.asarray(x.effect.bounds()[0], float)[x.ix] for x in lin])
    hi = np.concatenate([np.asarray(x.effect.bounds()[1], float)[x.ix] for x in lin])
    sc = np.where(np.abs(theta_lin0) > 0, np.abs(theta_lin0), 1.0)
    Aw = A * w[:, None] * sc[None, :]
    bw = b * w
    keep_col = np.linalg.norm(Aw, axis=0) > 1e-12 * max(1.0, float(np.linalg.norm(Aw)))
    if not keep_col.any():
        return model, {"rows": int(len(b)), "note": "regressor empty for the measured joints"}
    Ak = Aw[:, keep_col]
    lam = ridge * float(np.linalg.norm(Ak)) / math.sqrt(Ak.shape[1])
    Aa = np.concatenate([Ak, lam * np.eye(Ak.shape[1])])
    ba = np.concatenate([bw, lam * theta_lin0[keep_col] / sc[keep_col]])
    lo_k, hi_k = lo[keep_col] / sc[keep_col], hi[keep_col] / sc[keep_col]
    sol = lsq_linear(Aa, ba, bounds=(lo_k, hi_k), lsmr_tol="auto")
    theta_lin = theta_lin0.copy()
    theta_lin[keep_col] = sol.x * sc[keep_col]
    new = {}
    k = 0
    by_name = {x.name: x for x in lin}
    for n, e in model_effects(model).items():
        entry = by_name.get(n)
        if entry is None:
            new[n] = e
            continue
        th = np.asarray(e.theta(), float).copy()
        th[entry.ix] = theta_lin[k : k + len(entry.ix)]
        k += len(entry.ix)
        new[n] = e.with_theta(th)
    try:
        out = rebuild(model, new)
    except ValueError as exc:
        return model, {"rows": int(len(b)), "note": f"equation-error solution rejected: {exc}"}
    return out, {"rows": int(len(b)), "cost": float(sol.cost), "status": int(sol.status)}
