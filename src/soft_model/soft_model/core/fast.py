"""Compiled fast path of the model and of the implicit trapezoid (numba, no Python per step).

A model whose effects all come from the contract library is evaluated here from flat parameter
arrays: every library effect exports ``compiled_params() -> (code, params (k,))`` (codes below);
``pack(model)`` concatenates them into ``P`` (float64) and a table ``E`` (n_effects, 4) of
``(code, offset in P, length, first state index or -1)``, in model order (input effects first).
An effect without ``compiled_params`` (a user's new effect) or returning
None makes ``pack`` return None: the model then runs on the Python path (``model.evaluate``),
with the same results. The kernels reproduce ``model.evaluate`` and ``model.newton_jacobian``
to round-off (checked by ``test/test_fast.py``). Two trapezoid steps: ``step_relinearized``
(default, ``TimeSettings.newton = "relinearized"``: the Newton matrix at every iterate, solved by
the velocity Schur complement of ``_newton_solve``) and ``step_kernel`` (``"frozen"``: the seed's
matrix at the step's start, inverted once).

Codes and parameter layouts (N links, nq = 3 N, nb bellows):

    GRAVITY     1   ()                              force -f_g from the sweep
    ELASTIC     2   A (N*6)                         linear (a1 = k_e, a4 = k_b) or hyper-elastic
    RADIAL      3   gain (N), m (N), A (N*6)        A: the bound elasticity's law
    DAMPING     4   diag(R) (nq)
    ACTUATION   5   G (nq*nb), row-major
    CREEP       6   a1 (nq), a2 (nq), K (nq)        states lambda (nq)
    PAYLOAD     7   (m_total, a_g (3))              tip point mass
    LAG         8   (T,)                            input effect, states p (nb)
    LINEAR      9   K (nq*nq), D (nq*nq), f0 (nq)   F = f0 - K q - D qd (``base.compiled_linear``)
    TIP_WRENCH 10   follower, m (3), f (3), n,      F = J_tip^T s(t) (R^T m, R^T f) (follower: (m, f)),
                    t_tab (n), s_tab (n)            s = np.interp(t, t_tab, s_tab) (``compiled_tip_wrench``)
    FRICTION   11   mu (nq), s (nq), v (nq), x_b    states z (nq): F = -mu z, zdot = ``base.friction_rate``

LINEAR and TIP_WRENCH are generic: a user's effect (e.g. the benchmarks' ``rod_elasticity`` and
``end_moment``) runs compiled by returning them from its ``compiled_params``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from .dynamics import sweep_magnus4, sweep_rk2
from .effects import base as _base
from .effects.base import _h_s, elastic_kernel, friction_rate

GRAVITY, ELASTIC, RADIAL, DAMPING = (_base.CODE_GRAVITY, _base.CODE_ELASTIC, _base.CODE_RADIAL,
                                     _base.CODE_DAMPING)  # fmt: skip
ACTUATION, CREEP, PAYLOAD, LAG = _base.CODE_ACTUATION, _base.CODE_CREEP, _base.CODE_PAYLOAD, _base.CODE_LAG
LINEAR, TIP_WRENCH, FRICTION = _base.CODE_LINEAR, _base.CODE_TIP_WRENCH, _base.CODE_FRICTION


class Packed:
    """Flat arrays of a model for the kernels (see the module docstring).

    Attributes:
        E: (n_effects, 4) int64 table. P: (p,) float64 parameters.
        body: the tuple of ``Body`` arrays passed to the sweep.
    """

    def __init__(self, model: Any, E: np.ndarray, P: np.ndarray) -> None:
        b = model.body
        self.E = E
        self.P = P
        self.body = (b.lengths, b.nsteps, b.link_data, b.gravity, float(b.tip_mass), int(b.scheme_id))
        self.nq = model.nq
        self.nb = model.n_bellows
        self.nx = model.nx


def pack(model: Any) -> Packed | None:
    """Flat parameters of every effect of ``model`` (active and internal), or None (Python path)."""
    rows = []
    parts = []
    off = 0
    sl = model.state_slices
    for n, e in model.all_effects():
        if e.kind == "measurement":
            continue
        fn = getattr(e, "compiled_params", None)
        if fn is None:
            return None
        cp = fn()
        if cp is None:
            return None
        code, arr = cp
        arr = np.ascontiguousarray(arr, dtype=float).ravel()
        s = sl.get(n)
        rows.append((int(code), off, arr.size, -1 if s is None else s.start))
        parts.append(arr)
        off += arr.size
    E = np.array(rows, dtype=np.int64).reshape(-1, 4)
    P = np.concatenate(parts) if parts else np.zeros(0)
    return Packed(model, E, P)


def pack_partial(model: Any) -> tuple[Packed | None, list[str]]:
    """The dynamics effects of ``model`` that have ``compiled_params`` packed (for their K, D by
    ``_stiffness_damping`` on the Python path), and the names of the others (None if none packs)."""
    rows = []
    parts = []
    others = []
    off = 0
    for n, e in model.all_effects():
        if e.kind != "dynamics":
            continue
        fn = getattr(e, "compiled_params", None)
        cp = fn() if fn is not None else None
        if cp is None:
            others.append(n)
            continue
        code, arr = cp
        arr = np.ascontiguousarray(arr, dtype=float).ravel()
        rows.append((int(code), off, arr.size, -1))
        parts.append(arr)
        off += arr.size
    if not rows:
        return None, others
    return Packed(model, np.array(rows, dtype=np.int64).reshape(-1, 4), np.concatenate(parts)), others


class FastBuffers:
    """Scratch of the kernels (allocated once per workspace)."""

    def __init__(self, nq: int, nb: int, nx: int) -> None:
        self.p = np.zeros(nb)
        self.tmp = np.zeros(nq)
        self.Kt = np.zeros((nq, nq))
        self.K = np.zeros((nq, nq))
        self.D = np.zeros((nq, nq))
        self.Kg = np.zeros((nq, nq))
        self.q2 = np.zeros(nq)
        self.fg2 = np.zeros(nq)
        self.M2 = np.zeros((nq, nq))
        self.C2 = np.zeros((nq, nq))
        self.g2 = np.eye(4)
        self.J2 = np.zeros((6, nq))
        self.Jd2 = np.zeros((6, nq))
        self.scratch2 = np.zeros((7, 6, nq))
        self.zero = np.zeros(nq)
        self.w = np.zeros(nx)
        self.base = np.zeros(nx)
        self.e = np.zeros(nx)
        self.fw = np.zeros(nx)
        self.L = np.zeros((nq, nq))  # Cholesky factor of M + added mass
        self.S = np.zeros((nq, nq))  # Schur complement of the Newton matrix (step_relinearized)
        self.piv = np.zeros(nq, dtype=np.int64)
        self.r = np.zeros(nq)
        self.d = np.zeros(nx)


# ----------------------------------------------------------------------------------------------- kernels


@njit(cache=True)
def _sweep(lengths, nsteps, link_data, ag, tip_mass, scheme, q, qd, want_c, M, C, fg, g_tip, J_tip, Jd_tip,
           scr):  # fmt: skip
    """The spatial sweep of ``dynamics`` for scheme 0 (rk2) or 1 (magnus4)."""
    if scheme == 0:
        sweep_rk2(lengths, nsteps, link_data, ag, tip_mass, q, qd, want_c, M, C, fg, g_tip, J_tip, Jd_tip,
                  scr)  # fmt: skip
    else:
        sweep_magnus4(lengths, nsteps, link_data, ag, tip_mass, q, qd, want_c, M, C, fg, g_tip, J_tip, Jd_tip,
                      scr)  # fmt: skip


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
def _eval(
    lengths, nsteps, link_data, ag, tip_mass, scheme, E, P, nq, nb, t, x, u,
    M, C, fg, g_tip, J_tip, Jd_tip, scr, Mt, F, p, tmp, Kt, Lc, xd,
):  # fmt: skip
    """xdot (into xd) at (t, x, u); fills M, C, fg, tip (sweep), Mt (M + added mass), F (sum of forces)."""
    q = x[:nq]
    qd = x[nq : 2 * nq]
    _sweep(lengths, nsteps, link_data, ag, tip_mass, scheme, q, qd, True, M, C, fg, g_tip, J_tip, Jd_tip, scr)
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
    if not _chol_solve(Mt, tmp, Lc, xd[nq : 2 * nq]):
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
def _chol_solve(A, b, L, out):
    """out = A^-1 b by Cholesky (A symmetric positive definite), no allocation; False if A is not SPD."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
    return True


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
def _gravity_stiffness(
    lengths, nsteps, link_data, ag, tip_mass, scheme, q, fg0, q2, zero, M2, C2, fg2, g2, J2, Jd2, scr2, Kg,
):  # fmt: skip
    """Kg = d f_g / d q by forward differences of the sweep without C (nq sweeps)."""
    nq = q.shape[0]
    for j in range(nq):
        for a in range(nq):
            q2[a] = q[a]
        hj = 1e-7 * max(1.0, abs(q[j]))
        q2[j] += hj
        hj = q2[j] - q[j]
        _sweep(lengths, nsteps, link_data, ag, tip_mass, scheme, q2, zero, False, M2, C2, fg2, g2, J2, Jd2,
               scr2)  # fmt: skip
        for a in range(nq):
            Kg[a, j] = (fg2[a] - fg0[a]) / hj
    # symmetric (the Hessian of U_g)
    for a in range(nq):
        for b in range(a + 1, nq):
            v = 0.5 * (Kg[a, b] + Kg[b, a])
            Kg[a, b] = v
            Kg[b, a] = v


