"""Evaluation of the model and of its Newton matrix, compiled (``model.evaluate``, ``newton_jacobian``).

A model is evaluated from flat parameters (``pack.pack``): ``E`` (n_effects, 4) rows
``(code, offset in P, length, first state index or -1)`` and ``P`` (float64). What each effect
contributes is its own kernels' business (``effects.base.CompiledKernels``, in the effect's
module), reached through the generated switch ``dispatch``; here is only what every model shares:
the sweep, the sums, the accelerations, the Newton blocks. ``evaluate`` is xdot at (t, x, u);
``stiffness_damping`` the effects' K = -d force/dq, D = C - d force/dqd; ``newton_jacobian`` /
``newton_matrix`` the dense matrix of the frozen Newton step; ``newton_solve`` the relinearized
step's solve through the velocity Schur complement. All buffers come in ``W``
(``buffers.Buffers``), the body in ``B`` (``buffers.BodyArrays``). Each kernel reproduces the
Python path to round-off (``test/test_fast.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import dispatch
from .linalg import chol_solve, lu_solve
from .sweep import gravity_stiffness, sweep


@njit(cache=True)
def evaluate(B, E, P, nq, nb, t, x, u, W, xd):
    """xdot at (t, x, u) into xd (nx,); fills W's sweep (M, C, fg, tip), Mt (M + added mass), F (forces)."""
    q = x[:nq]
    qd = x[nq : 2 * nq]
    M, C, Mt, F, tmp = W.M, W.C, W.Mt, W.F, W.tmp
    sweep(B, q, qd, True, M, C, W.fg, W.g_tip, W.J_tip, W.Jd_tip, W.scratch)
    for k in range(nb):
        W.p[k] = u[k]
    dispatch.pressures(E, P, x, u, nb, W.p)
    for a in range(nq):
        F[a] = 0.0
        for b in range(nq):
            Mt[a, b] = M[a, b]
    dispatch.force(E, P, t, x, nq, nb, B, W)
    # accelerations: Mt qdd = F - C qd
    for a in range(nq):
        xd[a] = qd[a]
        acc = F[a]
        for b in range(nq):
            acc -= C[a, b] * qd[b]
        tmp[a] = acc
    if not chol_solve(Mt, tmp, W.L, xd[nq : 2 * nq]):
        qdd = np.linalg.solve(Mt, tmp)
        for a in range(nq):
            xd[nq + a] = qdd[a]
    dispatch.rate(E, P, t, x, u, nq, nb, W, xd)


@njit(cache=True)
def stiffness_damping(B, E, P, nq, x, use_kg, W):
    """W.K = -d force/dq (+ W.Kg if use_kg), W.D = C - d force/dqd of the effects, at the last state."""
    K, D, C, Kg = W.K, W.D, W.C, W.Kg
    for a in range(nq):
        for b in range(nq):
            K[a, b] = Kg[a, b] if use_kg else 0.0
            D[a, b] = C[a, b]
    dispatch.stiffness(E, P, x, nq, B, W)


@njit(cache=True)
def _input_state(E, P):
    """(first state index, d pdot/dp) of the input effect with states, or (-1, 0)."""
    for j in range(E.shape[0]):
        c, o, n = E[j, 0], E[j, 1], E[j, 2]
        if dispatch.has_input_decay(c):
            return E[j, 3], dispatch.input_decay(c, P[o : o + n])
    return -1, 0.0


@njit(cache=True)
def newton_jacobian(B, E, P, nq, nb, nx, x, use_kg, W):
    """The Newton matrix d xdot / d x into W.J at the last evaluated state (``model.newton_jacobian``)."""
    stiffness_damping(B, E, P, nq, x, use_kg, W)
    K, D, J, col = W.K, W.D, W.J, W.col
    for a in range(nx):
        for b in range(nx):
            J[a, b] = 0.0
    Minv = np.linalg.inv(W.Mt)
    for a in range(nq):
        J[a, nq + a] = 1.0
        for b in range(nq):
            acck = 0.0
            accd = 0.0
            for k in range(nq):
                acck += Minv[a, k] * K[k, b]
                accd += Minv[a, k] * D[k, b]
            J[nq + a, b] = -acck
            J[nq + a, nq + b] = -accd
    # extra states: their force blocks M^-1 dF/dz (joint states, pressures) and their rates
    lag_s, decay = _input_state(E, P)
    for j in range(E.shape[0]):
        c, o, n, s = E[j, 0], E[j, 1], E[j, 2], E[j, 3]
        Pe = P[o : o + n]
        if dispatch.has_joint_state(c):
            for b in range(nq):
                zv, zz = dispatch.joint_state(c, Pe, x, s, nq, b, col)
                for a in range(nq):
                    acc = 0.0
                    for r in range(nq):
                        acc += Minv[a, r] * col[r]
                    J[nq + a, s + b] += acc
                J[s + b, nq + b] = zv
                J[s + b, s + b] = zz
        if lag_s >= 0 and dispatch.has_input_gain(c):
            for a in range(nq):
                for k in range(nb):
                    acc = 0.0
                    for r in range(nq):
                        acc += Minv[a, r] * dispatch.input_gain(c, Pe, r, k, nb)
                    J[nq + a, lag_s + k] += acc
    if lag_s >= 0:
        for k in range(nb):
            J[lag_s + k, lag_s + k] = decay


