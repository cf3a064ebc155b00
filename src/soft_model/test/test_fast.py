"""The compiled fast path (core/compiled/) against the Python path, and the one trapezoid stepper.

- for every combination of library effects: xdot and the Newton matrix of the kernels equal
  ``model.evaluate`` / ``model.newton_jacobian`` to ~1e-10 on random states (both spatial schemes);
- a model with an effect that has no ``compiled_params`` falls back to the Python path;
- ``simulate`` gives the same trajectory on both paths;
- stepping ``TrapezoidStepper`` as the plant does equals ``simulate`` on the same grid.
"""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.core import fast
from soft_model.core.compiled import evaluate as compiled_eval
from soft_model.core.description import trunk_description
from soft_model.core.dynamics import SpatialSettings
from soft_model.core.integrate import TimeSettings, TrapezoidStepper, simulate
from soft_model.core.model import build_model, evaluate, gravity_stiffness, newton_jacobian
from test_effects import _params, _state, _two_link

COMBOS = [
    ("gravity", "linear_elasticity", "rayleigh_damping", "pneumatic_actuation"),
    ("gravity", "hyperelastic_stiffening", "radial_asymmetry", "rayleigh_damping",
     "pneumatic_actuation", "viscoelastic_creep"),
    ("gravity", "linear_elasticity", "radial_asymmetry", "pneumatic_actuation", "tip_payload",
     "actuator_lag"),
    ("hyperelastic_stiffening", "linear_elasticity", "rayleigh_damping", "pneumatic_actuation",
     "actuator_lag", "viscoelastic_creep", "tip_payload", "sensor_bias", "sensor_misalignment"),
    ("gravity", "linear_elasticity", "rayleigh_damping", "pneumatic_actuation", "coulomb_friction",
     "viscoelastic_creep"),
    ("linear_elasticity", "pneumatic_actuation"),
]  # fmt: skip


def _model(names, desc=None, scheme="magnus4", n_s=12):
    desc = _two_link() if desc is None else desc
    p = _params(desc)
    return build_model(desc, {n: p[n] for n in names}, SpatialSettings(n_s, scheme))


@pytest.mark.parametrize("scheme", ["magnus4", "rk2"])
@pytest.mark.parametrize("names", COMBOS, ids=lambda c: "+".join(n[:6] for n in c))
def test_fast_evaluate_and_jacobian_equal_the_python_path(names, scheme):
    model = _model(names, scheme=scheme)
    st = TrapezoidStepper(model, TimeSettings(gravity_stiffness=True))
    assert st.fast
    ws = model.workspace()
    rng = np.random.default_rng(3)
    out = np.zeros(model.nx)
    for _ in range(4):
        x = _state(model, rng)
        u = rng.normal(size=model.n_bellows) * 2e4
        t = float(rng.uniform(0, 1))
        ref = evaluate(model, ws, t, x, u).copy()
        st.evaluate(t, x, u, out)
        np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))
        np.testing.assert_allclose(st.ws.M_total, ws.M_total, rtol=1e-12, atol=1e-14)
        # Newton matrix (with the gravity stiffness) at that state
        Kg = gravity_stiffness(model, ws) if "gravity" in names else None
        Jref = newton_jacobian(model, ws, None, Kg)
        Hinv = np.zeros((model.nx, model.nx))
        compiled_eval.newton_matrix(st._B, st._E, st._P, model.nq, model.n_bellows, model.nx, 0.0, x,
                            st._use_kg, st._W, Hinv)  # fmt: skip
        scale = np.max(np.abs(Jref))
        np.testing.assert_allclose(st.J, Jref, rtol=1e-7, atol=1e-9 * scale)


def test_friction_states_in_the_smooth_region_equal_the_python_path():
    """coulomb_friction with z in [-1.1, 1.1] and qd near its sign smoothing (where the
    smoothstep and the tanh bend): kernels = Python path, Schur solve = full Newton matrix."""
    model = _model(COMBOS[0] + ("coulomb_friction",))
    st = TrapezoidStepper(model, TimeSettings())
    assert st.fast
    ws = model.workspace()
    rng = np.random.default_rng(11)
    sl = model.state_slices["coulomb_friction"]
    out = np.zeros(model.nx)
    for _ in range(6):
        x = _state(model, rng, qd=rng.normal(size=model.nq) * np.tile([1e-5, 1e-3, 1e-3], 2) * 3)
        x[sl] = rng.uniform(-1.1, 1.1, size=model.nq)
        ref = evaluate(model, ws, 0.1, x, np.full(model.n_bellows, 1e4)).copy()
        st.evaluate(0.1, x, np.full(model.n_bellows, 1e4), out)
        np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))
        Jref = newton_jacobian(model, ws, None, None)
        half = 0.005
        e = rng.normal(size=model.nx)
        d = np.zeros(model.nx)
        W = st._W
        assert compiled_eval.newton_solve(st._B, st._E, st._P, model.nq, model.n_bellows, model.nx, half, x,
                                  False, W, e, d)  # fmt: skip
        d_ref = np.linalg.solve(np.eye(model.nx) - half * Jref, e)
        np.testing.assert_allclose(d, d_ref, rtol=1e-7, atol=1e-9)


