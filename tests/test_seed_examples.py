"""The seed's Table 3.1 reading and Examples 3.3 and 3.4, against closed forms and independent derivations.

* Table 3.1: one reading (``soft_model.core.seed_tables``), checked against the seed's own
  conditions (below eq. 3.47) and used by both the Example 3.7 scenario and the Table 3.2 arm.
* Example 3.3 (eq. 3.50-3.52): the 1-DOF Kelvin-Voigt creep response. A straight link driven
  along its axis is exactly that system (M_eps = m L^2 / 3 is constant at zero curvature); our
  model's trajectory is compared with the matrix exponential of eq. 3.50-3.52 (scipy ``expm``).
* Example 3.4: the hanging one-link robot's equilibrium against the scalar force balance
  k_e(eps) eps = m g L / 2 (brentq), and the seed's eps* = 0.0021, kappa* = 0.0174 with the
  measured reason they are not reproduced.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from soft_model.core.description import LinkDescription, RobotDescription, trunk_description
from soft_model.core.dynamics import SpatialSettings
from soft_model.core.integrate import TimeSettings, simulate
from soft_model.core.model import build_model
from soft_model.core.seed_tables import (
    EXAMPLE_3_6_BENDING,
    TABLE_3_1_ALPHA,
    TABLE_3_1_ALPHA_PRINTED,
    table_3_1_alpha,
)
from soft_model.core.statics import equilibrium
from soft_model.tools.modelfile import load_model_file, model_file_from_dict

pytestmark = pytest.mark.no_rclpy

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------------- Table 3.1
def test_table_3_1_printed_bending_pair_violates_the_seeds_conditions_and_the_reading_does_not() -> None:
    """Seed, below eq. 3.47: alpha1 > alpha2, alpha4 > alpha5, alpha1, alpha4 > 0 (k_e(0), k_b(0) > 0)."""
    p, a = TABLE_3_1_ALPHA_PRINTED, TABLE_3_1_ALPHA
    assert p[3] - p[4] < 0.0  # printed: k_b(0) = a4 - a5 = -1.1e-2 N m/rad
    assert a[0] > a[1] > 0.0 and a[3] > a[4] > 0.0
    assert a[3] - a[4] == pytest.approx(p[4] - p[3])  # the reading swaps, it does not invent
    assert (a[0], a[1]) == pytest.approx((p[0] * 1e-3, p[1] * 1e-3))  # N mm -> J
    assert (a[2], a[5]) == (p[2], p[5])


def test_one_reading_for_the_scenario_and_the_table_3_2_arm() -> None:
    from soft_control.core.scenarios import ALPHA_SI, example_3_7

    assert tuple(ALPHA_SI) == TABLE_3_1_ALPHA
    sc = example_3_7()
    np.testing.assert_array_equal(sc.plant.effect("hyperelastic_stiffening").alpha[0], TABLE_3_1_ALPHA)
    arm = load_model_file(ROOT / "config" / "models" / "arm6_table32.yaml")
    rows = arm.effects["hyperelastic_stiffening"]["alpha"]
    assert len(rows) == 6
    for row in rows:
        assert tuple(row) == table_3_1_alpha(EXAMPLE_3_6_BENDING)
    assert tuple(rows[0])[:3] == TABLE_3_1_ALPHA[:3]


def test_alpha_from_errors_name_the_key() -> None:
    robot = {"name": "t", "gravity": [0, 0, 9.81], "links": [{"length": 0.06, "mass": 0.02, "radius": 0.02}]}
    bad = {"robot": robot, "effects": {"hyperelastic_stiffening": {"alpha_from": {"table": "table_9"}}}}
    with pytest.raises(ValueError, match="hyperelastic_stiffening.alpha_from"):
        model_file_from_dict(bad)
    neg = {"robot": robot, "effects": {"hyperelastic_stiffening": {
        "alpha_from": {"table": "table_3_1", "bending": [1.31e-3, 1.23e-2]}}}}
    with pytest.raises(ValueError, match="k_b"):
        model_file_from_dict(neg)


# ---------------------------------------------------------------------------------------------- Example 3.3
M_, K_, C_, K_LAM, A1, A2 = 0.1, 10.0, 0.1, 2.0, 2.0, 5.0
"""Example 3.3: m [kg], k [N/m], c [N s/m], k_lambda, alpha_lambda1, alpha_lambda2."""


def _one_dof_model(creep: bool):
    """A straight link whose elongation is the seed's 1-DOF system: M_eps = m L^2/3 = 0.1 kg (L = 1 m,
    0.3 kg), k_e = k, r_eps = c, creep (a1, a2, K) = (alpha_l1, alpha_l2, k_lambda) on eps, no
    gravity, and a_eps = 1/3 m^3 so that three equal pressures p [Pa] give the force u = p [N]."""
    desc = RobotDescription(name="kv", gravity=(0.0, 0.0, 0.0),
                            links=(LinkDescription(length=1.0, mass=3 * M_, radius=0.02, bellows=3),))
    eff = {
        "linear_elasticity": {"k_e": [K_], "k_b": [1.0]},
        "rayleigh_damping": {"r_eps": [C_], "r_kappa": [1e-3]},
        "pneumatic_actuation": {"a_eps": [1.0 / 3.0], "a_kappa": [0.0]},
    }
    if creep:
        eff["viscoelastic_creep"] = {"a1": [[A1, 1.0, 1.0]], "a2": [[A2, 0.0, 0.0]], "K": [[K_LAM, 0.0, 0.0]]}
    return build_model(desc, eff, SpatialSettings(8))


def _closed_form(creep: bool, u: float, t: np.ndarray) -> np.ndarray:
    """eq. 3.50-3.52 (with the evident x1' = x2) from rest under a constant force u:
    x(t) = A^-1 (e^{At} - I) B u, by scipy's matrix exponential. Returns (T, 3) = (eps, eps', lambda)."""
    kl = K_LAM if creep else 0.0
    A = np.array([[0.0, 1.0, 0.0], [-K_ / M_, -C_ / M_, kl / M_], [0.0, -A2, -A1]])
    B = np.array([0.0, 1.0 / M_, 0.0])
    Ainv = np.linalg.inv(A)
    return np.array([Ainv @ (expm(A * tk) - np.eye(3)) @ B * u for tk in t])


@pytest.mark.parametrize("creep", [False, True], ids=["hookean", "kelvin_voigt"])
def test_example_3_3_creep_response_against_the_matrix_exponential(creep: bool) -> None:
    model = _one_dof_model(creep)
    u = 0.5  # N: the block's plateau; setpoint u / k = 0.05
    t = np.linspace(0.0, 6.0, 601)
    t_u = np.array([0.0, 6.0])
    res = simulate(model, t_u, np.full((2, 3), u), np.zeros(6), t, TimeSettings(f_s=4000.0))
    ref = _closed_form(creep, u, t)
    scale = np.abs(ref[:, 0]).max()
    np.testing.assert_allclose(res.q[:, 0], ref[:, 0], atol=2e-4 * scale)  # trapezoid O(dt^2)
    np.testing.assert_allclose(res.q[:, 1:], 0.0, atol=1e-12)  # no bending from equal pressures
    if creep:
        lam = res.z["viscoelastic_creep"][:, 0]
        np.testing.assert_allclose(lam, ref[:, 2], atol=2e-4 * np.abs(ref[:, 2]).max())


def test_example_3_3_kelvin_voigt_creeps_and_still_oscillates() -> None:
    """The seed's reading of Fig. 3.9 from the eigenvalues of eq. 3.50-3.52 (closed form, no model).

    Hookean (k_lambda = 0): one lightly damped pair, -0.5 +- 9.99j (zeta 0.05): it rings around
    u / k. Kelvin-Voigt: a pair -1 +- 14.1j ("does allow for oscillations", not the overdamped
    response) plus one real mode -1 (the creep): a monotone part of the response, absent in the
    Hookean model, that carries eps to the same setpoint u / k (lambda -> 0 at rest).
    """
    hook = np.linalg.eigvals(np.array([[0, 1], [-K_ / M_, -C_ / M_]]))
    kv = np.linalg.eigvals(np.array([[0, 1, 0], [-K_ / M_, -C_ / M_, K_LAM / M_], [0, -A2, -A1]]))
    np.testing.assert_allclose(sorted(hook.imag), [-np.sqrt(K_ / M_ - 0.25), np.sqrt(K_ / M_ - 0.25)])
    osc = kv[np.abs(kv.imag) > 1e-9]
    real = kv[np.abs(kv.imag) <= 1e-9].real
    assert osc.size == 2 and real.size == 1 and real[0] < 0.0
    # the creep stiffens the oscillation: (k + k_lambda alpha_l2) / m = 200 -> |omega| ~ 14.1 rad/s
    assert np.abs(osc.imag).max() == pytest.approx(np.sqrt((K_ + K_LAM * A2) / M_ - 1.0), rel=1e-2)
    t = np.linspace(0.0, 60.0, 6001)
    x = _closed_form(True, 0.5, t)
    assert x[-1, 0] == pytest.approx(0.5 / K_, rel=1e-6) and abs(x[-1, 2]) < 1e-9


# ---------------------------------------------------------------------------------------------- Example 3.4
def test_example_3_4_hanging_equilibrium_against_the_force_balance() -> None:
    """One-link robot (m0 = 17.3 g, L = 64.4 mm, Table 3.1 as read) hanging from rest.

    Independent derivation: straight and hanging, the weight's generalized force on eps is
    m g L / 2 (the centre of mass moves L eps / 2), so k_e(eps) eps = m g L / 2 (eq. 3.45), solved
    by brentq: eps_eq = 0.00299. The seed prints eps* = 0.0021 and kappa* = 0.0174 on a ring of bent
    equilibria; with the reading's k_b(0) = 0.011 N m/rad > 0 the straight pose is stable (positive
    Hessian below), so kappa = 0 here, and the seed's ring needs the printed, negative k_b(0).
    With the printed a4, a5 the straight pose is unstable but the bent equilibrium lies where
    k_b(beta) > 0, beta ~ 7.8 rad (k_b(beta) = 0 at cosh(0.229 beta) = 3.06), not at kappa* L = 1.1e-3
    rad: neither reading gives the seed's constants, so they are recorded, not asserted.
    """
    desc = trunk_description()
    lk = desc.links[0]
    assert (lk.mass, lk.length) == (0.0173, 0.0644)
    a = TABLE_3_1_ALPHA
    model = build_model(desc, {"gravity": {}, "hyperelastic_stiffening": {"alpha": [list(a)]}})
    eq = equilibrium(model)
    g = float(np.linalg.norm(desc.gravity))

    def balance(e: float) -> float:
        ke = a[0] + a[1] * (np.tanh(a[2] * e) ** 2 - 1.0)
        return ke * e - lk.mass * g * lk.length / 2.0

    eps_eq = brentq(balance, 0.0, 0.1, xtol=1e-15)
    assert eps_eq == pytest.approx(0.00299, abs=1e-5)
    np.testing.assert_allclose(eq.q, [eps_eq, 0.0, 0.0], atol=1e-9)
    # stable straight: the Hessian of U at the equilibrium is positive definite (k_b(0) > 0)
    from soft_model.core.statics import stiffness

    Kq = stiffness(model, model.workspace(), eq.q, np.zeros(3))
    assert np.linalg.eigvalsh(0.5 * (Kq + Kq.T)).min() > 0.0
    # the printed pair: k_b(0) < 0 and k_b(beta) vanishes at beta = arccosh(sqrt(a5 / a4)) / |a6|
    p = TABLE_3_1_ALPHA_PRINTED
    beta0 = np.arccosh(np.sqrt(p[4] / p[3])) / abs(p[5])
    assert beta0 == pytest.approx(7.8, abs=0.05) and beta0 > 1000 * 0.0174 * lk.length
