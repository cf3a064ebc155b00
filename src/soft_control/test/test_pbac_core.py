"""Core tests of the controller on the soft-robot model of soft_model.core (no rclpy).

- the Slotine-Li terms equal the model's equation of motion (sign conventions, payload, asymmetry);
- the payload's Coriolis factorisation keeps dM/dt - 2C skew-symmetric;
- V = 1/2 e_r^T M e_r + 1/2 e^T K_p e is non-increasing along a closed-loop core simulation with
  exact parameters (sampled controller, core integrator), and decays;
- estimates of the identifiable parameters converge under persistent excitation;
- saturation, anti-windup and projection hold in closed loop; timeout and NaN -> safe state.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("soft_model.core.model")

from soft_control.core.closed_loop import simulate_closed_loop  # noqa: E402
from soft_control.core.core_model import CoreControlModel  # noqa: E402
from soft_control.core.pbac import PBAC, PBACGains, PressureLimits, RefSample, lyapunov  # noqa: E402
from soft_control.core.reference import Blend, Circle361, SetPoint  # noqa: E402
from soft_control.core.safety import SafetyMonitor, VelocityEstimator  # noqa: E402
from soft_control.core.scenarios import ALPHA_SI, example_effects  # noqa: E402
from soft_model.core.description import trunk_description  # noqa: E402
from soft_model.core.model import build_model, evaluate_forces  # noqa: E402

DESC = trunk_description()


def _model(ratio: float = 1.0, payload: float = 0.1, asymmetry: bool = False):
    a = np.array(ALPHA_SI)
    a[[0, 1, 3, 4]] *= ratio
    return build_model(DESC, example_effects(DESC, a, payload, asymmetry))


@pytest.mark.parametrize("asymmetry", [False, True])
@pytest.mark.parametrize("adapt", [(), ("stiffness",), ("stiffness", "payload")])
def test_slotine_li_terms_match_equation_of_motion(asymmetry: bool, adapt: tuple[str, ...]) -> None:
    """h0 + Y theta at (qd_r, qdd_r) = (qd, qdd) equals (M + added) qdd + C qd - sum of forces (u = 0)."""
    m = _model(asymmetry=asymmetry)
    cm = CoreControlModel(m, adapt)
    ws = m.workspace()
    rng = np.random.default_rng(3)
    for _ in range(4):
        q = np.array([0.01, 20.0, -10.0]) + rng.normal(size=3) * [0.01, 5.0, 5.0]
        qd = rng.normal(size=3) * [0.05, 20.0, 20.0]
        qdd = rng.normal(size=3) * [0.5, 100.0, 100.0]
        F = evaluate_forces(m, ws, 0.0, np.concatenate([q, qd]), np.zeros(3))
        lhs = ws.M_total @ qdd + ws.dyn.C @ qd - F
        h0, Y = cm.slotine_li(0.0, q, qd, qd, qdd)
        assert np.allclose(h0 + Y @ cm.theta_nominal(), lhs, rtol=1e-9, atol=1e-12 * np.abs(lhs).max())
    if adapt:
        # the regressor is linear: changing theta changes the force by Y dtheta, as the model does
        th = cm.theta_nominal() * 1.3
        names = m.theta_names()
        full = m.theta().copy()
        for n, v in zip(cm.param_names(), th, strict=True):
            full[names.index(n)] = v
        m2 = m.with_theta(full)
        ws = m2.workspace()
        F2 = evaluate_forces(m2, ws, 0.0, np.concatenate([q, qd]), np.zeros(3))
        lhs2 = ws.M_total @ qdd + ws.dyn.C @ qd - F2
        assert np.allclose(h0 + Y @ th, lhs2, rtol=1e-9, atol=1e-12 * np.abs(lhs2).max())


def test_actuation_map_and_sign() -> None:
    """G is the contract's eq. 3.27 map: bellow 1 pushes kappa_x negative (bends away from it)."""
    cm = CoreControlModel(_model())
    G = cm.actuation_matrix(np.zeros(3))
    lk = DESC.links[0]
    assert np.allclose(G[0], lk.a_eps_geometric)
    assert G[1, 0] == pytest.approx(-lk.a_kappa_geometric)
    assert G[2, 0] == pytest.approx(0.0, abs=1e-20)


