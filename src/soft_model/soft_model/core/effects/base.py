"""The Effect Protocol, the evaluation context and shared helpers for effect modules.

An *effect* is one named physical phenomenon of CONTRACT section 5. The model sums the
generalized forces of its dynamics effects on the right-hand side of

    (M(q) + sum added_mass) qdd + C(q, qd) qd = sum force(ctx),

so a force is positive in the direction of q (gravity's force is ``-ws.fg``, elasticity's is
``-grad U``). Input effects transform the measured regulator pressures ``u`` into the chamber
pressures ``p`` the actuation sees; measurement effects act on the output map only.

Conventions: q = (eps_1, kx_1, ky_1, ..., eps_N, kx_N, ky_N), shape (nq,), nq = 3 N;
pressures in Pa; forces in the units of the matching q component (J per unit strain, N m^2
per unit curvature [1/m]).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from ..description import RobotDescription


@dataclass(eq=False)
class EvalContext:
    """Everything an effect may read when it is evaluated (mutable, reused every step).

    Attributes:
        body: the compiled ``dynamics.Body``.
        ws: the ``dynamics.Workspace`` after ``lagrangian(body, ws, q, qd)``: M, C, fg, g_tip,
            J_tip, Jd_tip at (q, qd).
        t: time [s].
        q: configuration, (nq,).
        qd: configuration rate, (nq,).
        u: measured regulator pressures [Pa], (n_bellows,).
        p: effective chamber pressures after the input effects [Pa], (n_bellows,).
        z: this effect's slice of the extra state, (n_states,) (set by the model before each call).
    """

    body: Any
    ws: Any
    t: float
    q: np.ndarray
    qd: np.ndarray
    u: np.ndarray
    p: np.ndarray
    z: np.ndarray


@runtime_checkable
class Effect(Protocol):
    """What the model needs from an effect (see docs/effects.md)."""

    name: ClassVar[str]
    kind: ClassVar[str]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> Effect: ...
    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> Effect: ...
    def to_params(self) -> dict[str, Any]: ...
    def theta(self) -> np.ndarray: ...
    def with_theta(self, theta: np.ndarray) -> Effect: ...
    def theta_names(self) -> list[str]: ...
    def bounds(self) -> tuple[np.ndarray, np.ndarray]: ...
    def n_states(self) -> int: ...
    def initial_states(self, ctx: EvalContext) -> np.ndarray: ...
    def force(self, ctx: EvalContext) -> np.ndarray: ...
    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]: ...
    def added_mass(self, ctx: EvalContext) -> np.ndarray | None: ...
    def state_rate(self, ctx: EvalContext) -> np.ndarray: ...
    def regressor(self, ctx: EvalContext) -> np.ndarray | None: ...
    def linear_mask(self) -> np.ndarray: ...
    def potential(self, ctx: EvalContext) -> float | None: ...
    def measure(self, q: np.ndarray) -> np.ndarray: ...


# ----------------------------------------------------------------------------------------------
# validation helpers (one-line ValueError naming effect.key, the value and the expectation)
# ----------------------------------------------------------------------------------------------


def _is_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))


def check_keys(
    effect: str, params: Mapping[str, Any], required: tuple[str, ...], optional: tuple[str, ...] = ()
) -> None:
    """Raise if ``params`` is not a mapping, lacks a required key or has an unknown one."""
    if params is None:
        params = {}
    if not isinstance(params, Mapping):
        raise ValueError(f"{effect}: got {params!r}, expected a mapping of parameters")
    for key in required:
        if key not in params:
            raise ValueError(f"{effect}.{key}: missing, expected it among the parameters of {effect}")
    for key in params:
        if key not in required and key not in optional:
            allowed = ", ".join(required + optional) or "no parameters"
            raise ValueError(f"{effect}.{key}: got unknown parameter {key!r}, expected one of: {allowed}")


def scalar(
    effect: str,
    key: str,
    value: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    strict_lo: bool = False,
) -> float:
    """A finite number, optionally bounded (``lo < value`` if ``strict_lo`` else ``lo <= value``)."""
    if not _is_number(value) or not math.isfinite(float(value)):
        raise ValueError(f"{effect}.{key}: got {value!r}, expected a finite number")
    x = float(value)
    if lo is not None and (x <= lo if strict_lo else x < lo):
        raise ValueError(
            f"{effect}.{key}: got {value!r}, expected a number {'>' if strict_lo else '>='} {lo:g}"
        )
    if hi is not None and x > hi:
        raise ValueError(f"{effect}.{key}: got {value!r}, expected a number <= {hi:g}")
    return x


def per_link(
    effect: str,
    key: str,
    value: Any,
    n_links: int,
    *,
    inner: int | None = None,
    lo: float | None = None,
    strict_lo: bool = False,
) -> np.ndarray:
    """A list of ``n_links`` numbers (or of ``n_links`` lists of ``inner`` numbers); read-only array.

    Returns shape (n_links,) or (n_links, inner).
    """
    what = (
        f"{n_links} numbers (one per link)"
        if inner is None
        else f"{n_links} lists of {inner} numbers (one list per link)"
    )
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != n_links:
        raise ValueError(f"{effect}.{key}: got {value!r}, expected a list of {what}")
    rows = []
    for i, v in enumerate(value):
        if inner is None:
            rows.append(scalar(effect, f"{key}[{i}]", v, lo=lo, strict_lo=strict_lo))
        else:
            if not isinstance(v, (list, tuple, np.ndarray)) or len(v) != inner:
                raise ValueError(f"{effect}.{key}[{i}]: got {v!r}, expected a list of {inner} numbers")
            rows.append(
                [scalar(effect, f"{key}[{i}][{j}]", w, lo=lo, strict_lo=strict_lo) for j, w in enumerate(v)]
            )
    arr = np.asarray(rows, dtype=float)
    arr.setflags(write=False)
    return arr


def frozen_array(x: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Copy ``x`` into a read-only float array (reshaped to ``shape`` if given)."""
    arr = np.array(x, dtype=float)
    if shape is not None:
        arr = arr.reshape(shape)
    arr.setflags(write=False)
    return arr


