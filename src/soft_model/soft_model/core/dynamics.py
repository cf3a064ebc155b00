"""Lagrangian entities M(q), C(q, qdot), f_g(q) of the PCC soft robot in one spatial sweep.

The seed's matrix-differential equation (MDE, eq. 3.31-3.40) integrates, from base to tip,
the pose g, the body Jacobian J (eq. 3.30), its time derivative Jd and the integrals

    M   = int J^T Ms J dsigma                                               (eq. 3.21)
    C   = int J^T [Ms Jd + (Ms ad_eta - ad_eta^T Ms) J] dsigma               (eq. 3.22)
    f_g = dU_g/dq = -int rho (dgamma/dq)^T a_g dsigma,  dgamma/dq = R J_v  (eq. 3.23)

with the slice inertia ``Ms = diag(rho r^2/4, rho r^2/4, rho r^2/2, rho, rho, rho)`` per unit
rest length and ``eta = J qdot``. Jd is the true time derivative of the matrix J (the seed's
``Ad^-1 B2`` equals ``Jd qdot + ad_eta J qdot`` only as a vector), so ``C + C^T = dM/dt`` and
``qdot^T (dM/dt - 2 C) qdot = 0`` (passivity, Assumption 3.2).

Two spatial schemes (``SpatialSettings.scheme``), both with n_s steps over the robot:

* ``"rk2"``: the seed's explicit second-order scheme: Heun's method on the MDE state
  (Phi, gamma, J, Jd, M, C, f_g), written in the body frame (``J = Ad_g^-1 B1``,
  ``Jd = Ad_g^-1 B2 - ad_eta J``). Heun on (J, Jd) is the exact time derivative of
  Heun on J, so passivity holds to round-off for the discrete M, C as well.
* ``"magnus4"``: per step the exact exponential (Magnus) propagator of g, J, Jd for the
  constant strain of the link (:mod:`soft_model.core.kinematics`) and 2-point Gauss-Legendre
  quadrature of the integrands, 4th order in the step length.

The tip payload of :meth:`Body.from_description` (default 0) adds a point mass at the tip.
"""

from __future__ import annotations

import numpy as np

from .body import SCHEMES, Body, SpatialSettings, Workspace, split_steps
from .compiled.sweep import sweep_magnus4, sweep_rk2

_SWEEPS = (sweep_rk2, sweep_magnus4)


# --------------------------------------------------------------------------- public API


def lagrangian(body: Body, ws: Workspace, q: np.ndarray, qd: np.ndarray) -> None:
    """Fill ws.M, ws.C, ws.fg, ws.g_tip, ws.J_tip, ws.Jd_tip at (q (nq,), qd (nq,)) in one sweep.

    q = (eps_i [-], kx_i [1/m], ky_i [1/m]) per link, qd its rate [1/s, 1/(m s)].
    Inputs must be float64 arrays of shape (nq,); other inputs are converted.
    """
    if not (isinstance(q, np.ndarray) and q.dtype == np.float64 and q.shape == (body.nq,)):
        q = np.ascontiguousarray(q, dtype=float).reshape(body.nq)
    if not (isinstance(qd, np.ndarray) and qd.dtype == np.float64 and qd.shape == (body.nq,)):
        qd = np.ascontiguousarray(qd, dtype=float).reshape(body.nq)
    _SWEEPS[body.scheme_id](
        body.lengths,
        body.nsteps,
        body.link_data,
        body.gravity,
        body.tip_mass,
        q,
        qd,
        True,
        ws.M,
        ws.C,
        ws.fg,
        ws.g_tip,
        ws.J_tip,
        ws.Jd_tip,
        ws.scratch,
    )


def _sweep_no_c(body: Body, ws: Workspace, q: np.ndarray) -> None:
    q = np.ascontiguousarray(q, dtype=float).reshape(body.nq)
    _SWEEPS[body.scheme_id](
        body.lengths,
        body.nsteps,
        body.link_data,
        body.gravity,
        body.tip_mass,
        q,
        ws._zero,
        False,
        ws.M,
        ws.C,
        ws.fg,
        ws.g_tip,
        ws.J_tip,
        ws.Jd_tip,
        ws.scratch,
    )


def mass_matrix(body: Body, ws: Workspace, q: np.ndarray) -> np.ndarray:
    """Generalized inertia M(q) (nq, nq) [kg m^2 per unit of q^2] (a copy).

    Runs the sweep at qd = 0 (no Coriolis part): refreshes ws.M, ws.fg, ws.g_tip, ws.J_tip and
    leaves ws.C and ws.Jd_tip zero.
    """
    _sweep_no_c(body, ws, q)
    return ws.M.copy()


def coriolis(body: Body, ws: Workspace, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Coriolis matrix C(q, qd) (nq, nq) (a copy), passivity-preserving: qd^T (dM/dt - 2C) qd = 0."""
    lagrangian(body, ws, q, qd)
    return ws.C.copy()


def gravity_force(body: Body, ws: Workspace, q: np.ndarray) -> np.ndarray:
    """Gravity force f_g(q) = dU_g/dq (nq,) [J per unit of q] (a copy); sweep at qd = 0 as mass_matrix."""
    _sweep_no_c(body, ws, q)
    return ws.fg.copy()


def gravity_potential(body: Body, q: np.ndarray, n_quad: int = 50) -> float:
    """U_g(q) = -int rho gamma . a_g dsigma [J], 8-point Gauss-Legendre on n_quad cells per link.

    Uses the exact backbone (closed form per link), independent of the sweep; used by the tests.
    Includes the tip point mass.
    """
    from .kinematics import backbone_kernel

    q = np.ascontiguousarray(q, dtype=float).reshape(body.nq)
    xg, wg = np.polynomial.legendre.leggauss(8)
    sig = []
    wts = []
    s0 = 0.0
    for i in range(body.n_links):
        L = float(body.lengths[i])
        rho = float(body.link_data[i, 0])
        edges = np.linspace(0.0, L, n_quad + 1)
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            sig.append(s0 + 0.5 * (a + b) + 0.5 * (b - a) * xg)
            wts.append(rho * 0.5 * (b - a) * wg)
        s0 += L
    sig.append(np.array([body.total_length]))
    wts.append(np.array([body.tip_mass]))
    sigma = np.concatenate(sig)
    pts = np.empty((sigma.size, 3))
    backbone_kernel(body.lengths, q, sigma, pts)
    return -float(np.concatenate(wts) @ (pts @ body.gravity))


__all__ = [
    "SCHEMES",
    "Body",
    "SpatialSettings",
    "Workspace",
    "split_steps",
    "lagrangian",
    "mass_matrix",
    "coriolis",
    "gravity_force",
    "gravity_potential",
]
