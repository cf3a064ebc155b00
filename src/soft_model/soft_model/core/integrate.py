"""Time integration: implicit trapezoid with an approximate-Hessian Newton iteration, and a reference.

Trapezoidal rule (seed eq. 3.66) on the full state x = (q, qd, z):

    x_{i+1} = x_i + h/2 (f(t_i, x_i) + f(t_{i+1}, x_{i+1}))

solved by the Newton iteration of eq. 3.67-3.68 with the approximate Hessian of eq. 3.69-3.70,
``H = I - h/2 J``, J from ``model.newton_jacobian`` (M, K, D of the effects, plus the extra-state
blocks). By default (``TimeSettings.newton = "relinearized"``) every correction uses H at the
current iterate (M, C of its own sweep, the effects' K, D there; on the compiled path solved
through the velocity Schur complement, an nq x nq LU, no extra sweep): the stiff modes that the
trapezoid leaves ringing at the Nyquist rate make a matrix built at x_i a poor model at x_{i+1}
(docs/ARCHITECTURE.md, speed of the trapezoid). With ``newton="frozen"`` (the seed's) H is built
once per step at x_i and inverted once, and rebuilt once at the current iterate when an
iteration contracts the scaled residual by less than 4x. The first iterate
``w_1 = x_i + H(x_i)^-1 h f_i`` is the linearly implicit (Rosenbrock-Euler) predictor; iterations
stop when every component of the residual e(w) satisfies
|e_k| <= atol + rtol max(|w_k|, max_t |x_k|).

Outputs at arbitrary times ``t_out`` come from cubic Hermite interpolation between steps using
the stored derivatives (no extra model evaluations). The reference integrator is scipy's
``solve_ivp`` (DOP853 or Radau) at rtol 1e-10. Pressures are sampled (t_u, U) and interpolated
linearly in time (held constant outside [t_u[0], t_u[-1]]).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from .compiled import evaluate as _ev
from .compiled import step as _step
from .compiled.buffers import make_buffers
from .compiled.linalg import inverse, solve_dense
from .compiled.pack import Packed, pack, pack_partial, why_not_compiled
from .model import (
    ModelWorkspace,
    SoftModel,
    assemble_newton_jacobian,
    evaluate,
    gravity_stiffness,
    newton_jacobian,
)

METHODS = ("trapezoid", "reference")


def _diverged(t: float, detail: str = "", where: str = "at") -> FloatingPointError:
    """The one-line error of a trapezoid step that diverged at (or after) time t [s]."""
    msg = f"simulate: the trapezoid diverged {where} t = {t:g} s (try a higher f_s)"
    return FloatingPointError(f"{msg}: {detail}" if detail else msg)

NEWTON = ("relinearized", "frozen")


@dataclass(frozen=True)
class TimeSettings:
    """Settings of ``simulate``.

    Attributes:
        f_s: step rate of the trapezoid [Hz] (dt <= 1/f_s; the grid ends exactly at t_out[-1]).
        method: "trapezoid" (eq. 3.66-3.70) or "reference" (scipy solve_ivp).
        rtol, atol: Newton stopping tolerances per state component (far below the scheme's own
            truncation error at usual f_s; 1e-9/1e-11 changes a 60 s run by ~1e-5 1/m).
        max_newton: maximum Newton iterations per step.
        relax: the seed's step factor alpha^+ in (0, 1].
        jacobian_every: rebuild the Newton matrix every this many steps (1: every step); with
            ``newton="relinearized"`` only the gravity stiffness (if ``gravity_stiffness``) is
            rebuilt this often, the rest of the matrix follows every iterate.
        newton: "relinearized" (default): each Newton correction uses the matrix at the current
            iterate (M, C of its own evaluation, the effects' K, D there), solved through the
            velocity Schur complement (an nq x nq LU, no extra sweep); "frozen": the seed's
            matrix built at the step's start (every ``jacobian_every`` steps) and inverted once,
            rebuilt once within a step that contracts by less than 4x. Same predictor, same
            stopping test: both give the trapezoid solution to the Newton tolerance.
        ref_method: "DOP853" or "Radau" for the reference.
        ref_rtol, ref_atol: tolerances of the reference.
        gravity_stiffness: add d f_g/dq (seed eq. 3.70; forward differences of the sweep, nq
            sweeps without C) to the Newton matrix whenever it is rebuilt: 3-8 % fewer Newton
            iterations for 1.5-3.3x the CPU (``benchmarks/bench_gravity_stiffness.py``), so off.
        fast: the compiled path (``core/compiled``): None = whenever every effect of the model
            runs compiled (``compiled_params`` with kernels the generated dispatcher knows; else the
            Python path, ``SimResult.info["why_python"]`` says why), True = required, False = never.
        max_halvings: ``TrapezoidStepper.step`` (the nodes' stepping) retries a step whose
            Newton iteration diverged (non-finite iterate or singular matrix) as two half steps
            (pressures interpolated linearly), recursively down to 2^-max_halvings of the step;
            0 disables it. A step that only reaches ``max_newton`` is accepted and counted
            (``unconverged_steps``), as before: halving it would cost up to 15 steps in a node.
            ``simulate`` / ``run`` (offline) never subdivide: there a failing step raises and
            says to raise f_s.
    """

    f_s: float = 100.0
    method: str = "trapezoid"
    rtol: float = 1e-5
    atol: float = 1e-7
    max_newton: int = 12
    relax: float = 1.0
    jacobian_every: int = 1
    ref_method: str = "DOP853"
    ref_rtol: float = 1e-10
    ref_atol: float = 1e-12
    gravity_stiffness: bool = False
    fast: bool | None = None
    newton: str = "relinearized"
    max_halvings: int = 3

    def __post_init__(self) -> None:
        if not (isinstance(self.f_s, (int, float)) and math.isfinite(self.f_s) and self.f_s > 0):
            raise ValueError(f"time.f_s: got {self.f_s!r}, expected a number > 0 [Hz]")
        if self.method not in METHODS:
            raise ValueError(f"time.method: got {self.method!r}, expected one of {', '.join(METHODS)}")
        if self.ref_method not in ("DOP853", "Radau", "RK45", "BDF", "LSODA"):
            raise ValueError(f"time.ref_method: got {self.ref_method!r}, expected DOP853 or Radau")
        if not (0.0 < self.relax <= 1.0):
            raise ValueError(f"time.relax: got {self.relax!r}, expected a number in (0, 1]")
        if self.newton not in NEWTON:
            raise ValueError(f"time.newton: got {self.newton!r}, expected one of {', '.join(NEWTON)}")
        if int(self.max_newton) < 1 or int(self.jacobian_every) < 1:
            raise ValueError("time.max_newton, time.jacobian_every: expected integers >= 1")
        if not (isinstance(self.max_halvings, int) and 0 <= self.max_halvings <= 10):
            raise ValueError(f"time.max_halvings: got {self.max_halvings!r}, expected an integer in [0, 10]")


@dataclass(frozen=True, eq=False)
class SimResult:
    """Simulated trajectory at the output times.

    Attributes:
        t: output times [s], (T,).
        x: states (T, nx).
        q: configurations (T, nq).
        qd: rates (T, nq).
        z: extra states by effect name, each (T, n_states).
        info: figures of the run: n_steps, newton_iterations, max_iterations, unconverged_steps,
            cpu_s, method.
    """

    t: np.ndarray
    x: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    z: dict[str, np.ndarray] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


ProgressFn = Callable[[float, float], None]


def input_interpolator(t_u: np.ndarray, U: np.ndarray, n_bellows: int) -> Callable[[float], np.ndarray]:
    """u(t) by linear interpolation of samples (t_u (T,), U (T, n_bellows)); constant outside."""
    t_u, U = _check_inputs(t_u, U, n_bellows)

    def u_of_t(t: float) -> np.ndarray:
        k = int(np.searchsorted(t_u, t, side="right"))
        if k <= 0:
            return U[0].copy()
        if k >= t_u.size:
            return U[-1].copy()
        a = (t - t_u[k - 1]) / (t_u[k] - t_u[k - 1])
        return (1.0 - a) * U[k - 1] + a * U[k]

    return u_of_t


def _check_inputs(t_u: np.ndarray, U: np.ndarray, n_bellows: int) -> tuple[np.ndarray, np.ndarray]:
    t_u = np.asarray(t_u, dtype=float).ravel()
    U = np.asarray(U, dtype=float)
    if U.ndim == 1 and n_bellows == 1:
        U = U[:, None]
    if t_u.size == 0:
        return np.zeros(1), np.zeros((1, n_bellows))
    if U.shape != (t_u.size, n_bellows):
        raise ValueError(f"U: got shape {U.shape}, expected ({t_u.size}, {n_bellows}) pressures [Pa]")
    if not np.all(np.isfinite(U)) or not np.all(np.isfinite(t_u)):
        raise ValueError("U, t_u: got non-finite values, expected finite pressures and times")
    if t_u.size > 1 and np.any(np.diff(t_u) <= 0):
        order = np.argsort(t_u, kind="stable")
        t_u, U = t_u[order], U[order]
        keep = np.concatenate([[True], np.diff(t_u) > 0])
        t_u, U = t_u[keep], U[keep]
    return t_u, U


def _sample_inputs(t_u: np.ndarray, U: np.ndarray, t: np.ndarray) -> np.ndarray:
    """U interpolated at times t, (len(t), n_bellows)."""
    if t_u.size == 1:
        return np.repeat(U, t.size, axis=0)
    return np.column_stack([np.interp(t, t_u, U[:, k]) for k in range(U.shape[1])])


def _hermite(t_grid: np.ndarray, X: np.ndarray, F: np.ndarray, t_out: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of states X (n+1, nx) with derivatives F at times t_out."""
    n = t_grid.size - 1
    if n == 0:
        return np.repeat(X[:1], t_out.size, axis=0)
    k = np.clip(np.searchsorted(t_grid, t_out, side="right") - 1, 0, n - 1)
    h = (t_grid[k + 1] - t_grid[k])[:, None]
    s = ((t_out - t_grid[k])[:, None]) / h
    s2, s3 = s * s, s * s * s
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    return h00 * X[k] + h10 * h * F[k] + h01 * X[k + 1] + h11 * h * F[k + 1]


def _prepare_x0(model: SoftModel, x0: np.ndarray, u0: np.ndarray) -> np.ndarray:
    x0 = np.asarray(x0, dtype=float).ravel()
    nq = model.nq
    if x0.size == model.nx:
        return x0.copy()
    if x0.size == nq:
        return model.initial_state(x0, None, u0)
    if x0.size == 2 * nq:
        return model.initial_state(x0[:nq], x0[nq:], u0)
    raise ValueError(
        f"x0: got {x0.size} values, expected {model.nx} (full state), {2 * nq} (q, qd) or {nq} (q)"
    )


def simulate(
    model: SoftModel,
    t_u: np.ndarray,
    U: np.ndarray,
    x0: np.ndarray,
    t_out: np.ndarray,
    settings: TimeSettings | None = None,
    *,
    ws: ModelWorkspace | None = None,
    progress: ProgressFn | None = None,
) -> SimResult:
    """Simulate the model driven by sampled pressures.

    Args:
        model: the model.
        t_u: input sample times [s], (T_u,).
        U: measured pressures [Pa], (T_u, n_bellows), interpolated linearly.
        x0: initial state at t_out[0]: (nx,), or (q, qd) (2 nq,), or q (nq,) at rest (extra states
            at rest under u(t_out[0])).
        t_out: output times [s], increasing, (T,); the run starts at t_out[0].
        settings: ``TimeSettings`` (default f_s = 100 Hz trapezoid).
        ws: a workspace to reuse (``model.workspace()``); a new one if None.
        progress: called as progress(t, t_end) about every 1 % of the run (trapezoid) or every
            model evaluation batch (reference); cheap, never prints.
    Returns:
        SimResult at t_out.
    """
    settings = TimeSettings() if settings is None else settings
    t_out = np.asarray(t_out, dtype=float).ravel()
    if t_out.size == 0:
        raise ValueError("t_out: got an empty array, expected at least one output time")
    if t_out.size > 1 and np.any(np.diff(t_out) < 0):
        raise ValueError("t_out: got decreasing times, expected increasing output times")
    t_u, U = _check_inputs(t_u, U, model.n_bellows)
    ws = model.workspace() if ws is None else ws
    u0 = _sample_inputs(t_u, U, t_out[:1])[0]
    x = _prepare_x0(model, x0, u0)
    if not np.all(np.isfinite(x)):
        raise ValueError("x0: got non-finite values, expected a finite initial state")
    t0 = time.process_time()
    if settings.method == "reference":
        X, info = _reference(model, ws, t_u, U, x, t_out, settings, progress)
    else:
        X, info = _trapezoid(model, ws, t_u, U, x, t_out, settings, progress)
    info["cpu_s"] = time.process_time() - t0
    info["method"] = settings.method
    nq = model.nq
    z = {n: X[:, s] for n, s in model.state_slices.items() if n not in ("q", "qd")}
    return SimResult(t=t_out, x=X, q=X[:, :nq], qd=X[:, nq : 2 * nq], z=z, info=info)


def _trapezoid(
    model: SoftModel,
    ws: ModelWorkspace,
    t_u: np.ndarray,
    U: np.ndarray,
    x: np.ndarray,
    t_out: np.ndarray,
    st: TimeSettings,
    progress: ProgressFn | None,
) -> tuple[np.ndarray, dict]:
    t_start, t_end = float(t_out[0]), float(t_out[-1])
    n = max(0, int(math.ceil((t_end - t_start) * st.f_s - 1e-9)))
    t_grid = np.linspace(t_start, t_end, n + 1)
    h = (t_end - t_start) / n if n else 0.0
    Ug = _sample_inputs(t_u, U, t_grid)
    stepper = TrapezoidStepper(model, st, ws=ws)
    stepper.reset(t_start, x, Ug[0])
    X, Fd = stepper.run(t_grid, Ug, progress)
    Xo = _hermite(t_grid, X, Fd, t_out)
    info = {"n_steps": n, "dt": h, **stepper.figures()}
    return Xo, info


def _packed(model: SoftModel, ws: ModelWorkspace) -> Packed | None:
    """``compiled.pack.pack(model)``, cached on the workspace (repeated short ``simulate`` calls reuse it)."""
    cache = ws._fast_packed
    if cache is None or cache[0] is not model:
        cache = (model, pack(model))
        ws._fast_packed = cache
    return cache[1]


class TrapezoidStepper:
    """The implicit trapezoid (seed eq. 3.66-3.70), one step at a time or over a grid.

    The one implementation of the scheme: ``simulate`` runs it over its grid, the ``plant`` and
    ``model_monitor`` nodes step it on demand with the latest pressures. A step from (t, x) to
    t + dt solves ``w = x + dt/2 (f(t, x, u_now) + f(t + dt, w, u_next))`` by Newton's method
    with the approximate Hessian ``H = I - dt/2 J`` (J from ``model.newton_jacobian``, plus the
    gravity stiffness if ``settings.gravity_stiffness``): with ``settings.newton ==
    "relinearized"`` (default) at every iterate (the gravity stiffness rebuilt every
    ``jacobian_every`` steps), with ``"frozen"`` rebuilt every ``settings.jacobian_every``
    steps at the current state and once more within a step whose iteration contracts by less
    than 4x; the first iterate is the linearly implicit predictor ``w = x + H^-1 dt f``. f at
    (t, x) is the one of the previous step's end (or of ``reset``), so u_now is the u_next of the
    previous step. Newton stops when |e_k| <= atol + rtol max(|w_k|, max_t |x_k|) for all k.

    With every effect from the library (``compiled_params``) the step runs compiled
    (``core/compiled``: one kernel call per step, ``run`` loops in the kernel; no array is
    allocated per step at the Python level); otherwise on the Python path (``model.evaluate``),
    with the same results to round-off.

    Args:
        model: the model.
        settings: ``TimeSettings`` (f_s gives the default step 1/f_s, tolerances, ...).
        ws: a workspace to reuse (``model.workspace()``).

    Attributes:
        t: time [s] of the current state. x: current state (nx,) (an internal buffer: copy it to
        keep it). f: dx/dt at (t, x). fast: whether the compiled path is used.
    """

    def __init__(
        self, model: SoftModel, settings: TimeSettings | None = None, *, ws: ModelWorkspace | None = None
    ) -> None:
        st = TimeSettings() if settings is None else settings
        self.model = model
        self.settings = st
        self.ws = model.workspace() if ws is None else ws
        self.h = 1.0 / st.f_s
        nx = model.nx
        self.t = 0.0
        self.x = np.zeros(nx)
        self.f = np.zeros(nx)
        self.scale = np.zeros(nx)
        self.J = np.zeros((nx, nx))
        self.Hinv = np.eye(nx)
        self._eye = np.eye(nx)
        self._base = np.zeros(nx)
        self._w = np.zeros(nx)
        self._e = np.zeros(nx)
        self.n = 0  # steps since the last reset
        self._h_built = -1.0  # step of the current Newton matrix
        # figures: iterations, max iterations per step, unconverged steps, refreshes, failed
        self.stats = np.zeros(5, dtype=np.int64)
        self.halved = 0  # steps of ``step`` retried as half steps
        self._u = np.zeros(model.n_bellows)  # pressures of the current state (for half steps)
        self._max_it = int(st.max_newton)
        self._every = int(st.jacobian_every)
        self._use_kg = bool(st.gravity_stiffness) and model.has_sweep_gravity
        self._relin = st.newton == "relinearized"
        packed = None if st.fast is False else _packed(model, self.ws)
        if st.fast is True and packed is None:
            raise ValueError(
                "time.fast: got True, expected a model whose effects all run compiled "
                f"({why_not_compiled(model)})"
            )
        self.fast = packed is not None
        # why the model runs on the Python path ('' on the compiled one, or when told fast=False)
        self.why_python = "" if self.fast or st.fast is False else why_not_compiled(model)
        self._hyb: tuple[Packed | None, list] | None = None
        self._W = make_buffers(self.ws, self.J)
        self._Kg = self._W.Kg
        if not self.fast and self._relin:
            sub, others = pack_partial(model)
            sl = model.state_slices
            py_dyn = [(e, sl.get(n, slice(0, 0))) for n, e in model.all_effects()
                      if e.kind == "dynamics" and n in others]  # fmt: skip
            self._hyb = (sub, py_dyn)
        if packed is not None:
            self._B = packed.body
            self._E = packed.E
            self._P = packed.P
            self._tol = (float(st.rtol), float(st.atol), float(st.relax))

    # -- evaluation --------------------------------------------------------------------------------
    def evaluate(self, t: float, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> np.ndarray:
        """dx/dt at (t, x, u) into out (nx,), on the stepper's path; the workspace holds this state."""
        if self.fast:
            m = self.model
            _ev.evaluate(self._B, self._E, self._P, m.nq, m.n_bellows, float(t), x, u, self._W, out)
        else:
            out[:] = evaluate(self.model, self.ws, t, x, u)
        return out

    def _newton_matrix(self, h: float) -> None:
        """Hinv = (I - h/2 J)^-1 at the last evaluated state (Python path)."""
        K = gravity_stiffness(self.model, self.ws, self._Kg) if self._use_kg else None
        newton_jacobian(self.model, self.ws, self.J, K)
        self.Hinv = inverse(self._eye - (0.5 * h) * self.J)

    # -- stepping ----------------------------------------------------------------------------------
    def reset(self, t: float, x: np.ndarray, u: np.ndarray) -> None:
        """Start (or jump) to state x (nx,) at time t [s] under pressures u [Pa] (n_bellows,).

        The Newton matrix is rebuilt at the next step; the tolerance scale restarts from |x|.
        """
        x = np.asarray(x, dtype=float).ravel()
        if x.size != self.model.nx:
            raise ValueError(f"x: got {x.size} values, expected {self.model.nx} (full state)")
        u = np.ascontiguousarray(u, dtype=float).ravel()
        self.t = float(t)
        self.x[:] = x
        self._u[:] = u
        self.evaluate(self.t, self.x, u, self.f)
        if not np.all(np.isfinite(self.f)):
            raise FloatingPointError(f"simulate: non-finite state derivative at t = {self.t:g} s")
        np.abs(self.x, out=self.scale)
        self.n = 0

    def set_input(self, u: np.ndarray) -> None:
        """The pressures jump to u [Pa] at the current time (zero-order hold): f is re-evaluated at
        (t, x, u); the Newton matrix is kept (unlike ``reset``)."""
        self._u[:] = np.ascontiguousarray(u, dtype=float).ravel()
        self.evaluate(self.t, self.x, self._u, self.f)

    def step(self, u_next: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Advance by dt (default 1/f_s) [s] to pressures u_next [Pa] (n_bellows,); returns self.x.

        A step whose Newton iteration diverges is retried as two half steps
        (``TimeSettings.max_halvings``; counted in ``halved``); FloatingPointError if it still
        diverges at the smallest step.
        """
        h = self.h if dt is None else float(dt)
        u = np.ascontiguousarray(u_next, dtype=float).ravel()
        self._advance(u, h, int(self.settings.max_halvings))
        return self.x

    def _advance(self, u: np.ndarray, h: float, halvings: int) -> None:
        """One step of h to pressures u, or two half steps if it diverges and halvings > 0.

        A step that diverges leaves t, x, f, scale and the current pressures untouched (every step
        writes them only once its iterate is accepted), so the half steps start from them.
        """
        if halvings <= 0:
            self._single_step(u, h)
            return
        try:
            self._single_step(u, h)
            return
        except FloatingPointError:
            pass
        self.stats[4] = 0
        # the kernels build the Newton matrix from the last evaluated state, the diverged iterate's
        self.evaluate(self.t, self.x, self._u, self.f)
        self.halved += 1
        self._advance(0.5 * (self._u + u), 0.5 * h, halvings - 1)
        self._advance(u, 0.5 * h, halvings - 1)

    def _single_step(self, u: np.ndarray, h: float) -> None:
        """One trapezoid step of h [s] to pressures u (FloatingPointError if it diverges)."""
        try:
            self._single_step_raw(u, h)
        except np.linalg.LinAlgError as exc:  # a NaN / singular Newton matrix
            raise _diverged(self.t + h, str(exc)) from None

    def _single_step_raw(self, u: np.ndarray, h: float) -> None:
        rebuild = self.n % self._every == 0 or h != self._h_built
        t1 = self.t + h
        if self.fast:
            m = self.model
            if self._relin:
                it = _step.step_relinearized(
                    self._B, self._E, self._P, m.nq, m.n_bellows, m.nx, t1, h, u, self.x, self.f, self.scale,
                    self._tol, self._max_it, rebuild, self._use_kg, self._W, self.stats,
                )  # fmt: skip
            else:
                it = _step.step_kernel(
                    self._B, self._E, self._P, m.nq, m.n_bellows, m.nx, t1, h, u, self.x, self.f, self.scale,
                    self._tol, self._max_it, rebuild, self._use_kg, self.Hinv, self._W, self.stats,
                )  # fmt: skip
            if it < 0:
                raise _diverged(t1)
        else:
            self._step_python(t1, h, u, rebuild)
        self._h_built = h
        self.t = t1
        self._u[:] = u
        self.n += 1

    def _python_jacobian(self) -> np.ndarray:
        """``model.newton_jacobian`` at the last evaluated state (with the gravity stiffness of the
        last rebuild if ``gravity_stiffness``), into self.J; the K, D of the effects that have
        ``compiled_params`` come from the compiled kernel (same values), the others' from their
        ``force_jacobians`` (Python path of ``newton="relinearized"``, called every iterate)."""
        if self._hyb is None:
            return newton_jacobian(self.model, self.ws, self.J, self._Kg if self._use_kg else None)
        m, ws = self.model, self.ws
        nq, nx = m.nq, m.nx
        packed, py_dyn = self._hyb
        K, D = self._W.K, self._W.D
        if packed is not None:
            _ev.stiffness_damping(packed.body, packed.E, packed.P, nq, ws.x, self._use_kg, self._W)
        else:
            K[:] = self._Kg if self._use_kg else 0.0
            D[:] = ws.dyn.C
        ctx = ws.ctx
        x = ws.x
        for e, s in py_dyn:
            ctx.z = x[s]
            Ke, De = e.force_jacobians(ctx)
            K += Ke
            D += De
        J = self.J
        J[:] = 0.0
        Fz = None
        G = None
        for e, s in ws._dyn:
            ctx.z = x[s]
            fs = e.force_state_jacobian(ctx)
            if fs is not None:
                Fz = np.zeros((nq, nx)) if Fz is None else Fz
                Fz[:, s] += fs
            gi = e.input_jacobian(ctx)
            if gi is not None:
                G = gi if G is None else G + gi
        for _inp, s in ws._inputs:
            if s is not None and G is not None:
                Fz = np.zeros((nq, nx)) if Fz is None else Fz
                Fz[:, s] += G
        return assemble_newton_jacobian(ws, J, K, D, Fz)

    def _solve_here(self, h: float, e: np.ndarray) -> np.ndarray:
        """(I - h/2 J)^-1 e with J the Newton matrix at the last evaluated state (Python path of
        ``newton="relinearized"``; the gravity stiffness is the one of the last rebuild)."""
        self._python_jacobian()
        return solve_dense(self.J, 0.5 * h, np.ascontiguousarray(e, dtype=float))

    def _residual(self, w: np.ndarray, base: np.ndarray, fw: np.ndarray, half: float, rtol: float,
                  atol: float) -> float:
        """Trapezoid residual ``self._e = w - base - h/2 f(w)`` and its largest scaled size."""
        e = self._e
        np.subtract(w, base, out=e)
        e -= half * fw
        return float(np.max(np.abs(e) / (atol + rtol * np.maximum(np.abs(w), self.scale))))

    def _accept(self, w: np.ndarray, fw: np.ndarray, it: int, t1: float) -> None:
        """Take the iterate w (and f(w)) as the new state; FloatingPointError if it is not finite."""
        if not np.all(np.isfinite(w)):
            self.stats[4] = 1
            raise _diverged(t1)
        self.x[:] = w
        self.f[:] = fw
        np.maximum(self.scale, np.abs(self.x), out=self.scale)
        self.stats[0] += it
        self.stats[1] = max(int(self.stats[1]), it)

    def _step_python_relin(self, t1: float, h: float, u: np.ndarray, rebuild: bool) -> None:
        st = self.settings
        rtol, atol, relax = st.rtol, st.atol, st.relax
        half = 0.5 * h
        x, f, base, e = self.x, self.f, self._base, self._e
        if rebuild and self._use_kg:
            gravity_stiffness(self.model, self.ws, self._Kg)
        np.multiply(f, half, out=base)
        base += x
        w = x + self._solve_here(h, h * f)
        it = 0
        while True:
            it += 1
            fw = evaluate(self.model, self.ws, t1, w, u)
            r = self._residual(w, base, fw, half, rtol, atol)
            if r <= 1.0:
                break
            if it >= self._max_it:
                self.stats[2] += 1
                break
            if not np.isfinite(r):
                break
            w -= relax * self._solve_here(h, e)
        self._accept(w, fw, it, t1)

    def _step_python(self, t1: float, h: float, u: np.ndarray, rebuild: bool) -> None:
        if self._relin:
            self._step_python_relin(t1, h, u, rebuild)
            return
        st = self.settings
        rtol, atol, relax = st.rtol, st.atol, st.relax
        half = 0.5 * h
        x, f, base, w, e = self.x, self.f, self._base, self._w, self._e
        if rebuild:
            self._newton_matrix(h)
        np.multiply(f, half, out=base)
        base += x
        np.dot(self.Hinv, f, out=w)
        w *= h
        w += x
        it = 0
        prev = np.inf
        refreshed = False
        while True:
            it += 1
            fw = evaluate(self.model, self.ws, t1, w, u)
            r = self._residual(w, base, fw, half, rtol, atol)
            if r <= 1.0:
                break
            if it >= self._max_it:
                self.stats[2] += 1
                break
            if r > 0.25 * prev and not refreshed:
                self._newton_matrix(h)
                refreshed = True
                self.stats[3] += 1
            prev = r
            w -= relax * (self.Hinv @ e)
        self._accept(w, fw, it, t1)

    def run(
        self, t_grid: np.ndarray, Ug: np.ndarray, progress: ProgressFn | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Step over t_grid (n+1,) (t_grid[0] = self.t) with pressures Ug (n+1, n_bellows).

        Returns the states X and their derivatives F at the grid, each (n+1, nx).
        """
        t_grid = np.ascontiguousarray(t_grid, dtype=float)
        Ug = np.ascontiguousarray(Ug, dtype=float)
        n = t_grid.size - 1
        nx = self.model.nx
        X = np.empty((n + 1, nx))
        Fd = np.empty((n + 1, nx))
        X[0] = self.x
        Fd[0] = self.f
        t_end = float(t_grid[-1])
        report = max(1, n // 100)
        if n and float(t_grid[1] - t_grid[0]) != self._h_built:
            self.n = 0  # another step than the current Newton matrix's: rebuild at the first step
        if self.fast:
            m = self.model
            chunk = report if progress is not None else max(n, 1)
            i0 = 0
            while i0 < n:
                i1 = min(n, i0 + chunk)
                try:
                    bad = _step.run_kernel(
                        self._B, self._E, self._P, m.nq, m.n_bellows, nx, t_grid, Ug, X, Fd, i0, i1, self.n,
                        self.x, self.f, self.scale, self._tol, self._max_it, self._every, self._use_kg,
                        self.Hinv, self._W, self.stats, self._relin,
                    )  # fmt: skip
                except np.linalg.LinAlgError as exc:  # a NaN / singular Newton matrix
                    raise _diverged(self.t, str(exc), where="after") from None
                if bad:
                    raise _diverged(t_grid[bad])
                self.n += i1 - i0
                self.t = float(t_grid[i1])
                if progress is not None:
                    progress(self.t, t_end)
                i0 = i1
            self._h_built = float(t_grid[-1] - t_grid[-2]) if n else self._h_built
            if n:
                self._u[:] = Ug[-1]
            return X, Fd
        for i in range(n):
            h = float(t_grid[i + 1] - t_grid[i])
            self._step_python(float(t_grid[i + 1]), h, Ug[i + 1], self.n % self._every == 0)
            self.n += 1
            self.t = float(t_grid[i + 1])
            X[i + 1] = self.x
            Fd[i + 1] = self.f
            if progress is not None and (i + 1) % report == 0:
                progress(self.t, t_end)
        self._h_built = float(t_grid[-1] - t_grid[-2]) if n else self._h_built
        if n:
            self._u[:] = Ug[-1]
        return X, Fd

    @property
    def qdd(self) -> np.ndarray:
        """Joint accelerations at the current state (nq,) (a view of f)."""
        nq = self.model.nq
        return self.f[nq : 2 * nq]

    @property
    def unconverged(self) -> int:
        """Steps that reached max_newton without meeting the tolerance."""
        return int(self.stats[2])

    def figures(self) -> dict[str, Any]:
        """newton_iterations, max_iterations, unconverged_steps, jacobian_refreshes, path."""
        return {
            "newton_iterations": int(self.stats[0]),
            "max_iterations": int(self.stats[1]),
            "unconverged_steps": int(self.stats[2]),
            "jacobian_refreshes": int(self.stats[3]),
            "halved_steps": int(self.halved),
            "path": "fast" if self.fast else "python",
            "why_python": self.why_python,
        }


def _reference(
    model: SoftModel,
    ws: ModelWorkspace,
    t_u: np.ndarray,
    U: np.ndarray,
    x: np.ndarray,
    t_out: np.ndarray,
    st: TimeSettings,
    progress: ProgressFn | None,
) -> tuple[np.ndarray, dict]:
    u_of_t = input_interpolator(t_u, U, model.n_bellows)
    t_start, t_end = float(t_out[0]), float(t_out[-1])
    count = [0]

    def fun(t: float, y: np.ndarray) -> np.ndarray:
        count[0] += 1
        if progress is not None and count[0] % 1000 == 0:
            progress(float(t), t_end)
        return evaluate(model, ws, t, y, u_of_t(t)).copy()

    def jac(t: float, y: np.ndarray) -> np.ndarray:
        evaluate(model, ws, t, y, u_of_t(t))
        return newton_jacobian(model, ws)

    if t_end == t_start:
        return x[None, :].repeat(t_out.size, axis=0), {"n_steps": 0, "n_evaluations": 0}
    kw: dict[str, Any] = {}
    if st.ref_method in ("Radau", "BDF"):
        kw["jac"] = jac
    sol = solve_ivp(
        fun, (t_start, t_end), x, method=st.ref_method, t_eval=t_out, rtol=st.ref_rtol, atol=st.ref_atol, **kw
    )
    if not sol.success:
        raise FloatingPointError(f"simulate (reference): {sol.message}")
    return sol.y.T.copy(), {"n_steps": int(sol.t.size), "n_evaluations": int(sol.nfev)}


__all__ = ["TimeSettings", "SimResult", "TrapezoidStepper", "simulate", "input_interpolator", "METHODS"]
