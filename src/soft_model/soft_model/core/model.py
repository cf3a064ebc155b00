"""SoftModel: robot description + effects + spatial settings; state layout, rhs, output, energy.

State layout: x = (q, qd, z_1, ..., z_k), q and qd (nq,), then the extra states of the effects that
have them (``viscoelastic_creep``: lambda (nq,), ``actuator_lag``: p (n_bellows,)) in the order of
``model.effects``; ``model.state_slices[name]`` gives each slice.

Equations of motion (seed eq. 3.25 with every effect's force on the right-hand side):

    (M(q) + sum_e added_mass_e) qdd = sum_e force_e(t, q, qd, p, z_e) - C(q, qd) qd
    dz_e/dt = state_rate_e(...)

with p the chamber pressures (the measured pressures u, or the state of an input effect).

Typical use::

    model = build_model(desc, {"gravity": {}, "linear_elasticity": {...}, ...})
    ws = model.workspace()
    xdot = rhs(model, ws, t, x, u)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .body import Body, SpatialSettings, Workspace
from .compiled.linalg import accelerations, inverse
from .description import RobotDescription
from .dynamics import _sweep_no_c, lagrangian
from .effects import REGISTRY, DeclaredPayload, EffectBase, EvalContext

_KIND_ORDER = {"input": 0, "dynamics": 1, "measurement": 2}


@dataclass(frozen=True, eq=False)
class SoftModel:
    """A constant model (what the robot is); scratch memory lives in ``ModelWorkspace``.

    Attributes:
        description: the robot.
        effects: name -> active effect (bound), input effects first, then dynamics, then measurement.
        spatial: spatial discretisation settings of the body.
        body: compiled ``dynamics.Body``.
        replaced: effects given but not active (``linear_elasticity`` when ``hyperelastic_stiffening``
            is given); kept for saving the model file.
        internal: effects not in the model file: ``DeclaredPayload`` for a declared robot.payload_mass
            when ``tip_payload`` is not given.
        state_slices: name -> slice of x, for "q", "qd" and each effect with states.
        nq, nx: dimensions of q and x.
    """

    description: RobotDescription
    effects: Mapping[str, EffectBase]
    spatial: SpatialSettings
    body: Any
    replaced: Mapping[str, EffectBase] = field(default_factory=dict)
    internal: tuple[EffectBase, ...] = ()
    state_slices: Mapping[str, slice] = field(default_factory=dict)
    nq: int = 0
    nx: int = 0

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the active effects, in model order."""
        return tuple(self.effects)

    def all_effects(self) -> list[tuple[str, EffectBase]]:
        """(name, effect) of the active effects, then the internal ones (declared payload)."""
        return list(self.effects.items()) + [(e.name, e) for e in self.internal]

    # -- look-up ---------------------------------------------------------------------------------
    def effect(self, name: str) -> EffectBase:
        """The active effect ``name`` (KeyError if absent)."""
        return self.effects[name]

    @property
    def has_sweep_gravity(self) -> bool:
        """Whether an active effect's force is -f_g of the sweep (its stiffness is d f_g/dq)."""
        return any(e.sweep_gravity for e in self.effects.values())

    def has(self, name: str) -> bool:
        """Whether ``name`` is an active effect."""
        return name in self.effects

    @property
    def n_bellows(self) -> int:
        """Number of pressure inputs."""
        return self.description.n_bellows

    def effect_params(self) -> dict[str, dict[str, Any]]:
        """name -> parameters of every effect given (active and replaced), for the model file."""
        out: dict[str, dict[str, Any]] = {}
        for n, e in self.effects.items():
            out[n] = e.to_params()
        for n, e in self.replaced.items():
            out[n] = e.to_params()
        return out

    # -- parameters ------------------------------------------------------------------------------
    def theta(self) -> np.ndarray:
        """All parameters of the active effects, concatenated in effect order, (p,)."""
        parts = [e.theta() for e in self.effects.values()]
        return np.concatenate(parts) if parts else np.zeros(0)

    def theta_names(self) -> list[str]:
        """``effect.param[i]`` for each entry of ``theta()``."""
        return [f"{n}.{t}" for n, e in self.effects.items() for t in e.theta_names()]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Physical bounds of ``theta()``."""
        lo = [e.bounds()[0] for e in self.effects.values()]
        hi = [e.bounds()[1] for e in self.effects.values()]
        return (np.concatenate(lo) if lo else np.zeros(0)), (np.concatenate(hi) if hi else np.zeros(0))

    def linear_mask(self) -> np.ndarray:
        """(p,) bool, which entries of ``theta()`` enter the forces linearly."""
        parts = [e.linear_mask() for e in self.effects.values()]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=bool)

    def with_theta(self, theta: np.ndarray) -> SoftModel:
        """A model with new parameters (order of ``theta()``); effects are re-bound, Body is reused."""
        theta = np.asarray(theta, dtype=float).ravel()
        expected = sum(e.theta().size for e in self.effects.values())
        if theta.size != expected:
            raise ValueError(f"theta: got {theta.size} entries, expected {expected}")
        new = []
        k = 0
        for e in self.effects.values():
            n = e.theta().size
            new.append(e.with_theta(theta[k : k + n]) if n else e)
            k += n
        if k != theta.size:
            raise ValueError(f"theta: got {theta.size} entries, expected {k}")
        return _assemble(
            self.description, self.names, new, self.spatial, self.body, self.replaced, self.internal
        )

    def with_effect(self, name: str, effect: EffectBase) -> SoftModel:
        """A model with the active effect ``name`` replaced by ``effect`` (re-bound)."""
        if name not in self.effects:
            raise KeyError(name)
        effects = [effect if n == name else e for n, e in self.effects.items()]
        return _assemble(
            self.description, self.names, effects, self.spatial, self.body, self.replaced, self.internal
        )

    # -- states ----------------------------------------------------------------------------------
    def workspace(self) -> ModelWorkspace:
        """Fresh scratch memory for rhs/simulate/statics (one per thread)."""
        return ModelWorkspace(self)

    def initial_state(
        self, q0: np.ndarray, qd0: np.ndarray | None = None, u0: np.ndarray | None = None, t0: float = 0.0
    ) -> np.ndarray:
        """x0 = (q0, qd0 or 0, extra states at rest under u0 (or zero pressures)), (nx,)."""
        q0 = np.asarray(q0, dtype=float).ravel()
        if q0.size != self.nq:
            raise ValueError(f"q0: got {q0.size} values, expected {self.nq} (all joints, link by link)")
        qd0 = np.zeros(self.nq) if qd0 is None else np.asarray(qd0, dtype=float).ravel()
        u0 = np.zeros(self.n_bellows) if u0 is None else np.asarray(u0, dtype=float).ravel()
        x = np.zeros(self.nx)
        x[: self.nq] = q0
        x[self.nq : 2 * self.nq] = qd0
        ctx = EvalContext(body=self.body, ws=None, t=t0, q=q0, qd=qd0, u=u0, p=u0, z=np.zeros(0))
        for n, e in self.effects.items():
            if n in self.state_slices:
                x[self.state_slices[n]] = e.initial_states(ctx)
        return x

    def split(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Slices of a state trajectory X (T, nx) or state (nx,) by name ("q", "qd", effect names)."""
        return {n: X[..., s] for n, s in self.state_slices.items()}


