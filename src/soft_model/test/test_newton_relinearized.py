"""The re-linearized Newton iteration of the trapezoid and the generic compiled effect forms.

- ``newton="relinearized"`` (default) and ``"frozen"`` (the seed's matrix at the step's start)
  solve the same trapezoid equations: trajectories agree to the Newton tolerance, both paths;
- the Schur-complement solve of the fast path equals (I - h/2 J)^-1 e with J = newton_jacobian,
  also with the extra states of creep and actuator lag;
- a user's effect returning ``compiled_linear`` / ``compiled_tip_wrench`` runs compiled, with the
  Python path's results.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pytest

from soft_model.core.compiled import evaluate as compiled_eval
from soft_model.core.compiled.pack import pack
from soft_model.core.dynamics import SpatialSettings
from soft_model.core.effects import REGISTRY
from soft_model.core.effects.base import (
    EffectBase,
    compiled_linear,
    compiled_tip_wrench,
    tip_wrench_force,
)
from soft_model.core.integrate import TimeSettings, TrapezoidStepper, simulate
from soft_model.core.model import build_model, evaluate, gravity_stiffness, newton_jacobian
from test_effects import _params, _state, _two_link
from test_fast import COMBOS, _model


def _inputs(model, T=0.5):
    t_u = np.linspace(0, T, 51)
    U = np.zeros((t_u.size, model.n_bellows))
    U[:, 0] = 3e4 * np.sin(2 * np.pi * 2 * t_u)
    U[:, 4] = 2e4 * t_u
    return t_u, U


@pytest.mark.parametrize(
    "names", [COMBOS[0], COMBOS[1], COMBOS[2]], ids=["base", "hyper+creep", "lag+payload"]
)
@pytest.mark.parametrize("use_fast", [True, False])
def test_relinearized_equals_frozen_to_the_newton_tolerance(names, use_fast):
    model = _model(names)
    t_u, U = _inputs(model)
    x0 = model.initial_state(np.array([0.01, 3.0, -2.0, 0.0, 1.0, 2.0]))
    t_out = np.linspace(0, 0.5, 26)
    r = {
        nw: simulate(model, t_u, U, x0, t_out, TimeSettings(f_s=200.0, fast=use_fast, newton=nw))
        for nw in ("relinearized", "frozen")
    }
    assert r["relinearized"].info["path"] == ("fast" if use_fast else "python")
    tol = 1e-7 + 1e-5 * np.max(np.abs(r["frozen"].x), axis=0)
    assert np.max(np.abs(r["relinearized"].x - r["frozen"].x) / tol) < 5.0
    assert r["relinearized"].info["newton_iterations"] <= r["frozen"].info["newton_iterations"]
    assert r["relinearized"].info["unconverged_steps"] == 0


@pytest.mark.parametrize("names", COMBOS, ids=lambda c: "+".join(n[:6] for n in c))
def test_schur_solve_equals_the_full_newton_matrix(names):
    model = _model(names)
    st = TrapezoidStepper(model, TimeSettings(gravity_stiffness=True))
    ws = model.workspace()
    rng = np.random.default_rng(5)
    out = np.zeros(model.nx)
    d = np.zeros(model.nx)
    half = 0.5 * 0.01
    for _ in range(3):
        x = _state(model, rng)
        u = rng.normal(size=model.n_bellows) * 2e4
        evaluate(model, ws, 0.3, x, u)
        st.evaluate(0.3, x, u, out)
        Kg = gravity_stiffness(model, ws) if "gravity" in names else None
        if Kg is not None:
            st._W.Kg[:] = Kg
        J = newton_jacobian(model, ws, None, Kg)
        e = rng.normal(size=model.nx)
        ref = np.linalg.solve(np.eye(model.nx) - half * J, e)
        assert compiled_eval.newton_solve(st._B, st._E, st._P, model.nq, model.n_bellows, model.nx, half, x,
                                  Kg is not None, st._W, e, d)  # fmt: skip
        np.testing.assert_allclose(d, ref, rtol=1e-7, atol=1e-9 * np.max(np.abs(ref)))


@dataclass(frozen=True, eq=False)
class _Spring(EffectBase):
    """A user's constant-coefficient effect (generic LINEAR form)."""

    name: ClassVar[str] = "test_spring"
    k: float = 0.0

    @classmethod
    def from_params(cls, desc, params: Mapping[str, Any]):
        return cls(**cls.dims(desc), k=float(params["k"]))

    def _K(self):
        return self.k * (np.eye(self.nq) + 0.1 * np.ones((self.nq, self.nq)))

    def _D(self):
        return 1e-4 * np.eye(self.nq)

    def _f0(self):
        return np.linspace(-1e-3, 1e-3, self.nq)

    def force(self, ctx):
        return self._f0() - self._K() @ ctx.q - self._D() @ ctx.qd

    def force_jacobians(self, ctx):
        return self._K(), self._D()

    def compiled_params(self):
        return compiled_linear(self._K(), self._D(), self._f0())


