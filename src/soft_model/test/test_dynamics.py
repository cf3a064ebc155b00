"""Tests of soft_model.core.dynamics: M, C, f_g of the MDE sweep (both spatial schemes)."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.core.description import (
    LinkDescription,
    RobotDescription,
    six_link_description,
    trunk_description,
)
from soft_model.core.dynamics import (
    Body,
    SpatialSettings,
    Workspace,
    coriolis,
    gravity_force,
    gravity_potential,
    lagrangian,
    mass_matrix,
)
from soft_model.core.kinematics import closed_form_tip, jacobian, jacobian_dot, pose
from soft_model.core.lie import hat3

SCHEMES = ("rk2", "magnus4")


def _three_link() -> RobotDescription:
    """Unequal links, tilted gravity: exercises the piece-wise selection and all gravity components."""
    links = (
        LinkDescription(length=0.03, mass=0.02, radius=0.02),
        LinkDescription(length=0.045, mass=0.025, radius=0.015),
        LinkDescription(length=0.02, mass=0.01, radius=0.012),
    )
    return RobotDescription(name="three", gravity=(1.0, -2.0, 9.5), links=links)


def _random_state(rng: np.random.Generator, n: int, kmax: float = 40.0) -> tuple[np.ndarray, np.ndarray]:
    q = np.empty(3 * n)
    qd = np.empty(3 * n)
    q[0::3] = rng.uniform(-0.1, 0.2, n)
    q[1::3] = rng.uniform(-kmax, kmax, n)
    q[2::3] = rng.uniform(-kmax, kmax, n)
    qd[0::3] = rng.uniform(-1.0, 1.0, n)
    qd[1::3] = rng.uniform(-200.0, 200.0, n)
    qd[2::3] = rng.uniform(-200.0, 200.0, n)
    return q, qd


def _mdot_fd(body: Body, ws: Workspace, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """dM/dt along qd by Richardson-extrapolated central differences (error O(h^4))."""

    def d(h: float) -> np.ndarray:
        return (mass_matrix(body, ws, q + h * qd) - mass_matrix(body, ws, q - h * qd)) / (2 * h)

    h = 1e-3 / np.max(np.abs(qd) / np.maximum(np.abs(q), 1.0))
    return (4.0 * d(h / 2) - d(h)) / 3.0


DESCS = {"trunk": trunk_description, "six": six_link_description, "three": _three_link}


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("name", sorted(DESCS))
def test_mass_matrix_spd(scheme: str, name: str) -> None:
    desc = DESCS[name]()
    body = Body.from_description(desc, SpatialSettings(6 * desc.n_links, scheme))
    ws = Workspace(body)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd = _random_state(rng, desc.n_links)
        lagrangian(body, ws, q, qd)
        assert np.array_equal(ws.M, ws.M.T)
        assert np.linalg.eigvalsh(ws.M).min() > 0.0
    # also straight (zero curvature, Remark 3.3)
    lagrangian(body, ws, np.zeros(body.nq), np.zeros(body.nq))
    assert np.linalg.eigvalsh(ws.M).min() > 0.0


def _kinetic(body: Body, ws: Workspace, q: np.ndarray, qd: np.ndarray) -> float:
    return float(qd @ mass_matrix(body, ws, q) @ qd)


def _christoffel_force(body: Body, ws: Workspace, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Euler-Lagrange Coriolis force dM/dt qd - 1/2 grad_q(qd^T M qd) from finite differences of M."""
    grad = np.empty(body.nq)
    for k in range(body.nq):
        e = np.zeros(body.nq)
        e[k] = hk = 1e-5 * max(1.0, abs(q[k]))
        grad[k] = (
            8 * (_kinetic(body, ws, q + e, qd) - _kinetic(body, ws, q - e, qd))
            - (_kinetic(body, ws, q + 2 * e, qd) - _kinetic(body, ws, q - 2 * e, qd))
        ) / (12 * hk)
    return _mdot_fd(body, ws, q, qd) @ qd - 0.5 * grad


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("name", ["trunk", "three"])
def test_passivity(scheme: str, name: str) -> None:
    """N = dM/dt - 2C is skew-symmetric (Assumption 3.2), dM/dt from finite differences of M alone.

    dM/dt is taken independently of C: central differences of ``mass_matrix`` along qd. Skew
    symmetry means w^T N w = 0 for EVERY w (not only w = qd, where it is the power balance), and
    N + N^T = 0 entrywise; both fail if C's integrand (eq. 3.22) loses or mis-signs a term.
    """
    desc = DESCS[name]()
    body = Body.from_description(desc, SpatialSettings(5 * desc.n_links, scheme))
    ws = Workspace(body)
    rng = np.random.default_rng(7)
    for _ in range(4):
        q, qd = _random_state(rng, desc.n_links)
        C = coriolis(body, ws, q, qd)
        Md = _mdot_fd(body, ws, q, qd)
        N = Md - 2.0 * C
        assert np.abs(N + N.T).max() < 1e-7 * np.abs(Md).max()
        for w in (qd, *rng.normal(size=(3, body.nq)) * np.abs(qd)):
            assert abs(w @ N @ w) < 1e-7 * (np.abs(w) @ np.abs(Md) @ np.abs(w))


