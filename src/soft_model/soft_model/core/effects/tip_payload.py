"""``tip_payload``: a point mass at the tip of the last link (seed eq. 3.26, Remark 3.4).

With the body twist of the tip (omega, v) = J_tip qdot (body frame), the point's acceleration in
soft_base is R (vdot + omega x v). The mass m adds

    added mass      m Jv^T Jv                           (to M)
    force           m Jv^T (R^T a_g - Jd_v qdot - omega x v)

which is passive (the Coriolis part is m Jv^T (Jd_v + [omega]x Jv)). Parameter ``mass`` [kg] for
the whole robot; a declared ``robot.payload_mass`` is added as a known mass (``known_mass``); the
regressor column is the force per kg, the inertia column ``-Jv^T Jv qdd`` is ``added_mass / mass``.
Without this effect, ``build_model`` honours ``robot.payload_mass`` with ``DeclaredPayload``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, frozen_array, scalar


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@njit(cache=True)
def _payload(mass, grav, g_tip, J_tip, Jd_tip, qd, nq, F, Mt):
    """Tip point mass: F += m Jv^T (R^T a_g - Jd_v qd - w x v), Mt += m Jv^T Jv."""
    w = np.zeros(3)
    v = np.zeros(3)
    jdv = np.zeros(3)
    for r in range(3):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for b in range(nq):
            a0 += J_tip[r, b] * qd[b]
            a1 += J_tip[3 + r, b] * qd[b]
            a2 += Jd_tip[3 + r, b] * qd[b]
        w[r] = a0
        v[r] = a1
        jdv[r] = a2
    acc = np.zeros(3)
    for r in range(3):
        acc[r] = g_tip[0, r] * grav[0] + g_tip[1, r] * grav[1] + g_tip[2, r] * grav[2] - jdv[r]
    acc[0] -= w[1] * v[2] - w[2] * v[1]
    acc[1] -= w[2] * v[0] - w[0] * v[2]
    acc[2] -= w[0] * v[1] - w[1] * v[0]
    for a in range(nq):
        F[a] += mass * (J_tip[3, a] * acc[0] + J_tip[4, a] * acc[1] + J_tip[5, a] * acc[2])
        for b in range(nq):
            Mt[a, b] += mass * (
                J_tip[3, a] * J_tip[3, b] + J_tip[4, a] * J_tip[4, b] + J_tip[5, a] * J_tip[5, b]
            )


@njit(cache=True)
def _payload_damping(mass, J_tip, Jd_tip, qd, nq, D):
    """D += m Jv^T (Jd_v + [w]x Jv - [v]x Jw) (tip_payload.force_jacobians)."""
    w = np.zeros(3)
    v = np.zeros(3)
    for r in range(3):
        a0 = 0.0
        a1 = 0.0
        for b in range(nq):
            a0 += J_tip[r, b] * qd[b]
            a1 += J_tip[3 + r, b] * qd[b]
        w[r] = a0
        v[r] = a1
    X = np.empty((3, nq))
    for b in range(nq):
        jv0, jv1, jv2 = J_tip[3, b], J_tip[4, b], J_tip[5, b]
        jw0, jw1, jw2 = J_tip[0, b], J_tip[1, b], J_tip[2, b]
        X[0, b] = Jd_tip[3, b] + (w[1] * jv2 - w[2] * jv1) - (v[1] * jw2 - v[2] * jw1)
        X[1, b] = Jd_tip[4, b] + (w[2] * jv0 - w[0] * jv2) - (v[2] * jw0 - v[0] * jw2)
        X[2, b] = Jd_tip[5, b] + (w[0] * jv1 - w[1] * jv0) - (v[0] * jw1 - v[1] * jw0)
    for a in range(nq):
        for b in range(nq):
            D[a, b] += mass * (J_tip[3, a] * X[0, b] + J_tip[4, a] * X[1, b] + J_tip[5, a] * X[2, b])


@njit(cache=True)
def payload_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force and added mass of the tip point mass, Pe = (total mass [kg], a_g (3))."""
    _payload(Pe[0], Pe[1:4], W.g_tip, W.J_tip, W.Jd_tip, x[nq : 2 * nq], nq, W.F, W.Mt)