def build_model(
    desc: RobotDescription,
    effects: Mapping[str, Mapping[str, Any] | None],
    spatial: SpatialSettings | None = None,
) -> SoftModel:
    """Build a model from the effects mapping of a model file (CONTRACT section 5).

    Args:
        desc: robot description.
        effects: effect name -> parameters (None or {} for parameterless effects).
        spatial: spatial settings (default ``SpatialSettings()``).
    Raises:
        ValueError (one line) for unknown effect names or bad parameters.
    """
    spatial = SpatialSettings() if spatial is None else spatial
    if not isinstance(effects, Mapping):
        raise ValueError(f"effects: got {effects!r}, expected a mapping effect name -> parameters")
    built: dict[str, EffectBase] = {}
    for name, params in effects.items():
        if name not in REGISTRY:
            raise ValueError(
                f"effects.{name}: got unknown effect {name!r}, expected one of {sorted(REGISTRY)}"
            )
        built[name] = REGISTRY[name].from_params(desc, {} if params is None else params)
    replaced: dict[str, EffectBase] = {}
    for e in list(built.values()):
        for r in e.replaces:
            if r in built:
                replaced[r] = built.pop(r)
    internal: tuple[EffectBase, ...] = ()
    if desc.payload_mass > 0.0 and not any(e.carries_declared_payload for e in built.values()):
        internal = (DeclaredPayload.from_description(desc),)
    n_inputs = sum(1 for e in built.values() if e.kind == "input")
    if n_inputs > 1:
        raise ValueError(f"effects: got {n_inputs} input effects, expected at most one")
    body = Body.from_description(desc, spatial)
    return _assemble(desc, tuple(built), list(built.values()), spatial, body, replaced, internal)