@dataclass(frozen=True, eq=False)
class _Wrench(EffectBase):
    """A user's tip load with a time table (generic TIP_WRENCH form)."""

    name: ClassVar[str] = "test_wrench"
    follower: bool = False
    T_TAB: ClassVar[np.ndarray] = np.array([0.0, 0.1, 0.3])
    S_TAB: ClassVar[np.ndarray] = np.array([0.0, 1.0, 0.5])
    M: ClassVar[np.ndarray] = np.array([1e-3, -2e-3, 5e-4])
    F: ClassVar[np.ndarray] = np.array([0.02, 0.0, -0.05])

    @classmethod
    def from_params(cls, desc, params: Mapping[str, Any]):
        return cls(**cls.dims(desc), follower=bool(params.get("follower", False)))

    def force(self, ctx):
        return tip_wrench_force(ctx, self.M, self.F, self.T_TAB, self.S_TAB, self.follower)

    def compiled_params(self):
        return compiled_tip_wrench(self.M, self.F, self.T_TAB, self.S_TAB, self.follower)


@pytest.mark.parametrize("follower", [False, True])
def test_user_effects_with_generic_compiled_forms_run_compiled(follower, monkeypatch):
    monkeypatch.setitem(REGISTRY, "test_spring", _Spring)
    monkeypatch.setitem(REGISTRY, "test_wrench", _Wrench)
    desc = _two_link()
    p = _params(desc)
    effects = {n: p[n] for n in ("gravity", "rayleigh_damping", "pneumatic_actuation", "linear_elasticity")}
    effects["test_spring"] = {"k": 2e-4}
    effects["test_wrench"] = {"follower": follower}
    model = build_model(desc, effects, SpatialSettings(8))
    assert pack(model) is not None
    ws = model.workspace()
    st = TrapezoidStepper(model)
    rng = np.random.default_rng(1)
    out = np.zeros(model.nx)
    for t in (0.05, 0.2, 0.7):
        x = _state(model, rng)
        u = rng.normal(size=model.n_bellows) * 2e4
        ref = evaluate(model, ws, t, x, u).copy()
        st.evaluate(t, x, u, out)
        np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))
    t_u, U = _inputs(model)
    x0 = model.initial_state(np.array([0.01, 3.0, -2.0, 0.0, 1.0, 2.0]))
    t_out = np.linspace(0, 0.5, 26)
    r = {f: simulate(model, t_u, U, x0, t_out, TimeSettings(f_s=200.0, fast=f)) for f in (True, False)}
    assert r[True].info["path"] == "fast" and r[False].info["path"] == "python"
    assert r[True].info["newton_iterations"] == r[False].info["newton_iterations"]
    np.testing.assert_allclose(r[True].x, r[False].x, rtol=1e-8, atol=1e-8 * np.max(np.abs(r[False].x)))


def test_bad_newton_setting():
    with pytest.raises(ValueError, match="time.newton"):
        TimeSettings(newton="exact")
