"""``linear_elasticity``: U = 1/2 k_e eps^2 + 1/2 k_b beta^2 per link (seed eq. 3.24, constant k).

beta = |kappa| L (1 + eps), so beta^2 = (kx^2 + ky^2) L^2 (1 + eps)^2 is smooth at kappa = 0.
Parameters per link: ``k_e`` [J], ``k_b`` [N m/rad]; both enter the force linearly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, bend_geometry, check_keys, frozen_array, per_link
from .hyperelastic_stiffening import ELASTIC, elastic_kernel


@dataclass(frozen=True, eq=False)
class LinearElasticity(EffectBase):
    """Hookean stretch and bend stiffness per link.

    Attributes:
        k_e: elongation stiffness per link [J], (N,).
        k_b: bending stiffness per link [N m/rad], (N,).
        lengths: rest lengths [m], (N,) (from the description, not identified).
    """

    name: ClassVar[str] = "linear_elasticity"
    theta_fields: ClassVar[tuple[str, ...]] = ("k_e", "k_b")
    linear_fields: ClassVar[tuple[str, ...]] = ("k_e", "k_b")
    has_potential: ClassVar[bool] = True
    compiled: ClassVar[CompiledKernels] = ELASTIC  # the hyper-elastic law with a2 = a5 = 0

    k_e: np.ndarray = None  # type: ignore[assignment]
    k_b: np.ndarray = None  # type: ignore[assignment]
    lengths: np.ndarray = None  # type: ignore[assignment]
    _A: np.ndarray = field(default=None, init=False, repr=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.k_e is not None:
            A = np.zeros((self.k_e.size, 6))
            A[:, 0] = self.k_e
            A[:, 3] = self.k_b
            object.__setattr__(self, "_A", A)

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> LinearElasticity:
        """Validate ``{k_e: [..], k_b: [..]}`` (one positive number per link)."""
        check_keys(cls.name, params, ("k_e", "k_b"))
        n = desc.n_links
        return cls(
            **cls.dims(desc),
            k_e=per_link(cls.name, "k_e", params["k_e"], n, lo=0.0, strict_lo=True),
            k_b=per_link(cls.name, "k_b", params["k_b"], n, lo=0.0, strict_lo=True),
            lengths=frozen_array([lk.length for lk in desc.links]),
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> LinearElasticity:
        """Start values of the order of the thesis robot (k_e 13 J, k_b 0.06 N m/rad), scaled by mass."""
        scale = [lk.mass / 0.0173 for lk in desc.links]
        return cls.from_params(desc, {"k_e": [13.0 * s for s in scale], "k_b": [0.06 * s for s in scale]})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"k_e": [float(v) for v in self.k_e], "k_b": [float(v) for v in self.k_b]}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Stiffnesses are positive: [1e-9, inf)."""
        n = self.theta().size
        return np.full(n, 1e-9), np.full(n, np.inf)

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: the elastic law (N, 6) with a1 = k_e, a4 = k_b, flattened."""
        return ELASTIC, self._A.ravel()

    # -- the energy ------------------------------------------------------------------------------
    def bending_energy(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """U_bend = 1/2 k_b beta^2 per link (N,), its gradient (N, 3) and Hessian (N, 3, 3)."""
        beta, g, H = bend_geometry(q, self.lengths)
        kb = np.asarray(self.k_b)
        return 0.5 * kb * beta * beta, kb[:, None] * g, kb[:, None, None] * H

    def potential(self, ctx: EvalContext) -> float:
        """Total elastic energy [J]."""
        return float(elastic_kernel(ctx.q, self.lengths, self._A, False, np.empty(self.nq), self._kdummy()))

    def _kdummy(self) -> np.ndarray:
        return np.empty((1, 1))

    def force(self, ctx: EvalContext) -> np.ndarray:
        """-grad U, (nq,)."""
        F = np.empty(self.nq)
        elastic_kernel(ctx.q, self.lengths, self._A, False, F, self._kdummy())
        return F

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) = (hess U, 0)."""
        F = np.empty(self.nq)
        K = np.zeros((self.nq, self.nq))
        elastic_kernel(ctx.q, self.lengths, self._A, True, F, K)
        return K, np.zeros((self.nq, self.nq))

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, 2N): columns k_e[0..N-1], k_b[0..N-1]."""
        n = self.nq // 3
        _, g, _ = bend_geometry(ctx.q, self.lengths)
        Y = np.zeros((self.nq, 2 * n))
        for i in range(n):
            Y[3 * i, i] = -ctx.q[3 * i]
            Y[3 * i : 3 * i + 3, n + i] = -g[i]
        return Y