def initial_state(
    model: SoftModel, q0: np.ndarray, qd0: np.ndarray | None = None, u0: np.ndarray | None = None
) -> np.ndarray:
    """x0 (nx,) = (q0, qd0 or 0, extra states at rest under u0); same as ``model.initial_state``."""
    return model.initial_state(q0, qd0, u0)


def _assemble(
    desc: RobotDescription,
    names: tuple[str, ...],
    effects: list[EffectBase],
    spatial: SpatialSettings,
    body: Any,
    replaced: Mapping[str, EffectBase],
    internal: tuple[EffectBase, ...] = (),
) -> SoftModel:
    """Order by kind, bind (finalize) and lay out the states."""
    order = sorted(range(len(names)), key=lambda i: _KIND_ORDER.get(effects[i].kind, 1))
    names = tuple(names[i] for i in order)
    effects = [effects[i] for i in order]
    by_name = dict(zip(names, effects, strict=False))
    bound = [e.bind(by_name) for e in effects]
    internal = tuple(e.bind(by_name) for e in internal)
    nq = desc.nq
    slices: dict[str, slice] = {"q": slice(0, nq), "qd": slice(nq, 2 * nq)}
    k = 2 * nq
    for n, e in zip(names, bound, strict=False):
        ns = e.n_states()
        if ns:
            slices[n] = slice(k, k + ns)
            k += ns
    return SoftModel(
        description=desc,
        effects=MappingProxyType(dict(zip(names, bound, strict=False))),
        spatial=spatial,
        body=body,
        replaced=MappingProxyType(dict(replaced)),
        internal=tuple(internal),
        state_slices=MappingProxyType(slices),
        nq=nq,
        nx=k,
    )


class ModelWorkspace:
    """Scratch memory of one model: the dynamics Workspace, the evaluation context and buffers.

    After ``evaluate`` it holds, at the evaluated state: ``dyn`` (M, C, fg, tip), ``M_total``
    (nq, nq), ``F`` (sum of effect forces, (nq,)), ``xdot`` (nx,).
    """

    def __init__(self, model: SoftModel) -> None:
        self.model = model
        self.dyn = Workspace(model.body)
        nq, nb = model.nq, model.n_bellows
        z0 = np.zeros(0)
        self.ctx = EvalContext(
            body=model.body,
            ws=self.dyn,
            t=0.0,
            q=np.zeros(nq),
            qd=np.zeros(nq),
            u=np.zeros(nb),
            p=np.zeros(nb),
            z=z0,
        )
        self.F = np.zeros(nq)
        self.M_total = np.zeros((nq, nq))
        self.xdot = np.zeros(model.nx)
        self.x = np.zeros(model.nx)
        sl = model.state_slices
        allf = model.all_effects()
        self._inputs = [(e, sl.get(n)) for n, e in allf if e.kind == "input"]
        self._dyn = [(e, sl.get(n, slice(0, 0))) for n, e in allf if e.kind == "dynamics"]
        self._dyn_named = [(n, e, sl.get(n, slice(0, 0))) for n, e in allf if e.kind == "dynamics"]
        self._massy = [e for e, _ in self._dyn if e.has_added_mass]
        self._stateful = [(e, sl[n]) for n, e in allf if n in sl]
        self.dyn2: Workspace | None = None
        self._fast_packed: tuple | None = None  # (model, fast.Packed or None), see integrate._packed


