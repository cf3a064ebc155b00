"""Evaluation of the model and of its Newton matrix, compiled (``model.evaluate``, ``newton_jacobian``).

A model is evaluated from flat parameters (``pack.pack``): ``E`` (n_effects, 4) rows
``(code, offset in P, length, first state index or -1)`` and ``P`` (float64). ``evaluate`` is
xdot at (t, x, u); ``stiffness_damping`` the effects' K = -d force/dq, D = C - d force/dqd;
``newton_jacobian`` / ``newton_matrix`` the dense matrix of the frozen Newton step; ``newton_solve``
the relinearized step's solve through the velocity Schur complement. All buffers come in
``W`` (``buffers.Buffers``), the body in ``B`` (``buffers.BodyArrays``). Each kernel reproduces the
Python path to round-off (``test/test_fast.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..effects import base as _base
from ..effects.base import _h_s, elastic_kernel, friction_rate
from .linalg import chol_solve, lu_solve
from .sweep import gravity_stiffness, sweep

GRAVITY, ELASTIC, RADIAL, DAMPING = (_base.CODE_GRAVITY, _base.CODE_ELASTIC, _base.CODE_RADIAL,
                                     _base.CODE_DAMPING)  # fmt: skip
ACTUATION, CREEP, PAYLOAD, LAG = _base.CODE_ACTUATION, _base.CODE_CREEP, _base.CODE_PAYLOAD, _base.CODE_LAG
LINEAR, TIP_WRENCH, FRICTION = _base.CODE_LINEAR, _base.CODE_TIP_WRENCH, _base.CODE_FRICTION


@njit(cache=True)
def _radial_force(q, lengths, gain, m, A, out):
    """Force of radial_asymmetry, -gain grad(w U_bend) per link, into out (nq,) (assigns)."""
    n = lengths.shape[0]
    for i in range(n):
        e1 = 1.0 + q[3 * i]
        kx = q[3 * i + 1]
        ky = q[3 * i + 2]
        L = lengths[i]
        c = L * L
        s2 = kx * kx + ky * ky
        beta = L * e1 * math.sqrt(s2)
        a4, a5, a6 = A[i, 3], A[i, 4], A[i, 5]
        yb = a6 * beta
        thb = math.tanh(yb)
        kb = a4 - a5 * (1.0 - thb * thb)
        ub = 0.5 * a4 * beta * beta - a5 * beta * beta * _h_s(yb)
        g0 = kb * c * e1 * s2
        g1 = kb * c * e1 * e1 * kx
        g2 = kb * c * e1 * e1 * ky
        r = math.hypot(kx, ky)
        mi = m[i]
        phi = math.atan2(ky, kx)
        s = math.sin(mi * phi)
        cs = math.cos(mi * phi)
        w = 0.5 * L * e1 * r * (s + 1.0)
        gw0 = 0.5 * L * r * (s + 1.0)
        if r > 1e-300:
            gw1 = 0.5 * L * e1 * (kx * (s + 1.0) - mi * cs * ky) / r
            gw2 = 0.5 * L * e1 * (ky * (s + 1.0) + mi * cs * kx) / r
        else:
            gw1 = 0.0
            gw2 = 0.0
        gi = gain[i]
        out[3 * i] = gi * -(ub * gw0 + w * g0)
        out[3 * i + 1] = gi * -(ub * gw1 + w * g1)
        out[3 * i + 2] = gi * -(ub * gw2 + w * g2)


@njit(cache=True)
def _tip_wrench(Pw, t, g_tip, J_tip, nq, F):
    """F += J_tip^T s(t) w_body, Pw = (follower, m (3), f (3), n, t_tab (n), s_tab (n))."""
    n = int(Pw[7])
    tt = Pw[8 : 8 + n]
    ss = Pw[8 + n : 8 + 2 * n]
    if t <= tt[0]:
        s = ss[0]
    elif t >= tt[n - 1]:
        s = ss[n - 1]
    else:
        lo = 0
        hi = n - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if tt[mid] <= t:
                lo = mid
            else:
                hi = mid
        a = (t - tt[lo]) / (tt[hi] - tt[lo])
        s = (1.0 - a) * ss[lo] + a * ss[hi]
    wb = np.empty(6)
    for r in range(3):
        if Pw[0] != 0.0:
            wb[r] = Pw[1 + r]
            wb[3 + r] = Pw[4 + r]
        else:
            wb[r] = g_tip[0, r] * Pw[1] + g_tip[1, r] * Pw[2] + g_tip[2, r] * Pw[3]
            wb[3 + r] = g_tip[0, r] * Pw[4] + g_tip[1, r] * Pw[5] + g_tip[2, r] * Pw[6]
    for a in range(nq):
        acc = 0.0
        for r in range(6):
            acc += J_tip[r, a] * wb[r]
        F[a] += s * acc


@njit(cache=True)
def _payload(mass, grav, g_tip, J_tip, Jd_tip, qd, nq, F, Mt):
    """Tip point mass: F += m Jv^T (R^T a_g - Jd_v qd - w x v), Mt += m Jv^T Jv."""
    w = np.zeros(3)
    v = np.zeros(3)
    jdv = np.zeros(3)
    for r in range(3):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for b in range(nq):
            a0 += J_tip[r, b] * qd[b]
            a1 += J_tip[3 + r, b] * qd[b]
            a2 += Jd_tip[3 + r, b] * qd[b]
        w[r] = a0
        v[r] = a1
        jdv[r] = a2
    acc = np.zeros(3)
    for r in range(3):
        acc[r] = g_tip[0, r] * grav[0] + g_tip[1, r] * grav[1] + g_tip[2, r] * grav[2] - jdv[r]
    acc[0] -= w[1] * v[2] - w[2] * v[1]
    acc[1] -= w[2] * v[0] - w[0] * v[2]
    acc[2] -= w[0] * v[1] - w[1] * v[0]
    for a in range(nq):
        F[a] += mass * (J_tip[3, a] * acc[0] + J_tip[4, a] * acc[1] + J_tip[5, a] * acc[2])
        for b in range(nq):
            Mt[a, b] += mass * (
                J_tip[3, a] * J_tip[3, b] + J_tip[4, a] * J_tip[4, b] + J_tip[5, a] * J_tip[5, b]
            )


@njit(cache=True)
def _payload_damping(mass, J_tip, Jd_tip, qd, nq, D):
    """D += m Jv^T (Jd_v + [w]x Jv - [v]x Jw) (tip_payload.force_jacobians)."""
    w = np.zeros(3)
    v = np.zeros(3)
    for r in range(3):
        a0 = 0.0
        a1 = 0.0
        for b in range(nq):
            a0 += J_tip[r, b] * qd[b]
            a1 += J_tip[3 + r, b] * qd[b]
        w[r] = a0
        v[r] = a1
    X = np.empty((3, nq))
    for b in range(nq):
        jv0, jv1, jv2 = J_tip[3, b], J_tip[4, b], J_tip[5, b]
        jw0, jw1, jw2 = J_tip[0, b], J_tip[1, b], J_tip[2, b]
        X[0, b] = Jd_tip[3, b] + (w[1] * jv2 - w[2] * jv1) - (v[1] * jw2 - v[2] * jw1)
        X[1, b] = Jd_tip[4, b] + (w[2] * jv0 - w[0] * jv2) - (v[2] * jw0 - v[0] * jw2)
        X[2, b] = Jd_tip[5, b] + (w[0] * jv1 - w[1] * jv0) - (v[0] * jw1 - v[1] * jw0)
    for a in range(nq):
        for b in range(nq):
            D[a, b] += mass * (J_tip[3, a] * X[0, b] + J_tip[4, a] * X[1, b] + J_tip[5, a] * X[2, b])


@njit(cache=True)
def evaluate(B, E, P, nq, nb, t, x, u, W, xd):
    """xdot at (t, x, u) into xd (nx,); fills W's sweep (M, C, fg, tip), Mt (M + added mass), F (forces)."""
    q = x[:nq]
    qd = x[nq : 2 * nq]
    lengths = B.lengths
    M, C, fg, g_tip, J_tip, Jd_tip = W.M, W.C, W.fg, W.g_tip, W.J_tip, W.Jd_tip
    Mt, F, p, tmp, Kt = W.Mt, W.F, W.p, W.tmp, W.Kt
    sweep(B, q, qd, True, M, C, fg, g_tip, J_tip, Jd_tip, W.scratch)
    n_eff = E.shape[0]
    for k in range(nb):
        p[k] = u[k]
    for j in range(n_eff):
        if E[j, 0] == LAG:
            s = E[j, 3]
            for k in range(nb):
                p[k] = x[s + k]
    for a in range(nq):
        F[a] = 0.0
        for b in range(nq):
            Mt[a, b] = M[a, b]
    nl = lengths.shape[0]
    for j in range(n_eff):
        code = E[j, 0]
        o = E[j, 1]
        s = E[j, 3]
        if code == GRAVITY:
            for a in range(nq):
                F[a] -= fg[a]
        elif code == ELASTIC:
            A = P[o : o + 6 * nl].reshape((nl, 6))
            elastic_kernel(q, lengths, A, False, tmp, Kt)
            for a in range(nq):
                F[a] += tmp[a]
        elif code == RADIAL:
            A = P[o + 2 * nl : o + 8 * nl].reshape((nl, 6))
            _radial_force(q, lengths, P[o : o + nl], P[o + nl : o + 2 * nl], A, tmp)
            for a in range(nq):
                F[a] += tmp[a]
        elif code == DAMPING:
            for a in range(nq):
                F[a] -= P[o + a] * qd[a]
        elif code == ACTUATION:
            for a in range(nq):
                acc = 0.0
                for k in range(nb):
                    acc += P[o + a * nb + k] * p[k]
                F[a] += acc
        elif code == CREEP:
            for a in range(nq):
                F[a] += P[o + 2 * nq + a] * x[s + a]
        elif code == FRICTION:
            for a in range(nq):
                F[a] -= P[o + a] * x[s + a]
        elif code == PAYLOAD:
            mass = P[o]
            _payload(mass, P[o + 1 : o + 4], g_tip, J_tip, Jd_tip, qd, nq, F, Mt)
        elif code == LINEAR:
            for a in range(nq):
                acc = P[o + 2 * nq * nq + a]
                for b in range(nq):
                    acc -= P[o + a * nq + b] * q[b] + P[o + nq * nq + a * nq + b] * qd[b]
                F[a] += acc
        elif code == TIP_WRENCH:
            _tip_wrench(P[o : o + E[j, 2]], t, g_tip, J_tip, nq, F)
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
    for j in range(n_eff):
        code = E[j, 0]
        o = E[j, 1]
        s = E[j, 3]
        if code == CREEP:
            for a in range(nq):
                xd[s + a] = -P[o + a] * x[s + a] - P[o + nq + a] * qd[a]
        elif code == FRICTION:
            for a in range(nq):
                xd[s + a] = friction_rate(qd[a], x[s + a], P[o + nq + a], P[o + 2 * nq + a], P[o + 3 * nq])[0]
        elif code == LAG:
            T = P[o]
            for k in range(nb):
                xd[s + k] = (u[k] - x[s + k]) / T