@njit(cache=True)
def _stiffness_damping(lengths, E, P, nq, x, C, J_tip, Jd_tip, K, D, Kt, tmp, q2, use_kg, Kg):
    """K = -d force/dq (+ Kg if use_kg) and D = C - d force/dqd of the effects at the last evaluated state."""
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
def _diag_state(code, P, o, nq, a, qd, z):
    """Diagonal extra state of joint a (CREEP, FRICTION): (kc, zv, zz) with force += kc z,
    zv = d zdot/d qdot, zz = d zdot/dz."""
    if code == CREEP:
        return P[o + 2 * nq + a], -P[o + nq + a], -P[o + a]
    _r, zv, zz = friction_rate(qd, z, P[o + nq + a], P[o + 2 * nq + a], P[o + 3 * nq])
    return -P[o + a], zv, zz


@njit(cache=True)
def _jacobian(
    lengths, E, P, nq, nb, nx, x, C, J_tip, Jd_tip, Mt, K, D, Kt, tmp, q2, use_kg, Kg, J,
):  # fmt: skip
    """Newton matrix d xdot / d x (into J) at the last evaluated state (model.newton_jacobian)."""
    _stiffness_damping(lengths, E, P, nq, x, C, J_tip, Jd_tip, K, D, Kt, tmp, q2, use_kg, Kg)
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
                kc, zv, zz = _diag_state(code, P, o, nq, b, x[nq + b], x[s + b])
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
def _eval_t(B, E, P, nq, nb, t, x, u, W, xd):
    """``_eval`` on the tuples B (body arrays) and W (buffers)."""
    lengths, nsteps, link_data, ag, tip_mass, scheme = B
    M, C, fg, g_tip, J_tip, Jd_tip, scr, Mt, F, p, tmp, Kt = W[0:12]
    _eval(
        lengths, nsteps, link_data, ag, tip_mass, scheme, E, P, nq, nb, t, x, u,
        M, C, fg, g_tip, J_tip, Jd_tip, scr, Mt, F, p, tmp, Kt, W[29], xd,
    )  # fmt: skip


