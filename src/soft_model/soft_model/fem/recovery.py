"""From a finite-element solution to PCC configurations (seed eq. 3.44, Fig. 3.6).

- ``end_cap_pose``: the rigid motion of the end cap's outer face (least-squares rotation of its
  vertices, Kabsch/Umeyama through ``scipy.spatial.transform.Rotation.align_vectors``) applied to
  the rest tip frame (origin on the axis at z = L): g_L^FEM in SE(3).
- ``pcc_configuration``: q* = argmin || log_SE(3)(g(L, q)^-1 g_L^FEM) || (eq. 3.44) over
  q = (eps, kx, ky), with the translation part divided by L so both parts are dimensionless.
- ``centreline``: volume-weighted centroids of the deformed body in slices of the rest height,
  and ``backbone_deviation`` its distance to the PCC backbone gamma(sigma, q*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ..core.kinematics import kin_at
from ..core.lie import inv_se3, log_se3


@dataclass(frozen=True)
class PccFit:
    """Result of eq. 3.44 for one load case.

    Attributes:
        q: (eps, kx, ky) [-, 1/m, 1/m].
        beta: bending angle |kappa| L (1 + eps) [rad] (CONTRACT section 1).
        phi: heading atan2(ky, kx) [rad].
        residual: || log(g(L, q)^-1 g_FEM) || at q (rotation [rad], translation / L).
    """

    q: tuple[float, float, float]
    beta: float
    phi: float
    residual: float


@dataclass(frozen=True)
class BackboneDeviation:
    """Distance of the FEM centreline from the PCC backbone (seed Fig. 3.6).

    Attributes:
        max_mm: largest distance [mm].
        rms_mm: RMS distance [mm].
        relative: max distance / L [-].
    """

    max_mm: float
    rms_mm: float
    relative: float


def pcc_pose(q: np.ndarray, length: float, sigma: float | None = None) -> np.ndarray:
    """Pose g(sigma, q) (4, 4) of the one-link PCC backbone, from the model's own kinematics
    (``core.kinematics.kin_at``, seed eq. 3.12-3.13, CONTRACT section 1)."""
    g = np.empty((4, 4))
    scratch = np.empty((6, 3))
    s = length if sigma is None else float(sigma)
    qq = np.asarray(q, dtype=float)
    kin_at(np.array([float(length)]), qq, np.zeros(3), s, g, scratch, np.empty((6, 3)))
    return g


def end_cap_pose(ref: np.ndarray, disp: np.ndarray, length: float) -> np.ndarray:
    """g_L^FEM (4, 4): best rigid motion of the top-face vertices applied to the rest tip frame.

    Args:
        ref: (3, n) rest positions of the end cap's outer-face vertices [m].
        disp: (3, n) their displacements [m].
        length: rest length L [m] (the rest tip frame sits at (0, 0, L)).
    """
    x0 = ref.mean(axis=1)
    x = ref + disp
    x1 = x.mean(axis=1)
    rot, _ = Rotation.align_vectors((x - x1[:, None]).T, (ref - x0[:, None]).T)
    R = rot.as_matrix()
    g = np.eye(4)
    g[:3, :3] = R
    g[:3, 3] = x1 + R @ (np.array([0.0, 0.0, length]) - x0)
    return g


def regularization_factor(K: np.ndarray | None) -> np.ndarray | None:
    """Upper Cholesky factor R (3, 3) of Remark 3.5's K (R^T R = K), or None without K.

    Raises:
        ValueError: K is not a symmetric positive-definite (3, 3) matrix (naming the problem).
    """
    if K is None:
        return None
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise ValueError(f"regularization: got shape {K.shape}, expected a finite (3, 3) matrix K")
    if not np.allclose(K, K.T, rtol=1e-12, atol=0.0):
        raise ValueError("regularization: K must be symmetric (Remark 3.5: K > 0)")
    try:
        return np.linalg.cholesky(K).T
    except np.linalg.LinAlgError:
        raise ValueError(
            f"regularization: K must be positive definite (Remark 3.5), eigenvalues {np.linalg.eigvalsh(K)}"
        ) from None


def pcc_configuration(g_fem: np.ndarray, length: float, regularization: np.ndarray | None = None) -> PccFit:
    """q* of eq. 3.44 for the end-cap pose g_fem (4, 4) of a body of rest length L [m].

    With ``regularization`` K (3, 3), symmetric positive definite, the regression minimizes
    1/2 ||log(...)||^2 + U*(q), U* = 1/2 q^T K q (seed Remark 3.5: it keeps the recovery from
    over-fitting where the PCC backbone cannot match the FEM pose, e.g. non-constant curvature);
    K in the units of q^-2 (eps [-], kappa [1/m]). ``PccFit.residual`` stays the pose error alone.
    """
    scale = np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])
    chol = regularization_factor(regularization)

    def pose_res(q: np.ndarray) -> np.ndarray:
        return scale * log_se3(inv_se3(pcc_pose(q, length)) @ g_fem)

    def res(q: np.ndarray) -> np.ndarray:
        r = pose_res(q)
        return r if chol is None else np.concatenate([r, chol @ q])

    # start: pure bend from the tip rotation, strain from the tip height
    R = g_fem[:3, :3]
    rv = Rotation.from_matrix(R).as_rotvec()
    eps0 = float(np.linalg.norm(g_fem[:3, 3])) / length - 1.0
    q0 = np.array([eps0, rv[1] / length, -rv[0] / length])
    sol = least_squares(res, q0, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    eps, kx, ky = (float(v) for v in sol.x)
    beta = math.hypot(kx, ky) * length * (1.0 + eps)
    resid = float(np.linalg.norm(pose_res(sol.x)))
    return PccFit(q=(eps, kx, ky), beta=beta, phi=math.atan2(ky, kx), residual=resid)


def centreline(
    points: np.ndarray, tets: np.ndarray, disp: np.ndarray, length: float, n: int = 16
) -> np.ndarray:
    """(n, 3) volume-weighted centroids [m] of the deformed body in n slices of the rest height.

    Args:
        points: (3, n_nodes) rest vertices [m]; tets: (4, n_tets); disp: (3, n_nodes) [m].
    """
    X = points[:, tets]  # (3, 4, ne)
    x = X + disp[:, tets]
    a, b, c = X[:, 1] - X[:, 0], X[:, 2] - X[:, 0], X[:, 3] - X[:, 0]
    vol = np.abs(np.einsum("ij,ij->j", a, np.cross(b, c, axis=0))) / 6.0
    z = X[2].mean(axis=0)
    cen = x.mean(axis=1)
    edges = np.linspace(0.0, length, n + 1)
    idx = np.clip(np.searchsorted(edges, z) - 1, 0, n - 1)
    out = np.zeros((n, 3))
    for k in range(n):
        sel = idx == k
        out[k] = (cen[:, sel] * vol[sel]).sum(axis=1) / vol[sel].sum()
    return out


def backbone_deviation(line: np.ndarray, q: tuple[float, float, float], length: float) -> BackboneDeviation:
    """Distance of centreline points (n, 3) [m] to the PCC backbone gamma(sigma, q), sigma in [0, L]."""
    sig = np.linspace(0.0, length, 400)
    curve = np.array([pcc_pose(np.asarray(q), length, s)[:3, 3] for s in sig])
    d = np.min(np.linalg.norm(line[:, None, :] - curve[None, :, :], axis=2), axis=1)
    return BackboneDeviation(
        max_mm=float(d.max() * 1e3),
        rms_mm=float(np.sqrt(np.mean(d * d)) * 1e3),
        relative=float(d.max() / length),
    )
