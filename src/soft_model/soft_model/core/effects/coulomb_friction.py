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

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, per_link

DEFAULT_SLIP = (1e-3, 0.1, 0.1)
DEFAULT_V_EPS = (1e-5, 1e-3, 1e-3)
X_BREAK = 0.8


# -- compiled kernels (the Python path calls friction_rate and friction_path too) ------------


@njit(cache=True)
def friction_rate(qd: float, z: float, s: float, v: float, x_break: float) -> tuple[float, float, float]:
    """Elasto-plastic friction state of one joint: (zdot, d zdot/d qdot, d zdot/dz).

    zdot = qdot (1 - alpha(x)) / s, x = tanh(qdot / v) z, alpha the C1 smoothstep from 0 at
    ``x_break`` to 1 at x = 1 (z saturates at +-1 while sliding; below x_break the joint is a
    spring of displacement s per unit z). s: pre-sliding displacement, v: sign smoothing velocity.
    """
    sg = math.tanh(qd / v)
    x = sg * z
    u = (x - x_break) / (1.0 - x_break)
    if u < 0.0:
        u = 0.0
    elif u > 1.0:
        u = 1.0
    alpha = u * u * (3.0 - 2.0 * u)
    dalpha = 6.0 * u * (1.0 - u) / (1.0 - x_break)
    rate = qd * (1.0 - alpha) / s
    d_qd = ((1.0 - alpha) - qd * dalpha * z * (1.0 - sg * sg) / v) / s
    d_z = -qd * dalpha * sg / s
    return rate, d_qd, d_z


@njit(cache=True)
def friction_path(
    t: np.ndarray, qd: np.ndarray, s: np.ndarray, v: np.ndarray, x_break: float, z0: np.ndarray
) -> np.ndarray:
    """Friction states along a velocity path: z (T, nq) from qd (T, nq) at times t (T,).

    Explicit midpoint substeps with qd interpolated linearly, each short enough that
    h |d zdot/dz| <= 0.2 (the sliding branch is stiff: |qdot| / s times the smoothstep slope).
    """
    T, nq = qd.shape
    z = np.empty((T, nq))
    slope = 1.5 / (1.0 - x_break)  # max of the smoothstep's derivative
    for j in range(nq):
        zj = z0[j]
        z[0, j] = zj
        for i in range(T - 1):
            dt = t[i + 1] - t[i]
            q0, q1 = qd[i, j], qd[i + 1, j]
            vmax = max(abs(q0), abs(q1))
            n_sub = int(min(1000.0, math.ceil(dt * vmax * slope / (0.2 * s[j])))) + 1
            h = dt / n_sub
            for k in range(n_sub):
                va = q0 + (q1 - q0) * (k / n_sub)
                vm = q0 + (q1 - q0) * ((k + 0.5) / n_sub)
                zh = zj + 0.5 * h * friction_rate(va, zj, s[j], v[j], x_break)[0]
                zj = zj + h * friction_rate(vm, zh, s[j], v[j], x_break)[0]
            z[i + 1, j] = zj
    return z


@njit(cache=True)
def friction_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force: W.F -= mu z, Pe = (mu, slip, v_eps) each (nq) and x_break, z = x[s : s + nq]."""
    for a in range(nq):
        W.F[a] -= Pe[a] * x[s + a]


@njit(cache=True)
def friction_state_rate(Pe, s, t, x, u, nq, nb, W, xd):  # noqa: ANN001, ANN201 - numba kernel
    """dz/dt of every joint (``friction_rate``)."""
    for a in range(nq):
        xd[s + a] = friction_rate(x[nq + a], x[s + a], Pe[nq + a], Pe[2 * nq + a], Pe[3 * nq])[0]


@njit(cache=True)
def friction_joint_state(Pe, x, s, nq, b, col):  # noqa: ANN001, ANN201 - numba kernel
    """Newton blocks of z_b: col = d force/d z_b (-mu_b e_b); returns (d zdot/d qd, d zdot/dz)."""
    for a in range(nq):
        col[a] = 0.0
    col[b] = -Pe[b]
    _r, zv, zz = friction_rate(x[nq + b], x[s + b], Pe[nq + b], Pe[2 * nq + b], Pe[3 * nq])
    return zv, zz


FRICTION = CompiledKernels(force=friction_force, rate=friction_state_rate, joint_state=friction_joint_state)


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
    compiled: ClassVar[CompiledKernels] = FRICTION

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

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """Compiled path: mu, slip, v_eps, each (nq,), and X_BREAK."""
        return FRICTION, np.concatenate(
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
