"""soft_model.core.effects: forces against potentials, regressors against forces, validation, states.

Every check compares two independent computations (finite differences of the potential, the
regressor product, closed forms) so it fails when either side is wrong.
"""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.core.description import LinkDescription, RobotDescription, trunk_description
from soft_model.core.dynamics import SpatialSettings
from soft_model.core.effects import REGISTRY
from soft_model.core.model import build_model, effect_forces, evaluate, newton_jacobian, output

pytestmark = pytest.mark.no_rclpy

SPATIAL = SpatialSettings(n_s=12)


def _two_link() -> RobotDescription:
    """Unequal links (3 and 4 bellows), tilted gravity, declared payload 0."""
    return RobotDescription(
        name="two",
        gravity=(1.0, -2.0, 9.0),
        links=(
            LinkDescription(length=0.06, mass=0.02, radius=0.02, bellows=3),
            LinkDescription(length=0.04, mass=0.012, radius=0.015, bellows=4),
        ),
    )


def _params(desc: RobotDescription) -> dict[str, dict]:
    """Non-trivial parameters for every registered effect."""
    n = desc.n_links
    return {
        "gravity": {},
        "linear_elasticity": {"k_e": [13.0, 9.0][:n], "k_b": [0.06, 0.03][:n]},
        "hyperelastic_stiffening": {
            "alpha": [[20.0, 7.0, 10.0, 0.09, 0.03, 2.0], [15.0, 5.0, -8.0, 0.05, 0.02, -1.5]][:n]
        },
        "radial_asymmetry": {"gain": [1.0, 0.7][:n]},
        "rayleigh_damping": {"r_eps": [2e-3, 1e-3][:n], "r_kappa": [2.5e-7, 1e-7][:n]},
        "pneumatic_actuation": {"a_eps": [6.2e-6, 4e-6][:n], "a_kappa": [7.9e-8, 5e-8][:n]},
        "viscoelastic_creep": {
            "a1": [[0.4, 0.5, 0.6], [1.0, 2.0, 3.0]][:n],
            "a2": [[1.0, 0.8, 0.9], [0.5, 0.4, 0.3]][:n],
            "K": [[5.0, 1e-4, 2e-4], [3.0, 1e-4, 1e-4]][:n],
        },
        "tip_payload": {"mass": 0.03},
        "actuator_lag": {"time_constant": 0.05},
        "sensor_bias": {"offset": {"link1_curvature_x": 0.3, "link1_elongation": -0.01}},
        "sensor_misalignment": {"angle": [0.2, -0.4][:n]},
        "coulomb_friction": {
            "mu": [[1e-3, 1e-6, 2e-6], [2e-3, 1e-6, 1e-6]][:n],
            "slip": [[1e-3, 0.1, 0.2], [2e-3, 0.1, 0.1]][:n],
        },
        "residual_force": {
            "terms": [
                {"joint": "link1_curvature_x", "term": "qd*abs(qd)", "coefficient": -2e-9},
                {"joint": "link1_elongation", "term": "q*p2", "coefficient": -1e-6},
            ]
        },
    }