@njit(cache=True)
def _newton_matrix(B, E, P, nq, nb, nx, half, x, use_kg, W, Hinv):
    """Hinv = (I - h/2 J)^-1 with J the Newton matrix at the last evaluated state x."""
    lengths, nsteps, link_data, ag, tip_mass, scheme = B
    M, C, fg, g_tip, J_tip, Jd_tip, scr, Mt, F, p, tmp, Kt = W[0:12]
    K, D, Kg, q2, fg2, M2, C2, g2, J2, Jd2, scr2, zero, J = W[12:25]
    if use_kg:
        _gravity_stiffness(
            lengths, nsteps, link_data, ag, tip_mass, scheme, x[:nq], fg, q2, zero, M2, C2, fg2, g2, J2, Jd2,
            scr2, Kg,
        )  # fmt: skip
    _jacobian(lengths, E, P, nq, nb, nx, x, C, J_tip, Jd_tip, Mt, K, D, Kt, tmp, q2, use_kg, Kg, J)
    H = np.eye(nx)
    for a in range(nx):
        for b in range(nx):
            H[a, b] -= half * J[a, b]
    Hinv[:, :] = np.linalg.inv(H)


@njit(cache=True)
def _lu_solve(S, piv, b):
    """b <- S^-1 b by LU with partial pivoting, S (n, n) overwritten by its factors (no allocation).

    Returns False when S is singular (b is then left partly solved)."""
    n = S.shape[0]
    for k in range(n):
        p = k
        big = abs(S[k, k])
        for i in range(k + 1, n):
            if abs(S[i, k]) > big:
                big = abs(S[i, k])
                p = i
        if not big > 0.0:
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = S[k, j]
                S[k, j] = S[p, j]
                S[p, j] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        d = 1.0 / S[k, k]
        for i in range(k + 1, n):
            f = S[i, k] * d
            if f != 0.0:
                S[i, k] = f
                for j in range(k + 1, n):
                    S[i, j] -= f * S[k, j]
                b[i] -= f * b[k]
            else:
                S[i, k] = 0.0
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= S[i, j] * b[j]
        b[i] = acc / S[i, i]
    return True


