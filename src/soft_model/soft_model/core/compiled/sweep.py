"""Spatial sweeps of the MDE (seed eq. 3.31-3.40), compiled: M, C, f_g and the tip in one pass.

``sweep_rk2`` is the seed's explicit 2nd-order scheme, ``sweep_magnus4`` the exact per-step
exponential propagator with 2-point Gauss-Legendre quadrature (see :mod:`soft_model.core.dynamics`
for the maths; ``dynamics.lagrangian`` is the public entry point). ``sweep`` picks one by
``Body.scheme_id``; ``gravity_stiffness`` differentiates f_g by forward differences of the sweep.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kinematics import _ad_mat, propagate, step_constants, strain_twist

_GL_C1 = 0.5 - math.sqrt(3.0) / 6.0
_GL_C2 = 0.5 + math.sqrt(3.0) / 6.0


@njit(cache=True)
def _accumulate(
    Jn: np.ndarray,
    Jdn: np.ndarray,
    ncols: int,
    w: float,
    ms: np.ndarray,
    rho_g: float,
    a_body: np.ndarray,
    qd: np.ndarray,
    want_c: bool,
    Y: np.ndarray,
    M: np.ndarray,
    C: np.ndarray,
    fg: np.ndarray,
) -> None:
    """Add one quadrature node (weight w [m]) to M (upper triangle), C and fg.

    ms (>= 6,): slice inertia diagonal; rho_g: mass density for gravity; a_body (3,): R^T a_g.
    """
    m0 = w * ms[0]
    m1 = w * ms[1]
    m2 = w * ms[2]
    m3 = w * ms[3]
    m4 = w * ms[4]
    m5 = w * ms[5]
    for a in range(ncols):
        t0 = m0 * Jn[0, a]
        t1 = m1 * Jn[1, a]
        t2 = m2 * Jn[2, a]
        t3 = m3 * Jn[3, a]
        t4 = m4 * Jn[4, a]
        t5 = m5 * Jn[5, a]
        for b in range(a, ncols):
            M[a, b] += (
                t0 * Jn[0, b] + t1 * Jn[1, b] + t2 * Jn[2, b] + t3 * Jn[3, b] + t4 * Jn[4, b] + t5 * Jn[5, b]
            )
        fg[a] -= w * rho_g * (Jn[3, a] * a_body[0] + Jn[4, a] * a_body[1] + Jn[5, a] * a_body[2])
    if not want_c:
        return
    e = np.zeros(6)
    for r in range(6):
        acc = 0.0
        for a in range(ncols):
            acc += Jn[r, a] * qd[a]
        e[r] = acc
    ms0 = ms[0]
    ms1 = ms[1]
    ms2 = ms[2]
    ms3 = ms[3]
    ms4 = ms[4]
    ms5 = ms[5]
    for b in range(ncols):
        x0 = Jn[0, b]
        x1 = Jn[1, b]
        x2 = Jn[2, b]
        x3 = Jn[3, b]
        x4 = Jn[4, b]
        x5 = Jn[5, b]
        # ad_eta x = (w x xw, v x xw + w x xv)
        a0 = e[1] * x2 - e[2] * x1
        a1 = e[2] * x0 - e[0] * x2
        a2 = e[0] * x1 - e[1] * x0
        a3 = e[4] * x2 - e[5] * x1 + e[1] * x5 - e[2] * x4
        a4 = e[5] * x0 - e[3] * x2 + e[2] * x3 - e[0] * x5
        a5 = e[3] * x1 - e[4] * x0 + e[0] * x4 - e[1] * x3
        # y = Ms x ; -ad_eta^T y = (w x yw + v x yv, w x yv)
        y0 = ms0 * x0
        y1 = ms1 * x1
        y2 = ms2 * x2
        y3 = ms3 * x3
        y4 = ms4 * x4
        y5 = ms5 * x5
        Y[0, b] = ms0 * (Jdn[0, b] + a0) + (e[1] * y2 - e[2] * y1) + (e[4] * y5 - e[5] * y4)
        Y[1, b] = ms1 * (Jdn[1, b] + a1) + (e[2] * y0 - e[0] * y2) + (e[5] * y3 - e[3] * y5)
        Y[2, b] = ms2 * (Jdn[2, b] + a2) + (e[0] * y1 - e[1] * y0) + (e[3] * y4 - e[4] * y3)
        Y[3, b] = ms3 * (Jdn[3, b] + a3) + (e[1] * y5 - e[2] * y4)
        Y[4, b] = ms4 * (Jdn[4, b] + a4) + (e[2] * y3 - e[0] * y5)
        Y[5, b] = ms5 * (Jdn[5, b] + a5) + (e[0] * y4 - e[1] * y3)
    for a in range(ncols):
        j0 = w * Jn[0, a]
        j1 = w * Jn[1, a]
        j2 = w * Jn[2, a]
        j3 = w * Jn[3, a]
        j4 = w * Jn[4, a]
        j5 = w * Jn[5, a]
        for b in range(ncols):
            C[a, b] += j0 * Y[0, b] + j1 * Y[1, b] + j2 * Y[2, b] + j3 * Y[3, b] + j4 * Y[4, b] + j5 * Y[5, b]


@njit(cache=True)
def _tip_mass(
    tip_mass: float,
    ag: np.ndarray,
    Phi: np.ndarray,
    J: np.ndarray,
    Jd: np.ndarray,
    qd: np.ndarray,
    want_c: bool,
    Y: np.ndarray,
    M: np.ndarray,
    C: np.ndarray,
    fg: np.ndarray,
) -> None:
    """Point mass at the tip: body inertia diag(0, 0, 0, m, m, m) at sigma = L_total."""
    ms = np.zeros(6)
    ms[3:] = tip_mass
    a_body = np.empty(3)
    for r in range(3):
        a_body[r] = Phi[0, r] * ag[0] + Phi[1, r] * ag[1] + Phi[2, r] * ag[2]
    _accumulate(J, Jd, J.shape[1], 1.0, ms, tip_mass, a_body, qd, want_c, Y, M, C, fg)


@njit(cache=True)
def _finish(
    Phi: np.ndarray,
    gam: np.ndarray,
    J: np.ndarray,
    Jd: np.ndarray,
    M: np.ndarray,
    g_tip: np.ndarray,
    J_tip: np.ndarray,
    Jd_tip: np.ndarray,
) -> None:
    """Symmetric fill of M from its upper triangle, tip outputs."""
    nq = M.shape[0]
    for a in range(nq):
        for b in range(a):
            M[a, b] = M[b, a]
    for r in range(4):
        for c in range(4):
            g_tip[r, c] = 0.0
    for r in range(3):
        for c in range(3):
            g_tip[r, c] = Phi[r, c]
        g_tip[r, 3] = gam[r]
    g_tip[3, 3] = 1.0
    for r in range(6):
        for c in range(nq):
            J_tip[r, c] = J[r, c]
            Jd_tip[r, c] = Jd[r, c]


@njit(cache=True)
def _loc_y(
    L: np.ndarray, Ld: np.ndarray, e: np.ndarray, ms: np.ndarray, dl: np.ndarray, Y: np.ndarray, W: np.ndarray
) -> None:
    """Per node, body frame, for the 3 local columns L, Ld (6, 3) with twist e (6,) and local twist dl (6,).

    Y = Ms Ld + C_eta L and W = -(C_eta L + ad_dl^T Ms L), C_eta = Ms ad_e - ad_e^T Ms.
    """
    for b in range(3):
        x0, x1, x2, x3, x4, x5 = L[0, b], L[1, b], L[2, b], L[3, b], L[4, b], L[5, b]
        a0 = e[1] * x2 - e[2] * x1
        a1 = e[2] * x0 - e[0] * x2
        a2 = e[0] * x1 - e[1] * x0
        a3 = e[4] * x2 - e[5] * x1 + e[1] * x5 - e[2] * x4
        a4 = e[5] * x0 - e[3] * x2 + e[2] * x3 - e[0] * x5
        a5 = e[3] * x1 - e[4] * x0 + e[0] * x4 - e[1] * x3
        y0, y1, y2, y3, y4, y5 = ms[0] * x0, ms[1] * x1, ms[2] * x2, ms[3] * x3, ms[4] * x4, ms[5] * x5
        # C_eta x = Ms ad_e x + (w x yw + v x yv, w x yv)
        c0 = ms[0] * a0 + (e[1] * y2 - e[2] * y1) + (e[4] * y5 - e[5] * y4)
        c1 = ms[1] * a1 + (e[2] * y0 - e[0] * y2) + (e[5] * y3 - e[3] * y5)
        c2 = ms[2] * a2 + (e[0] * y1 - e[1] * y0) + (e[3] * y4 - e[4] * y3)
        c3 = ms[3] * a3 + (e[1] * y5 - e[2] * y4)
        c4 = ms[4] * a4 + (e[2] * y3 - e[0] * y5)
        c5 = ms[5] * a5 + (e[0] * y4 - e[1] * y3)
        Y[0, b] = ms[0] * Ld[0, b] + c0
        Y[1, b] = ms[1] * Ld[1, b] + c1
        Y[2, b] = ms[2] * Ld[2, b] + c2
        Y[3, b] = ms[3] * Ld[3, b] + c3
        Y[4, b] = ms[4] * Ld[4, b] + c4
        Y[5, b] = ms[5] * Ld[5, b] + c5
        # ad_dl^T y = (-dw x yw - dv x yv, -dw x yv)
        W[0, b] = -c0 + (dl[1] * y2 - dl[2] * y1) + (dl[4] * y5 - dl[5] * y4)
        W[1, b] = -c1 + (dl[2] * y0 - dl[0] * y2) + (dl[5] * y3 - dl[3] * y5)
        W[2, b] = -c2 + (dl[0] * y1 - dl[1] * y0) + (dl[3] * y4 - dl[4] * y3)
        W[3, b] = -c3 + (dl[1] * y5 - dl[2] * y4)
        W[4, b] = -c4 + (dl[2] * y3 - dl[0] * y5)
        W[5, b] = -c5 + (dl[0] * y4 - dl[1] * y3)


@njit(cache=True)
def _ET_add(R: np.ndarray, p: np.ndarray, w: float, X: np.ndarray, ncol: int, out: np.ndarray) -> None:
    """out (6, ncol) += w E^T X for E = Ad of (R, p)^-1, i.e. E^T y = (R y_w + p x (R y_v), R y_v)."""
    for b in range(ncol):
        r0 = R[0, 0] * X[3, b] + R[0, 1] * X[4, b] + R[0, 2] * X[5, b]
        r1 = R[1, 0] * X[3, b] + R[1, 1] * X[4, b] + R[1, 2] * X[5, b]
        r2 = R[2, 0] * X[3, b] + R[2, 1] * X[4, b] + R[2, 2] * X[5, b]
        out[0, b] += w * (R[0, 0] * X[0, b] + R[0, 1] * X[1, b] + R[0, 2] * X[2, b] + p[1] * r2 - p[2] * r1)
        out[1, b] += w * (R[1, 0] * X[0, b] + R[1, 1] * X[1, b] + R[1, 2] * X[2, b] + p[2] * r0 - p[0] * r2)
        out[2, b] += w * (R[2, 0] * X[0, b] + R[2, 1] * X[1, b] + R[2, 2] * X[2, b] + p[0] * r1 - p[1] * r0)
        out[3, b] += w * r0
        out[4, b] += w * r1
        out[5, b] += w * r2


@njit(cache=True)
def sweep_magnus4(
    lengths: np.ndarray,
    nsteps: np.ndarray,
    link_data: np.ndarray,
    ag: np.ndarray,
    tip_mass: float,
    q: np.ndarray,
    qd: np.ndarray,
    want_c: bool,
    M: np.ndarray,
    C: np.ndarray,
    fg: np.ndarray,
    g_tip: np.ndarray,
    J_tip: np.ndarray,
    Jd_tip: np.ndarray,
    scratch: np.ndarray,
) -> None:
    """4th-order sweep: exact SE(3) propagator per step, 2-point Gauss-Legendre quadrature.

    Composite form, O(n_s + N nq^2): within link i the columns of the earlier links are
    ``E(s) J_b`` (E the inverse adjoint of the pose relative to the link base), so their
    integrals reduce to 6x6 and 6x3 link integrals (inertia of the link seen from its base),
    contracted with J_b once per link. The sums are those of Gauss nodes carrying the exact
    J(sigma), Jd(sigma) of :mod:`soft_model.core.kinematics` (checked by the tests).
    """
    n = lengths.size
    M[:, :] = 0.0
    C[:, :] = 0.0
    fg[:] = 0.0
    J = scratch[0]
    Jd = scratch[1]
    Jo = scratch[2]
    Jdo = scratch[3]
    Ytip = scratch[4]
    J[:, :] = 0.0
    Jd[:, :] = 0.0
    Phi = np.eye(3)
    gam = np.zeros(3)
    xi = np.empty(6)
    xid = np.empty(6)
    Rc = np.empty((4, 3, 3))
    pc = np.empty((4, 3))
    TJc = np.empty((4, 6, 3))
    TdJc = np.empty((4, 6, 3))
    dc = np.empty((4, 6))
    # per Gauss family k (nodes at (m + c_k) h): local columns, their rate, pose rel. the link base
    LF = np.empty((2, 6, 3))
    LdF = np.empty((2, 6, 3))
    RF = np.empty((2, 3, 3))
    pF = np.empty((2, 3))
    L = np.empty((6, 3))
    Ld = np.empty((6, 3))
    Ln = np.empty((6, 3))
    Ldn = np.empty((6, 3))
    Y = np.empty((6, 3))
    Wm = np.empty((6, 3))
    MsL = np.empty((6, 3))
    Rm = np.empty((3, 3))
    Rn = np.empty((3, 3))
    pn = np.empty(3)
    A6 = np.empty((6, 6))
    N6 = np.empty((6, 6))
    D = np.empty((6, 3))
    F1 = np.empty((6, 3))
    F2 = np.empty((6, 3))
    Mll = np.empty((3, 3))
    Cll = np.empty((3, 3))
    fl = np.empty(3)
    eb = np.empty(6)
    e = np.empty(6)
    dl = np.empty(6)
    a_b = np.empty(3)
    a_n = np.empty(3)
    P1 = np.empty(3)
    Bm = np.empty((6, 6))
    adE = np.empty((6, 6))
    for i in range(n):
        strain_twist(q, qd, i, xi, xid)
        ns = nsteps[i]
        h = lengths[i] / ns
        step_constants(xi, xid, _GL_C1 * h, Rc[0], pc[0], TJc[0], TdJc[0], dc[0])
        step_constants(xi, xid, _GL_C2 * h, Rc[1], pc[1], TJc[1], TdJc[1], dc[1])
        step_constants(xi, xid, h, Rc[2], pc[2], TJc[2], TdJc[2], dc[2])
        step_constants(xi, xid, lengths[i], Rc[3], pc[3], TJc[3], TdJc[3], dc[3])
        for k in range(2):
            LF[k] = TJc[k]
            LdF[k] = TdJc[k]
            RF[k] = Rc[k]
            pF[k] = pc[k]
        npv = 3 * i
        col0 = npv
        ms = link_data[i, 1:7]
        rho = link_data[i, 0]
        cross = npv > 0
        for r in range(6):
            acc = 0.0
            for a in range(npv):
                acc += J[r, a] * qd[a]
            eb[r] = acc
        for r in range(3):
            a_b[r] = Phi[0, r] * ag[0] + Phi[1, r] * ag[1] + Phi[2, r] * ag[2]
        A6[:, :] = 0.0
        N6[:, :] = 0.0
        D[:, :] = 0.0
        F1[:, :] = 0.0
        F2[:, :] = 0.0
        Mll[:, :] = 0.0
        Cll[:, :] = 0.0
        fl[:] = 0.0
        P1[:] = 0.0
        w = 0.5 * h
        Rh = Rc[2]
        ph = pc[2]
        for m in range(ns):
            for k in range(2):
                # local columns at the node (body frame), pose of the node relative to the link base
                Ln = LF[k]
                Ldn = LdF[k]
                Rn = RF[k]
                pn = pF[k]
                for r in range(6):
                    dl[r] = Ln[r, 0] * qd[col0] + Ln[r, 1] * qd[col0 + 1] + Ln[r, 2] * qd[col0 + 2]
                # node twist e = E eb + dl, E x = (Rn^T xw, Rn^T (xv - pn x xw))
                t0 = eb[3] - (pn[1] * eb[2] - pn[2] * eb[1])
                t1 = eb[4] - (pn[2] * eb[0] - pn[0] * eb[2])
                t2 = eb[5] - (pn[0] * eb[1] - pn[1] * eb[0])
                for r in range(3):
                    e[r] = Rn[0, r] * eb[0] + Rn[1, r] * eb[1] + Rn[2, r] * eb[2] + dl[r]
                    e[3 + r] = Rn[0, r] * t0 + Rn[1, r] * t1 + Rn[2, r] * t2 + dl[3 + r]
                    a_n[r] = Rn[0, r] * a_b[0] + Rn[1, r] * a_b[1] + Rn[2, r] * a_b[2]
                # local-local block
                for a in range(3):
                    for b in range(3):
                        acc = 0.0
                        for r in range(6):
                            acc += Ln[r, a] * ms[r] * Ln[r, b]
                        Mll[a, b] += w * acc
                    fl[a] -= w * rho * (Ln[3, a] * a_n[0] + Ln[4, a] * a_n[1] + Ln[5, a] * a_n[2])
                if want_c:
                    _loc_y(Ln, Ldn, e, ms, dl, Y, Wm)
                    for a in range(3):
                        for b in range(3):
                            acc = 0.0
                            for r in range(6):
                                acc += Ln[r, a] * Y[r, b]
                            Cll[a, b] += w * acc
                if cross:
                    for r in range(6):
                        for b in range(3):
                            MsL[r, b] = ms[r] * Ln[r, b]
                    _ET_add(Rn, pn, w, MsL, 3, F1)
                    for r in range(3):
                        P1[r] += w * pn[r]
                    # A_node = [[sum_k ms_k r_k r_k^T - m p^ p^, m p^], [-m p^, m I]]
                    mm = ms[3]
                    px, py, pz = pn[0], pn[1], pn[2]
                    pp = px * px + py * py + pz * pz
                    for r in range(3):
                        for cc in range(3):
                            acc = 0.0
                            for kk in range(3):
                                acc += ms[kk] * Rn[r, kk] * Rn[cc, kk]
                            # -p^ p^ = pp I - p p^T
                            acc -= mm * pn[r] * pn[cc]
                            if r == cc:
                                acc += mm * pp
                            Bm[r, cc] = acc
                            Bm[3 + r, 3 + cc] = mm if r == cc else 0.0
                    # m p^ in the upper right, -m p^ lower left
                    Bm[0, 3] = 0.0
                    Bm[0, 4] = -mm * pz
                    Bm[0, 5] = mm * py
                    Bm[1, 3] = mm * pz
                    Bm[1, 4] = 0.0
                    Bm[1, 5] = -mm * px
                    Bm[2, 3] = -mm * py
                    Bm[2, 4] = mm * px
                    Bm[2, 5] = 0.0
                    for r in range(3):
                        for cc in range(3):
                            Bm[3 + r, cc] = Bm[cc, 3 + r]
                    for r in range(6):
                        for cc in range(6):
                            A6[r, cc] += w * Bm[r, cc]
                    if want_c:
                        _ET_add(Rn, pn, w, Y, 3, D)
                        _ET_add(Rn, pn, w, Wm, 3, F2)
                        # N6 += w ad_{d'}^T A_node, d' = Ad_{g_n} dl = (Rn dw, pn x (Rn dw) + Rn dv)
                        o0 = Rn[0, 0] * dl[0] + Rn[0, 1] * dl[1] + Rn[0, 2] * dl[2]
                        o1 = Rn[1, 0] * dl[0] + Rn[1, 1] * dl[1] + Rn[1, 2] * dl[2]
                        o2 = Rn[2, 0] * dl[0] + Rn[2, 1] * dl[1] + Rn[2, 2] * dl[2]
                        u0 = Rn[0, 0] * dl[3] + Rn[0, 1] * dl[4] + Rn[0, 2] * dl[5] + py * o2 - pz * o1
                        u1 = Rn[1, 0] * dl[3] + Rn[1, 1] * dl[4] + Rn[1, 2] * dl[5] + pz * o0 - px * o2
                        u2 = Rn[2, 0] * dl[3] + Rn[2, 1] * dl[4] + Rn[2, 2] * dl[5] + px * o1 - py * o0
                        for cc in range(6):
                            y0, y1, y2 = Bm[0, cc], Bm[1, cc], Bm[2, cc]
                            y3, y4, y5 = Bm[3, cc], Bm[4, cc], Bm[5, cc]
                            N6[0, cc] -= w * ((o1 * y2 - o2 * y1) + (u1 * y5 - u2 * y4))
                            N6[1, cc] -= w * ((o2 * y0 - o0 * y2) + (u2 * y3 - u0 * y5))
                            N6[2, cc] -= w * ((o0 * y1 - o1 * y0) + (u0 * y4 - u1 * y3))
                            N6[3, cc] -= w * (o1 * y5 - o2 * y4)
                            N6[4, cc] -= w * (o2 * y3 - o0 * y5)
                            N6[5, cc] -= w * (o0 * y4 - o1 * y3)
                if m + 1 < ns:
                    # advance this family by one step h: g <- g exp(h xi), exact
                    propagate(Ln, Ldn, 3, 0, Rh, ph, TJc[2], TdJc[2], dc[2], L, Ld)
                    Ln[:, :] = L
                    Ldn[:, :] = Ld
                    for r in range(3):
                        pn[r] += Rn[r, 0] * ph[0] + Rn[r, 1] * ph[1] + Rn[r, 2] * ph[2]
                    for r in range(3):
                        r0, r1, r2 = Rn[r, 0], Rn[r, 1], Rn[r, 2]
                        for cc in range(3):
                            Rm[r, cc] = r0 * Rh[0, cc] + r1 * Rh[1, cc] + r2 * Rh[2, cc]
                    Rn[:, :] = Rm
        # ---- contract the link integrals
        for a in range(3):
            for b in range(a, 3):
                M[col0 + a, col0 + b] += Mll[a, b]
            fg[col0 + a] += fl[a]
            if want_c:
                for b in range(3):
                    C[col0 + a, col0 + b] += Cll[a, b]
        if cross:
            # M[P, P] += J_b^T A6 J_b ; M[P, Q] += J_b^T F1
            for a in range(npv):
                for k in range(6):
                    acc = 0.0
                    for r in range(6):
                        acc += J[r, a] * A6[r, k]
                    Jo[k, a] = acc  # (A6^T J_b)[:, a] = (J_b^T A6)^T
                for b in range(a, npv):
                    acc = 0.0
                    for k in range(6):
                        acc += Jo[k, a] * J[k, b]
                    M[a, b] += acc
                for b in range(3):
                    acc = 0.0
                    for r in range(6):
                        acc += J[r, a] * F1[r, b]
                    M[a, col0 + b] += acc
                # fg[P] += J_b^T f6, f6 = -rho (P1 x a_b, L a_b)
                f0 = -rho * (P1[1] * a_b[2] - P1[2] * a_b[1])
                f1 = -rho * (P1[2] * a_b[0] - P1[0] * a_b[2])
                f2 = -rho * (P1[0] * a_b[1] - P1[1] * a_b[0])
                hl = lengths[i]
                fg[a] += J[0, a] * f0 + J[1, a] * f1 + J[2, a] * f2
                fg[a] += -rho * hl * (J[3, a] * a_b[0] + J[4, a] * a_b[1] + J[5, a] * a_b[2])
            if want_c:
                # K = A6 ad_eb - ad_eb^T A6 - N6 ; C[P,P] += J_b^T (A6 Jd_b + K J_b), Bm <- K
                _ad_mat(eb, adE)
                for r in range(6):
                    for cc in range(6):
                        acc = -N6[r, cc]
                        for k in range(6):
                            acc += A6[r, k] * adE[k, cc] - adE[k, r] * A6[k, cc]
                        Bm[r, cc] = acc
                for a in range(npv):
                    for k in range(6):
                        acc1 = 0.0
                        acc2 = 0.0
                        for r in range(6):
                            acc1 += J[r, a] * A6[r, k]
                            acc2 += J[r, a] * Bm[r, k]
                        Jo[k, a] = acc1
                        Jdo[k, a] = acc2
                    for b in range(npv):
                        acc = 0.0
                        for k in range(6):
                            acc += Jo[k, a] * Jd[k, b] + Jdo[k, a] * J[k, b]
                        C[a, b] += acc
                    for b in range(3):
                        acc = 0.0
                        acc2 = 0.0
                        for r in range(6):
                            acc += J[r, a] * D[r, b]
                            acc2 += F1[r, b] * Jd[r, a] + F2[r, b] * J[r, a]
                        C[a, col0 + b] += acc
                        C[col0 + b, a] += acc2
        # ---- move J, Jd, pose to the link end (exact propagator over the whole link)
        ncols = npv + 3
        propagate(J, Jd, ncols, col0, Rc[3], pc[3], TJc[3], TdJc[3], dc[3], Jo, Jdo)
        for r in range(6):
            for cc in range(ncols):
                J[r, cc] = Jo[r, cc]
                Jd[r, cc] = Jdo[r, cc]
        RL = Rc[3]
        for r in range(3):
            gam[r] += Phi[r, 0] * pc[3, 0] + Phi[r, 1] * pc[3, 1] + Phi[r, 2] * pc[3, 2]
        for r in range(3):
            r0, r1, r2 = Phi[r, 0], Phi[r, 1], Phi[r, 2]
            for cc in range(3):
                Rm[r, cc] = r0 * RL[0, cc] + r1 * RL[1, cc] + r2 * RL[2, cc]
        Phi[:, :] = Rm
    if tip_mass > 0.0:
        _tip_mass(tip_mass, ag, Phi, J, Jd, qd, want_c, Ytip, M, C, fg)
    _finish(Phi, gam, J, Jd, M, g_tip, J_tip, Jd_tip)


@njit(cache=True)
def _rk2_rate(
    xi: np.ndarray,
    xid: np.ndarray,
    J: np.ndarray,
    Jd: np.ndarray,
    ncols: int,
    col0: int,
    dJ: np.ndarray,
    dJd: np.ndarray,
) -> None:
    """Body-frame MDE rates dJ = -ad_xi J + J* Theta, dJd = -ad_xi Jd - ad_xid J (6, nq)."""
    w0, w1, w2, v0, v1, v2 = xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]
    u0, u1, u2, z0, z1, z2 = xid[0], xid[1], xid[2], xid[3], xid[4], xid[5]
    for b in range(ncols):
        x0, x1, x2, x3, x4, x5 = J[0, b], J[1, b], J[2, b], J[3, b], J[4, b], J[5, b]
        y0, y1, y2, y3, y4, y5 = Jd[0, b], Jd[1, b], Jd[2, b], Jd[3, b], Jd[4, b], Jd[5, b]
        dJ[0, b] = -(w1 * x2 - w2 * x1)
        dJ[1, b] = -(w2 * x0 - w0 * x2)
        dJ[2, b] = -(w0 * x1 - w1 * x0)
        dJ[3, b] = -(v1 * x2 - v2 * x1 + w1 * x5 - w2 * x4)
        dJ[4, b] = -(v2 * x0 - v0 * x2 + w2 * x3 - w0 * x5)
        dJ[5, b] = -(v0 * x1 - v1 * x0 + w0 * x4 - w1 * x3)
        dJd[0, b] = -(w1 * y2 - w2 * y1) - (u1 * x2 - u2 * x1)
        dJd[1, b] = -(w2 * y0 - w0 * y2) - (u2 * x0 - u0 * x2)
        dJd[2, b] = -(w0 * y1 - w1 * y0) - (u0 * x1 - u1 * x0)
        dJd[3, b] = -(v1 * y2 - v2 * y1 + w1 * y5 - w2 * y4) - (z1 * x2 - z2 * x1 + u1 * x5 - u2 * x4)
        dJd[4, b] = -(v2 * y0 - v0 * y2 + w2 * y3 - w0 * y5) - (z2 * x0 - z0 * x2 + u2 * x3 - u0 * x5)
        dJd[5, b] = -(v0 * y1 - v1 * y0 + w0 * y4 - w1 * y3) - (z0 * x1 - z1 * x0 + u0 * x4 - u1 * x3)
    dJ[5, col0] += 1.0
    dJ[1, col0 + 1] += 1.0
    dJ[0, col0 + 2] -= 1.0


@njit(cache=True)
def sweep_rk2(
    lengths: np.ndarray,
    nsteps: np.ndarray,
    link_data: np.ndarray,
    ag: np.ndarray,
    tip_mass: float,
    q: np.ndarray,
    qd: np.ndarray,
    want_c: bool,
    M: np.ndarray,
    C: np.ndarray,
    fg: np.ndarray,
    g_tip: np.ndarray,
    J_tip: np.ndarray,
    Jd_tip: np.ndarray,
    scratch: np.ndarray,
) -> None:
    """The seed's explicit 2nd-order (Heun) sweep of the MDE, body-frame form."""
    n = lengths.size
    nq = q.size
    M[:, :] = 0.0
    C[:, :] = 0.0
    fg[:] = 0.0
    J = scratch[0]
    Jd = scratch[1]
    Jp = scratch[2]
    Jdp = scratch[3]
    Y = scratch[4]
    k1 = scratch[5]
    k1d = scratch[6]
    for arr in (J, Jd, Jp, Jdp, k1, k1d):
        arr[:, :] = 0.0
    k2 = np.zeros((6, nq))
    k2d = np.zeros((6, nq))
    Phi = np.eye(3)
    gam = np.zeros(3)
    xi = np.empty(6)
    xid = np.empty(6)
    a_b = np.empty(3)
    dPhi1 = np.empty((3, 3))
    Phip = np.empty((3, 3))
    dgam1 = np.empty(3)
    for i in range(n):
        strain_twist(q, qd, i, xi, xid)
        ns = nsteps[i]
        h = lengths[i] / ns
        ncols = 3 * (i + 1)
        col0 = 3 * i
        ms = link_data[i, 1:7]
        rho = link_data[i, 0]
        G = np.zeros((3, 3))
        G[0, 1] = -xi[2]
        G[0, 2] = xi[1]
        G[1, 0] = xi[2]
        G[1, 2] = -xi[0]
        G[2, 0] = -xi[1]
        G[2, 1] = xi[0]
        for _ in range(ns):
            # node at the step start
            for r in range(3):
                a_b[r] = Phi[0, r] * ag[0] + Phi[1, r] * ag[1] + Phi[2, r] * ag[2]
            _accumulate(J, Jd, ncols, 0.5 * h, ms, rho, a_b, qd, want_c, Y, M, C, fg)
            # predictor (Euler): Phi' = Phi Gamma^, gamma' = Phi U, J' = -ad_xi J + J* Theta, ...
            _rk2_rate(xi, xid, J, Jd, ncols, col0, k1, k1d)
            for r in range(3):
                for cc in range(3):
                    dPhi1[r, cc] = Phi[r, 0] * G[0, cc] + Phi[r, 1] * G[1, cc] + Phi[r, 2] * G[2, cc]
                dgam1[r] = Phi[r, 2] * xi[5]
            for r in range(6):
                for col in range(ncols):
                    Jp[r, col] = J[r, col] + h * k1[r, col]
                    Jdp[r, col] = Jd[r, col] + h * k1d[r, col]
            for r in range(3):
                for cc in range(3):
                    Phip[r, cc] = Phi[r, cc] + h * dPhi1[r, cc]
            # node at the predicted step end
            for r in range(3):
                a_b[r] = Phip[0, r] * ag[0] + Phip[1, r] * ag[1] + Phip[2, r] * ag[2]
            _accumulate(Jp, Jdp, ncols, 0.5 * h, ms, rho, a_b, qd, want_c, Y, M, C, fg)
            # corrector (trapezoid)
            _rk2_rate(xi, xid, Jp, Jdp, ncols, col0, k2, k2d)
            for r in range(6):
                for col in range(ncols):
                    J[r, col] += 0.5 * h * (k1[r, col] + k2[r, col])
                    Jd[r, col] += 0.5 * h * (k1d[r, col] + k2d[r, col])
            for r in range(3):
                gam[r] += 0.5 * h * (dgam1[r] + Phip[r, 2] * xi[5])
                for cc in range(3):
                    Phi[r, cc] += (
                        0.5
                        * h
                        * (
                            dPhi1[r, cc]
                            + Phip[r, 0] * G[0, cc]
                            + Phip[r, 1] * G[1, cc]
                            + Phip[r, 2] * G[2, cc]
                        )
                    )
    if tip_mass > 0.0:
        _tip_mass(tip_mass, ag, Phi, J, Jd, qd, want_c, Y, M, C, fg)
    _finish(Phi, gam, J, Jd, M, g_tip, J_tip, Jd_tip)


