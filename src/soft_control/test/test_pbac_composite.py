"""Composite / concurrent-learning adaptation (``soft_control.core.pbac.CompositeSettings``).

- the history stack: exact data is consistent (``R theta_true = r``), recording never lowers the
  information (sigma_min), which equals the smallest singular value of the stacked matrix;
- on the analytic 2-DOF arm with a set-point (no persistent excitation) and a stack of exact
  data, ``V + 1/2 theta_err^T K_pi^-1 theta_err`` is non-increasing and the estimates converge,
  where the gradient law alone does not;
- Example 3.7: along the steady circle of eq. 3.61 the alpha_4 / alpha_5 columns are collinear
  (near-singular Gram matrix), which is why the seed's gradient law cannot separate them; the
  transient is 450 x better conditioned; with the composite term the stack's information grows
  during the transient and all five estimates are within 10 % after 8 s (the full 120 s run is
  ``soft-pbac-sim --scenario example_3_7``, docs/control.md); exact parameters stay exact and
  V stays non-increasing with the composite term on.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from soft_control.core.pbac import (  # noqa: E402
    PBAC,
    CompositeSettings,
    HistoryStack,
    PBACGains,
    PressureLimits,
    lyapunov,
)
from soft_control.core.reference import Circle361, SetPoint  # noqa: E402
from toy_arm import THETA_TRUE, ToyArm, true_accel, true_mass  # noqa: E402


def test_history_stack_information_and_consistency() -> None:
    """Exact data: R theta = r; sigma_min never decreases once full and equals the SVD's value."""
    rng = np.random.default_rng(1)
    p, scale = 4, np.array([2.0, 0.5, 1e-2, 3.0])
    theta = scale * (1.0 + 0.1 * rng.normal(size=p))
    st = HistoryStack(p, scale, size=6)
    info = []
    for k in range(40):
        Z = rng.normal(size=(3, p)) / scale
        Z[:, 3] = Z[:, 2] * scale[2] / scale[3] * (1.0 + 0.01 * k / 40)  # nearly collinear columns
        st.offer(Z, Z @ theta, float(k))
        info.append(st.information())
        if len(st) == st.size:
            M = np.vstack(st.Z) * scale
            assert st.information() == pytest.approx(np.linalg.svd(M, compute_uv=False)[-1], rel=1e-6)
    assert len(st) == 6 and st.replacements > 0
    full = np.array(info[5:])
    assert np.all(np.diff(full) >= -1e-9 * full[:-1])
    assert np.allclose(st.rate(theta), 0.0, atol=1e-9 * np.abs(st.r).max())
    st.clear()
    assert len(st) == 0 and st.information() == 0.0


