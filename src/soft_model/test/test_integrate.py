"""soft_model.core.integrate: energy conservation, the power balance, trapezoid vs reference.

The trapezoid's energy drift and its error against the reference are printed (``pytest -s``) so the
figures can be reported; the assertions hold them to bounds that a wrong scheme would break.
"""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.core.description import trunk_description
from soft_model.core.dynamics import SpatialSettings
from soft_model.core.integrate import TimeSettings, simulate
from soft_model.core.model import build_model, effect_forces, energy, total_energy

pytestmark = pytest.mark.no_rclpy

SPATIAL = SpatialSettings(n_s=10)
# a soft robot (bending ~2 Hz, elongation ~30 Hz) so that the tight reference stays cheap
SOFT = {"gravity": {}, "linear_elasticity": {"k_e": [1.0], "k_b": [0.01]}}
DAMP = {
    "rayleigh_damping": {"r_eps": [2e-4], "r_kappa": [5e-8]},
    "pneumatic_actuation": {"a_eps": [6.2e-6], "a_kappa": [7.9e-8]},
}


def _model(extra: dict | None = None):
    return build_model(trunk_description(), {**SOFT, **(extra or {})}, SPATIAL)


def test_energy_is_conserved_without_damping():
    model = _model()
    ws = model.workspace()
    x0 = model.initial_state(np.array([0.02, 8.0, -4.0]), np.array([0.0, 20.0, 30.0]))
    t = np.linspace(0.0, 10.0, 51)
    ref = simulate(model, [0.0], np.zeros((1, 3)), x0, t, TimeSettings(method="reference"))
    E = np.array([total_energy(model, ws, x) for x in ref.x])
    kin = np.array([energy(model, ws, x)[0] for x in ref.x])
    drift_ref = np.abs(E - E[0]).max() / np.abs(E).max()
    trap = simulate(model, [0.0], np.zeros((1, 3)), x0, t, TimeSettings(f_s=200.0))
    Et = np.array([total_energy(model, ws, x) for x in trap.x])
    drift_trap = np.abs(Et - Et[0]).max() / np.abs(Et).max()
    print(f"\nenergy drift over 10 s: reference {drift_ref:.2e}, trapezoid (f_s 200 Hz) {drift_trap:.2e}")
    assert kin.max() > 0.1 * np.abs(E).max()  # the motion exchanges a good share of the energy
    assert drift_ref < 1e-6
    assert drift_trap < 2e-2


def test_power_balance_with_damping_and_input():
    """dE/dt = qd^T (G u - R qd) along a forced, damped reference trajectory."""
    model = _model(DAMP)
    ws = model.workspace()
    x0 = model.initial_state(np.array([0.01, 3.0, 1.0]))
    t_u = np.linspace(0.0, 1.0, 101)
    U = np.column_stack([2e4 * (1 + np.sin(7 * t_u + k)) for k in range(3)])
    t = np.linspace(0.2, 0.8, 13)
    res = simulate(model, t_u, U, x0, np.concatenate([[0.0], t]), TimeSettings(method="reference"))
    h = 1e-4
    for k, tk in enumerate(t, start=1):
        # (E(t + h) - E(t)) / h is the mean power over [t, t + h] = power at t + h/2 + O(h^2)
        around = simulate(model, t_u, U, res.x[k], np.array([0.0, h]) + tk, TimeSettings(method="reference"))
        E1 = total_energy(model, ws, around.x[1])
        E0 = total_energy(model, ws, res.x[k])
        dE = (E1 - E0) / h
        u = np.array([np.interp(tk + h / 2, t_u, U[:, j]) for j in range(3)])
        xm = 0.5 * (res.x[k] + around.x[1])
        f = effect_forces(model, ws, tk + h / 2, xm, u)
        qd = xm[3:6]
        power = float(qd @ (f["pneumatic_actuation"] + f["rayleigh_damping"]))
        assert abs(power) > 1e-6
        assert dE == pytest.approx(power, rel=2e-3, abs=1e-9)


def test_trapezoid_converges_to_the_reference():
    model = _model(DAMP)
    x0 = model.initial_state(np.array([0.0, 5.0, 0.0]))
    t = np.linspace(0.0, 1.0, 101)
    U = np.column_stack([2e4 * (0.5 + 0.5 * np.sin(3 * t + k * 2 * np.pi / 3)) for k in range(3)])
    ref = simulate(model, t, U, x0, t, TimeSettings(method="reference"))
    errs = []
    for fs in (400.0, 800.0, 1600.0):
        r = simulate(model, t, U, x0, t, TimeSettings(f_s=fs))
        assert r.info["unconverged_steps"] == 0
        errs.append(np.abs(r.q - ref.q).max(axis=0))
    errs = np.array(errs)
    print("\ntrapezoid max |q - q_ref| over 1 s (eps, kx, ky) at 400/800/1600 Hz:\n", errs)
    assert np.abs(ref.q[:, 1:]).max() > 20.0  # large bending (beta ~ 2 rad)
    assert np.all(errs[2, 1:] < 0.1)  # curvature within 0.1 1/m at 1600 Hz
    ratio = errs[1, 1:] / errs[2, 1:]
    assert np.all(ratio > 3.0)  # second order: halving dt divides the error by ~4


