"""``hyperelastic_stiffening``: strain-dependent stiffness of seed eq. 3.45-3.46 (CONTRACT sec. 5).

Per link, alpha = (a1, ..., a6):

    k_e(eps)  = a1 + a2 (tanh(a3 eps)^2 - 1),      U_ext  = int_0^eps  k_e(s) s ds
    k_b(beta) = a4 + a5 (tanh(a6 beta)^2 - 1),     U_bend = int_0^beta k_b(s) s ds

in closed form with P(x; a) = int_0^x (tanh(a s)^2 - 1) s ds = -x^2 h(a x),
h(y) = tanh(y)/y - log(cosh(y))/y^2 (h(0) = 1/2), so that a3, a6 -> 0 is regular.
It replaces ``linear_elasticity`` for all links when both are given. a1, a2, a4, a5 enter the
force linearly; a3, a6 do not.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import (
    CompiledKernels,
    EffectBase,
    EvalContext,
    bend_geometry,
    check_keys,
    frozen_array,
    log_cosh,
    per_link,
    tanh_over_x,
)


def _h(y: np.ndarray) -> np.ndarray:
    """h(y) = tanh(y)/y - log(cosh(y))/y^2, smooth and even, h(0) = 1/2."""
    y = np.asarray(y, dtype=float)
    small = np.abs(y) < 1e-3
    ys = np.where(small, 1.0, y)
    return np.where(small, 0.5 - y * y / 4.0, tanh_over_x(ys) - log_cosh(ys) / (ys * ys))


def stiffness_terms(
    x: np.ndarray, a_lin: np.ndarray, a_nl: np.ndarray, a_rate: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For k(x) = a_lin + a_nl (tanh(a_rate x)^2 - 1), elementwise over links.

    Returns:
        U = int_0^x k(s) s ds, k(x), k'(x)/x (smooth at 0), P(x; a_rate) (the a_nl basis energy).
    """
    y = a_rate * x
    th = np.tanh(y)
    sech2 = 1.0 - th * th
    P = -x * x * _h(y)
    k = a_lin - a_nl * sech2
    kp_over_x = 2.0 * a_nl * a_rate * a_rate * tanh_over_x(y) * sech2
    return 0.5 * a_lin * x * x + a_nl * P, k, kp_over_x, P


# -- compiled kernels (the Python path calls elastic_kernel too) ------------------------------


@njit(cache=True)
def _tanh_over_x_s(x: float) -> float:
    if abs(x) < 1e-4:
        return 1.0 - x * x / 3.0
    return math.tanh(x) / x


@njit(cache=True)
def _h_s(y: float) -> float:
    if abs(y) < 1e-3:
        return 0.5 - y * y / 4.0
    ay = abs(y)
    lc = ay + math.log1p(math.exp(-2.0 * ay)) - math.log(2.0)
    return math.tanh(y) / y - lc / (y * y)


@njit(cache=True)
def elastic_kernel(
    q: np.ndarray, lengths: np.ndarray, A: np.ndarray, want_k: bool, F: np.ndarray, K: np.ndarray
) -> float:
    """Force -grad U (into F (nq,)), Hessian of U (into K (nq, nq) if want_k), returns U [J].

    U per link = int_0^eps k_e(s) s ds + int_0^beta k_b(s) s ds with
    k_e = a1 + a2 (tanh(a3 eps)^2 - 1), k_b = a4 + a5 (tanh(a6 beta)^2 - 1), A (N, 6) = (a1..a6).
    """
    n = lengths.shape[0]
    U = 0.0
    for i in range(n):
        e = q[3 * i]
        kx = q[3 * i + 1]
        ky = q[3 * i + 2]
        L = lengths[i]
        a1, a2, a3, a4, a5, a6 = A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5]
        # extension
        ye = a3 * e
        the = math.tanh(ye)
        se = 1.0 - the * the
        ke = a1 - a2 * se
        U += 0.5 * a1 * e * e - a2 * e * e * _h_s(ye)
        # bending
        e1 = 1.0 + e
        s2 = kx * kx + ky * ky
        c = L * L
        beta = L * e1 * math.sqrt(s2)
        yb = a6 * beta
        thb = math.tanh(yb)
        sb = 1.0 - thb * thb
        kb = a4 - a5 * sb
        U += 0.5 * a4 * beta * beta - a5 * beta * beta * _h_s(yb)
        g0 = c * e1 * s2
        g1 = c * e1 * e1 * kx
        g2 = c * e1 * e1 * ky
        F[3 * i] = -(ke * e + kb * g0)
        F[3 * i + 1] = -kb * g1
        F[3 * i + 2] = -kb * g2
        if want_k:
            kpe = 2.0 * a2 * a3 * a3 * _tanh_over_x_s(ye) * se
            kpb = 2.0 * a5 * a6 * a6 * _tanh_over_x_s(yb) * sb
            r = 3 * i
            K[r, r] = ke + kpe * e * e + kb * c * s2 + kpb * g0 * g0
            K[r, r + 1] = K[r + 1, r] = kb * 2.0 * c * e1 * kx + kpb * g0 * g1
            K[r, r + 2] = K[r + 2, r] = kb * 2.0 * c * e1 * ky + kpb * g0 * g2
            K[r + 1, r + 1] = kb * c * e1 * e1 + kpb * g1 * g1
            K[r + 2, r + 2] = kb * c * e1 * e1 + kpb * g2 * g2
            K[r + 1, r + 2] = K[r + 2, r + 1] = kpb * g1 * g2
    return U



