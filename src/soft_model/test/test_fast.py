"""The compiled fast path (core/compiled/) against the Python path, and the one trapezoid stepper.

- for every combination of library effects: xdot and the Newton matrix of the kernels equal
  ``model.evaluate`` / ``model.newton_jacobian`` to ~1e-10 on random states (both spatial schemes);
- a model with an effect that has no ``compiled_params`` falls back to the Python path;
- ``core/compiled/dispatch.py`` is what ``tools/generate_dispatch`` writes from the registry, and an
  effect registered at run time with kernels of its own falls back to the Python path, saying to
  regenerate it (its generic ``compiled_linear`` form runs compiled at once, with the same result);
- ``simulate`` gives the same trajectory on both paths;
- stepping ``TrapezoidStepper`` as the plant does equals ``simulate`` on the same grid.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from numba import njit

from soft_model.core.compiled import evaluate as compiled_eval
from soft_model.core.compiled.pack import pack
from soft_model.core.description import trunk_description
from soft_model.core.dynamics import SpatialSettings
from soft_model.core.effects.base import CompiledKernels, EffectBase, check_keys, compiled_linear, per_link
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
    assert pack(model) is None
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


def test_dispatch_is_generated_from_the_registry():
    from soft_model.tools.generate_dispatch import TARGET, generate_source

    assert TARGET.read_text() == generate_source(), (
        "core/compiled/dispatch.py is stale: run python -m soft_model.tools.generate_dispatch"
    )


@njit
def _spring_force(Pe, s, t, x, nq, nb, B, W):
    for a in range(nq):
        W.F[a] -= Pe[a] * x[a]


@njit
def _spring_stiffness(Pe, x, nq, B, W):
    for a in range(nq):
        W.K[a, a] += Pe[a]


_SPRING = CompiledKernels(force=_spring_force, stiffness=_spring_stiffness)


@dataclass(frozen=True, eq=False)
class _JointSpring(EffectBase):
    """A new library-style effect: force -k q per joint, with compiled kernels of its own."""

    name: ClassVar[str] = "joint_spring"
    theta_fields: ClassVar[tuple[str, ...]] = ("k",)
    linear_fields: ClassVar[tuple[str, ...]] = ("k",)
    compiled: ClassVar[CompiledKernels] = _SPRING
    k: np.ndarray = None

    @classmethod
    def from_params(cls, desc, params):
        check_keys(cls.name, params, ("k",))
        return cls(**cls.dims(desc), k=per_link(cls.name, "k", params["k"], desc.n_links, inner=3, lo=0.0))

    @classmethod
    def initial_guess(cls, desc):
        return cls.from_params(desc, {"k": [[1.0, 1e-3, 1e-3]] * desc.n_links})

    def to_params(self):
        return {"k": self.k.tolist()}

    def force(self, ctx):
        return -self.k.ravel() * ctx.q

    def force_jacobians(self, ctx):
        return np.diag(self.k.ravel()), np.zeros((self.nq, self.nq))

    def compiled_params(self):
        return _SPRING, self.k.ravel()


@dataclass(frozen=True, eq=False)
class _JointSpringLinear(_JointSpring):
    """The same physics through the generic form, which the generated dispatcher always knows."""

    name: ClassVar[str] = "joint_spring_linear"

    def compiled_params(self):
        return compiled_linear(np.diag(self.k.ravel()))


def test_effect_registered_at_run_time_falls_back_with_a_message_or_runs_generic(monkeypatch):
    from soft_model.core.effects import REGISTRY
    from soft_model.core.effects.base import kernel_key
    from soft_model.tools.generate_dispatch import generate_source, library_kernels

    lib = library_kernels()  # the library's kernel sets, before the new effect is registered
    monkeypatch.setitem(REGISTRY, "joint_spring", _JointSpring)
    monkeypatch.setitem(REGISTRY, "joint_spring_linear", _JointSpringLinear)
    desc = _two_link()
    p = _params(desc)
    k = {"k": [[3.0, 2e-3, 1e-3], [2.0, 1e-3, 3e-3]]}
    base = {n: p[n] for n in COMBOS[0]}
    own = build_model(desc, {**base, "joint_spring": k}, SpatialSettings(12))
    generic = build_model(desc, {**base, "joint_spring_linear": k}, SpatialSettings(12))
    st = TrapezoidStepper(own)
    assert not st.fast and "generate_dispatch" in st.why_python and "joint_spring" in st.why_python
    with pytest.raises(ValueError, match="generate_dispatch"):
        TrapezoidStepper(own, TimeSettings(fast=True))
    assert TrapezoidStepper(generic).fast
    # regenerating with the new kernels gives them the next code and leaves the library's as they are
    src = generate_source(lib + [_SPRING])
    assert f"    {kernel_key(_SPRING)!r}: {len(lib) + 1}," in src
    key = kernel_key(_SPRING)
    assert key[0].endswith("._spring_force") and key[2].endswith("._spring_stiffness")
    assert all(line in src for line in generate_source(lib).splitlines() if line.startswith("    ('"))
    # the Python path of the new effect and the compiled generic form integrate the same physics
    t_u = np.array([0.0, 0.3])
    U = np.full((2, own.n_bellows), 2e4)
    x0 = own.initial_state(np.array([0.01, 3.0, -2.0, 0.0, 1.0, 2.0]))
    t_out = np.linspace(0.0, 0.3, 7)
    r_own = simulate(own, t_u, U, x0, t_out, TimeSettings(f_s=200.0))
    r_gen = simulate(generic, t_u, U, x0, t_out, TimeSettings(f_s=200.0))
    assert r_own.info["path"] == "python" and r_gen.info["path"] == "fast"
    np.testing.assert_allclose(r_own.x, r_gen.x, rtol=1e-8, atol=1e-8 * np.max(np.abs(r_gen.x)))