def test_passivity_along_a_trajectory() -> None:
    """d/dt (1/2 qd^T M qd) = qd^T (tau - f) along a simulated free motion: the power balance of
    the simulated dynamics, with dM/dt from M at neighbouring instants of the trajectory (no C)."""
    desc = _three_link()
    body = Body.from_description(desc, SpatialSettings(15, "magnus4"))
    ws = Workspace(body)
    rng = np.random.default_rng(3)
    q0, qd0 = _random_state(rng, desc.n_links, kmax=20.0)
    qd0 *= 0.2
    # integrate the unforced, undamped arm without gravity (M qdd + C qd = 0) by RK4 for a few steps
    def acc(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        M = mass_matrix(body, ws, q)
        return np.linalg.solve(M, -coriolis(body, ws, q, qd) @ qd)

    h = 2e-5
    states = [(q0, qd0)]
    for _ in range(2):
        q, qd = states[-1]
        k1q, k1v = qd, acc(q, qd)
        k2q, k2v = qd + h / 2 * k1v, acc(q + h / 2 * k1q, qd + h / 2 * k1v)
        k3q, k3v = qd + h / 2 * k2v, acc(q + h / 2 * k2q, qd + h / 2 * k2v)
        k4q, k4v = qd + h * k3v, acc(q + h * k3q, qd + h * k3v)
        q1 = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        states.append((q1, qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)))
    # kinetic energy is conserved (C qd does no work): dE/dt by central difference ~ 0
    E = [0.5 * qd @ mass_matrix(body, ws, q) @ qd for q, qd in states]
    dE = (E[2] - E[0]) / (2 * h)
    qm, qdm = states[1]
    Md_traj = (mass_matrix(body, ws, states[2][0]) - mass_matrix(body, ws, states[0][0])) / (2 * h)
    power_scale = abs(qdm @ Md_traj @ qdm)
    assert power_scale > 0
    assert abs(dE) < 1e-5 * power_scale
    # and the same skew symmetry with the trajectory's dM/dt
    N = Md_traj - 2.0 * coriolis(body, ws, qm, qdm)
    assert np.abs(N + N.T).max() < 1e-5 * np.abs(Md_traj).max()


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("name", ["trunk", "three"])
def test_coriolis_equals_christoffel(scheme: str, name: str) -> None:
    """C qd = dM/dt qd - 1/2 grad_q(qd^T M qd) (Euler-Lagrange) for random states.

    Exact for magnus4 (its nodes carry the exact J of the exact pose), so checked at a coarse
    n_s; for rk2 the Heun-integrated J is not the Jacobian of a group-valued map and the identity
    holds to O(h^2): checked on a fine grid.
    """
    desc = DESCS[name]()
    n_s = (200 if scheme == "rk2" else 5) * desc.n_links
    body = Body.from_description(desc, SpatialSettings(n_s, scheme))
    ws = Workspace(body)
    rng = np.random.default_rng(8)
    tol = 1e-3 if scheme == "rk2" else 1e-6
    for _ in range(3):
        q, qd = _random_state(rng, desc.n_links)
        f_el = _christoffel_force(body, ws, q, qd)
        C = coriolis(body, ws, q, qd)
        assert np.abs(C @ qd - f_el).max() < tol * np.abs(f_el).max()


