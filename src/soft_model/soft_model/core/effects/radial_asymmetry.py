"""``radial_asymmetry``: bending energy of the active elasticity scaled by alpha_phi (seed eq. 3.47).

    alpha_phi(q) = 1/2 gain beta (sin(m phi) + 1) + 1,   phi = atan2(kappa_y, kappa_x),

m = bellows of the link. The effect contributes the *extra* energy (alpha_phi - 1) U_bend, so the
elasticity effect keeps its own meaning and the sum is alpha_phi U_bend. It needs the bending
energy of ``hyperelastic_stiffening`` if present, else of ``linear_elasticity``: ``bind`` (called by
``build_model``) attaches that effect. beta sin(m phi) is bounded and U_bend ~ beta^2, so the energy
is C^2 at kappa = 0. ``gain`` (per link) enters the force linearly.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from ..description import RobotDescription
from .base import CompiledKernels, EffectBase, EvalContext, check_keys, frozen_array, per_link
from .hyperelastic_stiffening import ELASTIC, _h_s

# -- compiled kernels ----------------------------------------------------------------------


@njit(cache=True)
def radial_force_kernel(q, lengths, gain, m, A, out):  # noqa: ANN001, ANN201 - numba kernel
    """Force of radial_asymmetry, -gain grad(w U_bend) per link, into out (nq,) (assigns)."""
    n = lengths.shape[0]
    for i in range(n):
        e1 = 1.0 + q[3 * i]
        kx = q[3 * i + 1]
        ky = q[3 * i + 2]
        L = lengths[i]
        c = L * L
        s2 = kx * kx + ky * ky
        beta = L * e1 * math.sqrt(s2)
        a4, a5, a6 = A[i, 3], A[i, 4], A[i, 5]
        yb = a6 * beta
        thb = math.tanh(yb)
        kb = a4 - a5 * (1.0 - thb * thb)
        ub = 0.5 * a4 * beta * beta - a5 * beta * beta * _h_s(yb)
        g0 = kb * c * e1 * s2
        g1 = kb * c * e1 * e1 * kx
        g2 = kb * c * e1 * e1 * ky
        r = math.hypot(kx, ky)
        mi = m[i]
        phi = math.atan2(ky, kx)
        s = math.sin(mi * phi)
        cs = math.cos(mi * phi)
        w = 0.5 * L * e1 * r * (s + 1.0)
        gw0 = 0.5 * L * r * (s + 1.0)
        if r > 1e-300:
            gw1 = 0.5 * L * e1 * (kx * (s + 1.0) - mi * cs * ky) / r
            gw2 = 0.5 * L * e1 * (ky * (s + 1.0) + mi * cs * kx) / r
        else:
            gw1 = 0.0
            gw2 = 0.0
        gi = gain[i]
        out[3 * i] = gi * -(ub * gw0 + w * g0)
        out[3 * i + 1] = gi * -(ub * gw1 + w * g1)
        out[3 * i + 2] = gi * -(ub * gw2 + w * g2)


@njit(cache=True)
def radial_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled force: W.F += -gain grad(w U_bend), Pe = (gain (N), m (N), the elasticity's alpha (N*6))."""
    nl = B.lengths.shape[0]
    A = Pe[2 * nl : 8 * nl].reshape((nl, 6))
    radial_force_kernel(x[:nq], B.lengths, Pe[:nl], Pe[nl : 2 * nl], A, W.tmp)
    for a in range(nq):
        W.F[a] += W.tmp[a]


