"""``actuator_lag``: chamber pressures follow the measured regulator pressures with a first-order lag.

    dp/dt = (u - p) / time_constant,     actuation uses p

Input effect: states p, one per bellow [Pa], starting at u(t0). Parameter ``time_constant`` [s],
whole robot. Not linear in its parameter.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, frozen_array, scalar


@njit(cache=True)
def lag_pressures(Pe, s, x, u, nb, p):  # noqa: ANN001, ANN201 - numba kernel
    """The chamber pressures are the states p = x[s : s + nb]."""
    for k in range(nb):
        p[k] = x[s + k]


@njit(cache=True)
def lag_rate(Pe, s, t, x, u, nq, nb, W, xd):  # noqa: ANN001, ANN201 - numba kernel
    """dp/dt = (u - p) / T, Pe = (T,)."""
    for k in range(nb):
        xd[s + k] = (u[k] - x[s + k]) / Pe[0]


@njit(cache=True)
def lag_decay(Pe):  # noqa: ANN001, ANN201 - numba kernel
    """d pdot_k / d p_k = -1 / T."""
    return -1.0 / Pe[0]


LAG = CompiledKernels(pressures=lag_pressures, rate=lag_rate, input_decay=lag_decay)


@dataclass(frozen=True, eq=False)
class ActuatorLag(EffectBase):
    """First-order pressure dynamics between regulator and chamber.

    Attributes:
        time_constant: T [s], shape ().
    """

    name: ClassVar[str] = "actuator_lag"
    kind: ClassVar[str] = "input"
    theta_fields: ClassVar[tuple[str, ...]] = ("time_constant",)
    compiled: ClassVar[CompiledKernels] = LAG

    time_constant: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> ActuatorLag:
        """Validate ``{time_constant: T}`` (a number > 0 [s])."""
        check_keys(cls.name, params, ("time_constant",))
        T = scalar(cls.name, "time_constant", params["time_constant"], lo=0.0, strict_lo=True)
        return cls(**cls.dims(desc), time_constant=frozen_array(T))

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> ActuatorLag:
        """50 ms."""
        return cls.from_params(desc, {"time_constant": 0.05})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"time_constant": float(self.time_constant)}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """T in [1e-4, 10] s."""
        return np.full(1, 1e-4), np.full(1, 10.0)

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: (T,)."""
        return LAG, np.array([float(self.time_constant)])

    def n_states(self) -> int:
        """p: one per bellow."""
        return self.n_bellows

    def initial_states(self, ctx: EvalContext) -> np.ndarray:
        """p = u (at rest)."""
        return np.array(ctx.u, dtype=float)

    def pressures(self, ctx: EvalContext) -> np.ndarray:
        """Chamber pressures p = z [Pa], (n_bellows,)."""
        return ctx.z

    def state_rate(self, ctx: EvalContext) -> np.ndarray:
        """(u - p) / T, (n_bellows,)."""
        return (ctx.u - ctx.z) / float(self.time_constant)

    def state_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(0, 0, -I/T)."""
        nb = self.n_bellows
        return (np.zeros((nb, self.nq)), np.zeros((nb, self.nq)), -np.eye(nb) / float(self.time_constant))