def test_coriolis_identity_is_not_trivial() -> None:
    """C + C^T = dM/dt at a fast state where dM/dt is far from zero (the identity is not vacuous)."""
    body = Body.from_description(trunk_description(), SpatialSettings(8, "magnus4"))
    ws = Workspace(body)
    q = np.array([0.05, 25.0, -12.0])
    qd = np.array([0.4, 80.0, 30.0])
    Md = _mdot_fd(body, ws, q, qd)
    lagrangian(body, ws, q, qd)
    assert np.abs(ws.C + ws.C.T - Md).max() < 1e-7 * np.abs(Md).max()
    assert np.abs(Md).max() > 1e-3 * np.abs(ws.M).max()  # dM/dt is not trivially small here


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("name", ["trunk", "three"])
def test_gravity_force_is_gradient(scheme: str, name: str) -> None:
    """f_g = grad of -rho int gamma . a_g computed independently from the exact backbone."""
    desc = DESCS[name]()
    n_s = 200 * desc.n_links if scheme == "rk2" else 60 * desc.n_links
    body = Body.from_description(desc, SpatialSettings(n_s, scheme), payload_mass=0.01)
    ws = Workspace(body)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, _ = _random_state(rng, desc.n_links)
        fg = gravity_force(body, ws, q)
        grad = np.empty(body.nq)
        for k in range(body.nq):
            hk = 1e-5 * max(1.0, abs(q[k]))
            e = np.zeros(body.nq)
            e[k] = hk
            grad[k] = (
                8 * (gravity_potential(body, q + e) - gravity_potential(body, q - e))
                - (gravity_potential(body, q + 2 * e) - gravity_potential(body, q - 2 * e))
            ) / (12 * hk)
        tol = 1e-4 if scheme == "rk2" else 1e-8
        assert np.abs(fg - grad).max() < tol * np.abs(grad).max()


def test_gravity_sign_hanging() -> None:
    """Hanging robot (a_g along +z): bending raises the tip, so U_g grows with |kappa|: f_g . q > 0."""
    body = Body.from_description(trunk_description())
    ws = Workspace(body)
    fg = gravity_force(body, ws, np.array([0.0, 15.0, 0.0]))
    assert fg[1] > 0.0
    fg = gravity_force(body, ws, np.array([0.1, 0.0, 0.0]))
    assert fg[0] < 0.0  # elongation lowers the hanging body


@pytest.mark.parametrize("scheme", SCHEMES)
def test_closed_form_tip_one_link(scheme: str) -> None:
    """Integrated tip position vs eq. 3.18 (planar) and its 3D form."""
    desc = trunk_description()
    L = desc.total_length
    body = Body.from_description(desc, SpatialSettings(200, scheme))
    ws = Workspace(body)
    for q in ([0.0, 30.0, 0.0], [0.1, -20.0, 35.0], [-0.05, 1e-9, -2e-9], [0.0, 0.0, 0.0]):
        q = np.array(q)
        lagrangian(body, ws, q, np.zeros(3))
        err = np.linalg.norm(ws.g_tip[:3, 3] - closed_form_tip(*q, L))
        assert err < (1e-4 * L if scheme == "rk2" else 1e-13)


def test_magnus4_more_accurate_and_orders() -> None:
    """At equal n_s magnus4 beats rk2 for the tip and for M; observed orders ~2 and ~4."""
    desc = trunk_description()
    q = np.array([0.08, 35.0, -20.0])
    qd = np.array([0.5, 60.0, -40.0])
    ref = Body.from_description(desc, SpatialSettings(400, "magnus4"))
    wsr = Workspace(ref)
    lagrangian(ref, wsr, q, qd)
    Mref, Cref = wsr.M.copy(), wsr.C.copy()
    tip = closed_form_tip(*q, desc.total_length)
    errs: dict[str, list[float]] = {"rk2": [], "magnus4": []}
    ns_list = (8, 16, 32)
    for scheme in SCHEMES:
        for ns in ns_list:
            b = Body.from_description(desc, SpatialSettings(ns, scheme))
            ws = Workspace(b)
            lagrangian(b, ws, q, qd)
            e_m = np.abs(ws.M - Mref).max() / np.abs(Mref).max()
            e_c = np.abs(ws.C - Cref).max() / np.abs(Cref).max()
            errs[scheme].append(max(e_m, e_c))
            e_tip = np.linalg.norm(ws.g_tip[:3, 3] - tip)
            if scheme == "magnus4":
                assert e_tip < 1e-14
            else:
                assert e_tip > 1e-8
    for k in range(len(ns_list)):
        assert errs["magnus4"][k] < 0.1 * errs["rk2"][k]
    order = {s: np.log2(np.array(errs[s][:-1]) / np.array(errs[s][1:])) for s in SCHEMES}
    assert np.all((order["rk2"] > 1.7) & (order["rk2"] < 2.7)), order
    assert np.all((order["magnus4"] > 3.7) & (order["magnus4"] < 4.3)), order