def test_payload_coriolis_is_passive() -> None:
    """qd_r -> C_total(q, qd) qd_r of the Slotine-Li terms satisfies skew(dM/dt - 2C)."""
    cm = CoreControlModel(_model(), ("stiffness", "payload"))
    th = cm.theta_nominal()
    rng = np.random.default_rng(5)
    z = np.zeros(3)
    for _ in range(3):
        q = np.array([0.01, 25.0, 5.0]) + rng.normal(size=3) * [0.01, 5.0, 5.0]
        qd = rng.normal(size=3) * [0.1, 30.0, 30.0]
        h00, Y0 = cm.slotine_li(0.0, q, qd, z, z)
        C = np.column_stack([
            (lambda hy: hy[0] + hy[1] @ th)(cm.slotine_li(0.0, q, qd, np.eye(3)[j], z)) - (h00 + Y0 @ th)
            for j in range(3)])
        h = 1e-6
        Md = (cm.inertia(q + h * qd, th) - cm.inertia(q - h * qd, th)) / (2 * h)
        S = Md - 2.0 * C
        assert np.abs(S + S.T).max() < 1e-5 * np.abs(Md).max()


def _run(law, ref, t_end: float, rate: float = 1000.0, plant=None, x0=None):
    plant = _model() if plant is None else plant
    x0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]) if x0 is None else x0
    return simulate_closed_loop(plant, law, ref.sample, x0, t_end, rate, 2 * rate)


def test_lyapunov_non_increasing_core_exact_parameters() -> None:
    """Exact model in the controller, no adaptation: V(t) non-increasing (sampled loop) and decaying."""
    gains = PBACGains(Lambda=np.full(3, 3.0), Kp=np.array([5.0, 5e-5, 5e-5]), Kd=np.array([0.05, 1e-5, 1e-5]),
                      Kpi=np.zeros(5))
    cm = CoreControlModel(_model(), ("stiffness", "payload"))
    law = PBAC(cm, gains, PressureLimits.uniform(3, -1e6, 1e6))
    ref = Circle361(1, 0.01, 0.01, 20.0, 1.0)
    x0 = np.array([0.0, 5.0, 5.0, 0.0, 0.0, 0.0])
    res = _run(law, ref, 1.5, 1000.0, x0=x0)
    V = np.array([lyapunov(cm.inertia(q, cm.theta_nominal()), q - qd_, (v - vd) + gains.Lambda * (q - qd_),
                           gains.Kp) for q, v, qd_, vd in zip(res.q, res.qd, res.q_d, res.qd_d, strict=True)])
    assert V[-1] < 0.05 * V[0]
    # sampled (1 kHz zero-order hold) loop: allow round-off sized increases only
    assert np.max(np.diff(V)) <= 1e-4 * V[0], np.max(np.diff(V)) / V[0]


def test_lyapunov_fails_for_a_wrong_sign() -> None:
    """The same check detects a destabilising sign (negative K_d): V grows somewhere."""
    gains = PBACGains(Lambda=np.full(3, 3.0), Kp=np.array([5.0, 5e-5, 5e-5]), Kd=np.array([0.05, 1e-5, 1e-5]),
                      Kpi=np.zeros(5))
    cm = CoreControlModel(_model(), ("stiffness", "payload"))
    law = PBAC(cm, gains, PressureLimits.uniform(3, -1e6, 1e6))
    object.__setattr__(law.gains, "Kd", -np.array([0.0, 1.5e-5, 1.5e-5]))
    res = _run(law, Circle361(1, 0.01, 0.01, 20.0, 1.0), 0.5, 1000.0, x0=np.array([0.0, 5.0, 5.0, 0, 0, 0]))
    V = np.array([lyapunov(cm.inertia(q, cm.theta_nominal()), q - qd_, (v - vd) + 3.0 * (q - qd_), gains.Kp)
                  for q, v, qd_, vd in zip(res.q, res.qd, res.q_d, res.qd_d, strict=True)])
    assert np.max(np.diff(V)) > 1e-3 * V[0]