@njit(cache=True)
def newton_matrix(B, E, P, nq, nb, nx, half, x, use_kg, W, Hinv):
    """Hinv = (I - h/2 J)^-1 with J the Newton matrix (into W.J) at the last evaluated state x."""
    if use_kg:
        gravity_stiffness(B, x[:nq], W)
    newton_jacobian(B, E, P, nq, nb, nx, x, use_kg, W)
    H = np.eye(nx)
    for a in range(nx):
        for b in range(nx):
            H[a, b] -= half * W.J[a, b]
    Hinv[:, :] = np.linalg.inv(H)


@njit(cache=True)
def newton_solve(B, E, P, nq, nb, nx, half, x, use_kg, W, e, d):
    """d = (I - h/2 J)^-1 e with J the Newton matrix at the last evaluated state x, by the velocity
    Schur complement (no nx x nx matrix, no M^-1):

        (M + h/2 D + h^2/4 K - h^2/4 Fz Dz^-1 Zv) dv = M e_v - h/2 K e_q + h/2 Fz Dz^-1 e_z,
        dq = e_q + h/2 dv,   dz = Dz^-1 (e_z + h/2 Zv dv),   Dz = I - h/2 Zz,

    exact for the states the kernels declare (joint states: Zq = 0, Zv and Zz diagonal; the input
    effect's pressures: Zz diagonal, coupled through the effects' input gains). K includes the
    gravity stiffness W.Kg if use_kg (built by the caller). Returns False if singular.
    """
    Mt, K, D, S, piv, r, col = W.Mt, W.K, W.D, W.S, W.piv, W.r, W.col
    stiffness_damping(B, E, P, nq, x, use_kg, W)
    hh = half * half
    for a in range(nq):
        acc = 0.0
        for b in range(nq):
            S[a, b] = Mt[a, b] + half * D[a, b] + hh * K[a, b]
            acc += Mt[a, b] * e[nq + b] - half * K[a, b] * e[b]
        r[a] = acc
    lag_s, decay = _input_state(E, P)
    dz_in = 1.0 - half * decay
    for j in range(E.shape[0]):
        c, o, n, s = E[j, 0], E[j, 1], E[j, 2], E[j, 3]
        Pe = P[o : o + n]
        if dispatch.has_joint_state(c):
            for b in range(nq):
                zv, zz = dispatch.joint_state(c, Pe, x, s, nq, b, col)
                dz = 1.0 - half * zz
                for a in range(nq):
                    if col[a] != 0.0:
                        S[a, b] -= hh * col[a] * zv / dz
                        r[a] += half * col[a] * e[s + b] / dz
        elif lag_s >= 0 and dispatch.has_input_gain(c):
            for a in range(nq):
                acc = 0.0
                for k in range(nb):
                    acc += dispatch.input_gain(c, Pe, a, k, nb) * e[lag_s + k]
                r[a] += half * acc / dz_in
    if not lu_solve(S, piv, r):
        return False
    for a in range(nq):
        d[nq + a] = r[a]
        d[a] = e[a] + half * r[a]
    for a in range(2 * nq, nx):
        d[a] = e[a]
    for j in range(E.shape[0]):
        c, o, n, s = E[j, 0], E[j, 1], E[j, 2], E[j, 3]
        if dispatch.has_joint_state(c):
            Pe = P[o : o + n]
            for b in range(nq):
                zv, zz = dispatch.joint_state(c, Pe, x, s, nq, b, col)
                d[s + b] = (e[s + b] + half * zv * r[b]) / (1.0 - half * zz)
    if lag_s >= 0:
        for k in range(nb):
            d[lag_s + k] = e[lag_s + k] / dz_in
    return True
