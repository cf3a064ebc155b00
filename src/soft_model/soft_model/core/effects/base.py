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
from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numba import njit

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
    """What the model, the compiled path and identification need from an effect (docs/effects.md).

    Every member is declared here; ``EffectBase`` gives each optional one its default (shown in
    the comments), so callers never look a hook up with ``getattr``.
    """

    name: ClassVar[str]
    kind: ClassVar[str]  # "dynamics" | "input" | "measurement"
    theta_fields: ClassVar[tuple[str, ...]]  # default ()
    linear_fields: ClassVar[tuple[str, ...]]  # default ()
    has_added_mass: ClassVar[bool]  # default False: added_mass returns a matrix
    has_potential: ClassVar[bool]  # default False: potential returns the energy
    has_path_states: ClassVar[bool]  # default False: path_states gives the states along a path
    replaces: ClassVar[tuple[str, ...]]  # default (): effects this one supersedes when both are given
    output_order: ClassVar[int]  # default 0: order of the measurement effects in output()
    sweep_gravity: ClassVar[bool]  # default False: its force is -f_g of the sweep (gravity stiffness)
    carries_declared_payload: ClassVar[bool]  # default False: it honours robot.payload_mass itself
    compiled: ClassVar[CompiledKernels | None]  # default None: kernels of the compiled path

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> Effect: ...
    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> Effect: ...
    def to_params(self) -> dict[str, Any]: ...
    def theta(self) -> np.ndarray: ...
    def with_theta(self, theta: np.ndarray) -> Effect: ...
    def theta_names(self) -> list[str]: ...
    def bounds(self) -> tuple[np.ndarray, np.ndarray]: ...
    def linear_mask(self) -> np.ndarray: ...
    def bind(self, effects: Mapping[str, Any]) -> Effect: ...  # default: self
    def n_states(self) -> int: ...  # default 0
    def initial_states(self, ctx: EvalContext) -> np.ndarray: ...  # default zeros
    def state_rate(self, ctx: EvalContext) -> np.ndarray: ...  # default zeros
    def state_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None: ...
    def force_state_jacobian(self, ctx: EvalContext) -> np.ndarray | None: ...  # default None
    def path_states(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray | None: ...
    def start_grid(self, q: np.ndarray) -> list[np.ndarray]: ...  # default []: no start grid
    def pressures(self, ctx: EvalContext) -> np.ndarray: ...  # input effects; default ctx.u
    def force(self, ctx: EvalContext) -> np.ndarray: ...  # default zeros
    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]: ...  # default zeros
    def input_jacobian(self, ctx: EvalContext) -> np.ndarray | None: ...  # default None
    def added_mass(self, ctx: EvalContext) -> np.ndarray | None: ...  # default None
    def regressor(self, ctx: EvalContext) -> np.ndarray | None: ...  # default None
    def potential(self, ctx: EvalContext) -> float | None: ...  # default None
    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray] | None: ...  # default None
    def measure(self, q: np.ndarray) -> np.ndarray: ...  # default identity
    def unmeasure(self, y: np.ndarray) -> np.ndarray: ...  # default identity


# ----------------------------------------------------------------------------------------------
# the compiled path: an effect's numba kernels (composed into compiled/dispatch.py)
# ----------------------------------------------------------------------------------------------


class CompiledKernels(NamedTuple):
    """The numba functions of one effect's compiled path (``@njit(cache=True)``, module level).

    Every hook is optional (None). ``Pe`` is the effect's slice of the flat parameters (what its
    ``compiled_params`` returned), ``s`` the index of its first state in x (-1 without states),
    ``B`` the body (``compiled.buffers.BodyArrays``), ``W`` the buffers (``compiled.buffers.Buffers``:
    W.F, W.Mt, W.K, W.D, the sweep's W.fg, W.g_tip, W.J_tip, W.Jd_tip, chamber pressures W.p, scratch
    W.tmp, W.Kt, W.q2), q = x[:nq], qd = x[nq:2nq]. ``tools/generate_dispatch.py`` writes the switch
    over all registered kernel sets (``compiled/dispatch.py``).
    """

    force: Any = None  # force(Pe, s, t, x, nq, nb, B, W): W.F += force (and W.Mt += added mass)
    rate: Any = None  # rate(Pe, s, t, x, u, nq, nb, W, xd): xd[s : s + n_states] = dz/dt
    stiffness: Any = None  # stiffness(Pe, x, nq, B, W): W.K += -d force/dq, W.D += -d force/dqd
    pressures: Any = None  # pressures(Pe, s, x, u, nb, p): input effects write the chamber pressures p
    joint_state: Any = None  # joint_state(Pe, x, s, nq, b, col) -> (d zdot_b/d qd_b, d zdot_b/d z_b),
    #   col (nq,) <- d force/d z_b: one state per joint whose rate depends on its own qd_b and z_b only
    input_decay: Any = None  # input_decay(Pe) -> d pdot_k/d p_k (input effects with states p, diagonal)
    input_gain: Any = None  # input_gain(Pe, a, k, nb) -> d force_a/d p_k


