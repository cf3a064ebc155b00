"""``coulomb_friction`` (not in the contract table; the worked example of docs/effects.md).

Dry friction with pre-sliding per joint (an elasto-plastic bristle, after Dupont et al. 2002),
one state z_j, |z_j| <= 1:

    dz_j/dt = qdot_j (1 - alpha(tanh(qdot_j / v_j) z_j)) / s_j,        f_j = -mu_j z_j

alpha is the C1 smoothstep from 0 at x = 0.8 (``X_BREAK``) to 1 at x = 1: after a reversal the
joint is a spring (z changes by dq / s) until z nears the breakaway point, then it slides with
z = +-1, f = -+mu. ``mu``: per link 3 numbers (eps, kx, ky), the sliding friction level in the
joint's force unit (J, N m^2); ``slip``: optional, per link 3 numbers, the pre-sliding
displacement s in the unit of q (-, 1/m), default (1e-3, 0.1, 0.1); ``v_eps``: optional, the
velocity below which the sign of qdot is smoothed (unit of qdot), default (1e-5, 1e-3, 1e-3).

Why a state and not ``-mu tanh(qdot / v)``: the smoothed law is a huge viscous damper while the
joint sticks, so a model driven by measured (noisy) pressures integrates the noise into a random
walk of the stuck configuration; and Dahl's law (dz = (qdot - |qdot| z) / s) lets small
vibrations release a stuck joint completely. Here a small vibration stays inside the spring
branch and the stuck joint keeps its load (tests/test_effects.py). ``mu`` enters linearly
(regressor -z); z is a hysteresis of the motion alone (``path_states``), so identification fits
mu by equation error along the measured path.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..description import RobotDescription
from .base import CODE_FRICTION, EffectBase, EvalContext, check_keys, friction_path, friction_rate, per_link

DEFAULT_SLIP = (1e-3, 0.1, 0.1)
DEFAULT_V_EPS = (1e-5, 1e-3, 1e-3)
X_BREAK = 0.8


@dataclass(frozen=True, eq=False)
class CoulombFriction(EffectBase):
    """Elasto-plastic dry friction with pre-sliding on every joint.

    Attributes:
        mu: sliding friction levels, (N, 3).
        slip: pre-sliding displacements s (unit of q), (N, 3).
        v_eps: velocities below which the sign of qdot is smoothed (unit of qdot), (N, 3).
    """

    name: ClassVar[str] = "coulomb_friction"
    theta_fields: ClassVar[tuple[str, ...]] = ("mu", "slip")
    linear_fields: ClassVar[tuple[str, ...]] = ("mu",)
    has_path_states: ClassVar[bool] = True

    mu: np.ndarray = None  # type: ignore[assignment]
    slip: np.ndarray = None  # type: ignore[assignment]
    v_eps: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> CoulombFriction:
        """Validate ``{mu: [[3 numbers >= 0]] per link, slip, v_eps: [[3 numbers > 0]] (optional)}``."""
        check_keys(cls.name, params, ("mu",), ("slip", "v_eps"))
        n = desc.n_links
        mu = per_link(cls.name, "mu", params["mu"], n, inner=3, lo=0.0)
        opt = {}
        for key, default in (("slip", DEFAULT_SLIP), ("v_eps", DEFAULT_V_EPS)):
            opt[key] = per_link(
                cls.name, key, params.get(key, [list(default)] * n), n, inner=3, lo=0.0, strict_lo=True
            )
        return cls(**cls.dims(desc), mu=mu, **opt)

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> CoulombFriction:
        """Small friction: 1e-3 on elongation, 1e-6 on the curvatures; default slip."""
        return cls.from_params(desc, {"mu": [[1e-3, 1e-6, 1e-6]] * desc.n_links})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {k: [[float(v) for v in row] for row in getattr(self, k)] for k in ("mu", "slip", "v_eps")}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """mu >= 0; slip in [1e-6, 10] (unit of q)."""
        m = self.nq
        lo = np.concatenate([np.zeros(m), np.full(m, 1e-6)])
        hi = np.concatenate([np.full(m, np.inf), np.full(m, 10.0)])
        return lo, hi

    def n_states(self) -> int:
        """z: one per joint."""
        return self.nq

    def _rate(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """zdot (nq,) and its partial derivatives by qdot and by z (each (nq,), diagonal)."""
        qd, z = np.asarray(ctx.qd, dtype=float), np.asarray(ctx.z, dtype=float)
        s, v = self.slip.ravel(), self.v_eps.ravel()
        out = np.array([friction_rate(qd[j], z[j], s[j], v[j], X_BREAK) for j in range(self.nq)])
        return out[:, 0], out[:, 1], out[:, 2]

    def compiled_params(self) -> tuple[int, np.ndarray]:
        """Fast path: mu, slip, v_eps, each (nq,), and X_BREAK."""
        return CODE_FRICTION, np.concatenate(
            [self.mu.ravel(), self.slip.ravel(), self.v_eps.ravel(), [X_BREAK]]
        )

    def state_rate(self, ctx: EvalContext) -> np.ndarray:
        """dz/dt = qdot (1 - alpha(tanh(qdot / v_eps) z)) / s, (nq,)."""
        return self._rate(ctx)[0]

    def state_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(0, d zdot/d qdot, d zdot/dz), all diagonal."""
        _, d_qd, d_z = self._rate(ctx)
        return np.zeros((self.nq, self.nq)), np.diag(d_qd), np.diag(d_z)

    def path_states(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """z along a measured path (T, nq), from z = 0 at the first sample: a hysteresis of the
        motion alone, so ``mu`` can be fitted by equation error."""
        qd = np.ascontiguousarray(np.nan_to_num(np.asarray(qd, dtype=float)))
        return friction_path(
            np.ascontiguousarray(t, dtype=float), qd, self.slip.ravel(), self.v_eps.ravel(), X_BREAK,
            np.zeros(self.nq),
        )

    def start_grid(self, q: np.ndarray) -> list[np.ndarray]:
        """Start values of ``slip`` for identification (``sysid.fit.fit``): mu enters linearly and
        is re-estimated by equation error at each grid point; slip does not, and a fit started far
        from it hardly moves it. Grid: slip = {0.01, 0.02, 0.05} x the 95th percentile of |q_j|
        over the measurements (NaN-aware; 1e-3 / 0.1 where a joint is not measured).

        Args:
            q: (T, nq) measured configurations.

        Returns full theta vectors (mu as it is).
        """
        q = np.asarray(q, dtype=float)
        span = np.array(DEFAULT_SLIP * (self.nq // 3)) * 10.0
        for j in range(self.nq):
            col = q[:, j][np.isfinite(q[:, j])]
            p95 = np.percentile(np.abs(col - np.median(col)), 95) if col.size > 10 else 0.0
            if p95 > 0:
                span[j] = p95
        return [np.concatenate([self.mu.ravel(), f * span]) for f in (0.01, 0.02, 0.05)]

    def force(self, ctx: EvalContext) -> np.ndarray:
        """-mu z, (nq,)."""
        return -self.mu.ravel() * ctx.z

    def force_state_jacobian(self, ctx: EvalContext) -> np.ndarray:
        """-diag(mu), (nq, nq)."""
        return np.diag(-self.mu.ravel())

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """diag(-z), (nq, nq): columns mu in theta order."""
        return np.diag(-np.asarray(ctx.z, dtype=float))