def _state(model, rng, q=None, qd=None):
    nq = model.nq
    q = np.tile([0.02, 7.0, -4.0], nq // 3) + 0.3 * rng.normal(size=nq) if q is None else q
    qd = rng.normal(size=nq) if qd is None else qd
    x = model.initial_state(q, qd)
    x[2 * nq :] = rng.normal(size=model.nx - 2 * nq) * 1e3 if model.nx > 2 * nq else 0.0
    return x


def _potential(model, ws, name, x):
    effect_forces(model, ws, 0.0, x, np.zeros(model.n_bellows))
    ctx = ws.ctx
    s = model.state_slices.get(name, slice(0, 0))
    ctx.z = ws.x[s]
    return model.effects[name].potential(ctx)


CONSERVATIVE = [
    ("gravity", ("gravity", "linear_elasticity")),
    ("linear_elasticity", ("linear_elasticity",)),
    ("hyperelastic_stiffening", ("hyperelastic_stiffening",)),
    ("radial_asymmetry", ("linear_elasticity", "radial_asymmetry")),
    ("radial_asymmetry", ("hyperelastic_stiffening", "radial_asymmetry")),
    ("tip_payload", ("tip_payload",)),
]


@pytest.mark.parametrize("desc_fn", [trunk_description, _two_link])
@pytest.mark.parametrize("name,effects", CONSERVATIVE)
def test_force_is_minus_gradient_of_potential(desc_fn, name, effects):
    desc = desc_fn()
    allp = _params(desc)
    model = build_model(desc, {e: allp[e] for e in effects}, SPATIAL)
    ws = model.workspace()
    rng = np.random.default_rng(1)
    x = _state(model, rng, qd=np.zeros(model.nq))  # at rest: the payload's velocity terms vanish
    f = effect_forces(model, ws, 0.0, x, np.zeros(model.n_bellows))[name]
    grad = np.zeros(model.nq)
    for j in range(model.nq):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        grad[j] = (_potential(model, ws, name, xp) - _potential(model, ws, name, xm)) / (2 * h)
    scale = np.abs(f).max()
    assert scale > 0
    np.testing.assert_allclose(f, -grad, rtol=1e-5, atol=1e-6 * scale)


def _quad_energy(k, x: float) -> float:
    """int_0^x k(s) s ds by adaptive Gauss-Kronrod quadrature (scipy), independent of the kernels."""
    from scipy.integrate import quad

    return quad(lambda s: k(s) * s, 0.0, x, epsabs=0.0, epsrel=1e-13, limit=200)[0]


@pytest.mark.parametrize("alpha", [
    (20.0, 7.0, 10.0, 0.09, 0.03, 2.0),           # strain-stiffening (a3, a6 > 0)
    (2.23, 1.74, -455.0, 1.23e-2, 1.31e-3, -0.229),  # Table 3.1 as read in seed_parameters
])
def test_hyperelastic_law_against_quadrature_of_eq_3_45_3_46(alpha):
    """U and the force of ``hyperelastic_stiffening`` from eq. 3.45-3.46 typed here, integrated by
    quadrature, with beta = |kappa| L (1 + eps) (eq. 3.24) and -grad U by central differences of
    that quadrature: nothing shared with the effect's closed form (P = -x^2 h(a x))."""
    desc = trunk_description()
    L = desc.links[0].length
    a1, a2, a3, a4, a5, a6 = alpha
    k_e = lambda s: a1 + a2 * (np.tanh(a3 * s) ** 2 - 1.0)  # noqa: E731  eq. 3.45
    k_b = lambda s: a4 + a5 * (np.tanh(a6 * s) ** 2 - 1.0)  # noqa: E731  eq. 3.46 (alpha_phi = 1)

    def U_quad(q: np.ndarray) -> float:
        beta = np.hypot(q[1], q[2]) * L * (1.0 + q[0])
        return _quad_energy(k_e, q[0]) + _quad_energy(k_b, beta)

    model = build_model(desc, {"hyperelastic_stiffening": {"alpha": [list(alpha)]}}, SPATIAL)
    ws = model.workspace()
    for q in (np.array([0.004, 12.0, -7.0]), np.array([-0.02, -3.0, 25.0]), np.array([0.05, 40.0, 1.0])):
        x = model.initial_state(q)
        assert _potential(model, ws, "hyperelastic_stiffening", x) == pytest.approx(U_quad(q), rel=1e-9)
        f = effect_forces(model, ws, 0.0, x, np.zeros(3))["hyperelastic_stiffening"]
        grad = np.empty(3)
        for j in range(3):
            h = 1e-5 * max(1.0, abs(q[j])) if j else 1e-7
            e = np.zeros(3)
            e[j] = h
            grad[j] = (U_quad(q + e) - U_quad(q - e)) / (2 * h)
        np.testing.assert_allclose(f, -grad, rtol=1e-6, atol=1e-9 * np.abs(grad).max())


@pytest.mark.parametrize("name", ["linear_elasticity", "hyperelastic_stiffening"])
def test_stiffness_is_jacobian_of_force(name):
    desc = _two_link()
    model = build_model(desc, {name: _params(desc)[name]}, SPATIAL)
    ws = model.workspace()
    eff = model.effects[name]
    x = _state(model, np.random.default_rng(2))
    effect_forces(model, ws, 0.0, x, np.zeros(model.n_bellows))
    K, D = eff.force_jacobians(ws.ctx)
    Kfd = np.zeros_like(K)
    for j in range(model.nq):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        Kfd[:, j] = -(
            effect_forces(model, ws, 0.0, xp, np.zeros(model.n_bellows))[name]
            - effect_forces(model, ws, 0.0, xm, np.zeros(model.n_bellows))[name]
        ) / (2 * h)
    np.testing.assert_allclose(K, Kfd, rtol=1e-5, atol=1e-7 * np.abs(K).max())
    assert np.all(D == 0)


LINEAR = [
    "linear_elasticity",
    "hyperelastic_stiffening",
    "radial_asymmetry",
    "rayleigh_damping",
    "pneumatic_actuation",
    "viscoelastic_creep",
    "tip_payload",
    "coulomb_friction",
]


@pytest.mark.parametrize("name", LINEAR)
def test_regressor_times_theta_is_force(name):
    desc = _two_link()
    allp = _params(desc)
    effects = {name: allp[name]}
    if name == "radial_asymmetry":
        effects = {"hyperelastic_stiffening": allp["hyperelastic_stiffening"], name: allp[name]}
    model = build_model(desc, effects, SPATIAL)
    ws = model.workspace()
    rng = np.random.default_rng(3)
    x = _state(model, rng)
    u = rng.uniform(-2e4, 5e4, size=model.n_bellows)
    f = effect_forces(model, ws, 0.0, x, u)[name]
    eff = model.effects[name]
    Y = eff.regressor(ws.ctx)
    mask = eff.linear_mask()
    assert Y.shape == (model.nq, int(mask.sum()))
    assert mask.any()
    np.testing.assert_allclose(Y @ eff.theta()[mask], f, rtol=1e-10, atol=1e-14 * max(1.0, np.abs(f).max()))
    assert np.abs(f).max() > 0


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_params_and_theta_round_trip(name):
    desc = _two_link()
    cls = REGISTRY[name]
    eff = cls.from_params(desc, _params(desc)[name])
    again = cls.from_params(desc, eff.to_params())
    np.testing.assert_array_equal(again.theta(), eff.theta())
    th = eff.theta()
    assert len(eff.theta_names()) == th.size == eff.linear_mask().size
    lo, hi = eff.bounds()
    assert lo.shape == hi.shape == th.shape
    assert np.all(lo <= th) and np.all(th <= hi)
    moved = eff.with_theta(th * 1.1 + 1e-9)
    np.testing.assert_allclose(moved.theta(), th * 1.1 + 1e-9)
    np.testing.assert_array_equal(eff.theta(), th)  # frozen: the original is unchanged
    guess = cls.initial_guess(desc)
    glo, ghi = guess.bounds()
    assert np.all(glo <= guess.theta()) and np.all(guess.theta() <= ghi)


def test_initial_guess_uses_the_description():
    desc = _two_link()
    act = REGISTRY["pneumatic_actuation"].initial_guess(desc)
    np.testing.assert_allclose(act.a_eps, [lk.length * lk.bellow_area for lk in desc.links])
    np.testing.assert_allclose(
        act.a_kappa, [lk.length * lk.bellow_area * lk.bellow_radius for lk in desc.links]
    )


BAD = [
    ("linear_elasticity", {"k_e": [13.0, 1.0], "k_b": [0.06]}, "linear_elasticity.k_e"),
    ("linear_elasticity", {"k_e": ["a"], "k_b": [0.06]}, "linear_elasticity.k_e[0]"),
    ("linear_elasticity", {"k_e": [-1.0], "k_b": [0.06]}, "linear_elasticity.k_e[0]"),
    ("linear_elasticity", {"k_e": [1.0]}, "linear_elasticity.k_b"),
    ("linear_elasticity", {"k_e": [1.0], "k_b": [1.0], "kb": [1]}, "linear_elasticity.kb"),
    ("hyperelastic_stiffening", {"alpha": [[1, 2, 3]]}, "hyperelastic_stiffening.alpha[0]"),
    (
        "hyperelastic_stiffening",
        {"alpha": [[1.0, 2.0, 3.0, 1.0, 0.5, 1.0]]},
        "hyperelastic_stiffening.alpha[0]",
    ),
    ("viscoelastic_creep", {"a1": [[1, 1, 1]], "a2": [[1, 1, 1]], "K": [1, 1, 1]}, "viscoelastic_creep.K"),
    ("tip_payload", {"mass": -0.1}, "tip_payload.mass"),
    ("actuator_lag", {"time_constant": 0.0}, "actuator_lag.time_constant"),
    ("sensor_bias", {"offset": {"link9_elongation": 0.1}}, "sensor_bias.offset.link9_elongation"),
    ("sensor_misalignment", {"angle": [True]}, "sensor_misalignment.angle[0]"),
    ("coulomb_friction", {"mu": [[1e-3, -1.0, 0.0]]}, "coulomb_friction.mu[0][1]"),
    (
        "coulomb_friction",
        {"mu": [[1e-3, 0.0, 0.0]], "slip": [[0.0, 1.0, 1.0]]},
        "coulomb_friction.slip[0][0]",
    ),
    ("rayleigh_damping", {"r_eps": [float("nan")], "r_kappa": [1.0]}, "rayleigh_damping.r_eps[0]"),
]


@pytest.mark.parametrize("name,params,key", BAD)
def test_bad_params_give_one_line_naming_the_key(name, params, key):
    with pytest.raises(ValueError) as err:
        REGISTRY[name].from_params(trunk_description(), params)
    msg = str(err.value)
    assert msg.startswith(key + ":"), msg
    assert "\n" not in msg and "expected" in msg


def test_unknown_effect_is_rejected():
    with pytest.raises(ValueError, match=r"^effects\.friction: .*expected one of"):
        build_model(trunk_description(), {"friction": {}})


def test_smooth_at_zero_curvature():
    """Forces and stiffness are finite and continuous through kappa = 0 (beta = |kappa| L (1+eps))."""
    desc = trunk_description()
    allp = _params(desc)
    model = build_model(desc, {k: allp[k] for k in ("hyperelastic_stiffening", "radial_asymmetry")}, SPATIAL)
    ws = model.workspace()
    forces = []
    for kx in (-1e-7, 0.0, 1e-7):
        x = model.initial_state(np.array([0.01, kx, 0.0]))
        forces.append(sum(effect_forces(model, ws, 0.0, x, np.zeros(3)).values()))
        J = newton_jacobian(model, ws)
        assert np.all(np.isfinite(J))
    forces = np.array(forces)
    assert np.all(np.isfinite(forces))
    # through kappa_x = 0 the bending force is odd and linear: f_kx(kx) = -k_b(0) (1+eps)^2 L^2 kx
    # (alpha_phi -> 1 and beta -> 0 at the origin), about 1e-11 here: compared relative to that
    # slope, not with an absolute 1e-8 that any force below 1e-8 would pass
    a = allp["hyperelastic_stiffening"]["alpha"][0]
    L = desc.links[0].length
    slope = -(a[3] - a[4]) * (1.01 * L) ** 2
    expected = slope * np.array([-1e-7, 0.0, 1e-7])
    np.testing.assert_allclose(forces[:, 1], expected, rtol=1e-3, atol=1e-6 * abs(expected).max())
    np.testing.assert_allclose(forces[0, [0, 2]], forces[1, [0, 2]], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(forces[2, [0, 2]], forces[1, [0, 2]], rtol=1e-9, atol=1e-15)


def test_radial_asymmetry_scales_bending_energy_by_alpha_phi():
    desc = trunk_description()
    allp = _params(desc)
    base = build_model(desc, {"linear_elasticity": allp["linear_elasticity"]}, SPATIAL)
    asym = build_model(
        desc, {"linear_elasticity": allp["linear_elasticity"], "radial_asymmetry": {"gain": [1.0]}}, SPATIAL
    )
    q = np.array([0.03, 6.0, 9.0])
    wsb, wsa = base.workspace(), asym.workspace()
    x = base.initial_state(q)
    eps = q[0]
    k_e, k_b, L = 13.0, 0.06, desc.links[0].length
    beta = np.hypot(q[1], q[2]) * L * (1 + eps)
    phi = np.arctan2(q[2], q[1])
    alpha_phi = 0.5 * beta * (np.sin(3 * phi) + 1) + 1
    expected = 0.5 * k_e * eps**2 + alpha_phi * 0.5 * k_b * beta**2
    ub = _potential(base, wsb, "linear_elasticity", x)
    ua = ub + _potential(asym, wsa, "radial_asymmetry", x)
    assert ub == pytest.approx(0.5 * k_e * eps**2 + 0.5 * k_b * beta**2, rel=1e-12)
    assert ua == pytest.approx(expected, rel=1e-12)


def test_radial_asymmetry_needs_an_elasticity():
    with pytest.raises(ValueError, match="^radial_asymmetry: .*expected one of"):
        build_model(trunk_description(), {"radial_asymmetry": {"gain": [1.0]}}, SPATIAL)


def test_hyperelastic_replaces_linear_elasticity():
    desc = trunk_description()
    allp = _params(desc)
    model = build_model(
        desc,
        {
            "linear_elasticity": allp["linear_elasticity"],
            "hyperelastic_stiffening": allp["hyperelastic_stiffening"],
            "radial_asymmetry": {"gain": [1.0]},
        },
        SPATIAL,
    )
    assert "linear_elasticity" not in model.effects
    assert "linear_elasticity" in model.replaced
    assert model.effects["radial_asymmetry"].source is model.effects["hyperelastic_stiffening"]
    assert set(model.effect_params()) == {"linear_elasticity", "hyperelastic_stiffening", "radial_asymmetry"}


def test_hyperelastic_reduces_to_linear_without_stiffening():
    """a2 = a5 = 0: the hyper-elastic law is the Hookean one with k_e = a1, k_b = a4."""
    desc = _two_link()
    lin = build_model(desc, {"linear_elasticity": {"k_e": [13.0, 9.0], "k_b": [0.06, 0.03]}}, SPATIAL)
    hyp = build_model(
        desc,
        {
            "hyperelastic_stiffening": {
                "alpha": [[13.0, 0.0, 5.0, 0.06, 0.0, 3.0], [9.0, 0.0, 1.0, 0.03, 0.0, 1.0]]
            }
        },
        SPATIAL,
    )
    x = _state(lin, np.random.default_rng(4))
    fl = effect_forces(lin, lin.workspace(), 0.0, x, np.zeros(7))["linear_elasticity"]
    fh = effect_forces(hyp, hyp.workspace(), 0.0, x, np.zeros(7))["hyperelastic_stiffening"]
    np.testing.assert_allclose(fh, fl, rtol=1e-12)


def test_hyperelastic_stiffness_law():
    """k_e(eps) = a1 + a2 (tanh(a3 eps)^2 - 1): the force slope at eps matches (d/deps of k_e(eps) eps)."""
    desc = trunk_description()
    a = [20.0, 7.0, 10.0, 0.09, 0.03, 2.0]
    model = build_model(desc, {"hyperelastic_stiffening": {"alpha": [a]}}, SPATIAL)
    ws = model.workspace()
    for eps in (0.0, 0.05, 0.2, -0.1):
        f = effect_forces(model, ws, 0.0, model.initial_state(np.array([eps, 0.0, 0.0])), np.zeros(3))
        k_e = a[0] + a[1] * (np.tanh(a[2] * eps) ** 2 - 1)
        assert f["hyperelastic_stiffening"][0] == pytest.approx(-k_e * eps, rel=1e-12, abs=1e-15)


def test_actuation_map_matches_contract():
    desc = trunk_description()
    model = build_model(desc, {"pneumatic_actuation": {"a_eps": [2.0], "a_kappa": [3.0]}}, SPATIAL)
    u = np.array([1.0, 0.0, 0.0])
    f = effect_forces(model, model.workspace(), 0.0, model.initial_state(np.zeros(3)), u)[
        "pneumatic_actuation"
    ]
    np.testing.assert_allclose(f, [2.0, -3.0, 0.0])  # bellow 1 (at +x) bends the link towards -x
    u = np.array([0.0, 1.0, 0.0])
    f = effect_forces(model, model.workspace(), 0.0, model.initial_state(np.zeros(3)), u)[
        "pneumatic_actuation"
    ]
    phi = 2 * np.pi / 3
    np.testing.assert_allclose(f, [2.0, -3.0 * np.cos(phi), 3.0 * np.sin(phi)])


def test_actuator_lag_filters_the_pressures():
    desc = trunk_description()
    model = build_model(
        desc,
        {"pneumatic_actuation": {"a_eps": [1.0], "a_kappa": [1.0]}, "actuator_lag": {"time_constant": 0.1}},
        SPATIAL,
    )
    assert model.state_slices["actuator_lag"] == slice(6, 9)
    ws = model.workspace()
    u = np.array([100.0, 0.0, 0.0])
    x = model.initial_state(np.zeros(3), None, np.zeros(3))
    np.testing.assert_array_equal(x[6:], 0.0)
    xd = evaluate(model, ws, 0.0, x, u)
    np.testing.assert_allclose(xd[6:], [1000.0, 0.0, 0.0])
    # the actuation sees p (= 0), not u
    f = effect_forces(model, ws, 0.0, x, u)["pneumatic_actuation"]
    np.testing.assert_array_equal(f, 0.0)
    x[6:] = [50.0, 0.0, 0.0]
    f = effect_forces(model, ws, 0.0, x, u)["pneumatic_actuation"]
    np.testing.assert_allclose(f, [50.0, -50.0, 0.0])


def test_creep_state_rate_and_force():
    desc = trunk_description()
    p = {"a1": [[0.4, 0.5, 0.6]], "a2": [[1.0, 2.0, 3.0]], "K": [[5.0, 1e-4, 2e-4]]}
    model = build_model(desc, {"viscoelastic_creep": p}, SPATIAL)
    ws = model.workspace()
    x = model.initial_state(np.zeros(3), np.array([1.0, 2.0, 3.0]))
    x[6:] = [0.1, 0.2, 0.3]
    xd = evaluate(model, ws, 0.0, x, np.zeros(3))
    np.testing.assert_allclose(
        xd[6:], -np.array([0.4, 0.5, 0.6]) * [0.1, 0.2, 0.3] - np.array([1, 2, 3.0]) * [1, 2, 3]
    )
    f = effect_forces(model, ws, 0.0, x, np.zeros(3))["viscoelastic_creep"]
    np.testing.assert_allclose(f, [0.5, 2e-5, 6e-5])


def _tip_closed_form(desc: RobotDescription, q: np.ndarray) -> np.ndarray:
    from soft_model.core.kinematics import closed_form_tip

    return closed_form_tip(float(q[0]), float(q[1]), float(q[2]), desc.links[0].length)


def _point_mass_terms(desc: RobotDescription, q: np.ndarray, qd: np.ndarray, m: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Euler-Lagrange of a point mass m at the tip p(q) of a one-link robot (eq. 3.18 closed form).

    T = m/2 |Jp qd|^2 and V = -m a_g . p with Jp = dp/dq give the added mass m Jp^T Jp and the
    force m Jp^T (a_g - (d/ds)^2 p(q + s qd)|_0): the point's acceleration minus Jp qdd is the second
    directional derivative of p along qd. Both derivatives by Richardson-extrapolated central
    differences of p; nothing from the sweep or the effect's formula (Jd_v qd + omega x v).
    Returns (added mass (3, 3), force (3,)).
    """
    p0 = _tip_closed_form(desc, q)

    def jac(h: float) -> np.ndarray:
        cols = []
        for j in range(3):
            e = np.zeros(3)
            e[j] = h * max(1.0, abs(q[j]))
            cols.append((_tip_closed_form(desc, q + e) - _tip_closed_form(desc, q - e)) / (2 * e[j]))
        return np.array(cols).T

    def second(h: float) -> np.ndarray:
        return (_tip_closed_form(desc, q + h * qd) - 2 * p0 + _tip_closed_form(desc, q - h * qd)) / h**2

    Jp = (4 * jac(5e-6) - jac(1e-5)) / 3
    if np.any(qd):
        hs = 2e-3 / np.abs(qd).max()
        pdd_v = (4 * second(hs / 2) - second(hs)) / 3
    else:
        pdd_v = np.zeros(3)
    a_g = np.asarray(desc.gravity_vector, dtype=float)
    return m * Jp.T @ Jp, m * Jp.T @ (a_g - pdd_v)


@pytest.mark.parametrize("qd", [np.array([0.0, 0.0, 0.0]), np.array([0.3, 40.0, -25.0]),
                                np.array([-1.5, 5.0, 60.0])])
def test_tip_payload_velocity_force_against_euler_lagrange(qd):
    """``tip_payload``'s force, weight and velocity-dependent (centripetal/Coriolis) part, and its
    added mass equal the Euler-Lagrange terms of a point mass derived from the closed-form tip."""
    desc = trunk_description()
    model = build_model(desc, {"tip_payload": {"mass": 0.1}}, SPATIAL)
    ws = model.workspace()
    q = np.array([0.03, 18.0, -9.0])
    x = model.initial_state(q, qd)
    f = effect_forces(model, ws, 0.0, x, np.zeros(3))["tip_payload"]
    Ma = model.effects["tip_payload"].added_mass(ws.ctx)
    M_pm, f_pm = _point_mass_terms(desc, q, qd, 0.1)
    np.testing.assert_allclose(Ma, M_pm, rtol=1e-7, atol=1e-9 * np.abs(M_pm).max())
    np.testing.assert_allclose(f, f_pm, rtol=1e-6, atol=1e-7 * np.abs(f_pm).max())
    if np.any(qd):  # the velocity part alone, measured against its own size (not hidden by the weight)
        f0 = effect_forces(model, ws, 0.0, model.initial_state(q, np.zeros(3)), np.zeros(3))["tip_payload"]
        _, f_pm0 = _point_mass_terms(desc, q, np.zeros(3), 0.1)
        dv, dv_pm = f - f0, f_pm - f_pm0
        assert np.abs(dv_pm).max() > 0.02 * np.abs(f_pm0).max()  # resolvable beside the weight
        np.testing.assert_allclose(dv, dv_pm, rtol=1e-5, atol=1e-6 * np.abs(dv_pm).max())


def test_payload_added_mass_and_declared_mass():
    """tip_payload adds m Jv^T Jv to M; a declared robot.payload_mass acts even without the effect."""
    base = trunk_description()
    declared = RobotDescription(name="t", gravity=base.gravity, links=base.links, payload_mass=0.05)
    m0 = build_model(base, {"gravity": {}}, SPATIAL)
    m1 = build_model(base, {"gravity": {}, "tip_payload": {"mass": 0.05}}, SPATIAL)
    m2 = build_model(declared, {"gravity": {}}, SPATIAL)
    m3 = build_model(declared, {"gravity": {}, "tip_payload": {"mass": 0.02}}, SPATIAL)
    assert "declared_payload" not in m2.effects and len(m2.internal) == 1
    assert m2.theta().size == 0
    x = m0.initial_state(np.array([0.01, 5.0, 2.0]), np.array([0.1, 3.0, -2.0]))
    M, F, xd = [], [], []
    for m in (m0, m1, m2, m3):
        ws = m.workspace()
        xd.append(evaluate(m, ws, 0.0, x, np.zeros(3)).copy())
        M.append(ws.M_total.copy())
        F.append(ws.F.copy())
        Jv = ws.dyn.J_tip[3:].copy()
    np.testing.assert_allclose(M[1] - M[0], 0.05 * Jv.T @ Jv, rtol=1e-12)
    # the declared mass (DeclaredPayload, built by build_model) against the point-mass mechanics
    # derived here from the closed-form tip position alone (not against TipPayload's code)
    q, qd = x[:3], x[3:6]
    M_pm, f_pm = _point_mass_terms(base, q, qd, 0.05)
    np.testing.assert_allclose(M[2] - M[0], M_pm, rtol=1e-7, atol=1e-9 * np.abs(M_pm).max())
    np.testing.assert_allclose(F[2] - F[0], f_pm, rtol=1e-6, atol=1e-7 * np.abs(f_pm).max())
    np.testing.assert_allclose(M[3] - M[0], 0.07 * Jv.T @ Jv, rtol=1e-12)
    # weight at the straight hanging pose: force on eps = m g L (the tip moves along gravity with eps)
    ws = m1.workspace()
    f = effect_forces(m1, ws, 0.0, m1.initial_state(np.zeros(3)), np.zeros(3))["tip_payload"]
    assert f[0] == pytest.approx(0.05 * 9.81 * base.links[0].length, rel=1e-10)


def test_measurement_effects_act_on_output_only():
    desc = trunk_description()
    p = _params(desc)
    model = build_model(
        desc,
        {
            "linear_elasticity": p["linear_elasticity"],
            "sensor_bias": p["sensor_bias"],
            "sensor_misalignment": {"angle": [np.pi / 2]},
        },
        SPATIAL,
    )
    ref = build_model(desc, {"linear_elasticity": p["linear_elasticity"]}, SPATIAL)
    x = model.initial_state(np.array([0.02, 3.0, 1.0]), np.array([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(
        evaluate(model, model.workspace(), 0.0, x, np.zeros(3)),
        evaluate(ref, ref.workspace(), 0.0, x, np.zeros(3)),
    )
    y = output(model, np.array([0.02, 3.0, 1.0]))
    # rotate (3, 1) by 90 deg -> (-1, 3), then bias +0.3 on kx and -0.01 on eps
    np.testing.assert_allclose(y, [0.01, -0.7, 3.0], atol=1e-12)
    Y = output(model, np.array([[0.02, 3.0, 1.0]] * 4))
    np.testing.assert_allclose(Y, np.tile(y, (4, 1)))
    np.testing.assert_allclose(output(ref, np.array([0.02, 3.0, 1.0])), [0.02, 3.0, 1.0])


def _friction_path(
    qd_of_t, t_end: float, slip: float = 0.1, v: float = 1e-3, z0: float = 0.0, n: int = 20000
):
    """Integrate one joint's friction state along a prescribed velocity (fine explicit steps):
    returns t, q, z, each (n + 1,)."""
    from soft_model.core.effects.coulomb_friction import X_BREAK, friction_rate

    t = np.linspace(0.0, t_end, n + 1)
    h = t[1] - t[0]
    q, z = np.zeros(n + 1), np.full(n + 1, z0)
    for i in range(n):
        qd = qd_of_t(t[i] + 0.5 * h)
        q[i + 1] = q[i] + h * qd
        z[i + 1] = z[i] + h * friction_rate(qd, z[i], slip, v, X_BREAK)[0]
    return t, q, z


def test_coulomb_friction_sliding_presliding_and_dither():
    """The docs/effects.md example: sliding saturates at the Coulomb level, a reversal is a
    spring of displacement ``slip``, a closed cycle dissipates, and dither does not drift."""
    # sliding 1 1/m at 0.5 1/m/s: z -> 1 (force -mu), reached within a few slips
    t, q, z = _friction_path(lambda t: 0.5, 2.0)
    assert abs(z[-1] - 1.0) < 2e-3
    assert z[np.searchsorted(q, 0.3)] > 0.98
    # reversal from saturation: linear spring below the breakaway (dz = -dq / s)
    t, q, z = _friction_path(lambda t: -0.1, 0.5, z0=1.0)
    k = np.searchsorted(-q, 0.01)
    np.testing.assert_allclose(z[k], 1.0 + q[k] / 0.1, rtol=1e-3)
    # a closed cycle q = A sin(w t) dissipates: integral of f dq = -mu * integral of z dq < 0
    t, q, z = _friction_path(lambda t: 0.3 * 2 * np.pi * np.cos(2 * np.pi * t), 3.0)
    work = np.sum(-z[:-1] * np.diff(q))
    assert work < -0.5 * 4 * 0.3
    # dither of amplitude 0.005 (5 % of slip) at 15 Hz for 5 s on a saturated joint: z settles
    # into a loop just below the breakaway point and stops drifting (the stuck joint keeps ~75 %
    # of its load; Dahl's law would release it all, the smoothed tanh law creep without bound)
    from soft_model.core.effects.coulomb_friction import X_BREAK

    w = 2 * np.pi * 15
    t, q, z = _friction_path(lambda t: 0.005 * w * np.cos(w * t), 5.0, z0=1.0, n=100000)
    assert z.min() > X_BREAK - 2 * 0.005 / 0.1 - 0.02
    mean = [z[(t >= a) & (t < a + 1.0)].mean() for a in (0.0, 1.0, 3.0, 4.0)]
    assert abs(mean[3] - mean[2]) < 0.02 * abs(1.0 - mean[1])  # the drift dies out


def test_coulomb_friction_model_jacobians():
    """Force -mu z; state Jacobians equal finite differences of the state rate."""
    desc = trunk_description()
    mu = np.array([1e-3, 1e-6, 2e-6])
    model = build_model(desc, {"coulomb_friction": {"mu": [list(mu)]}}, SPATIAL)
    eff = model.effects["coulomb_friction"]
    ws = model.workspace()
    rng = np.random.default_rng(5)
    for _ in range(6):
        qd = rng.normal(size=3) * np.array([1e-5, 1e-3, 1e-3]) * 3
        x = model.initial_state(np.zeros(3), qd)
        sl = model.state_slices["coulomb_friction"]
        x[sl] = rng.uniform(-1.1, 1.1, size=3)
        f = effect_forces(model, ws, 0.0, x, np.zeros(3))["coulomb_friction"]
        np.testing.assert_allclose(f, -mu * x[sl])
        ctx = ws.ctx
        ctx.z = x[sl].copy()
        _, Zv, Zz = eff.state_jacobians(ctx)
        r0 = eff.state_rate(ctx)
        for j in range(3):
            for which, Zc, hstep in (("qd", Zv, 1e-9), ("z", Zz, 1e-7)):
                c = ctx.qd.copy() if which == "qd" else ctx.z.copy()
                cp, cm = c.copy(), c.copy()
                cp[j] += hstep
                cm[j] -= hstep
                if which == "qd":
                    ctx.qd = cp
                    rp = eff.state_rate(ctx)
                    ctx.qd = cm
                    rm = eff.state_rate(ctx)
                    ctx.qd = c
                else:
                    ctx.z = cp
                    rp = eff.state_rate(ctx)
                    ctx.z = cm
                    rm = eff.state_rate(ctx)
                    ctx.z = c
                np.testing.assert_allclose(Zc[:, j], (rp - rm) / (2 * hstep), rtol=1e-4,
                                           atol=1e-6 * max(1.0, np.max(np.abs(r0))))


def test_model_theta_round_trip_rebinds_radial_asymmetry():
    """model.with_theta changes the elasticity and re-binds radial_asymmetry to the new one."""
    desc = trunk_description()
    allp = _params(desc)
    model = build_model(
        desc,
        {
            "linear_elasticity": allp["linear_elasticity"],
            "radial_asymmetry": {"gain": [1.0]},
            "viscoelastic_creep": allp["viscoelastic_creep"],
        },
        SPATIAL,
    )
    th = model.theta()
    names = model.theta_names()
    assert names[:2] == ["linear_elasticity.k_e[0]", "linear_elasticity.k_b[0]"]
    assert len(names) == th.size == model.linear_mask().size == model.bounds()[0].size
    th2 = th.copy()
    th2[1] *= 2.0  # k_b
    m2 = model.with_theta(th2)
    assert m2.effects["radial_asymmetry"].source is m2.effects["linear_elasticity"]
    x = model.initial_state(np.array([0.01, 5.0, 3.0]))
    f1 = effect_forces(model, model.workspace(), 0.0, x, np.zeros(3))["radial_asymmetry"]
    f2 = effect_forces(m2, m2.workspace(), 0.0, x, np.zeros(3))["radial_asymmetry"]
    np.testing.assert_allclose(f2, 2.0 * f1, rtol=1e-12)  # U_bend doubles, so does its asymmetric part
    np.testing.assert_array_equal(m2.with_theta(th).theta(), th)
    with pytest.raises(ValueError, match="theta: got 2 entries"):
        model.with_theta(np.zeros(2))