@njit(cache=True)
def _newton_solve(B, E, P, nq, nb, nx, half, x, use_kg, W, e, d):
    """d = (I - h/2 J)^-1 e with J the Newton matrix at the last evaluated state x, by the velocity
    Schur complement (no nx x nx matrix, no M^-1):

        (M + h/2 D + h^2/4 K - h^2/4 Fz Dz^-1 Zv) dv = M e_v - h/2 K e_q + h/2 Fz Dz^-1 e_z,
        dq = e_q + h/2 dv,   dz = Dz^-1 (e_z + h/2 Zv dv),   Dz = I - h/2 Zz,

    exact for the library's extra states (creep, actuator lag: Zq = 0, Zz diagonal). K includes
    the gravity stiffness in W's Kg if use_kg (built by the caller). Returns False if singular.
    """
    lengths = B[0]
    M, C, fg, g_tip, J_tip, Jd_tip, scr, Mt, F, p, tmp, Kt = W[0:12]
    K, D, Kg, q2 = W[12], W[13], W[14], W[15]
    S, piv, r = W[30], W[31], W[32]
    _stiffness_damping(lengths, E, P, nq, x, C, J_tip, Jd_tip, K, D, Kt, tmp, q2, use_kg, Kg)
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
                kc, zv, zz = _diag_state(code, P, o, nq, a, x[nq + a], x[s + a])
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
    if not _lu_solve(S, piv, r):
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
                _kc, zv, zz = _diag_state(code, P, o, nq, a, x[nq + a], x[s + a])
                d[s + a] = (e[s + a] + half * zv * r[a]) / (1.0 - half * zz)
        elif code == LAG:
            for k in range(nb):
                d[s + k] = e[s + k] / (1.0 + half / P[o])
    return True