@njit(cache=True)
def stiffness_damping(B, E, P, nq, x, use_kg, W):
    """W.K = -d force/dq (+ W.Kg if use_kg), W.D = C - d force/dqd of the effects, at the last state."""
    lengths = B.lengths
    C, J_tip, Jd_tip, K, D, Kt, tmp, q2, Kg = W.C, W.J_tip, W.Jd_tip, W.K, W.D, W.Kt, W.tmp, W.q2, W.Kg
    q = x[:nq]
    qd = x[nq : 2 * nq]
    nl = lengths.shape[0]
    for a in range(nq):
        for b in range(nq):
            K[a, b] = Kg[a, b] if use_kg else 0.0
            D[a, b] = C[a, b]
    n_eff = E.shape[0]
    for j in range(n_eff):
        code = E[j, 0]
        o = E[j, 1]
        if code == ELASTIC:
            A = P[o : o + 6 * nl].reshape((nl, 6))
            for a in range(nq):
                for b in range(nq):
                    Kt[a, b] = 0.0
            elastic_kernel(q, lengths, A, True, tmp, Kt)
            for a in range(nq):
                for b in range(nq):
                    K[a, b] += Kt[a, b]
        elif code == RADIAL:
            A = P[o + 2 * nl : o + 8 * nl].reshape((nl, 6))
            gain = P[o : o + nl]
            m = P[o + nl : o + 2 * nl]
            fp = np.empty(nq)
            fm = np.empty(nq)
            for i in range(nl):
                for c in range(3):
                    col = 3 * i + c
                    hh = 1e-7 * max(1.0, abs(q[col]))
                    for a in range(nq):
                        q2[a] = q[a]
                    q2[col] = q[col] + hh
                    _radial_force(q2, lengths, gain, m, A, fp)
                    q2[col] = q[col] - hh
                    _radial_force(q2, lengths, gain, m, A, fm)
                    for r in range(3):
                        Kt[3 * i + r, col] = -(fp[3 * i + r] - fm[3 * i + r]) / (2 * hh)
                for r in range(3):
                    for c in range(3):
                        K[3 * i + r, 3 * i + c] += 0.5 * (Kt[3 * i + r, 3 * i + c] + Kt[3 * i + c, 3 * i + r])
        elif code == DAMPING:
            for a in range(nq):
                D[a, a] += P[o + a]
        elif code == PAYLOAD:
            _payload_damping(P[o], J_tip, Jd_tip, qd, nq, D)
        elif code == LINEAR:
            for a in range(nq):
                for b in range(nq):
                    K[a, b] += P[o + a * nq + b]
                    D[a, b] += P[o + nq * nq + a * nq + b]


