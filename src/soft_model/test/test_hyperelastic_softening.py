"""Strain-softening hyper-elasticity (seed eq. 3.45-3.46 with a2, a5 < 0) is allowed and positive.

The seed allows any alpha with k > 0. k(x) = a_lin + a_nl (tanh(a_rate x)^2 - 1) runs from
a_lin - a_nl at x = 0 to a_lin at |x| -> inf, so k > 0 at every strain iff a_lin > 0 and
a_lin - a_nl > 0; with a_nl < 0 (softening) the second follows from the first. ``from_params``
checks both, ``bounds()`` keeps a1, a4 > 0 and no longer forces a2, a5 >= 0.
Expected values: the energy by numerical quadrature of int_0^x k(s) s ds (scipy.integrate.quad of
the law itself, not of the closed form the effect uses) and the force as its central differences.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from soft_model.core.description import LinkDescription, RobotDescription
from soft_model.core.dynamics import SpatialSettings
from soft_model.core.model import build_model, effect_forces, energy

SOFT = [30.0, -8.0, 12.0, 0.05, -0.02, 3.0]  # k_e: 38 -> 30 J, k_b: 0.07 -> 0.05 N m/rad


def _desc() -> RobotDescription:
    link = LinkDescription(length=0.06, mass=0.02, radius=0.02, bellows=3)
    return RobotDescription(name="one", gravity=(0.0, 0.0, -9.81), links=(link,))


def _k(a_lin: float, a_nl: float, a_rate: float, x: float) -> float:
    return a_lin + a_nl * (np.tanh(a_rate * x) ** 2 - 1.0)


def test_softening_within_bounds_and_positive():
    model = build_model(_desc(), {"hyperelastic_stiffening": {"alpha": [SOFT]}})
    e = model.effect("hyperelastic_stiffening")
    lo, hi = e.bounds()
    th = e.theta()
    assert np.all(th >= lo) and np.all(th <= hi), (lo, th, hi)
    x = np.linspace(-2.0, 2.0, 401)
    assert np.all(_k(SOFT[0], SOFT[1], SOFT[2], x) > 0) and np.all(_k(SOFT[3], SOFT[4], SOFT[5], x) > 0)
    assert _k(SOFT[0], SOFT[1], SOFT[2], 0.0) > _k(SOFT[0], SOFT[1], SOFT[2], 1.0)  # softening


def test_softening_energy_and_force_against_quadrature():
    desc = _desc()
    model = build_model(desc, {"hyperelastic_stiffening": {"alpha": [SOFT]}}, SpatialSettings(4))
    ws = model.workspace()
    L = desc.links[0].length
    for q in (np.array([0.03, 4.0, -2.0]), np.array([-0.05, -9.0, 6.0])):
        eps, beta = q[0], np.hypot(q[1], q[2]) * L * (1.0 + q[0])
        u_ref = quad(lambda s: _k(*SOFT[:3], s) * s, 0.0, eps, epsabs=1e-14)[0]
        u_ref += quad(lambda s: _k(*SOFT[3:], s) * s, 0.0, beta, epsabs=1e-14)[0]
        x = model.initial_state(q)
        assert energy(model, ws, x)[1] == pytest.approx(u_ref, rel=1e-9)

        def u_of(qq: np.ndarray) -> float:
            e2, b2 = qq[0], np.hypot(qq[1], qq[2]) * L * (1.0 + qq[0])
            return (quad(lambda s: _k(*SOFT[:3], s) * s, 0.0, e2, epsabs=1e-15)[0]
                    + quad(lambda s: _k(*SOFT[3:], s) * s, 0.0, b2, epsabs=1e-15)[0])  # fmt: skip

        f = effect_forces(model, ws, 0.0, x, np.zeros(3))["hyperelastic_stiffening"]
        for j, h in enumerate((1e-6, 1e-4, 1e-4)):
            dq = np.zeros(3)
            dq[j] = h
            grad = (u_of(q + dq) - u_of(q - dq)) / (2 * h)
            assert f[j] == pytest.approx(-grad, rel=1e-6, abs=1e-9 * abs(f).max())


def test_nonpositive_stiffness_is_rejected():
    bad = [10.0, 12.0, 5.0, 0.05, 0.01, 2.0]  # k_e(0) = a1 - a2 = -2 J
    with pytest.raises(ValueError, match=r"hyperelastic_stiffening.alpha\[0\]"):
        build_model(_desc(), {"hyperelastic_stiffening": {"alpha": [bad]}})