@njit(cache=True)
def solve_dense(J, half, e):
    """(I - half J)^-1 e for a dense Newton matrix J (nx, nx) (the Python path's relinearized solve)."""
    n = J.shape[0]
    H = np.eye(n)
    for a in range(n):
        for b in range(n):
            H[a, b] -= half * J[a, b]
    return np.linalg.solve(H, e)


@njit(cache=True)
def _residual(nx, w, base, fw, half, scale, rtol, atol, e):
    """Trapezoid residual e = w - base - h/2 f(w) (in place) and its largest scaled size (nan-safe)."""
    r = 0.0
    for a in range(nx):
        e[a] = w[a] - base[a] - half * fw[a]
        sc = max(abs(w[a]), scale[a])
        ra = abs(e[a]) / (atol + rtol * sc)
        if ra > r or ra != ra:
            r = ra
    return r


@njit(cache=True)
def _accept(nx, w, fw, x, f, scale, stats, it):
    """Take the converged iterate w (and f(w)) as the new state; -1 (state unchanged) if not finite."""
    for a in range(nx):
        if not np.isfinite(w[a]):
            stats[4] = 1
            return -1
    for a in range(nx):
        x[a] = w[a]
        f[a] = fw[a]
        if abs(w[a]) > scale[a]:
            scale[a] = abs(w[a])
    stats[0] += it
    if it > stats[1]:
        stats[1] = it
    return it


@njit(cache=True)
def step_relinearized(B, E, P, nq, nb, nx, t1, h, u1, x, f, scale, tol, max_it, rebuild, use_kg, W, stats):
    """One trapezoid step like ``step_kernel``, the Newton matrix re-linearized at every iterate.

    Each Newton correction solves with M, C (the sweep of the iterate's own evaluation), the
    effects' K, D at the iterate and, if use_kg, the gravity stiffness of the step's start (rebuilt
    when ``rebuild``), by the Schur complement of ``_newton_solve`` (an nq x nq LU, no sweep). The
    predictor is the same linearly implicit step from (x, f) at the step's start. Same stopping test.
    """
    rtol, atol, relax = tol
    half = 0.5 * h
    base = W[25]
    e = W[26]
    fw = W[27]
    w = W[28]
    d = W[33]
    if rebuild and use_kg:
        lengths, nsteps, link_data, ag, tip_mass, scheme = B
        _gravity_stiffness(
            lengths, nsteps, link_data, ag, tip_mass, scheme, x[:nq], W[2], W[15], W[23], W[17], W[18],
            W[16], W[19], W[20], W[21], W[22], W[14],
        )  # fmt: skip
    for a in range(nx):
        base[a] = x[a] + half * f[a]
        e[a] = -h * f[a]
    if not _newton_solve(B, E, P, nq, nb, nx, half, x, use_kg, W, e, d):
        stats[4] = 1
        return -1
    for a in range(nx):
        w[a] = x[a] - d[a]
    it = 0
    while True:
        it += 1
        _eval_t(B, E, P, nq, nb, t1, w, u1, W, fw)
        r = _residual(nx, w, base, fw, half, scale, rtol, atol, e)
        if r <= 1.0:
            break
        if it >= max_it:
            stats[2] += 1
            break
        if r != r or not _newton_solve(B, E, P, nq, nb, nx, half, w, use_kg, W, e, d):
            stats[4] = 1
            return -1
        for a in range(nx):
            w[a] -= relax * d[a]
    return _accept(nx, w, fw, x, f, scale, stats, it)


