"""Kinematics of the piece-wise constant curvature (PCC) robot (seed eq. 3.7-3.17, 3.28-3.30).

Link i (0-based here) has the body-frame strain twist, constant along the link,

    xi_i = (Gamma, U) = (-ky_i, kx_i, 0, 0, 0, 1 + eps_i)      (eq. 3.10-3.11)

and ``g' = g hat6(xi)``. The body Jacobian obeys ``J' = -ad(xi) J + J* Theta`` (eq. 3.15, 3.30)
and its time derivative ``Jd' = -ad(xi) Jd - ad(xi_dot) J``. Within a link all three have an
exact solution over a step of length s (``X = s xi``, ``Xd = s xi_dot``):

    g(s)  = g(0) exp(X)
    J(s)  = Ad_{exp(-X)} J(0) + s T(X) J*
    Jd(s) = Ad_{exp(-X)} Jd(0) - ad(delta) Ad_{exp(-X)} J(0) + s dT/dt J*,   delta = T(X) Xd

with the tangent operator ``T(X) = sum_k (-ad_X)^k / (k+1)! = I - B ad_X + C ad_X^2``. The
two-term closed form holds because for a PCC strain omega is orthogonal to v, so
``ad_X^3 = -theta^2 ad_X`` (a zero-pitch screw). A, B, C are the Rodrigues coefficients of
``theta^2`` (series near zero, Remark 3.2), so nothing here divides by the curvature.

Functions here are exact (no spatial discretization): they are the reference for the
spatial schemes of :mod:`soft_model.core.dynamics`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .lie import rodrigues_coeffs, rodrigues_coeffs_ds

if TYPE_CHECKING:  # pragma: no cover
    from .body import Body

# joint-axis matrix J* (eq. 3.16): d xi / d (eps, kx, ky); columns map to rows (5, 1, 0) with sign (+, +, -)
JSTAR = np.array(
    [
        [0.0, 0.0, -1.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
    ]
)


@njit(cache=True)
def strain_twist(q: np.ndarray, qd: np.ndarray, i: int, xi: np.ndarray, xid: np.ndarray) -> None:
    """Write the strain twist xi (6,) [1/m, -] of link i and its rate xid (6,) [1/(m s), 1/s]."""
    xi[0] = -q[3 * i + 2]
    xi[1] = q[3 * i + 1]
    xi[2] = 0.0
    xi[3] = 0.0
    xi[4] = 0.0
    xi[5] = 1.0 + q[3 * i]
    xid[0] = -qd[3 * i + 2]
    xid[1] = qd[3 * i + 1]
    xid[2] = 0.0
    xid[3] = 0.0
    xid[4] = 0.0
    xid[5] = qd[3 * i]


@njit(cache=True)
def _ad_mat(x: np.ndarray, out: np.ndarray) -> None:
    """out (6, 6) = ad(x) = [[w^, 0], [v^, w^]] for x = (w, v) (6,)."""
    out[:, :] = 0.0
    for blk in range(2):
        o = 3 * blk
        out[o + 0, o + 1] = -x[2]
        out[o + 0, o + 2] = x[1]
        out[o + 1, o + 0] = x[2]
        out[o + 1, o + 2] = -x[0]
        out[o + 2, o + 0] = -x[1]
        out[o + 2, o + 1] = x[0]
    out[3, 1] = -x[5]
    out[3, 2] = x[4]
    out[4, 0] = x[5]
    out[4, 2] = -x[3]
    out[5, 0] = -x[4]
    out[5, 1] = x[3]


@njit(cache=True)
def _adv(x: tuple, y: tuple) -> tuple:
    """ad(x) y for 6-tuples x = (omega, v), y: (omega x y_w, v x y_w + omega x y_v)."""
    return (
        x[1] * y[2] - x[2] * y[1],
        x[2] * y[0] - x[0] * y[2],
        x[0] * y[1] - x[1] * y[0],
        x[4] * y[2] - x[5] * y[1] + x[1] * y[5] - x[2] * y[4],
        x[5] * y[0] - x[3] * y[2] + x[2] * y[3] - x[0] * y[5],
        x[3] * y[1] - x[4] * y[0] + x[0] * y[4] - x[1] * y[3],
    )


@njit(cache=True)
def step_constants(
    xi: np.ndarray,
    xid: np.ndarray,
    s: float,
    R: np.ndarray,
    p: np.ndarray,
    TJ: np.ndarray,
    TdJ: np.ndarray,
    delta: np.ndarray,
) -> None:
    """Exact one-link propagator over a material length s [m] for a constant PCC strain.

    Args:
        xi: strain twist (6,), omega part orthogonal to v part (zero-pitch screw).
        xid: its time derivative (6,), of the same form.
        s: step length [m] (rest length).
        R: out, rotation (3, 3) of ``exp(s xi)``.
        p: out, translation (3,) [m] of ``exp(s xi)``.
        TJ: out, ``s T(s xi) J*`` (6, 3): the link's own Jacobian columns gained over the step.
        TdJ: out, its time derivative (6, 3).
        delta: out, body velocity ``T(s xi) s xid`` (6,) of the step transform (= TJ @ qd_link).
    """
    X = (s * xi[0], s * xi[1], s * xi[2], s * xi[3], s * xi[4], s * xi[5])
    Xd = (s * xid[0], s * xid[1], s * xid[2], s * xid[3], s * xid[4], s * xid[5])
    th2 = X[0] * X[0] + X[1] * X[1] + X[2] * X[2]
    th2d = 2.0 * (X[0] * Xd[0] + X[1] * Xd[1] + X[2] * Xd[2])
    a, b, c = rodrigues_coeffs(th2)
    da, db, dc = rodrigues_coeffs_ds(th2)
    bd = db * th2d
    cd = dc * th2d
    # R = I + a W + b W^2, W = hat(omega); W^2 = w w^T - th2 I
    w0, w1, w2 = X[0], X[1], X[2]
    R[0, 0] = 1.0 + b * (w0 * w0 - th2)
    R[1, 1] = 1.0 + b * (w1 * w1 - th2)
    R[2, 2] = 1.0 + b * (w2 * w2 - th2)
    R[0, 1] = -a * w2 + b * w0 * w1
    R[1, 0] = a * w2 + b * w0 * w1
    R[0, 2] = a * w1 + b * w0 * w2
    R[2, 0] = -a * w1 + b * w0 * w2
    R[1, 2] = -a * w0 + b * w1 * w2
    R[2, 1] = a * w0 + b * w1 * w2
    # p = (I + b W + c W^2) v
    v0, v1, v2 = X[3], X[4], X[5]
    wv = w0 * v0 + w1 * v1 + w2 * v2
    p[0] = v0 + b * (w1 * v2 - w2 * v1) + c * (w0 * wv - th2 * v0)
    p[1] = v1 + b * (w2 * v0 - w0 * v2) + c * (w1 * wv - th2 * v1)
    p[2] = v2 + b * (w0 * v1 - w1 * v0) + c * (w2 * wv - th2 * v2)
    # T e = e - b ad_X e + c ad_X^2 e and its rate, for e = s J* columns (e5, e1, -e0)
    for k in range(3):
        if k == 0:
            e = (0.0, 0.0, 0.0, 0.0, 0.0, s)
        elif k == 1:
            e = (0.0, s, 0.0, 0.0, 0.0, 0.0)
        else:
            e = (-s, 0.0, 0.0, 0.0, 0.0, 0.0)
        u = _adv(X, e)
        uu = _adv(X, u)
        ud = _adv(Xd, e)
        m1 = _adv(Xd, u)
        m2 = _adv(X, ud)
        for r in range(6):
            TJ[r, k] = e[r] - b * u[r] + c * uu[r]
            TdJ[r, k] = -bd * u[r] - b * ud[r] + cd * uu[r] + c * (m1[r] + m2[r])
    # delta = T(X) Xd with Xd = s J* qd_link, qd_link = (xid[5], xid[1], -xid[0])
    for r in range(6):
        delta[r] = TJ[r, 0] * xid[5] + TJ[r, 1] * xid[1] - TJ[r, 2] * xid[0]


@njit(cache=True)
def propagate(
    J: np.ndarray,
    Jd: np.ndarray,
    ncols: int,
    col0: int,
    R: np.ndarray,
    p: np.ndarray,
    TJ: np.ndarray,
    TdJ: np.ndarray,
    delta: np.ndarray,
    Jo: np.ndarray,
    Jdo: np.ndarray,
) -> None:
    """Exact propagation of the body Jacobian J (6, nq) and its rate Jd (6, nq) over one step.

    Only the first ``ncols`` columns are touched (later links have zero columns); the step's
    link owns columns ``col0 .. col0+2``. Writes Jo, Jdo (6, nq), which must not alias J, Jd.
    """
    dw0 = delta[0]
    dw1 = delta[1]
    dw2 = delta[2]
    dv0 = delta[3]
    dv1 = delta[4]
    dv2 = delta[5]
    for col in range(ncols):
        x0 = J[0, col]
        x1 = J[1, col]
        x2 = J[2, col]
        # t = x_v - p x x_w
        t0 = J[3, col] - (p[1] * x2 - p[2] * x1)
        t1 = J[4, col] - (p[2] * x0 - p[0] * x2)
        t2 = J[5, col] - (p[0] * x1 - p[1] * x0)
        ew0 = R[0, 0] * x0 + R[1, 0] * x1 + R[2, 0] * x2
        ew1 = R[0, 1] * x0 + R[1, 1] * x1 + R[2, 1] * x2
        ew2 = R[0, 2] * x0 + R[1, 2] * x1 + R[2, 2] * x2
        ev0 = R[0, 0] * t0 + R[1, 0] * t1 + R[2, 0] * t2
        ev1 = R[0, 1] * t0 + R[1, 1] * t1 + R[2, 1] * t2
        ev2 = R[0, 2] * t0 + R[1, 2] * t1 + R[2, 2] * t2
        Jo[0, col] = ew0
        Jo[1, col] = ew1
        Jo[2, col] = ew2
        Jo[3, col] = ev0
        Jo[4, col] = ev1
        Jo[5, col] = ev2
        y0 = Jd[0, col]
        y1 = Jd[1, col]
        y2 = Jd[2, col]
        u0 = Jd[3, col] - (p[1] * y2 - p[2] * y1)
        u1 = Jd[4, col] - (p[2] * y0 - p[0] * y2)
        u2 = Jd[5, col] - (p[0] * y1 - p[1] * y0)
        # Ad_{exp(-X)} Jd - ad(delta) Ad_{exp(-X)} J
        Jdo[0, col] = R[0, 0] * y0 + R[1, 0] * y1 + R[2, 0] * y2 - (dw1 * ew2 - dw2 * ew1)
        Jdo[1, col] = R[0, 1] * y0 + R[1, 1] * y1 + R[2, 1] * y2 - (dw2 * ew0 - dw0 * ew2)
        Jdo[2, col] = R[0, 2] * y0 + R[1, 2] * y1 + R[2, 2] * y2 - (dw0 * ew1 - dw1 * ew0)
        Jdo[3, col] = (
            R[0, 0] * u0 + R[1, 0] * u1 + R[2, 0] * u2 - (dw1 * ev2 - dw2 * ev1) - (dv1 * ew2 - dv2 * ew1)
        )
        Jdo[4, col] = (
            R[0, 1] * u0 + R[1, 1] * u1 + R[2, 1] * u2 - (dw2 * ev0 - dw0 * ev2) - (dv2 * ew0 - dv0 * ew2)
        )
        Jdo[5, col] = (
            R[0, 2] * u0 + R[1, 2] * u1 + R[2, 2] * u2 - (dw0 * ev1 - dw1 * ev0) - (dv0 * ew1 - dv1 * ew0)
        )
    for k in range(3):
        for r in range(6):
            Jo[r, col0 + k] += TJ[r, k]
            Jdo[r, col0 + k] += TdJ[r, k]


@njit(cache=True)
def kin_at(
    lengths: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    sigma: float,
    g: np.ndarray,
    J: np.ndarray,
    Jd: np.ndarray,
) -> None:
    """Exact pose g (4, 4), body Jacobian J (6, nq) and its rate Jd (6, nq) at sigma [m].

    sigma is clipped to [0, sum(lengths)].
    """
    n = lengths.size
    nq = q.size
    Phi = np.eye(3)
    gam = np.zeros(3)
    J[:, :] = 0.0
    Jd[:, :] = 0.0
    Jo = np.zeros((6, nq))
    Jdo = np.zeros((6, nq))
    R = np.empty((3, 3))
    p = np.empty(3)
    TJ = np.empty((6, 3))
    TdJ = np.empty((6, 3))
    delta = np.empty(6)
    xi = np.empty(6)
    xid = np.empty(6)
    s0 = 0.0
    sig = max(0.0, sigma)
    for i in range(n):
        s = min(lengths[i], sig - s0)
        if s <= 0.0:
            break
        strain_twist(q, qd, i, xi, xid)
        step_constants(xi, xid, s, R, p, TJ, TdJ, delta)
        ncols = 3 * (i + 1)
        propagate(J, Jd, ncols, 3 * i, R, p, TJ, TdJ, delta, Jo, Jdo)
        J[:, :ncols] = Jo[:, :ncols]
        Jd[:, :ncols] = Jdo[:, :ncols]
        gam += Phi @ p
        Phi = Phi @ R
        s0 += lengths[i]
    g[:, :] = 0.0
    g[:3, :3] = Phi
    g[:3, 3] = gam
    g[3, 3] = 1.0


@njit(cache=True)
def backbone_kernel(lengths: np.ndarray, q: np.ndarray, sigmas: np.ndarray, out: np.ndarray) -> None:
    """Backbone points out (n, 3) [m] at non-decreasing material coordinates sigmas (n,) [m]."""
    n = lengths.size
    xi = np.empty(6)
    xid = np.empty(6)
    zero = np.zeros(q.size)
    R = np.empty((3, 3))
    p = np.empty(3)
    TJ = np.empty((6, 3))
    TdJ = np.empty((6, 3))
    delta = np.empty(6)
    Phi = np.eye(3)
    gam = np.zeros(3)
    i = 0
    s0 = 0.0  # start of link i
    sb = 0.0  # material coordinate of (Phi, gam)
    for k in range(sigmas.size):
        sk = max(sigmas[k], sb)
        while i < n - 1 and sk > s0 + lengths[i]:
            # move (Phi, gam) to the end of link i
            strain_twist(q, zero, i, xi, xid)
            step_constants(xi, xid, s0 + lengths[i] - sb, R, p, TJ, TdJ, delta)
            gam = gam + Phi @ p
            Phi = Phi @ R
            s0 += lengths[i]
            sb = s0
            i += 1
        sk = min(sk, s0 + lengths[i])
        strain_twist(q, zero, i, xi, xid)
        step_constants(xi, xid, sk - sb, R, p, TJ, TdJ, delta)
        gam = gam + Phi @ p
        Phi = Phi @ R
        sb = sk
        out[k, :] = gam


def _as_q(body: Body, q: np.ndarray) -> np.ndarray:
    q = np.ascontiguousarray(q, dtype=float)
    if q.shape != (body.nq,):
        raise ValueError(f"q: got shape {q.shape}, expected ({body.nq},)")
    return q


def pose(body: Body, q: np.ndarray, sigma: float) -> np.ndarray:
    """Pose g(sigma) (4, 4) in ``soft_base``: rotation and position [m] of the slice at sigma [m].

    Exact (closed form per link), sigma clipped to [0, L_total].
    """
    q = _as_q(body, q)
    g = np.empty((4, 4))
    J = np.empty((6, body.nq))
    kin_at(body.lengths, q, np.zeros(body.nq), float(sigma), g, J, np.empty((6, body.nq)))
    return g


def jacobian(body: Body, q: np.ndarray, sigma: float) -> np.ndarray:
    """Body-frame velocity Jacobian J(sigma, q) (6, nq): eta = (omega [rad/s], v [m/s]) = J qdot."""
    q = _as_q(body, q)
    J = np.empty((6, body.nq))
    kin_at(body.lengths, q, np.zeros(body.nq), float(sigma), np.empty((4, 4)), J, np.empty((6, body.nq)))
    return J


def jacobian_dot(body: Body, q: np.ndarray, qd: np.ndarray, sigma: float) -> np.ndarray:
    """Time derivative dJ/dt (6, nq) of the body Jacobian along qdot (nq,) at sigma [m]."""
    q = _as_q(body, q)
    qd = _as_q(body, qd)
    J = np.empty((6, body.nq))
    Jd = np.empty((6, body.nq))
    kin_at(body.lengths, q, qd, float(sigma), np.empty((4, 4)), J, Jd)
    return Jd


def tip_position(body: Body, q: np.ndarray) -> np.ndarray:
    """Tip position gamma(L_total) (3,) [m] in ``soft_base``."""
    return pose(body, q, body.total_length)[:3, 3].copy()


def backbone(body: Body, q: np.ndarray, n_points: int = 50) -> np.ndarray:
    """Points (n_points, 3) [m] along the backbone from base to tip, equally spaced in sigma."""
    if n_points < 2:
        raise ValueError(f"n_points: got {n_points!r}, expected an integer >= 2")
    q = _as_q(body, q)
    sig = np.linspace(0.0, body.total_length, int(n_points))
    out = np.empty((int(n_points), 3))
    backbone_kernel(body.lengths, q, sig, out)
    return out


def closed_form_tip(eps: float, kx: float, ky: float, length: float) -> np.ndarray:
    """One-link closed form gamma(L) (3,) [m] (eq. 3.18 and its 3D form); used by the tests.

    ``gamma = (1+eps) [kx (1-cos(k L))/k^2, ky (1-cos(k L))/k^2, sin(k L)/k]`` with k = |(kx, ky)|.
    """
    k = math.hypot(kx, ky)
    if k * length < 1e-8:
        return np.array([0.5 * kx * length**2, 0.5 * ky * length**2, length]) * (1.0 + eps)
    c = (1.0 - math.cos(k * length)) / k**2
    return (1.0 + eps) * np.array([kx * c, ky * c, math.sin(k * length) / k])