@njit(cache=True)
def sweep(B, q, qd, want_c, M, C, fg, g_tip, J_tip, Jd_tip, scratch):
    """The sweep of ``B.scheme`` (0 rk2, 1 magnus4) at (q, qd) into M, C, fg and the tip (C if ``want_c``)."""
    if B.scheme == 0:
        sweep_rk2(B.lengths, B.nsteps, B.link_data, B.gravity, B.tip_mass, q, qd, want_c, M, C, fg, g_tip,
                  J_tip, Jd_tip, scratch)  # fmt: skip
    else:
        sweep_magnus4(B.lengths, B.nsteps, B.link_data, B.gravity, B.tip_mass, q, qd, want_c, M, C, fg, g_tip,
                      J_tip, Jd_tip, scratch)  # fmt: skip


@njit(cache=True)
def gravity_stiffness(B, q, W):
    """W.Kg = d f_g / d q (nq, nq) at q, by forward differences of the sweep without C (nq sweeps),
    symmetrized (the Hessian of U_g); W.fg must hold f_g at q. Uses W's second-sweep buffers."""
    nq = q.shape[0]
    q2 = W.q2
    Kg = W.Kg
    for j in range(nq):
        for a in range(nq):
            q2[a] = q[a]
        hj = 1e-7 * max(1.0, abs(q[j]))
        q2[j] += hj
        hj = q2[j] - q[j]
        sweep(B, q2, W.zero, False, W.M2, W.C2, W.fg2, W.g2, W.J2, W.Jd2, W.scratch2)
        for a in range(nq):
            Kg[a, j] = (W.fg2[a] - W.fg[a]) / hj
    for a in range(nq):
        for b in range(a + 1, nq):
            v = 0.5 * (Kg[a, b] + Kg[b, a])
            Kg[a, b] = v
            Kg[b, a] = v
