"""``viscoelastic_creep``: Kelvin-Voigt creep states per joint (seed eq. 3.48-3.49).

    dlambda_j/dt = -a1_j lambda_j - a2_j qdot_j,      generalized force  +K_j lambda_j

Parameters per link, 3 numbers each (eps, kx, ky): ``a1`` [1/s], ``a2`` [-], ``K`` (force per unit
lambda, units of the joint's force). States: lambda, (nq,), zero at rest. K enters linearly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, per_link


@njit(cache=True)
def creep_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force: W.F += K lambda, Pe = (a1, a2, K) each (nq), lambda = x[s : s + nq]."""
    for a in range(nq):
        W.F[a] += Pe[2 * nq + a] * x[s + a]


@njit(cache=True)
def creep_rate(Pe, s, t, x, u, nq, nb, W, xd):  # noqa: ANN001, ANN201 - numba kernel
    """dlambda/dt = -a1 lambda - a2 qd."""
    for a in range(nq):
        xd[s + a] = -Pe[a] * x[s + a] - Pe[nq + a] * x[nq + a]


@njit(cache=True)
def creep_joint_state(Pe, x, s, nq, b, col):  # noqa: ANN001, ANN201 - numba kernel
    """Newton blocks of lambda_b: col = d force/d lambda_b (K_b e_b); returns (-a2_b, -a1_b)."""
    for a in range(nq):
        col[a] = 0.0
    col[b] = Pe[2 * nq + b]
    return -Pe[nq + b], -Pe[b]


CREEP = CompiledKernels(force=creep_force, rate=creep_rate, joint_state=creep_joint_state)


@dataclass(frozen=True, eq=False)
class ViscoelasticCreep(EffectBase):
    """Creep strains lambda with first-order dynamics driven by qdot.

    Attributes:
        a1: relaxation rates [1/s], (N, 3).
        a2: rate gains [-], (N, 3).
        K: creep force gains, (N, 3).
    """

    name: ClassVar[str] = "viscoelastic_creep"
    theta_fields: ClassVar[tuple[str, ...]] = ("a1", "a2", "K")
    linear_fields: ClassVar[tuple[str, ...]] = ("K",)
    compiled: ClassVar[CompiledKernels] = CREEP

    a1: np.ndarray = None  # type: ignore[assignment]
    a2: np.ndarray = None  # type: ignore[assignment]
    K: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> ViscoelasticCreep:
        """Validate ``{a1: [[3]], a2: [[3]], K: [[3]]}`` per link; all >= 0."""
        check_keys(cls.name, params, ("a1", "a2", "K"))
        n = desc.n_links
        return cls(
            **cls.dims(desc),
            a1=per_link(cls.name, "a1", params["a1"], n, inner=3, lo=0.0),
            a2=per_link(cls.name, "a2", params["a2"], n, inner=3, lo=0.0),
            K=per_link(cls.name, "K", params["K"], n, inner=3, lo=0.0),
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> ViscoelasticCreep:
        """The CONTRACT example values (a1 0.4 1/s, a2 1, K (5, 1e-4, 1e-4)) on every link."""
        n = desc.n_links
        return cls.from_params(
            desc, {"a1": [[0.4] * 3] * n, "a2": [[1.0] * 3] * n, "K": [[5.0, 1e-4, 1e-4]] * n}
        )

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {k: [[float(v) for v in row] for row in getattr(self, k)] for k in ("a1", "a2", "K")}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """a1 in [1e-3, 1e4] 1/s, a2 in [0, 1e4], K >= 0."""
        m = self.nq
        lo = np.concatenate([np.full(m, 1e-3), np.zeros(m), np.zeros(m)])
        hi = np.concatenate([np.full(m, 1e4), np.full(m, 1e4), np.full(m, np.inf)])
        return lo, hi

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: a1, a2, K, each (nq,)."""
        return CREEP, np.concatenate([self.a1.ravel(), self.a2.ravel(), self.K.ravel()])

    def n_states(self) -> int:
        """lambda: one per joint."""
        return self.nq

    def state_rate(self, ctx: EvalContext) -> np.ndarray:
        """dlambda/dt = -a1 lambda - a2 qdot, (nq,)."""
        return -self.a1.ravel() * ctx.z - self.a2.ravel() * ctx.qd

    def state_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(0, -diag(a2), -diag(a1))."""
        return (np.zeros((self.nq, self.nq)), np.diag(-self.a2.ravel()), np.diag(-self.a1.ravel()))

    def force(self, ctx: EvalContext) -> np.ndarray:
        """K lambda, (nq,)."""
        return self.K.ravel() * ctx.z

    def force_state_jacobian(self, ctx: EvalContext) -> np.ndarray:
        """diag(K), (nq, nq)."""
        return np.diag(self.K.ravel())

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """diag(lambda), (nq, nq): columns K in theta order."""
        return np.diag(np.asarray(ctx.z, dtype=float))