# ----------------------------------------------------------------------------------------------
# codes of the compiled fast path (core/fast.py): what ``compiled_params`` of a library effect returns
# ----------------------------------------------------------------------------------------------

CODE_GRAVITY, CODE_ELASTIC, CODE_RADIAL, CODE_DAMPING = 1, 2, 3, 4
CODE_ACTUATION, CODE_CREEP, CODE_PAYLOAD, CODE_LAG = 5, 6, 7, 8
# generic forms any effect (also a user's) may return from compiled_params to run compiled
CODE_LINEAR, CODE_TIP_WRENCH = 9, 10
CODE_FRICTION = 11


def compiled_linear(
    K: np.ndarray, D: np.ndarray | None = None, f0: np.ndarray | None = None
) -> tuple[int, np.ndarray]:
    """``compiled_params`` of a constant-coefficient force ``F = f0 - K q - D qd`` (K, D (nq, nq), f0 (nq,)).

    The effect's ``force`` must compute the same (its ``force_jacobians`` are (K, D))."""
    K = np.asarray(K, dtype=float)
    nq = K.shape[0]
    D = np.zeros((nq, nq)) if D is None else np.asarray(D, dtype=float)
    f0 = np.zeros(nq) if f0 is None else np.asarray(f0, dtype=float).ravel()
    if K.shape != (nq, nq) or D.shape != (nq, nq) or f0.shape != (nq,):
        raise ValueError(
            f"compiled_linear: got K {K.shape}, D {D.shape}, f0 {f0.shape}, "
            "expected (nq, nq), (nq, nq), (nq,)"
        )
    return CODE_LINEAR, np.concatenate([K.ravel(), D.ravel(), f0])


def compiled_tip_wrench(
    moment: np.ndarray, force: np.ndarray, t_tab: np.ndarray, s_tab: np.ndarray, follower: bool = False
) -> tuple[int, np.ndarray]:
    """``compiled_params`` of a tip wrench ``F = J_tip^T (s(t) w_body)`` (no stiffness in the Newton matrix).

    moment, force (3,) [N m, N] in ``soft_base`` (a dead load, ``w_body = (R^T m, R^T f)``) or,
    with ``follower``, in the tip frame; s(t) = ``np.interp(t, t_tab, s_tab)`` (constant outside).
    The effect's ``force`` must compute the same (``tip_wrench_force``)."""
    t_tab = np.asarray(t_tab, dtype=float).ravel()
    s_tab = np.asarray(s_tab, dtype=float).ravel()
    if t_tab.size < 1 or t_tab.shape != s_tab.shape or np.any(np.diff(t_tab) <= 0):
        raise ValueError("compiled_tip_wrench: got bad t_tab/s_tab, expected equal lengths, increasing times")
    w = np.concatenate([np.asarray(moment, dtype=float).ravel(), np.asarray(force, dtype=float).ravel()])
    head = np.array([1.0 if follower else 0.0, *w, float(t_tab.size)])
    return CODE_TIP_WRENCH, np.concatenate([head, t_tab, s_tab])