@njit(cache=True)
def elastic_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force: W.F += -grad U, Pe = alpha (N*6) (a linear law has a2 = a3 = a5 = a6 = 0)."""
    nl = B.lengths.shape[0]
    elastic_kernel(x[:nq], B.lengths, Pe.reshape((nl, 6)), False, W.tmp, W.Kt)
    for a in range(nq):
        W.F[a] += W.tmp[a]


@njit(cache=True)
def elastic_stiffness(Pe, x, nq, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled Newton block: W.K += hess U."""
    nl = B.lengths.shape[0]
    Kt = W.Kt
    for a in range(nq):
        for b in range(nq):
            Kt[a, b] = 0.0
    elastic_kernel(x[:nq], B.lengths, Pe.reshape((nl, 6)), True, W.tmp, Kt)
    for a in range(nq):
        for b in range(nq):
            W.K[a, b] += Kt[a, b]


ELASTIC = CompiledKernels(force=elastic_force, stiffness=elastic_stiffness)


@dataclass(frozen=True, eq=False)
class HyperelasticStiffening(EffectBase):
    """Hyper-elastic stretch and bend energy per link.

    Attributes:
        alpha: (N, 6) per link (a1 [J], a2 [J], a3 [-], a4 [N m/rad], a5 [N m/rad], a6 [1/rad]).
        lengths: rest lengths [m], (N,).
    """

    name: ClassVar[str] = "hyperelastic_stiffening"
    theta_fields: ClassVar[tuple[str, ...]] = ("alpha",)
    has_potential: ClassVar[bool] = True
    replaces: ClassVar[tuple[str, ...]] = ("linear_elasticity",)
    compiled: ClassVar[CompiledKernels] = ELASTIC

    alpha: np.ndarray = None  # type: ignore[assignment]
    lengths: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> HyperelasticStiffening:
        """Validate ``{alpha: [[a1..a6], ...]}`` (one list of 6 numbers per link).

        Requires k_e(0) = a1 - a2 > 0, k_e(inf) = a1 > 0 and the same for a4, a5 (Assumption 3.4).
        """
        check_keys(cls.name, params, ("alpha",))
        alpha = per_link(cls.name, "alpha", params["alpha"], desc.n_links, inner=6)
        for i, a in enumerate(alpha):
            for j0, what in ((0, "k_e"), (3, "k_b")):
                if min(a[j0], a[j0] - a[j0 + 1]) <= 0.0:
                    raise ValueError(
                        f"{cls.name}.alpha[{i}]: got {list(map(float, a))!r}, expected a{j0 + 1} > 0 and "
                        f"a{j0 + 1} - a{j0 + 2} > 0 (positive {what} at zero and infinite strain)"
                    )
        return cls(**cls.dims(desc), alpha=alpha, lengths=frozen_array([lk.length for lk in desc.links]))

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> HyperelasticStiffening:
        """Mild stiffening around the baseline stiffness (k_e(0) = 13 J, k_b(0) = 0.06 N m/rad per 17.3 g)."""
        rows = []
        for lk in desc.links:
            s = lk.mass / 0.0173
            rows.append([20.0 * s, 7.0 * s, 10.0, 0.09 * s, 0.03 * s, 2.0])
        return cls.from_params(desc, {"alpha": rows})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"alpha": [[float(v) for v in row] for row in self.alpha]}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """a1, a4 > 0; a2, a5 free (stiffening a2 > 0, softening a2 < 0); |a3|, |a6| <= 1e3.

        k runs from a1 - a2 at zero strain to a1 at large strain, so k > 0 at every strain iff
        a1 > 0 and a1 - a2 > 0 (the same for a4, a5). The box keeps a1, a4 > 0, which is enough
        for softening (a2 <= 0 gives k >= a1 > 0 everywhere); a stiffening a2 >= a1 is outside
        the valid range but is not a box constraint (the former box a2 >= 0 did not exclude it
        either): ``from_params`` rejects it (a model file holding it fails to load, one line).
        """
        n = self.alpha.shape[0]
        lo = np.tile([1e-9, -np.inf, -1e3, 1e-12, -np.inf, -1e3], n)
        hi = np.tile([np.inf, np.inf, 1e3, np.inf, np.inf, 1e3], n)
        return lo, hi

    def linear_mask(self) -> np.ndarray:
        """a1, a2, a4, a5 of every link."""
        return np.tile([True, True, False, True, True, False], self.alpha.shape[0])

    def start_grid(self, q: np.ndarray) -> list[np.ndarray]:
        """Start values of the nonlinear rates a3, a6 for identification (``sysid.fit.fit``).

        a1, a2, a4, a5 enter the force linearly and are re-estimated for each grid point by the
        equation error; a3, a6 do not, and a fit started far from them hardly moves them (the
        energy is flat in a rate while its a2, a5 are small). The grid spreads the saturation
        point over the measured strain range: a3 |eps| and a6 |beta| at the 95th percentile of
        the measurements in {0.3, 0.8, 1.6, 3.2}, the same for every link.

        Args:
            q: (T, nq) measured configurations (NaN where not measured).

        Returns full theta vectors (linear entries as they are).
        """
        q = np.asarray(q, dtype=float)
        n = self.alpha.shape[0]
        eps_typ = np.ones(n)
        beta_typ = np.ones(n)
        for i in range(n):
            e = np.abs(q[:, 3 * i])
            e = e[np.isfinite(e)]
            if e.size > 10 and np.percentile(e, 95) > 1e-6:
                eps_typ[i] = float(np.percentile(e, 95))
            k = np.hypot(q[:, 3 * i + 1], q[:, 3 * i + 2]) * float(self.lengths[i])
            k = k[np.isfinite(k)]
            if k.size > 10 and np.percentile(k, 95) > 1e-6:
                beta_typ[i] = float(np.percentile(k, 95))
        grid = []
        levels = (0.3, 0.8, 1.6, 3.2)
        for ye in levels:
            for yb in levels:
                a = np.array(self.alpha, dtype=float)
                a[:, 2] = np.clip(ye / eps_typ, 1e-3, 1e3)
                a[:, 5] = np.clip(yb / beta_typ, 1e-3, 1e3)
                grid.append(a.ravel())
        return grid

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: alpha (N, 6), flattened."""
        return ELASTIC, np.asarray(self.alpha, dtype=float).ravel()

    # -- the energy ------------------------------------------------------------------------------
    def bending_energy(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """U_bend per link (N,), gradient (N, 3), Hessian (N, 3, 3)."""
        a = self.alpha
        beta, g, H = bend_geometry(q, self.lengths)
        U, k, kpx, _ = stiffness_terms(beta, a[:, 3], a[:, 4], a[:, 5])
        grad = k[:, None] * g
        hess = k[:, None, None] * H + kpx[:, None, None] * g[:, :, None] * g[:, None, :]
        return U, grad, hess

    def potential(self, ctx: EvalContext) -> float:
        """Total elastic energy [J]."""
        return float(
            elastic_kernel(ctx.q, self.lengths, self.alpha, False, np.empty(self.nq), np.empty((1, 1)))
        )

    def force(self, ctx: EvalContext) -> np.ndarray:
        """-grad U, (nq,)."""
        F = np.empty(self.nq)
        elastic_kernel(ctx.q, self.lengths, self.alpha, False, F, np.empty((1, 1)))
        return F

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) = (hess U, 0)."""
        F = np.empty(self.nq)
        K = np.zeros((self.nq, self.nq))
        elastic_kernel(ctx.q, self.lengths, self.alpha, True, F, K)
        return K, np.zeros((self.nq, self.nq))

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, 4N): per link the columns of a1, a2, a4, a5 (order of theta[linear_mask])."""
        a = self.alpha
        n = a.shape[0]
        eps = ctx.q[0::3]
        beta, g, _ = bend_geometry(ctx.q, self.lengths)
        se = 1.0 - np.tanh(a[:, 2] * eps) ** 2
        sb = 1.0 - np.tanh(a[:, 5] * beta) ** 2
        Y = np.zeros((self.nq, 4 * n))
        for i in range(n):
            r = slice(3 * i, 3 * i + 3)
            Y[3 * i, 4 * i] = -eps[i]
            Y[3 * i, 4 * i + 1] = se[i] * eps[i]
            Y[r, 4 * i + 2] = -g[i]
            Y[r, 4 * i + 3] = sb[i] * g[i]
        return Y