def kernel_key(kernels: CompiledKernels) -> tuple[str, ...]:
    """The identity of a kernel set: ``module.function`` of each hook ('' where absent)."""
    out = []
    for f in kernels:
        py = getattr(f, "py_func", f)  # a numba dispatcher's Python function
        out.append("" if f is None else f"{py.__module__}.{py.__qualname__}")
    return tuple(out)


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


def compiled_linear(
    K: np.ndarray, D: np.ndarray | None = None, f0: np.ndarray | None = None
) -> tuple[CompiledKernels, np.ndarray]:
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
    return LINEAR, np.concatenate([K.ravel(), D.ravel(), f0])


def compiled_tip_wrench(
    moment: np.ndarray, force: np.ndarray, t_tab: np.ndarray, s_tab: np.ndarray, follower: bool = False
) -> tuple[CompiledKernels, np.ndarray]:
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
    return TIP_WRENCH, np.concatenate([head, t_tab, s_tab])


def tip_wrench_force(ctx: EvalContext, moment, force, t_tab, s_tab, follower: bool = False) -> np.ndarray:
    """Python form of ``compiled_tip_wrench``: ``J_tip^T (s(t) w_body)``, (nq,)."""
    s = float(np.interp(ctx.t, t_tab, s_tab))
    m = np.asarray(moment, dtype=float)
    f = np.asarray(force, dtype=float)
    if not follower:
        R = ctx.ws.g_tip[:3, :3]
        m, f = R.T @ m, R.T @ f
    return s * (ctx.ws.J_tip[:3].T @ m + ctx.ws.J_tip[3:].T @ f)


@njit(cache=True)
def linear_force(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """F += f0 - K q - D qd, Pe = (K (nq*nq), D (nq*nq), f0 (nq))."""
    F = W.F
    n2 = nq * nq
    for a in range(nq):
        acc = Pe[2 * n2 + a]
        for b in range(nq):
            acc -= Pe[a * nq + b] * x[b] + Pe[n2 + a * nq + b] * x[nq + b]
        F[a] += acc


@njit(cache=True)
def linear_stiffness(Pe, x, nq, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """K += K, D += D of ``linear_force``."""
    n2 = nq * nq
    for a in range(nq):
        for b in range(nq):
            W.K[a, b] += Pe[a * nq + b]
            W.D[a, b] += Pe[n2 + a * nq + b]


@njit(cache=True)
def tip_wrench_kernel(Pe, s, t, x, nq, nb, B, W):  # noqa: ANN001, ANN201 - numba kernel
    """F += J_tip^T s(t) w_body, Pe = (follower, m (3), f (3), n, t_tab (n), s_tab (n))."""
    n = int(Pe[7])
    tt = Pe[8 : 8 + n]
    ss = Pe[8 + n : 8 + 2 * n]
    if t <= tt[0]:
        sc = ss[0]
    elif t >= tt[n - 1]:
        sc = ss[n - 1]
    else:
        lo = 0
        hi = n - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if tt[mid] <= t:
                lo = mid
            else:
                hi = mid
        a = (t - tt[lo]) / (tt[hi] - tt[lo])
        sc = (1.0 - a) * ss[lo] + a * ss[hi]
    g_tip = W.g_tip
    J_tip = W.J_tip
    wb = np.empty(6)
    for r in range(3):
        if Pe[0] != 0.0:
            wb[r] = Pe[1 + r]
            wb[3 + r] = Pe[4 + r]
        else:
            wb[r] = g_tip[0, r] * Pe[1] + g_tip[1, r] * Pe[2] + g_tip[2, r] * Pe[3]
            wb[3 + r] = g_tip[0, r] * Pe[4] + g_tip[1, r] * Pe[5] + g_tip[2, r] * Pe[6]
    for a in range(nq):
        acc = 0.0
        for r in range(6):
            acc += J_tip[r, a] * wb[r]
        W.F[a] += sc * acc


LINEAR = CompiledKernels(force=linear_force, stiffness=linear_stiffness)
TIP_WRENCH = CompiledKernels(force=tip_wrench_kernel)


def generic_kernels() -> tuple[CompiledKernels, ...]:
    """The generic forms any effect (also a user's, registered at run time) may return."""
    return (LINEAR, TIP_WRENCH)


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
    replaces: ClassVar[tuple[str, ...]] = ()
    output_order: ClassVar[int] = 0
    sweep_gravity: ClassVar[bool] = False
    carries_declared_payload: ClassVar[bool] = False
    compiled: ClassVar[CompiledKernels | None] = None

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

    def start_grid(self, q: np.ndarray) -> list[np.ndarray]:
        """Start values (full theta vectors) of the nonlinear parameters for identification, spread
        over the measured range q (T, nq); default: none (start from theta())."""
        return []

    def pressures(self, ctx: EvalContext) -> np.ndarray:
        """Input effects: the chamber pressures [Pa] (n_bellows,) from ``ctx.u`` and ``ctx.z``; default u."""
        return ctx.u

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

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray] | None:
        """(kernels, flat float parameters) for the compiled path (``core/compiled``), or None.

        None (the default, e.g. a user's new effect) makes the model run on the Python path, with
        the same results. The kernels are the class's ``compiled`` or a generic form
        (``compiled_linear``, ``compiled_tip_wrench``).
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