@pytest.mark.parametrize("scheme", SCHEMES)
def test_tip_outputs_match_kinematics(scheme: str) -> None:
    """ws.g_tip, ws.J_tip, ws.Jd_tip agree with the exact kinematics (exactly for magnus4)."""
    desc = _three_link()
    body = Body.from_description(desc, SpatialSettings(300 if scheme == "rk2" else 6, scheme))
    ws = Workspace(body)
    q, qd = _random_state(np.random.default_rng(11), 3)
    lagrangian(body, ws, q, qd)
    L = body.total_length
    tol = 1e-4 if scheme == "rk2" else 1e-11
    J = jacobian(body, q, L)
    Jd = jacobian_dot(body, q, qd, L)
    assert np.abs(ws.g_tip - pose(body, q, L)).max() < tol
    assert np.abs(ws.J_tip - J).max() < tol * np.abs(J).max()
    assert np.abs(ws.Jd_tip - Jd).max() < tol * np.abs(Jd).max()


def test_payload_adds_point_mass() -> None:
    desc = six_link_description()
    m = 0.03
    b0 = Body.from_description(desc, SpatialSettings(12))
    b1 = Body.from_description(desc, SpatialSettings(12), payload_mass=m)
    w0, w1 = Workspace(b0), Workspace(b1)
    q, qd = _random_state(np.random.default_rng(5), 6)
    lagrangian(b0, w0, q, qd)
    lagrangian(b1, w1, q, qd)
    Jv = w0.J_tip[3:]
    assert np.allclose(w1.M - w0.M, m * Jv.T @ Jv, rtol=1e-10, atol=1e-14)
    a_body = w0.g_tip[:3, :3].T @ desc.gravity_vector
    assert np.allclose(w1.fg - w0.fg, -m * Jv.T @ a_body, rtol=1e-10, atol=1e-14)


def test_settings_validation_and_split() -> None:
    with pytest.raises(ValueError, match="n_s"):
        SpatialSettings(0)
    with pytest.raises(ValueError, match="scheme"):
        SpatialSettings(10, "rk4")
    body = Body.from_description(six_link_description(), SpatialSettings(60))
    assert body.nsteps.tolist() == [10] * 6
    body = Body.from_description(six_link_description(), SpatialSettings(3))
    assert body.nsteps.tolist() == [1] * 6
    with pytest.raises(AttributeError):
        body.nq = 4  # type: ignore[misc]


def _node_reference(body: Body, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, f_g as plain numpy sums over the 2-point Gauss nodes of every step, J and Jd from the
    exact kinematics at each node: what the magnus4 kernel must equal (it only reassociates)."""
    nq = body.nq
    M = np.zeros((nq, nq))
    C = np.zeros((nq, nq))
    fg = np.zeros(nq)
    c = np.array([0.5 - np.sqrt(3) / 6, 0.5 + np.sqrt(3) / 6])
    s0 = 0.0
    for i in range(body.n_links):
        h = body.lengths[i] / body.nsteps[i]
        ms = np.diag(body.link_data[i, 1:7])
        rho = body.link_data[i, 0]
        for k in range(body.nsteps[i]):
            for cc in c:
                sig = s0 + (k + cc) * h
                J = jacobian(body, q, sig)
                Jd = jacobian_dot(body, q, qd, sig)
                R = pose(body, q, sig)[:3, :3]
                eta = J @ qd
                A = np.zeros((6, 6))
                A[:3, :3] = A[3:, 3:] = hat3(eta[:3])
                A[3:, :3] = hat3(eta[3:])
                M += 0.5 * h * J.T @ ms @ J
                C += 0.5 * h * J.T @ (ms @ Jd + (ms @ A - A.T @ ms) @ J)
                fg -= 0.5 * h * rho * J[3:].T @ (R.T @ body.gravity)
        s0 += body.lengths[i]
    return M, C, fg


def test_magnus4_kernel_equals_node_sums() -> None:
    """The O(n_s + N nq^2) magnus4 kernel equals the node-by-node Gauss sums to round-off."""
    desc = _three_link()
    body = Body.from_description(desc, SpatialSettings(9, "magnus4"))
    ws = Workspace(body)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, qd = _random_state(rng, 3)
        lagrangian(body, ws, q, qd)
        for got, ref in zip((ws.M, ws.C, ws.fg), _node_reference(body, q, qd), strict=True):
            assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()


def test_body_pickles_and_rebuilds() -> None:
    """Process pools (identification, diagnosis) pickle the Body: it must round-trip."""
    import pickle

    body = Body.from_description(_three_link(), SpatialSettings(9, "rk2"), payload_mass=0.02)
    other = pickle.loads(pickle.dumps(body))
    assert other.settings == body.settings and other.tip_mass == body.tip_mass
    for name in ("lengths", "nsteps", "link_data", "gravity"):
        assert np.array_equal(getattr(other, name), getattr(body, name))
    wider = body.with_settings(SpatialSettings(30, "magnus4"))
    assert np.array_equal(wider.link_data, body.link_data) and wider.settings.scheme == "magnus4"