class RichReference:
    """Eq. 3.61 with a modulated curvature amplitude (persistent excitation of k_b and the payload)."""

    def __init__(self) -> None:
        self.base = Circle361(1, 0.01, 0.01, 1.0, 1.0)

    def sample(self, t: float) -> RefSample:
        b = self.base.sample(t)
        a, ad, add = 25.0 + 10.0 * np.sin(0.7 * t), 7.0 * np.cos(0.7 * t), -4.9 * np.sin(0.7 * t)
        q, qd, qdd = b.q.copy(), b.qd.copy(), b.qdd.copy()
        q[1:] = a * b.q[1:]
        qd[1:] = ad * b.q[1:] + a * b.qd[1:]
        qdd[1:] = add * b.q[1:] + 2 * ad * b.qd[1:] + a * b.qdd[1:]
        return RefSample(q, qd, qdd)


def test_estimates_converge_under_persistent_excitation() -> None:
    """a1, a4 and the payload mass from 0.8 x truth converge to within 4 % (a2, a5 held at truth)."""
    plant = _model()
    ctrl_model = build_model(DESC, example_effects(DESC, np.array(ALPHA_SI) * [0.8, 1, 1, 0.8, 1, 1], 0.08))
    adapt = ("hyperelastic_stiffening.alpha[0][0]", "hyperelastic_stiffening.alpha[0][3]", "tip_payload.mass")
    cm = CoreControlModel(ctrl_model, adapt)
    th0 = cm.theta_nominal()
    truth = np.array([ALPHA_SI[0], ALPHA_SI[3], 0.1])
    gains = PBACGains(Lambda=np.full(3, 2.0), Kp=np.array([5.0, 5e-5, 5e-5]), Kd=np.array([0.05, 1e-5, 1e-5]),
                      Kpi=np.array([2e3, 1e-2, 1.0]))
    law = PBAC(cm, gains, PressureLimits.uniform(3, -1e6, 1e6))
    ref = Blend(RichReference(), np.zeros(3), 1.0)
    res = _run(law, ref, 25.0, 250.0, plant=plant)
    err0 = np.abs(th0 / truth - 1.0)
    err = np.abs(res.theta[-1] / truth - 1.0)
    assert np.all(err < 0.04), res.theta[-1] / truth
    assert np.all(err < 0.25 * err0)


def test_saturation_projection_in_closed_loop() -> None:
    """Tight limits: commands stay in the box, adaptation frozen while saturated, estimates in bounds."""
    cm = CoreControlModel(_model(0.5, 0.05), ("stiffness", "payload"))
    th0 = cm.theta_nominal()
    lim = PressureLimits.uniform(3, -8e3, 8e3)
    gains = PBACGains(Lambda=np.ones(3), Kp=np.array([5.0, 5e-5, 5e-5]), Kd=np.array([0.05, 1e-5, 1e-5]),
                      Kpi=1e4 * th0**2)
    law = PBAC(cm, gains, lim)
    res = _run(law, Circle361(), 3.0, 250.0)
    assert np.all(res.u >= -8e3 - 1e-6) and np.all(res.u <= 8e3 + 1e-6)
    assert res.saturated.any()
    lo, hi = cm.theta_bounds()
    assert np.all(res.theta >= lo) and np.all(res.theta <= hi)
    A, b = cm.theta_constraints()
    assert np.all(res.theta @ A.T <= b + 1e-12)
    # frozen: theta unchanged across every step that was saturated
    for k in np.nonzero(res.saturated[:-1])[0]:
        assert np.array_equal(res.theta[k + 1], res.theta[k])