@njit(cache=True)
def step_kernel(B, E, P, nq, nb, nx, t1, h, u1, x, f, scale, tol, max_it, rebuild, use_kg, Hinv, W, stats):
    """One trapezoid step from (x, f) to t1 with pressures u1 (x, f, scale updated in place).

    tol = (rtol, atol, relax). stats (5,) int64: [iterations, max iterations, unconverged steps,
    Newton-matrix refreshes, failed (1 if the step gave non-finite values)] are accumulated.
    Returns the iterations of this step (-1 when it diverged; x, f are then left unchanged).
    """
    rtol, atol, relax = tol
    half = 0.5 * h
    base = W[25]
    e = W[26]
    fw = W[27]
    w = W[28]
    if rebuild:
        _newton_matrix(B, E, P, nq, nb, nx, half, x, use_kg, W, Hinv)
    for a in range(nx):
        base[a] = x[a] + half * f[a]
    for a in range(nx):
        acc = 0.0
        for b in range(nx):
            acc += Hinv[a, b] * f[b]
        w[a] = x[a] + h * acc
    it = 0
    prev = np.inf
    refreshed = False
    while True:
        it += 1
        _eval_t(B, E, P, nq, nb, t1, w, u1, W, fw)
        r = _residual(nx, w, base, fw, half, scale, rtol, atol, e)
        if r <= 1.0:
            break
        if it >= max_it:
            stats[2] += 1
            break
        if r > 0.25 * prev and not refreshed:
            _newton_matrix(B, E, P, nq, nb, nx, half, w, use_kg, W, Hinv)
            refreshed = True
            stats[3] += 1
        prev = r
        for a in range(nx):
            acc = 0.0
            for b in range(nx):
                acc += Hinv[a, b] * e[b]
            w[a] -= relax * acc
    return _accept(nx, w, fw, x, f, scale, stats, it)


@njit(cache=True)
def run_kernel(
    B, E, P, nq, nb, nx, t_grid, Ug, X, Fd, i0, i1, n0, x, f, scale, tol, max_it, every, use_kg, Hinv, W,
    stats, relin=False,
):  # fmt: skip
    """Steps i0..i1-1 of the grid t_grid (n+1,) with pressures Ug (n+1, nb); fills X[i+1], Fd[i+1] (nx,).

    n0: steps since the last reset at step i0 (the Newton matrix is rebuilt when (n0 + i - i0) %
    every == 0). Returns the grid index of the step that diverged (> 0), else 0.
    """
    for i in range(i0, i1):
        h = t_grid[i + 1] - t_grid[i]
        rebuild = (n0 + i - i0) % every == 0
        if relin:
            it = step_relinearized(
                B, E, P, nq, nb, nx, t_grid[i + 1], h, Ug[i + 1], x, f, scale, tol, max_it, rebuild, use_kg,
                W, stats,
            )  # fmt: skip
        else:
            it = step_kernel(
                B, E, P, nq, nb, nx, t_grid[i + 1], h, Ug[i + 1], x, f, scale, tol, max_it, rebuild, use_kg,
                Hinv, W, stats,
            )  # fmt: skip
        if it < 0:
            return i + 1
        for a in range(nx):
            X[i + 1, a] = x[a]
            Fd[i + 1, a] = f[a]
    return 0


def buffers_tuple(ws: Any, fb: FastBuffers, J: np.ndarray) -> tuple:
    """The W tuple of the kernels from a ModelWorkspace (its dyn, M_total, F), FastBuffers and J."""
    dyn = ws.dyn
    return (
        dyn.M, dyn.C, dyn.fg, dyn.g_tip, dyn.J_tip, dyn.Jd_tip, dyn.scratch, ws.M_total, ws.F, fb.p, fb.tmp,
        fb.Kt,
        fb.K, fb.D, fb.Kg, fb.q2, fb.fg2, fb.M2, fb.C2, fb.g2, fb.J2, fb.Jd2, fb.scratch2, fb.zero, J,
        fb.base, fb.e, fb.fw, fb.w, fb.L, fb.S, fb.piv, fb.r, fb.d,
    )  # fmt: skip


__all__ = [
    "pack",
    "pack_partial",
    "Packed",
    "FastBuffers",
    "step_kernel",
    "step_relinearized",
    "run_kernel",
    "buffers_tuple",
]