@njit(cache=True)
def radial_stiffness(Pe, x, nq, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """Compiled Newton block: W.K += the symmetrized per-link Hessian, by central differences."""
    nl = B.lengths.shape[0]
    lengths = B.lengths
    A = Pe[2 * nl : 8 * nl].reshape((nl, 6))
    gain = Pe[:nl]
    m = Pe[nl : 2 * nl]
    q = x[:nq]
    q2 = W.q2
    Kt = W.Kt
    K = W.K
    fp = np.empty(nq)
    fm = np.empty(nq)
    for i in range(nl):
        for c in range(3):
            col = 3 * i + c
            hh = 1e-7 * max(1.0, abs(q[col]))
            for a in range(nq):
                q2[a] = q[a]
            q2[col] = q[col] + hh
            radial_force_kernel(q2, lengths, gain, m, A, fp)
            q2[col] = q[col] - hh
            radial_force_kernel(q2, lengths, gain, m, A, fm)
            for r in range(3):
                Kt[3 * i + r, col] = -(fp[3 * i + r] - fm[3 * i + r]) / (2 * hh)
        for r in range(3):
            for c in range(3):
                K[3 * i + r, 3 * i + c] += 0.5 * (Kt[3 * i + r, 3 * i + c] + Kt[3 * i + c, 3 * i + r])


RADIAL = CompiledKernels(force=radial_force, stiffness=radial_stiffness)


@dataclass(frozen=True, eq=False)
class RadialAsymmetry(EffectBase):
    """Heading-dependent bending stiffness between bellows.

    Attributes:
        gain: per link [-], (N,); 1 is the seed's.
        lengths: rest lengths [m], (N,).
        m: bellows per link, (N,).
        source: the bound elasticity effect (has ``bending_energy``), None before ``bind``.
    """

    name: ClassVar[str] = "radial_asymmetry"
    theta_fields: ClassVar[tuple[str, ...]] = ("gain",)
    linear_fields: ClassVar[tuple[str, ...]] = ("gain",)
    has_potential: ClassVar[bool] = True
    sources: ClassVar[tuple[str, ...]] = ("hyperelastic_stiffening", "linear_elasticity")
    compiled: ClassVar[CompiledKernels] = RADIAL

    gain: np.ndarray = None  # type: ignore[assignment]
    lengths: np.ndarray = None  # type: ignore[assignment]
    m: np.ndarray = None  # type: ignore[assignment]
    source: Any = None

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> RadialAsymmetry:
        """Validate ``{gain: [..]}`` (one number >= 0 per link)."""
        check_keys(cls.name, params, ("gain",))
        return cls(
            **cls.dims(desc),
            gain=per_link(cls.name, "gain", params["gain"], desc.n_links, lo=0.0),
            lengths=frozen_array([lk.length for lk in desc.links]),
            m=frozen_array([lk.bellows for lk in desc.links]),
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> RadialAsymmetry:
        """gain 1 (the seed's) on every link."""
        return cls.from_params(desc, {"gain": [1.0] * desc.n_links})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"gain": [float(v) for v in self.gain]}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """gain in [0, 100]."""
        n = self.gain.size
        return np.zeros(n), np.full(n, 100.0)

    def bind(self, effects: Mapping[str, EffectBase]) -> RadialAsymmetry:
        """Attach the active elasticity (hyperelastic_stiffening preferred)."""
        for nm in self.sources:
            if nm in effects:
                return dataclasses.replace(self, source=effects[nm])
        raise ValueError(
            f"{self.name}: got effects {sorted(effects)!r}, expected one of "
            f"{list(self.sources)!r} to scale its bending energy"
        )

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray] | None:
        """Compiled path: gain (N), m (N) and the bound elasticity's law (N*6); None if that has none."""
        src = None if self.source is None else self.source.compiled_params()
        if src is None or src[0] is not ELASTIC:
            return None
        return RADIAL, np.concatenate([self.gain, self.m, src[1]])

    # -- the scaling ----------------------------------------------------------------------------
    def _w(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """w = 1/2 beta (sin(m phi) + 1) per link (N,) and its gradient per link (N, 3)."""
        qq = q.reshape(-1, 3)
        e1 = 1.0 + qq[:, 0]
        kx, ky = qq[:, 1], qq[:, 2]
        r = np.hypot(kx, ky)
        safe = r > 1e-300
        rs = np.where(safe, r, 1.0)
        phi = np.arctan2(ky, kx)
        s = np.sin(self.m * phi)
        c = np.cos(self.m * phi)
        L = self.lengths
        w = 0.5 * L * e1 * r * (s + 1.0)
        gw = np.zeros((qq.shape[0], 3))
        gw[:, 0] = 0.5 * L * r * (s + 1.0)
        gw[:, 1] = np.where(safe, 0.5 * L * e1 * (kx * (s + 1.0) - self.m * c * ky) / rs, 0.0)
        gw[:, 2] = np.where(safe, 0.5 * L * e1 * (ky * (s + 1.0) + self.m * c * kx) / rs, 0.0)
        return w, gw

    def alpha_phi(self, q: np.ndarray) -> np.ndarray:
        """alpha_phi per link (N,) [-]."""
        w, _ = self._w(q)
        return 1.0 + self.gain * w

    def _basis(self, q: np.ndarray) -> np.ndarray:
        """Per link the force per unit gain, -grad(w U_bend), (N, 3)."""
        if self.source is None:
            raise ValueError(f"{self.name}: not bound to an elasticity effect (use build_model)")
        ub, gub, _ = self.source.bending_energy(q)
        w, gw = self._w(q)
        return -(ub[:, None] * gw + w[:, None] * gub)

    def potential(self, ctx: EvalContext) -> float:
        """(alpha_phi - 1) U_bend summed over links [J]."""
        ub, _, _ = self.source.bending_energy(ctx.q)
        w, _ = self._w(ctx.q)
        return float(np.sum(self.gain * w * ub))

    def force(self, ctx: EvalContext) -> np.ndarray:
        """-grad((alpha_phi - 1) U_bend), (nq,)."""
        return (self.gain[:, None] * self._basis(ctx.q)).ravel()

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """K by central differences of the analytic force (per-link blocks), D = 0."""
        q = np.array(ctx.q, dtype=float)
        K = np.zeros((self.nq, self.nq))
        for j in range(self.nq):
            h = 1e-7 * max(1.0, abs(q[j]))
            qp = q.copy()
            qp[j] += h
            qm = q.copy()
            qm[j] -= h
            K[:, j] = -(
                (self.gain[:, None] * self._basis(qp)).ravel()
                - (self.gain[:, None] * self._basis(qm)).ravel()
            ) / (2 * h)
        return 0.5 * (K + K.T), np.zeros((self.nq, self.nq))

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, N): column i = force per unit gain of link i."""
        b = self._basis(ctx.q)
        n = b.shape[0]
        Y = np.zeros((self.nq, n))
        for i in range(n):
            Y[3 * i : 3 * i + 3, i] = b[i]
        return Y