def test_outputs_at_arbitrary_times_and_progress():
    model = _model(DAMP)
    x0 = model.initial_state(np.array([0.0, 5.0, 0.0]))
    calls = []
    t_out = np.array([0.0, 0.0137, 0.05, 0.2999, 0.3])
    r = simulate(
        model,
        [0.0],
        np.zeros((1, 3)),
        x0,
        t_out,
        TimeSettings(f_s=100.0),
        progress=lambda t, t_end: calls.append((t, t_end)),
    )
    fine = simulate(model, [0.0], np.zeros((1, 3)), x0, t_out, TimeSettings(method="reference"))
    assert r.q.shape == (5, 3) and r.qd.shape == (5, 3) and r.x.shape == (5, model.nx)
    np.testing.assert_allclose(r.q[0], x0[:3])
    assert np.abs(r.q - fine.q).max() < 0.5
    assert calls and calls[-1][1] == pytest.approx(0.3)
    assert all(a <= b + 1e-12 for (a, _), (b, _) in zip(calls, calls[1:], strict=False))


def test_extra_states_are_integrated():
    """Creep and actuator lag: lambda and p evolve, the trapezoid agrees with the reference."""
    model = _model(
        {
            **DAMP,
            "viscoelastic_creep": {
                "a1": [[20.0, 5.0, 5.0]],
                "a2": [[1.0, 1.0, 1.0]],
                "K": [[0.5, 1e-3, 1e-3]],
            },
            "actuator_lag": {"time_constant": 0.05},
        }
    )
    x0 = model.initial_state(np.zeros(3))
    t = np.linspace(0.0, 0.5, 51)
    U = np.tile([3e4, 0.0, 0.0], (t.size, 1))
    ref = simulate(model, t, U, x0, t, TimeSettings(method="reference"))
    trap = simulate(model, t, U, x0, t, TimeSettings(f_s=1600.0))
    p = trap.z["actuator_lag"][:, 0]
    np.testing.assert_allclose(p[-1], 3e4 * (1 - np.exp(-0.5 / 0.05)), rtol=1e-3)
    assert np.abs(trap.z["viscoelastic_creep"]).max() > 0
    scale = np.abs(ref.x).max(axis=0) + 1e-9
    err = np.abs(trap.x - ref.x).max(axis=0) / scale
    print("\nmax error / max |x| at 1600 Hz (q, qd, p, lambda):", np.round(err, 4))
    assert np.all(err[[0, 1, 6, 9, 10]] < 0.02)


def test_bad_inputs():
    model = _model(DAMP)
    x0 = model.initial_state(np.zeros(3))
    with pytest.raises(ValueError, match="U: got shape"):
        simulate(model, [0.0, 1.0], np.zeros((2, 2)), x0, [0.0, 1.0])
    with pytest.raises(ValueError, match="x0: got 5 values"):
        simulate(model, [0.0], np.zeros((1, 3)), np.zeros(5), [0.0, 1.0])
    with pytest.raises(ValueError, match="time.f_s"):
        TimeSettings(f_s=0.0)


@pytest.mark.parametrize("fast", [True, False])
def test_stepper_halves_a_step_that_diverges(fast):
    """``TrapezoidStepper.step``: a 100 kPa jump over 0.2 s steps makes the seed's frozen Newton
    diverge; with ``max_halvings`` the step is retried as half steps and the run goes on, bounded
    by the response of a fine reference; without, a one-line FloatingPointError."""
    from soft_model.core.integrate import TrapezoidStepper

    model = build_model(
        trunk_description(),
        {
            "gravity": {},
            "hyperelastic_stiffening": {"alpha": [[22.0, 7.0, 10.0, 0.15, 0.10, 3.0]]},
            "rayleigh_damping": {"r_eps": [3e-3], "r_kappa": [3e-7]},
            "pneumatic_actuation": {"a_eps": [6.5e-6], "a_kappa": [8e-8]},
        },
        SpatialSettings(6),
    )
    x0 = model.initial_state(np.zeros(3))
    u1 = np.array([100e3, 0.0, 0.0])

    def stepper(max_halvings: int, f_s: float, newton: str = "frozen") -> TrapezoidStepper:
        ts = TimeSettings(f_s=f_s, newton=newton, max_halvings=max_halvings, fast=fast)
        st = TrapezoidStepper(model, ts)
        st.reset(0.0, x0, np.zeros(3))
        return st

    plain = stepper(0, 5.0)
    with pytest.raises(FloatingPointError, match="diverged at t = 0.2 s"):
        plain.step(u1)
    halved = stepper(4, 5.0)
    for _ in range(5):
        halved.step(u1)
    assert halved.halved > 0 and halved.figures()["halved_steps"] == halved.halved
    assert abs(halved.t - 1.0) < 1e-12
    ref = stepper(0, 2000.0, "relinearized")
    for _ in range(2000):
        ref.step(u1)
    # bounded: within the overshoot of the same step (5 Hz steps do not resolve the 15 Hz mode)
    assert np.all(np.isfinite(halved.x))
    assert np.all(np.abs(halved.x[:3]) <= 2.0 * np.abs(ref.x[:3]) + 1e-9)
    with pytest.raises(ValueError, match="time.max_halvings"):
        TimeSettings(max_halvings=-1)
