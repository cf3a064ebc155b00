"""``pneumatic_actuation``: tau = G p, the actuation map of CONTRACT sec. 1 (seed eq. 3.27).

Per link with m bellows at phi_k = (k-1) 2 pi / m:
``tau_eps = a_eps sum_k p_k``, ``tau_kx = -a_kappa sum_k cos(phi_k) p_k``,
``tau_ky = a_kappa sum_k sin(phi_k) p_k``. Bellows are numbered link by link. Parameters per link:
``a_eps`` [m^3], ``a_kappa`` [m^4]; both linear. p are the chamber pressures [Pa] (= u unless an
input effect such as ``actuator_lag`` is present).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, frozen_array, per_link


def unit_maps(desc: RobotDescription) -> np.ndarray:
    """Actuation map per unit gain: (2N, nq, n_bellows); [i] for a_eps of link i, [N+i] for a_kappa."""
    n = desc.n_links
    B = np.zeros((2 * n, desc.nq, desc.n_bellows))
    k0 = 0
    for i, lk in enumerate(desc.links):
        phi = lk.bellow_angles
        cols = slice(k0, k0 + lk.bellows)
        B[i, 3 * i, cols] = 1.0
        B[n + i, 3 * i + 1, cols] = -np.cos(phi)
        B[n + i, 3 * i + 2, cols] = np.sin(phi)
        k0 += lk.bellows
    return B


@njit(cache=True)
def actuation_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force: W.F += G p, Pe = G (nq*nb) row-major, p the chamber pressures W.p."""
    for a in range(nq):
        acc = 0.0
        for k in range(nb):
            acc += Pe[a * nb + k] * W.p[k]
        W.F[a] += acc


@njit(cache=True)
def actuation_gain(Pe, a, k, nb):  # noqa: ANN001, ANN201 - numba kernel
    """d force_a / d p_k = G[a, k]."""
    return Pe[a * nb + k]


ACTUATION = CompiledKernels(force=actuation_force, input_gain=actuation_gain)


@dataclass(frozen=True, eq=False)
class PneumaticActuation(EffectBase):
    """Linear map from chamber pressures to generalized forces.

    Attributes:
        a_eps: elongation gain per link [m^3], (N,).
        a_kappa: bending gain per link [m^4], (N,).
        unit: actuation map per unit gain, (2N, nq, n_bellows).
        G: the actuation map, (nq, n_bellows).
    """

    name: ClassVar[str] = "pneumatic_actuation"
    theta_fields: ClassVar[tuple[str, ...]] = ("a_eps", "a_kappa")
    linear_fields: ClassVar[tuple[str, ...]] = ("a_eps", "a_kappa")
    compiled: ClassVar[CompiledKernels] = ACTUATION

    a_eps: np.ndarray = None  # type: ignore[assignment]
    a_kappa: np.ndarray = None  # type: ignore[assignment]
    unit: np.ndarray = None  # type: ignore[assignment]
    G: np.ndarray = field(default=None, init=False, repr=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.unit is not None:
            gains = np.concatenate([self.a_eps, self.a_kappa])
            object.__setattr__(self, "G", frozen_array(np.tensordot(gains, self.unit, axes=1)))

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> PneumaticActuation:
        """Validate ``{a_eps: [..], a_kappa: [..]}`` (numbers >= 0, one per link)."""
        check_keys(cls.name, params, ("a_eps", "a_kappa"))
        n = desc.n_links
        return cls(
            **cls.dims(desc),
            a_eps=per_link(cls.name, "a_eps", params["a_eps"], n, lo=0.0),
            a_kappa=per_link(cls.name, "a_kappa", params["a_kappa"], n, lo=0.0),
            unit=frozen_array(unit_maps(desc)),
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> PneumaticActuation:
        """Geometric gains a_eps = L A, a_kappa = L A r_b (CONTRACT sec. 3)."""
        return cls.from_params(
            desc,
            {
                "a_eps": [lk.a_eps_geometric for lk in desc.links],
                "a_kappa": [lk.a_kappa_geometric for lk in desc.links],
            },
        )

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"a_eps": [float(v) for v in self.a_eps], "a_kappa": [float(v) for v in self.a_kappa]}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Gains are >= 0."""
        n = self.theta().size
        return np.zeros(n), np.full(n, np.inf)

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: G (nq, n_bellows), row-major."""
        return ACTUATION, self.G.ravel()

    def force(self, ctx: EvalContext) -> np.ndarray:
        """G p, (nq,)."""
        return self.G @ ctx.p

    def input_jacobian(self, ctx: EvalContext) -> np.ndarray:
        """d force / d p = G, (nq, n_bellows)."""
        return self.G

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, 2N): columns a_eps[0..N-1], a_kappa[0..N-1]."""
        return (self.unit @ ctx.p).T