def test_effect_without_compiled_params_falls_back_to_python(monkeypatch):
    from dataclasses import dataclass

    from soft_model.core.effects import REGISTRY
    from soft_model.core.effects.rayleigh_damping import RayleighDamping

    @dataclass(frozen=True, eq=False)
    class UserDamping(RayleighDamping):  # a user's effect: no compiled_params of its own
        def compiled_params(self):
            return None

    monkeypatch.setitem(REGISTRY, "user_damping", UserDamping)
    desc = _two_link()
    p = _params(desc)
    model = build_model(
        desc, {**{n: p[n] for n in COMBOS[0]}, "user_damping": p["rayleigh_damping"]}, SpatialSettings(12)
    )
    assert fast.pack(model) is None
    assert not TrapezoidStepper(model).fast
    with pytest.raises(ValueError, match="time.fast"):
        TrapezoidStepper(model, TimeSettings(fast=True))
    res = simulate(model, [0.0], np.zeros((1, model.n_bellows)), np.zeros(model.nq), [0.0, 0.05])
    assert res.info["path"] == "python"


@pytest.mark.parametrize("names", [COMBOS[1], COMBOS[2]], ids=["hyper+creep", "lag+payload"])
def test_simulate_fast_equals_python(names):
    model = _model(names)
    t_u = np.linspace(0, 0.5, 51)
    U = np.zeros((t_u.size, model.n_bellows))
    U[:, 0] = 3e4 * np.sin(2 * np.pi * 2 * t_u)
    U[:, 4] = 2e4 * t_u
    x0 = model.initial_state(np.array([0.01, 3.0, -2.0, 0.0, 1.0, 2.0]))
    t_out = np.linspace(0, 0.5, 26)
    r = {}
    for f in (False, True):
        r[f] = simulate(model, t_u, U, x0, t_out, TimeSettings(f_s=200.0, fast=f, gravity_stiffness=True))
    assert r[True].info["path"] == "fast" and r[False].info["path"] == "python"
    assert r[True].info["newton_iterations"] == r[False].info["newton_iterations"]
    np.testing.assert_allclose(r[True].x, r[False].x, rtol=1e-8, atol=1e-8 * np.max(np.abs(r[False].x)))


@pytest.mark.parametrize("use_fast", [True, False])
def test_stepper_plant_style_equals_simulate(use_fast):
    model = build_model(
        trunk_description(),
        {n: _params(trunk_description())[n] for n in COMBOS[0]},
        SpatialSettings(10),
    )
    fs = 100.0
    t = np.linspace(0.0, 0.6, 61)
    U = np.zeros((t.size, 3))
    U[:, 1] = 2e4 * (t > 0.1)
    x0 = model.initial_state(np.zeros(3))
    st_settings = TimeSettings(f_s=fs, jacobian_every=3, fast=use_fast)
    ref = simulate(model, t, U, x0, t, st_settings)
    stepper = TrapezoidStepper(model, st_settings)
    stepper.reset(0.0, x0, U[0])
    X = [x0]
    for k in range(1, t.size):
        X.append(stepper.step(U[k]).copy())
    X = np.array(X)
    np.testing.assert_allclose(X, ref.x, rtol=0, atol=1e-12 * np.max(np.abs(ref.x)))
    assert stepper.t == pytest.approx(0.6)
    assert stepper.figures()["newton_iterations"] == ref.info["newton_iterations"]
    np.testing.assert_allclose(stepper.qdd, stepper.f[3:6])
    # re-anchoring keeps the time and restarts the Newton matrix
    stepper.reset(stepper.t, x0, U[0])
    assert stepper.t == pytest.approx(0.6) and stepper.n == 0
