"""``gravity``: distributed weight of the body, U_g = -int rho gamma(sigma)^T a_g dsigma (seed eq. 3.23).

The generalized force is ``-ws.fg`` (filled by ``dynamics.lagrangian``). No parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, frozen_array


@njit(cache=True)
def gravity_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force: W.F -= f_g of the sweep."""
    for a in range(nq):
        W.F[a] -= W.fg[a]


GRAVITY = CompiledKernels(force=gravity_force)


@dataclass(frozen=True, eq=False)
class Gravity(EffectBase):
    """Weight of the links in ``robot.gravity``.

    Attributes:
        gravity: a_g in soft_base [m/s^2], (3,).
        rho: mass per rest length per link [kg/m], (N,).
        lengths: rest lengths [m], (N,).
    """

    name: ClassVar[str] = "gravity"
    has_potential: ClassVar[bool] = True
    sweep_gravity: ClassVar[bool] = True
    compiled: ClassVar[CompiledKernels] = GRAVITY

    gravity: np.ndarray = None  # type: ignore[assignment]
    rho: np.ndarray = None  # type: ignore[assignment]
    lengths: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any] | None) -> Gravity:
        """``{}`` (no parameters)."""
        check_keys(cls.name, params or {}, ())
        return cls(
            **cls.dims(desc),
            gravity=frozen_array(desc.gravity_vector),
            rho=frozen_array([lk.rho for lk in desc.links]),
            lengths=frozen_array([lk.length for lk in desc.links]),
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> Gravity:
        """No parameters."""
        return cls.from_params(desc, {})

    def to_params(self) -> dict[str, Any]:
        """``{}``."""
        return {}

    def force(self, ctx: EvalContext) -> np.ndarray:
        """-f_g, (nq,)."""
        return -ctx.ws.fg

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: no parameters (the force is -f_g of the sweep)."""
        return GRAVITY, np.zeros(0)

    def potential(self, ctx: EvalContext) -> float:
        """U_g [J] by quadrature of the exact backbone (``dynamics.gravity_potential``)."""
        from ..dynamics import gravity_potential

        return gravity_potential(ctx.body, ctx.q, n_quad=20)