def evaluate_forces(
    model: SoftModel, ws: ModelWorkspace, t: float, x: np.ndarray, u: np.ndarray
) -> np.ndarray:
    """Run the spatial sweep and sum the effect forces at (t, x, u); fills ws.dyn, ws.F, ws.M_total.

    Returns ws.F (nq,) = sum of effect forces (C qd not included).
    """
    nq = model.nq
    ws.x[:] = x
    x = ws.x
    q = x[:nq]
    qd = x[nq : 2 * nq]
    lagrangian(model.body, ws.dyn, q, qd)
    ctx = ws.ctx
    ctx.t = t
    ctx.q = q
    ctx.qd = qd
    ctx.u = u
    p = u
    for e, s in ws._inputs:
        ctx.z = x[s] if s is not None else x[0:0]
        p = e.pressures(ctx)
    ctx.p = p
    F = ws.F
    F[:] = 0.0
    for e, s in ws._dyn:
        ctx.z = x[s]
        F += e.force(ctx)
    M = ws.M_total
    M[:] = ws.dyn.M
    for e in ws._massy:
        M += e.added_mass(ctx)
    return F


def evaluate(model: SoftModel, ws: ModelWorkspace, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """xdot at (t, x, u) into ws.xdot (returned; copy it to keep it)."""
    nq = model.nq
    F = evaluate_forces(model, ws, t, x, u)
    xd = ws.xdot
    xd[:nq] = ws.x[nq : 2 * nq]
    accelerations(ws.M_total, F, ws.dyn.C, ws.x, nq, xd)
    ctx = ws.ctx
    for e, s in ws._stateful:
        ctx.z = ws.x[s]
        xd[s] = e.state_rate(ctx)
    return xd


def rhs(model: SoftModel, ws: ModelWorkspace, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """dx/dt, (nx,), a new array. ``ws`` from ``model.workspace()``; u: pressures [Pa], (n_bellows,)."""
    return evaluate(model, ws, t, np.asarray(x, dtype=float), np.asarray(u, dtype=float)).copy()


def newton_jacobian(
    model: SoftModel, ws: ModelWorkspace, out: np.ndarray | None = None, stiffness: np.ndarray | None = None
) -> np.ndarray:
    """Approximate d xdot / d x at the last evaluated state (seed eq. 3.70), (nx, nx).

    Blocks: [[0, I, 0], [-M^-1 K, -M^-1 (C + D), M^-1 dF/dz], [dzdot/dq, dzdot/dqd, dzdot/dz]],
    K, D from the effects' ``force_jacobians`` plus ``stiffness`` (nq, nq) if given (e.g. the
    gravity stiffness of ``gravity_stiffness``; neglected otherwise), dF/dz from
    ``force_state_jacobian`` and, for an input effect's states, the effects' ``input_jacobian``.
    """
    nq, nx = model.nq, model.nx
    J = np.zeros((nx, nx)) if out is None else out
    J[:] = 0.0
    ctx = ws.ctx
    x = ws.x
    K = np.zeros((nq, nq)) if stiffness is None else np.array(stiffness, dtype=float)
    D = ws.dyn.C.copy()
    Fz = np.zeros((nq, nx))
    G = None
    for e, s in ws._dyn:
        ctx.z = x[s]
        Ke, De = e.force_jacobians(ctx)
        K += Ke
        D += De
        fs = e.force_state_jacobian(ctx)
        if fs is not None:
            Fz[:, s] += fs
        gi = e.input_jacobian(ctx)
        if gi is not None:
            G = gi if G is None else G + gi
    for _inp, s in ws._inputs:
        if s is not None and G is not None:
            Fz[:, s] += G
    return assemble_newton_jacobian(ws, J, K, D, Fz)


def assemble_newton_jacobian(
    ws: ModelWorkspace, J: np.ndarray, K: np.ndarray, D: np.ndarray, Fz: np.ndarray | None
) -> np.ndarray:
    """Fill J (nx, nx) (zeroed by the caller) from K, D (nq, nq), dF/dz Fz (nq, nx) or None and the
    stateful effects' ``state_jacobians`` at the workspace's last evaluated state (see
    :func:`newton_jacobian`); returns J."""
    nq = K.shape[0]
    nx = J.shape[0]
    ctx, x = ws.ctx, ws.x
    Minv = inverse(ws.M_total)
    J[:nq, nq : 2 * nq] = np.eye(nq)
    J[nq : 2 * nq, :nq] = -Minv @ K
    J[nq : 2 * nq, nq : 2 * nq] = -Minv @ D
    if nx > 2 * nq and Fz is not None:
        J[nq : 2 * nq, 2 * nq :] = Minv @ Fz[:, 2 * nq :]
    for e, s in ws._stateful:
        ctx.z = x[s]
        jac = e.state_jacobians(ctx)
        if jac is not None:
            Aq, Aqd, Az = jac
            J[s, :nq] = Aq
            J[s, nq : 2 * nq] = Aqd
            J[s, s] = Az
    return J


def gravity_stiffness(model: SoftModel, ws: ModelWorkspace, out: np.ndarray | None = None) -> np.ndarray:
    """d f_g / d q (nq, nq) at the last evaluated q, by forward differences of the sweep (symmetrized).

    Zero when no effect of the model takes its force from the sweep's f_g (``sweep_gravity``).
    Uses a second dynamics workspace (``ws.dyn2``).
    """
    nq = model.nq
    K = np.zeros((nq, nq)) if out is None else out
    if not model.has_sweep_gravity:
        K[:] = 0.0
        return K
    if ws.dyn2 is None:
        ws.dyn2 = Workspace(model.body)
    q = ws.x[:nq]
    fg0 = ws.dyn.fg
    q2 = q.copy()
    for j in range(nq):
        q2[:] = q
        q2[j] += 1e-7 * max(1.0, abs(q[j]))
        hj = q2[j] - q[j]
        _sweep_no_c(model.body, ws.dyn2, q2)
        K[:, j] = (ws.dyn2.fg - fg0) / hj
    K[:] = 0.5 * (K + K.T)
    return K


def output(model: SoftModel, q: np.ndarray) -> np.ndarray:
    """Measured configuration y from the true q ((nq,) or (T, nq)): the measurement effects in
    ``output_order`` (misalignment, then bias)."""
    y = np.asarray(q, dtype=float)
    for e in sorted(
        [e for e in model.effects.values() if e.kind == "measurement"],
        key=lambda e: e.output_order,
    ):
        y = e.measure(y)
    return y


def output_inverse(model: SoftModel, y: np.ndarray) -> np.ndarray:
    """True q from a measured y ((nq,) or (T, nq)): the inverse of ``output`` (NaN stays NaN)."""
    q = np.asarray(y, dtype=float)
    for e in sorted(
        [e for e in model.effects.values() if e.kind == "measurement"],
        key=lambda e: e.output_order,
        reverse=True,
    ):
        q = e.unmeasure(q)
    return q


def energy(
    model: SoftModel, ws: ModelWorkspace, x: np.ndarray, t: float = 0.0, u: np.ndarray | None = None
) -> tuple[float, float]:
    """(kinetic, potential) [J] at x: 1/2 qd^T (M + added mass) qd and the sum of effect potentials."""
    u = np.zeros(model.n_bellows) if u is None else np.asarray(u, dtype=float)
    evaluate_forces(model, ws, t, np.asarray(x, dtype=float), u)
    qd = ws.x[model.nq : 2 * model.nq]
    kin = 0.5 * float(qd @ ws.M_total @ qd)
    pot = 0.0
    ctx = ws.ctx
    for e, s in ws._dyn:
        ctx.z = ws.x[s]
        v = e.potential(ctx)
        if v is not None:
            pot += float(v)
    return kin, pot


def total_energy(model: SoftModel, ws: ModelWorkspace, x: np.ndarray) -> float:
    """Kinetic + potential energy [J] at x."""
    k, p = energy(model, ws, x)
    return k + p


def effect_forces(
    model: SoftModel, ws: ModelWorkspace, t: float, x: np.ndarray, u: np.ndarray
) -> dict[str, np.ndarray]:
    """name -> force (nq,) of every dynamics effect at (t, x, u) (for identification, diagnostics)."""
    evaluate_forces(model, ws, t, np.asarray(x, dtype=float), np.asarray(u, dtype=float))
    out = {}
    ctx = ws.ctx
    for n, e, s in ws._dyn_named:
        ctx.z = ws.x[s]
        out[n] = np.array(e.force(ctx))
    return out


__all__ = [
    "SoftModel",
    "ModelWorkspace",
    "build_model",
    "rhs",
    "evaluate",
    "evaluate_forces",
    "newton_jacobian",
    "gravity_stiffness",
    "output",
    "output_inverse",
    "energy",
    "total_energy",
    "effect_forces",
    "initial_state",
]
