"""Tests of soft_model.core.kinematics: pose, body Jacobian and its rate, backbone, zero curvature."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_model.core.description import LinkDescription, RobotDescription, trunk_description
from soft_model.core.dynamics import Body
from soft_model.core.kinematics import (
    backbone,
    closed_form_tip,
    jacobian,
    jacobian_dot,
    pose,
    tip_position,
)
from soft_model.core.lie import inv_se3, vee6


def _three_link() -> Body:
    links = (
        LinkDescription(length=0.03, mass=0.02, radius=0.02),
        LinkDescription(length=0.045, mass=0.025, radius=0.015),
        LinkDescription(length=0.02, mass=0.01, radius=0.012),
    )
    return Body.from_description(RobotDescription(name="three", gravity=(0.0, 0.0, 9.81), links=links))


def _twist_fd(body: Body, q: np.ndarray, qd: np.ndarray, sigma: float) -> np.ndarray:
    """Body twist vee(g^-1 dg/dt) by Richardson-extrapolated central differences of the pose."""
    g = pose(body, q, sigma)
    gi = inv_se3(g)

    def d(h: float) -> np.ndarray:
        return (pose(body, q + h * qd, sigma) - pose(body, q - h * qd, sigma)) / (2 * h)

    h = 1e-4
    return vee6(gi @ ((4 * d(h / 2) - d(h)) / 3))


def _states() -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(2)
    out = []
    for kscale in (40.0, 40.0, 1e-7, 0.0):
        q = np.empty(9)
        q[0::3] = rng.uniform(-0.1, 0.2, 3)
        q[1::3] = rng.uniform(-1, 1, 3) * kscale
        q[2::3] = rng.uniform(-1, 1, 3) * kscale
        qd = rng.uniform(-1, 1, 9) * np.array([1.0, 100.0, 100.0] * 3)
        out.append((q, qd))
    return out


SIGMAS = (0.0, 0.011, 0.03, 0.03 + 1e-12, 0.052, 0.075, 0.0899, 0.095)


@pytest.mark.parametrize("k", range(4))
def test_jacobian_against_pose_differences(k: int) -> None:
    """J qd equals the twist of finite differences of g, at link boundaries and near zero curvature."""
    body = _three_link()
    q, qd = _states()[k]
    for sigma in SIGMAS:
        eta = jacobian(body, q, sigma) @ qd
        eta_fd = _twist_fd(body, q, qd, sigma)
        assert np.abs(eta - eta_fd).max() < 1e-7 * (1.0 + np.abs(eta).max()), (sigma, eta, eta_fd)


@pytest.mark.parametrize("k", range(4))
def test_jacobian_dot_against_differences(k: int) -> None:
    body = _three_link()
    q, qd = _states()[k]
    for sigma in SIGMAS:
        Jd = jacobian_dot(body, q, qd, sigma)
        h = 1e-4
        d1 = (jacobian(body, q + h * qd, sigma) - jacobian(body, q - h * qd, sigma)) / (2 * h)
        d2 = (jacobian(body, q + 0.5 * h * qd, sigma) - jacobian(body, q - 0.5 * h * qd, sigma)) / h
        Jd_fd = (4 * d2 - d1) / 3
        assert np.abs(Jd - Jd_fd).max() < 1e-6 * (1.0 + np.abs(Jd).max()), sigma


def test_jacobian_columns_of_later_links_vanish() -> None:
    body = _three_link()
    q, _ = _states()[0]
    J = jacobian(body, q, 0.02)
    assert np.all(J[:, 3:] == 0.0)
    J = jacobian(body, q, 0.05)
    assert np.all(J[:, 6:] == 0.0) and np.abs(J[:, 3:6]).max() > 0


def test_straight_limits() -> None:
    """Remark 3.2: at zero curvature the linear velocity per curvature rate is sigma^2/2, no NaN."""
    body = Body.from_description(trunk_description())
    L = body.total_length
    J0 = jacobian(body, np.zeros(3), L)
    assert np.all(np.isfinite(J0))
    assert J0[3, 1] == pytest.approx(0.5 * L**2, rel=1e-14)  # v_x per kx
    assert J0[4, 2] == pytest.approx(0.5 * L**2, rel=1e-14)  # v_y per ky
    assert J0[1, 1] == pytest.approx(L) and J0[0, 2] == pytest.approx(-L)
    assert J0[5, 0] == pytest.approx(L)
    for tiny in (1e-12, 1e-8, 1e-5):
        Jt = jacobian(body, np.array([0.0, tiny, -tiny]), L)
        assert np.abs(Jt - J0).max() < 10 * tiny * L**2 + 1e-15


def test_closed_form_and_direction() -> None:
    """kappa_x > 0 bends the tip to +x (CONTRACT section 1); 3D closed form."""
    body = Body.from_description(trunk_description())
    L = body.total_length
    p = tip_position(body, np.array([0.0, 20.0, 0.0]))
    assert p[0] > 0 and abs(p[1]) < 1e-15
    p = tip_position(body, np.array([0.0, 0.0, 20.0]))
    assert p[1] > 0
    for q in ([0.0, 30.0, 0.0], [0.1, -20.0, 35.0], [-0.2, 70.0, 40.0], [0.0, 0.0, 0.0], [0.05, 1e-9, 0.0]):
        q = np.array(q)
        assert np.abs(tip_position(body, q) - closed_form_tip(*q, L)).max() < 1e-15
    R = pose(body, np.array([0.0, 30.0, -10.0]), L)[:3, :3]
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-15 and np.linalg.det(R) == pytest.approx(1.0)


def test_backbone() -> None:
    body = _three_link()
    q, _ = _states()[0]
    pts = backbone(body, q, 37)
    assert pts.shape == (37, 3)
    sig = np.linspace(0, body.total_length, 37)
    ref = np.array([pose(body, q, s)[:3, 3] for s in sig])
    assert np.abs(pts - ref).max() < 1e-14
    # arc length of the backbone is sum L_i (1 + eps_i)
    fine = backbone(body, q, 4000)
    arc = np.linalg.norm(np.diff(fine, axis=0), axis=1).sum()
    assert arc == pytest.approx(float(np.sum(body.lengths * (1 + q[0::3]))), rel=1e-6)
    with pytest.raises(ValueError):
        backbone(body, q, 1)


def test_example_3_1_through_zero_curvature() -> None:
    """Seed Example 3.1: q_d(t) = erf(t) (eps0 sin wt, k0 cos wt, k0 sin(3/2 wt - pi/4)) passes kx = ky = 0.

    The tip twist eta = J q_d' stays finite, bounded and continuous (no spike at the crossing).
    """
    body = Body.from_description(trunk_description())
    L = body.total_length
    eps0, k0, w = 0.1, 30.0, math.pi

    def qd_of(t: float) -> tuple[np.ndarray, np.ndarray]:
        e = math.erf(t)
        de = 2.0 / math.sqrt(math.pi) * math.exp(-t * t)
        f = np.array([eps0 * math.sin(w * t), k0 * math.cos(w * t), k0 * math.sin(1.5 * w * t - math.pi / 4)])
        df = w * np.array(
            [eps0 * math.cos(w * t), -k0 * math.sin(w * t), 1.5 * k0 * math.cos(1.5 * w * t - math.pi / 4)]
        )
        return e * f, de * f + e * df

    t_zero = 1.5  # w t = 3 pi / 2: cos = 0 and sin(9 pi/4 - pi/4) = 0
    q0, _ = qd_of(t_zero)
    assert abs(q0[1]) < 1e-12 and abs(q0[2]) < 1e-12
    ts = np.concatenate([np.linspace(0.0, 4.0, 2001), [t_zero]])
    ts.sort()
    eta = np.array([jacobian(body, *[qd_of(t)[0]], L) @ qd_of(t)[1] for t in ts])
    assert np.all(np.isfinite(eta))
    vmax = np.abs(eta).max(axis=0)
    # |omega| <= L |kappa_dot| + ... ~ 0.0644 * 175 ~ 11 rad/s; |v| ~ L^2 |kappa_dot| + L |eps_dot| < 0.5 m/s
    assert np.all(vmax < np.array([15.0, 15.0, 15.0, 0.5, 0.5, 0.5]))
    # continuity: the increments of eta are those of its analytic rate d/dt (J qd) = Jd qd + J qdd
    # (q_d'' in closed form), also across the zero-curvature crossing: no spike, no kink
    def qdd_of(t: float) -> np.ndarray:
        e = math.erf(t)
        de = 2.0 / math.sqrt(math.pi) * math.exp(-t * t)
        dde = -2.0 * t * de
        f = np.array([eps0 * math.sin(w * t), k0 * math.cos(w * t), k0 * math.sin(1.5 * w * t - math.pi / 4)])
        df = w * np.array(
            [eps0 * math.cos(w * t), -k0 * math.sin(w * t), 1.5 * k0 * math.cos(1.5 * w * t - math.pi / 4)]
        )
        ddf = -(w**2) * np.array([f[0], f[1], 2.25 * f[2]])
        return dde * f + 2.0 * de * df + e * ddf

    def eta_rate(t: float) -> np.ndarray:
        q, qd = qd_of(t)
        return jacobian_dot(body, q, qd, L) @ qd + jacobian(body, q, L) @ qdd_of(t)

    dt = np.diff(ts)
    ok = dt > 1e-9
    fd = np.diff(eta, axis=0)[ok] / dt[ok][:, None]
    mid = 0.5 * (ts[:-1] + ts[1:])[ok]
    exact = np.array([eta_rate(t) for t in mid])
    scale = np.abs(exact).max(axis=0)
    # difference quotient vs the rate at the midpoint: error dt^2/24 |d3 eta/dt3| ~ 1e-5 of the range
    assert np.all(np.abs(fd - exact).max(axis=0) < 1e-3 * scale), np.abs(fd - exact).max(axis=0) / scale
    k = int(np.searchsorted(ts, t_zero))
    assert np.abs(eta[k + 1] - eta[k - 1]).max() < 0.05 * (np.abs(eta).max() + 1e-12)