def tip_wrench_force(ctx: EvalContext, moment, force, t_tab, s_tab, follower: bool = False) -> np.ndarray:
    """Python form of ``compiled_tip_wrench``: ``J_tip^T (s(t) w_body)``, (nq,)."""
    s = float(np.interp(ctx.t, t_tab, s_tab))
    m = np.asarray(moment, dtype=float)
    f = np.asarray(force, dtype=float)
    if not follower:
        R = ctx.ws.g_tip[:3, :3]
        m, f = R.T @ m, R.T @ f
    return s * (ctx.ws.J_tip[:3].T @ m + ctx.ws.J_tip[3:].T @ f)


# ----------------------------------------------------------------------------------------------
# base class with the defaults of the Protocol
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class EffectBase:
    """Defaults for the Effect Protocol; concrete effects are frozen dataclasses deriving from it.

    Subclasses list their identifiable array fields in ``theta_fields`` (in theta order) and the
    ones entering the force linearly in ``linear_fields``; theta, with_theta, theta_names and
    linear_mask then follow. ``nq`` and ``n_bellows`` are the model dimensions.
    """

    name: ClassVar[str] = ""
    kind: ClassVar[str] = "dynamics"
    theta_fields: ClassVar[tuple[str, ...]] = ()
    linear_fields: ClassVar[tuple[str, ...]] = ()
    has_added_mass: ClassVar[bool] = False
    has_potential: ClassVar[bool] = False
    has_path_states: ClassVar[bool] = False  # True if ``path_states`` is implemented

    nq: int
    n_bellows: int

    # -- parameters ----------------------------------------------------------------------------
    def theta(self) -> np.ndarray:
        """Flat parameter vector, (p,), fields of ``theta_fields`` in order, row-major."""
        if not self.theta_fields:
            return np.zeros(0)
        return np.concatenate([np.asarray(getattr(self, f), dtype=float).ravel() for f in self.theta_fields])

    def with_theta(self, theta: np.ndarray) -> EffectBase:
        """A copy with the parameters of ``theta`` ((p,), order of ``theta()``)."""
        theta = np.asarray(theta, dtype=float).ravel()
        changes: dict[str, Any] = {}
        k = 0
        for f in self.theta_fields:
            old = np.asarray(getattr(self, f))
            n = old.size
            if k + n > theta.size:
                raise ValueError(f"{self.name}: theta has {theta.size} entries, expected {self.theta().size}")
            changes[f] = frozen_array(theta[k : k + n], old.shape)
            k += n
        if k != theta.size:
            raise ValueError(f"{self.name}: theta has {theta.size} entries, expected {k}")
        return dataclasses.replace(self, **changes)

    def theta_names(self) -> list[str]:
        """Names like ``k_e[0]`` or ``K[0][2]`` (YAML nesting), (p,)."""
        names: list[str] = []
        for f in self.theta_fields:
            arr = np.asarray(getattr(self, f))
            if arr.ndim == 0:
                names.append(f)
            else:
                for idx in np.ndindex(arr.shape):
                    names.append(f + "".join(f"[{i}]" for i in idx))
        return names

    def linear_mask(self) -> np.ndarray:
        """(p,) bool: True where theta enters the force linearly (columns of ``regressor``)."""
        if not self.theta_fields:
            return np.zeros(0, dtype=bool)
        return np.concatenate(
            [np.full(np.asarray(getattr(self, f)).size, f in self.linear_fields) for f in self.theta_fields]
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Physical bounds (lo, hi) of theta, each (p,); default: unbounded."""
        n = self.theta().size
        return np.full(n, -np.inf), np.full(n, np.inf)

    def bind(self, effects: Mapping[str, EffectBase]) -> EffectBase:
        """Finalize step: called once by ``build_model`` with all active effects; default: self."""
        return self

    # -- states --------------------------------------------------------------------------------
    def n_states(self) -> int:
        """Number of extra states this effect adds to x."""
        return 0

    def initial_states(self, ctx: EvalContext) -> np.ndarray:
        """Extra states at rest under the pressures ``ctx.u`` (also the statics steady state)."""
        return np.zeros(self.n_states())

    def state_rate(self, ctx: EvalContext) -> np.ndarray:
        """d z / dt, (n_states,)."""
        return np.zeros(self.n_states())

    def state_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(d zdot/dq (ns, nq), d zdot/dqd (ns, nq), d zdot/dz (ns, ns)) or None (no states)."""
        return None

    def force_state_jacobian(self, ctx: EvalContext) -> np.ndarray | None:
        """d force / d z, (nq, n_states), or None."""
        return None

    def path_states(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray | None:
        """States along a given configuration path, (T, n_states), or None (default).

        For states driven by the motion alone (hysteresis, e.g. friction), not by pressures or
        forces: identification then integrates them along the measured path (t (T,) [s], q, qd
        (T, nq)) and fits the parameters entering the force linearly by equation error.
        """
        return None

    # -- forces --------------------------------------------------------------------------------
    def force(self, ctx: EvalContext) -> np.ndarray:
        """Generalized force on the right-hand side, (nq,)."""
        return np.zeros(self.nq)

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) = (-d force/dq, -d force/dqd), each (nq, nq); may be approximate (Newton)."""
        z = np.zeros((self.nq, self.nq))
        return z, z

    def input_jacobian(self, ctx: EvalContext) -> np.ndarray | None:
        """d force / d p, (nq, n_bellows), or None when the force does not depend on pressures."""
        return None

    def added_mass(self, ctx: EvalContext) -> np.ndarray | None:
        """(nq, nq) added to M, or None."""
        return None

    def regressor(self, ctx: EvalContext) -> np.ndarray | None:
        """(nq, p_lin) with force = regressor @ theta[linear_mask] + (part not linear); None if none."""
        return None

    def potential(self, ctx: EvalContext) -> float | None:
        """Energy [J] whose negative gradient is the conservative part of the force, or None."""
        return None

    def compiled_params(self) -> tuple[int, np.ndarray] | None:
        """(code, flat float parameters) for the compiled fast path (``core/fast.py``), or None.

        Only the library effects have one; None (the default, e.g. a user's new effect) makes the
        model run on the Python path, with the same results.
        """
        return None

    def measure(self, q: np.ndarray) -> np.ndarray:
        """Measurement effects: true (nq,) or (T, nq) -> measured; identity for the others."""
        return q

    def unmeasure(self, y: np.ndarray) -> np.ndarray:
        """Inverse of ``measure`` (measured -> true); identity for the others."""
        return y

    # -- construction helpers ------------------------------------------------------------------
    @staticmethod
    def dims(desc: RobotDescription) -> dict[str, int]:
        """Keyword arguments nq, n_bellows for the constructor."""
        return {"nq": desc.nq, "n_bellows": desc.n_bellows}


def link_blocks(nq: int) -> np.ndarray:
    """Index helper: (N, 3) array of the q indices of each link."""
    return np.arange(nq).reshape(-1, 3)


def tanh_over_x(x: np.ndarray) -> np.ndarray:
    """tanh(x)/x, smooth at 0 (value 1), elementwise."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-4
    xs = np.where(small, 1.0, x)
    return np.where(small, 1.0 - x * x / 3.0, np.tanh(xs) / xs)


def log_cosh(x: np.ndarray) -> np.ndarray:
    """log(cosh(x)) without overflow, elementwise."""
    ax = np.abs(np.asarray(x, dtype=float))
    return ax + np.log1p(np.exp(-2.0 * ax)) - math.log(2.0)


def bend_geometry(q: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bending angle and the derivatives of beta^2/2 per link, smooth at zero curvature.

    beta = |kappa| L (1 + eps) (CONTRACT sec. 1, seed eq. 3.24).

    Args:
        q: configuration, (nq,).
        lengths: rest lengths L_i [m], (N,).
    Returns:
        beta (N,) [rad]; g = grad_q(beta^2/2) per link (N, 3); H = hess_q(beta^2/2) per link (N, 3, 3).
    """
    qq = q.reshape(-1, 3)
    e1 = 1.0 + qq[:, 0]
    kx = qq[:, 1]
    ky = qq[:, 2]
    s2 = kx * kx + ky * ky
    c = lengths * lengths
    beta = lengths * e1 * np.sqrt(s2)
    g = np.empty((qq.shape[0], 3))
    g[:, 0] = c * e1 * s2
    g[:, 1] = c * e1 * e1 * kx
    g[:, 2] = c * e1 * e1 * ky
    H = np.zeros((qq.shape[0], 3, 3))
    H[:, 0, 0] = c * s2
    H[:, 0, 1] = H[:, 1, 0] = 2.0 * c * e1 * kx
    H[:, 0, 2] = H[:, 2, 0] = 2.0 * c * e1 * ky
    H[:, 1, 1] = H[:, 2, 2] = c * e1 * e1
    return beta, g, H


def block_diag_links(H: np.ndarray) -> np.ndarray:
    """(N, 3, 3) per-link blocks -> (3N, 3N) block-diagonal matrix."""
    n = H.shape[0]
    out = np.zeros((3 * n, 3 * n))
    for i in range(n):
        out[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = H[i]
    return out


class BendingEnergySource(Protocol):
    """An elasticity effect whose bending energy ``radial_asymmetry`` can scale."""

    def bending_energy(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(U_bend per link (N,) [J], its gradient per link (N, 3), its Hessian per link (N, 3, 3))."""
        ...


# ----------------------------------------------------------------------------------------------
# compiled elastic kernel shared by linear_elasticity (a2 = a3 = a5 = a6 = 0) and hyperelastic
# ----------------------------------------------------------------------------------------------

from numba import njit  # noqa: E402


@njit(cache=True)
def _tanh_over_x_s(x: float) -> float:
    if abs(x) < 1e-4:
        return 1.0 - x * x / 3.0
    return math.tanh(x) / x


@njit(cache=True)
def _h_s(y: float) -> float:
    if abs(y) < 1e-3:
        return 0.5 - y * y / 4.0
    ay = abs(y)
    lc = ay + math.log1p(math.exp(-2.0 * ay)) - math.log(2.0)
    return math.tanh(y) / y - lc / (y * y)


@njit(cache=True)
def elastic_kernel(
    q: np.ndarray, lengths: np.ndarray, A: np.ndarray, want_k: bool, F: np.ndarray, K: np.ndarray
) -> float:
    """Force -grad U (into F (nq,)), Hessian of U (into K (nq, nq) if want_k), returns U [J].

    U per link = int_0^eps k_e(s) s ds + int_0^beta k_b(s) s ds with
    k_e = a1 + a2 (tanh(a3 eps)^2 - 1), k_b = a4 + a5 (tanh(a6 beta)^2 - 1), A (N, 6) = (a1..a6).
    """
    n = lengths.shape[0]
    U = 0.0
    for i in range(n):
        e = q[3 * i]
        kx = q[3 * i + 1]
        ky = q[3 * i + 2]
        L = lengths[i]
        a1, a2, a3, a4, a5, a6 = A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5]
        # extension
        ye = a3 * e
        the = math.tanh(ye)
        se = 1.0 - the * the
        ke = a1 - a2 * se
        U += 0.5 * a1 * e * e - a2 * e * e * _h_s(ye)
        # bending
        e1 = 1.0 + e
        s2 = kx * kx + ky * ky
        c = L * L
        beta = L * e1 * math.sqrt(s2)
        yb = a6 * beta
        thb = math.tanh(yb)
        sb = 1.0 - thb * thb
        kb = a4 - a5 * sb
        U += 0.5 * a4 * beta * beta - a5 * beta * beta * _h_s(yb)
        g0 = c * e1 * s2
        g1 = c * e1 * e1 * kx
        g2 = c * e1 * e1 * ky
        F[3 * i] = -(ke * e + kb * g0)
        F[3 * i + 1] = -kb * g1
        F[3 * i + 2] = -kb * g2
        if want_k:
            kpe = 2.0 * a2 * a3 * a3 * _tanh_over_x_s(ye) * se
            kpb = 2.0 * a5 * a6 * a6 * _tanh_over_x_s(yb) * sb
            r = 3 * i
            K[r, r] = ke + kpe * e * e + kb * c * s2 + kpb * g0 * g0
            K[r, r + 1] = K[r + 1, r] = kb * 2.0 * c * e1 * kx + kpb * g0 * g1
            K[r, r + 2] = K[r + 2, r] = kb * 2.0 * c * e1 * ky + kpb * g0 * g2
            K[r + 1, r + 1] = kb * c * e1 * e1 + kpb * g1 * g1
            K[r + 2, r + 2] = kb * c * e1 * e1 + kpb * g2 * g2
            K[r + 1, r + 2] = K[r + 2, r + 1] = kpb * g1 * g2
    return U


# ----------------------------------------------------------------------------------------------
# compiled friction-state kernel of coulomb_friction (Python and fast path share it)
# ----------------------------------------------------------------------------------------------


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