@njit(cache=True)
def diag_state(code, P, o, nq, a, qd, z):
    """Diagonal extra state of joint a (CREEP, FRICTION): (kc, zv, zz) with force += kc z,
    zv = d zdot/d qdot, zz = d zdot/dz."""
    if code == CREEP:
        return P[o + 2 * nq + a], -P[o + nq + a], -P[o + a]
    _r, zv, zz = friction_rate(qd, z, P[o + nq + a], P[o + 2 * nq + a], P[o + 3 * nq])
    return -P[o + a], zv, zz


@njit(cache=True)
def newton_jacobian(B, E, P, nq, nb, nx, x, use_kg, W):
    """The Newton matrix d xdot / d x into W.J at the last evaluated state (``model.newton_jacobian``)."""
    stiffness_damping(B, E, P, nq, x, use_kg, W)
    K, D, Mt, J = W.K, W.D, W.Mt, W.J
    for a in range(nx):
        for b in range(nx):
            J[a, b] = 0.0
    n_eff = E.shape[0]
    Minv = np.linalg.inv(Mt)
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
    # extra states: force blocks (creep K lambda, actuation G p) and the state rates
    lag_s = -1
    for j in range(n_eff):
        if E[j, 0] == LAG:
            lag_s = E[j, 3]
    for j in range(n_eff):
        code = E[j, 0]
        o = E[j, 1]
        s = E[j, 3]
        if code == CREEP or code == FRICTION:
            for b in range(nq):
                kc, zv, zz = diag_state(code, P, o, nq, b, x[nq + b], x[s + b])
                for a in range(nq):
                    J[nq + a, s + b] += Minv[a, b] * kc
                J[s + b, nq + b] = zv
                J[s + b, s + b] = zz
        elif code == ACTUATION and lag_s >= 0:
            for a in range(nq):
                for k in range(nb):
                    acc = 0.0
                    for r in range(nq):
                        acc += Minv[a, r] * P[o + r * nb + k]
                    J[nq + a, lag_s + k] += acc
        elif code == LAG:
            for k in range(nb):
                J[s + k, s + k] = -1.0 / P[o]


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

    exact for the library's extra states (creep, actuator lag: Zq = 0, Zz diagonal). K includes
    the gravity stiffness W.Kg if use_kg (built by the caller). Returns False if singular.
    """
    Mt, K, D, S, piv, r = W.Mt, W.K, W.D, W.S, W.piv, W.r
    stiffness_damping(B, E, P, nq, x, use_kg, W)
    hh = half * half
    for a in range(nq):
        acc = 0.0
        for b in range(nq):
            S[a, b] = Mt[a, b] + half * D[a, b] + hh * K[a, b]
            acc += Mt[a, b] * e[nq + b] - half * K[a, b] * e[b]
        r[a] = acc
    n_eff = E.shape[0]
    lag_s = -1
    lag_o = -1
    for j in range(n_eff):
        if E[j, 0] == LAG:
            lag_s = E[j, 3]
            lag_o = E[j, 1]
    for j in range(n_eff):
        code = E[j, 0]
        o = E[j, 1]
        s = E[j, 3]
        if code == CREEP or code == FRICTION:
            for a in range(nq):
                kc, zv, zz = diag_state(code, P, o, nq, a, x[nq + a], x[s + a])
                dz = 1.0 - half * zz
                S[a, a] -= hh * kc * zv / dz
                r[a] += half * kc * e[s + a] / dz
        elif code == ACTUATION and lag_s >= 0:
            dz = 1.0 + half / P[lag_o]
            for a in range(nq):
                acc = 0.0
                for k in range(nb):
                    acc += P[o + a * nb + k] * e[lag_s + k]
                r[a] += half * acc / dz
    if not lu_solve(S, piv, r):
        return False
    for a in range(nq):
        d[nq + a] = r[a]
        d[a] = e[a] + half * r[a]
    for a in range(2 * nq, nx):
        d[a] = e[a]
    for j in range(n_eff):
        code = E[j, 0]
        o = E[j, 1]
        s = E[j, 3]
        if code == CREEP or code == FRICTION:
            for a in range(nq):
                _kc, zv, zz = diag_state(code, P, o, nq, a, x[nq + a], x[s + a])
                d[s + a] = (e[s + a] + half * zv * r[a]) / (1.0 - half * zz)
        elif code == LAG:
            for k in range(nb):
                d[s + k] = e[s + k] / (1.0 + half / P[o])
    return True
