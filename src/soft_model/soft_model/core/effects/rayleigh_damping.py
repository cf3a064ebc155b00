"""``rayleigh_damping``: f = -diag(r_eps, r_kappa, r_kappa) qdot per link (seed eq. 3.25, R qdot).

Parameters per link: ``r_eps`` [J s], ``r_kappa`` [N m^3 s]; both linear.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, frozen_array, per_link


@njit(cache=True)
def damping_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force: W.F -= diag(R) qd, Pe = diag(R) (nq)."""
    for a in range(nq):
        W.F[a] -= Pe[a] * x[nq + a]


@njit(cache=True)
def damping_stiffness(Pe, x, nq, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled Newton block: W.D += diag(R)."""
    for a in range(nq):
        W.D[a, a] += Pe[a]


DAMPING = CompiledKernels(force=damping_force, stiffness=damping_stiffness)


@dataclass(frozen=True, eq=False)
class RayleighDamping(EffectBase):
    """Linear viscous damping of the strains.

    Attributes:
        r_eps: elongation damping per link [J s], (N,).
        r_kappa: curvature damping per link [N m^3 s], (N,).
    """

    name: ClassVar[str] = "rayleigh_damping"
    theta_fields: ClassVar[tuple[str, ...]] = ("r_eps", "r_kappa")
    linear_fields: ClassVar[tuple[str, ...]] = ("r_eps", "r_kappa")
    compiled: ClassVar[CompiledKernels] = DAMPING

    r_eps: np.ndarray = None  # type: ignore[assignment]
    r_kappa: np.ndarray = None  # type: ignore[assignment]
    _diag: np.ndarray = field(default=None, init=False, repr=False)  # type: ignore[assignment]
    _D: np.ndarray = field(default=None, init=False, repr=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.r_eps is not None:
            d = frozen_array(np.column_stack([self.r_eps, self.r_kappa]).repeat([1, 2], axis=1).ravel())
            object.__setattr__(self, "_diag", d)
            object.__setattr__(self, "_D", frozen_array(np.diag(d)))

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> RayleighDamping:
        """Validate ``{r_eps: [..], r_kappa: [..]}`` (numbers >= 0, one per link)."""
        check_keys(cls.name, params, ("r_eps", "r_kappa"))
        n = desc.n_links
        return cls(
            **cls.dims(desc),
            r_eps=per_link(cls.name, "r_eps", params["r_eps"], n, lo=0.0),
            r_kappa=per_link(cls.name, "r_kappa", params["r_kappa"], n, lo=0.0),
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> RayleighDamping:
        """Values of the order of the thesis robot (2e-3 J s, 2.5e-7 N m^3 s per 17.3 g)."""
        s = [lk.mass / 0.0173 for lk in desc.links]
        return cls.from_params(desc, {"r_eps": [2e-3 * v for v in s], "r_kappa": [2.5e-7 * v for v in s]})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"r_eps": [float(v) for v in self.r_eps], "r_kappa": [float(v) for v in self.r_kappa]}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Damping is >= 0."""
        n = self.theta().size
        return np.zeros(n), np.full(n, np.inf)

    def diagonal(self) -> np.ndarray:
        """diag(R), (nq,)."""
        return self._diag

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: diag(R) (nq,)."""
        return DAMPING, self._diag

    def force(self, ctx: EvalContext) -> np.ndarray:
        """-R qdot, (nq,)."""
        return -self._diag * ctx.qd

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """(0, R)."""
        return np.zeros((self.nq, self.nq)), self._D

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, 2N): columns r_eps[0..N-1], r_kappa[0..N-1]."""
        n = self.nq // 3
        Y = np.zeros((self.nq, 2 * n))
        for i in range(n):
            Y[3 * i, i] = -ctx.qd[3 * i]
            Y[3 * i + 1, n + i] = -ctx.qd[3 * i + 1]
            Y[3 * i + 2, n + i] = -ctx.qd[3 * i + 2]
        return Y