def _arm_loop(ctrl: PBAC, ref, x0: np.ndarray, t_end: float, dt: float):
    """RK4 closed loop with the law's continuous-time rate (evaluate includes the stack term)."""
    x = x0.copy()
    th = ctrl.theta.copy()

    def f(t, x, th):
        out, dth = ctrl.evaluate(t, x[:2], x[2:], ref.sample(t), th)
        return np.concatenate([x[2:], true_accel(x[:2], x[2:], out.u, THETA_TRUE)]), dth, out

    Vs, ths = [], []
    t = 0.0
    for _ in range(int(round(t_end / dt))):
        k1, l1, out = f(t, x, th)
        Vs.append(lyapunov(true_mass(x[:2], THETA_TRUE), out.e, out.e_r, ctrl.gains.Kp, th - THETA_TRUE,
                           ctrl.gains.Kpi))
        ths.append(th.copy())
        k2, l2, _ = f(t + dt / 2, x + dt / 2 * k1, th + dt / 2 * l1)
        k3, l3, _ = f(t + dt / 2, x + dt / 2 * k2, th + dt / 2 * l2)
        k4, l4, _ = f(t + dt, x + dt * k3, th + dt * l3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        th = th + dt / 6 * (l1 + 2 * l2 + 2 * l3 + l4)
        t += dt
    return np.array(Vs), np.array(ths)


@pytest.mark.parametrize("composite", [False, True])
def test_composite_term_keeps_lyapunov_and_converges_without_pe(composite: bool) -> None:
    """Set-point (no PE): with a stack of exact data V + theta term decreases and theta -> truth."""
    arm = ToyArm()
    gains = PBACGains(Lambda=np.array([5.0, 5.0]), Kp=np.array([2.0, 2.0]), Kd=np.array([1.0, 1.0]),
                      Kpi=np.array([0.5, 20.0, 20.0]))
    theta0 = THETA_TRUE * np.array([0.6, 0.7, 1.4])
    ctrl = PBAC(arm, gains, PressureLimits.uniform(2, -1e6, 1e6), theta0=theta0,
                composite=CompositeSettings(gain=1.0, size=10))
    rng = np.random.default_rng(0)
    for _ in range(10):  # exact data from past motion: tau_j = Y_j theta_true
        q, qd, qdd = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        h0, Y = arm.slotine_li(0.0, q, qd, qd, qdd)
        ctrl.stack.offer(ctrl.allocator.G_pinv @ Y, ctrl.allocator.G_pinv @ Y @ THETA_TRUE)
    k = np.sqrt(gains.Kpi)
    lam = np.linalg.eigvalsh(k[:, None] * ctrl.stack.R * k[None, :])
    assert lam[0] > 1e-3 * lam[-1]  # the stack is rich
    # k_c such that the fastest stack direction has a rate of 20 1/s (explicit RK4 below)
    ctrl.composite = CompositeSettings(gain=20.0 / lam[-1] if composite else 0.0, size=10)
    V, th = _arm_loop(ctrl, SetPoint(np.array([0.3, -0.2])), np.array([0.1, -0.1, 0.0, 0.0]), 20.0, 4e-3)
    assert np.max(np.diff(V)) <= 1e-10 * V[0]
    err = np.abs(th[-1] / THETA_TRUE - 1.0)
    if composite:
        assert np.all(err < 1e-3), th[-1] / THETA_TRUE
    else:
        assert np.max(err) > 0.05  # the gradient law alone: no PE, no convergence


# --------------------------------------------------------------------------- Example 3.7 (core model)
sm = pytest.importorskip("soft_model.core.model")

from soft_control.core.closed_loop import simulate_closed_loop  # noqa: E402
from soft_control.core.scenarios import DEFAULT_KPI, ESTIMATE_KEYS, example_3_7  # noqa: E402


def _columns(sc, samples) -> np.ndarray:
    """Pressure-weighted regressor columns, relative parameters: (3 K, 5)."""
    cm = sc.control_model
    Wh = np.linalg.pinv(cm.actuation_matrix(np.zeros(cm.nq)))
    rows = [Wh @ cm.slotine_li(0.0, q, qd, qd, qdd)[1] for q, qd, qdd in samples]
    return np.vstack(rows) * sc.theta0


def test_alpha4_alpha5_collinear_on_the_steady_circle() -> None:
    """Gram matrix of the alpha_4 / alpha_5 columns: near-singular along eq. 3.61, not along the ramp."""
    sc = example_3_7(adaptation="gradient")
    ts = np.linspace(0.0, 2.0 * np.pi, 120, endpoint=False)
    circle = [(r.q, r.qd, r.qdd) for r in map(sc.reference.sample, ts)]
    C = _columns(sc, circle)[:, 2:4]
    G = C.T @ C
    cos = G[0, 1] / np.sqrt(G[0, 0] * G[1, 1])
    assert abs(cos) > 1.0 - 1e-5 and np.linalg.cond(G) > 1e6, (cos, np.linalg.cond(G))
    # the transient (kappa from 0 to 30 1/m, beta 0 -> 1.93 rad) separates them
    q_end = sc.reference.sample(0.0).q
    z = np.zeros(3)
    ramp = [(s * q_end, z, z) for s in np.linspace(0.05, 1.0, 40)]
    C_r = _columns(sc, ramp)[:, 2:4]
    G_r = C_r.T @ C_r
    assert np.linalg.cond(G_r) < 1e-2 * np.linalg.cond(G)
    # the gradient law moves (alpha4, alpha5) along K_pi Y^T e_r: on the circle always in the fixed
    # direction K_pi (c4, c5), so it cannot change their ratio towards the truth (opposite signs)
    assert np.sign(G[0, 1]) < 0


@pytest.fixture(scope="module")
def composite_run():
    sc = example_3_7()
    law = PBAC(sc.control_model, sc.gains, sc.limits, theta0=sc.theta0, composite=sc.composite)
    info: dict[float, float] = {}
    step = law.step

    def logged(t, q, qd, ref, dt):
        out = step(t, q, qd, ref, dt)
        for tt in (0.05, 1.0, 4.0, 8.0 - 0.002):
            if abs(t - tt) < 1e-6:
                info[tt] = law.stack.information()
        return out

    law.step = logged
    res = simulate_closed_loop(sc.plant, law, sc.reference.sample, sc.x0, 8.0, 500.0, 1000.0, record_every=5)
    return sc, law, res, info


def test_stack_information_grows_during_transient(composite_run) -> None:
    """sigma_min of the stack rises by orders of magnitude over the transient; transient points stay."""
    sc, law, res, info = composite_run
    assert sc.composite is not None and law.composite_on
    i = [info[t] for t in sorted(info)]
    assert i[0] < 1e-2 * i[-1] and i[1] < i[2] <= i[3] * (1 + 1e-12), info
    # enough information to identify all five: the stack's own least-squares solution R^-1 r (the
    # point the composite term pulls to) is the truth up to the finite-difference acceleration bias
    # (documented at -0.8 % on alpha5), not a copied sigma_min bound
    theta_ls = np.linalg.solve(law.stack.R, law.stack.r)
    np.testing.assert_allclose(theta_ls / sc.theta_true, 1.0, atol=0.02)
    assert len(law.stack) == law.stack.size
    assert min(law.stack.times) < 1.0  # points of the first second are still in the stack


def test_composite_estimates_within_10_percent(composite_run) -> None:
    """All five estimates (alpha1, alpha2, alpha4, alpha5, m_delta) within 10 % after 8 s (120 s: < 1 %)."""
    sc, law, res, _ = composite_run
    ratio = res.theta[-1] / sc.theta_true
    assert np.all(np.abs(ratio - 1.0) < 0.1), dict(zip(ESTIMATE_KEYS, ratio.round(3), strict=True))
    # started at (0.75, 0.75, 0.45, 0.45, 0.65) x truth; estimates stay in the physical set
    A, b = sc.control_model.theta_constraints()
    assert np.all(res.theta @ A.T <= b + 1e-12)
    assert not res.saturated.any()


def test_composite_exact_parameters_lyapunov_non_increasing() -> None:
    """Exact initial estimates, composite on: V + 1/2 theta_err^T K_pi^-1 theta_err non-increasing (sampled
    1 kHz loop: round-off sized increases only) and decaying; the stack pulls the estimates back.

    (The gradient law alone moves exact estimates by up to 20 % in this transient, since e_r != 0, and
    its V_total only falls to 2e-3 V_total(0) in 1.5 s; the composite term takes it to < 1e-4.)
    """
    sc = example_3_7()
    cm = sc.control_model
    gains = PBACGains(Lambda=np.full(3, 3.0), Kp=sc.gains.Kp, Kd=sc.gains.Kd, Kpi=np.array(DEFAULT_KPI))
    law = PBAC(cm, gains, PressureLimits.uniform(3, -1e6, 1e6), theta0=sc.theta_true, composite=sc.composite)
    ref = Circle361(1, 0.01, 0.01, 20.0, 1.0)
    x0 = np.array([0.0, 5.0, 5.0, 0.0, 0.0, 0.0])
    res = simulate_closed_loop(sc.plant, law, ref.sample, x0, 1.5, 1000.0, 2000.0)
    assert len(law.stack) > 0
    lam = gains.Lambda
    V = np.array([lyapunov(cm.inertia(q, sc.theta_true), q - qd_, (v - vd) + lam * (q - qd_), gains.Kp,
                           th - sc.theta_true, gains.Kpi)
                  for q, v, qd_, vd, th in zip(res.q, res.qd, res.q_d, res.qd_d, res.theta, strict=True)])
    assert V[-1] < 1e-4 * V[0]
    assert np.max(np.diff(V)) <= 1e-6 * V[0], np.max(np.diff(V)) / V[0]
    assert np.all(np.abs(res.theta[-1] / sc.theta_true - 1.0) < 0.05), res.theta[-1] / sc.theta_true


@pytest.mark.parametrize("window", [1, 25])
def test_composite_window_tolerates_velocity_noise(window: int) -> None:
    """Velocities with noise (0.3 1/m/s on the curvatures, 6e-4 1/s on elongation, as an estimator
    gives over DDS): with one-period stack points the finite-difference accelerations carry
    sqrt(2) sigma / dt of noise and an estimate leaves the 10 % band within 8 s; averaged over 25
    periods (50 ms) all five stay within 5 %. Without noise, 25 periods keep them within 5 % too."""
    from dataclasses import replace

    sc = example_3_7()
    runs = {}
    for sigma in (0.0, 0.3):
        law = PBAC(sc.control_model, sc.gains, sc.limits, theta0=sc.theta0,
                   composite=replace(sc.composite, window=window))
        rng = np.random.default_rng(0)
        step = law.step
        scale = np.array([0.002, 1.0, 1.0]) * sigma

        def noisy(t, q, qd, ref, dt, step=step, rng=rng, scale=scale):
            return step(t, q, qd + scale * rng.normal(size=3), ref, dt)

        law.step = noisy
        res = simulate_closed_loop(sc.plant, law, sc.reference.sample, sc.x0, 8.0, 500.0, 1000.0,
                                   record_every=50)
        runs[sigma] = np.abs(res.theta[-1] / sc.theta_true - 1.0)
    if window == 1:
        assert np.all(runs[0.0] < 0.05)
        assert np.max(runs[0.3]) > 0.1, runs
    else:
        assert np.all(runs[0.0] < 0.05) and np.all(runs[0.3] < 0.05), runs


def test_composite_window_setting() -> None:
    with pytest.raises(ValueError, match="window=0"):
        CompositeSettings(gain=1.0, window=0).checked()