def test_safety_short_gap_degrades_and_resumes() -> None:
    """A gap of one control period beyond the timeout: zero pressure, no latch; the state's return
    resumes control and reports the gap's length."""
    s = SafetyMonitor(3, state_timeout=0.1, latch_after=1.0)
    u = np.array([1e3, 2e3, 3e3])
    st = s.check(0.0)
    assert not st.ok and st.mode == "waiting" and s.fault == ""
    s.on_state(0.0, np.zeros(3), np.zeros(3))
    st = s.check(0.05)
    assert st.ok and np.array_equal(s.filter(st, u), u)
    st = s.check(0.104)  # 0.1 s timeout + one 4 ms control period
    assert not st.ok and st.mode == "gap" and st.fault == "" and "0.104 s > 0.100 s" in st.message
    assert np.array_equal(s.filter(st, u), np.zeros(3))
    s.on_state(0.108, np.zeros(3), np.zeros(3))
    s.on_state(0.110, np.zeros(3), np.zeros(3))  # a second state before the next check
    st = s.check(0.110)
    assert st.ok and st.mode == "ok" and abs(st.recovered - 0.108) < 1e-12 and "resumed" in st.message
    assert s.check(0.112).recovered == 0.0 and s.gaps == 1


def test_safety_long_gap_latches_until_reset_and_fresh_state() -> None:
    s = SafetyMonitor(3, state_timeout=0.1, latch_after=1.0)
    s.on_state(0.0, np.zeros(3), np.zeros(3))
    assert s.check(0.5).mode == "gap"
    st = s.check(1.01)
    assert st.mode == "fault" and "1.010 s > latch_after 1.000 s" in st.fault
    s.on_state(1.02, np.zeros(3), np.zeros(3))
    assert not s.check(1.03).ok  # latched: a returning state does not clear it
    s.reset()
    assert s.check(1.04).mode == "waiting"  # still needs a fresh state
    s.on_state(1.05, np.zeros(3), np.zeros(3))
    assert s.check(1.06).ok
    with pytest.raises(ValueError, match="latch_after"):
        SafetyMonitor(3, state_timeout=0.5, latch_after=0.5)


def test_safety_nan_state_is_a_missing_sample_and_nan_command_latches() -> None:
    s = SafetyMonitor(3, state_timeout=0.1, latch_after=1.0)
    s.on_state(0.0, np.zeros(3), np.zeros(3))
    assert not s.on_state(0.05, np.array([0.0, np.nan, 0.0]), np.zeros(3))
    assert s.dropped == 1 and s.check(0.06).ok  # the last valid state is 0.06 s old
    assert s.check(0.11).mode == "gap"  # NaN samples do not refresh the state
    s.on_state(0.12, np.zeros(3), np.zeros(3))
    st = s.check(0.12)
    assert st.ok
    assert np.array_equal(s.filter(st, np.array([np.nan, 0.0, 0.0])), np.zeros(3))
    assert s.fault == "non-finite pressure command" and s.check(0.13).mode == "fault"


def test_velocity_estimator() -> None:
    """Differentiated and filtered positions approach the true rate of a ramp."""
    v = VelocityEstimator(20.0)
    for k in range(200):
        qd = v.update(k * 0.004, np.array([0.5 * k * 0.004, -2.0 * k * 0.004]))
    assert np.allclose(qd, [0.5, -2.0], rtol=1e-3)


def test_setpoint_tracking_with_wrong_estimates() -> None:
    """PBAC reaches a set-point on the core plant from 0.6 x stiffness estimates (tip error < 0.1 mm)."""
    from soft_model.core.kinematics import tip_position

    cm = CoreControlModel(_model(0.6, 0.06), ("stiffness", "payload"))
    gains = PBACGains(Lambda=np.full(3, 3.0), Kp=np.array([5.0, 5e-5, 5e-5]), Kd=np.array([0.05, 1e-5, 1e-5]),
                      Kpi=300.0 * cm.theta_nominal() ** 2)
    law = PBAC(cm, gains, PressureLimits.uniform(3, -60e3, 120e3))
    target = np.array([0.01, 15.0, -10.0])
    res = _run(law, Blend(SetPoint(target), np.zeros(3), 1.0), 8.0, 250.0)
    plant = _model()
    err = np.linalg.norm(tip_position(plant.body, res.q[-1]) - tip_position(plant.body, target))
    assert err < 1e-4, err