@njit(cache=True)
def payload_stiffness(Pe, x, nq, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled Newton block: W.D += the velocity Jacobian of the tip mass's inertia force."""
    _payload_damping(Pe[0], W.J_tip, W.Jd_tip, x[nq : 2 * nq], nq, W.D)


PAYLOAD = CompiledKernels(force=payload_force, stiffness=payload_stiffness)


@dataclass(frozen=True, eq=False)
class TipPayload(EffectBase):
    """Point mass at the tip.

    Attributes:
        mass: identified tip mass [kg], shape ().
        known_mass: declared robot.payload_mass [kg] (not identified).
        gravity: a_g in soft_base [m/s^2], (3,).
    """

    name: ClassVar[str] = "tip_payload"
    theta_fields: ClassVar[tuple[str, ...]] = ("mass",)
    linear_fields: ClassVar[tuple[str, ...]] = ("mass",)
    has_added_mass: ClassVar[bool] = True
    has_potential: ClassVar[bool] = True
    carries_declared_payload: ClassVar[bool] = True
    compiled: ClassVar[CompiledKernels] = PAYLOAD

    mass: np.ndarray = None  # type: ignore[assignment]
    known_mass: float = 0.0
    gravity: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> TipPayload:
        """Validate ``{mass: m}`` (a number >= 0 [kg])."""
        check_keys(cls.name, params, ("mass",))
        m = scalar(cls.name, "mass", params["mass"], lo=0.0)
        return cls(
            **cls.dims(desc),
            mass=frozen_array(m),
            known_mass=float(desc.payload_mass),
            gravity=frozen_array(desc.gravity_vector),
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> TipPayload:
        """10 % of the body mass as the unknown extra tip mass."""
        return cls.from_params(desc, {"mass": 0.1 * sum(lk.mass for lk in desc.links)})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"mass": float(self.mass)}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """mass in [0, 10] kg."""
        return np.zeros(1), np.full(1, 10.0)

    @property
    def total_mass(self) -> float:
        """mass + known_mass [kg]."""
        return float(self.mass) + self.known_mass

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: (total mass [kg], a_g (3,))."""
        return PAYLOAD, np.concatenate([[self.total_mass], self.gravity])

    def _per_kg(self, ctx: EvalContext) -> np.ndarray:
        ws = ctx.ws
        R = ws.g_tip[:3, :3]
        Jw = ws.J_tip[:3]
        Jv = ws.J_tip[3:]
        w = Jw @ ctx.qd
        v = Jv @ ctx.qd
        acc = R.T @ self.gravity - ws.Jd_tip[3:] @ ctx.qd - np.cross(w, v)
        return Jv.T @ acc

    def force(self, ctx: EvalContext) -> np.ndarray:
        """Weight and velocity-dependent inertia force of the tip mass, (nq,)."""
        return self.total_mass * self._per_kg(ctx)

    def added_mass(self, ctx: EvalContext) -> np.ndarray:
        """m Jv^T Jv, (nq, nq)."""
        Jv = ctx.ws.J_tip[3:]
        return self.total_mass * (Jv.T @ Jv)

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """K ~ 0 (weight stiffness neglected in the Newton matrix), D ~ m Jv^T (Jd_v + [w]x Jv - [v]x Jw)."""
        ws = ctx.ws
        Jw = ws.J_tip[:3]
        Jv = ws.J_tip[3:]
        w = Jw @ ctx.qd
        v = Jv @ ctx.qd
        D = self.total_mass * (Jv.T @ (ws.Jd_tip[3:] + _hat(w) @ Jv - _hat(v) @ Jw))
        return np.zeros((self.nq, self.nq)), D

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, 1): force per kg of ``mass`` (the known mass is the part not linear in theta)."""
        return self._per_kg(ctx)[:, None]

    def potential(self, ctx: EvalContext) -> float:
        """-m a_g . p_tip [J]."""
        return -self.total_mass * float(np.dot(self.gravity, ctx.ws.g_tip[:3, 3]))


@dataclass(frozen=True, eq=False)
class DeclaredPayload(TipPayload):
    """The declared ``robot.payload_mass`` alone (no identifiable parameter); added by build_model."""

    name: ClassVar[str] = "declared_payload"
    theta_fields: ClassVar[tuple[str, ...]] = ()
    linear_fields: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def from_description(cls, desc: RobotDescription) -> DeclaredPayload:
        """mass 0, known_mass = robot.payload_mass."""
        return cls(
            **cls.dims(desc),
            mass=frozen_array(0.0),
            known_mass=float(desc.payload_mass),
            gravity=frozen_array(desc.gravity_vector),
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """No parameters."""
        return np.zeros(0), np.zeros(0)

    def regressor(self, ctx: EvalContext) -> None:
        """No identifiable parameter."""
        return None
