"""The rclpy part of the ``pbac`` node (imported only after ``--help`` was handled)."""

from __future__ import annotations

import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
from trajectory_msgs.msg import JointTrajectory

from soft_control.core.pbac import RefSample
from soft_control.core.reference import Blend, Circle361, SampledTrajectory, SetPoint, core_tip_circle
from soft_control.core.safety import SafetyMonitor, VelocityEstimator
from soft_control.ros.pbac_node import PbacParams, _per_joint, build_controller, load_model_text
from soft_model import conversions as conv
from soft_model.ros.node_main import set_realtime


class HeldSample:
    """A reference sample held until the next message (sensor_msgs/JointState on /reference)."""

    def __init__(self, q: np.ndarray, qd: np.ndarray) -> None:
        self.s = RefSample(q, qd, np.zeros_like(q))

    def sample(self, t: float) -> RefSample:
        """The held sample."""
        return self.s


class PbacNode(Node):
    """Controller node (see :mod:`soft_control.ros.pbac_node`)."""

    def __init__(self, spec: type = PbacParams) -> None:
        super().__init__("pbac")
        from soft_model.ros.params import declare_and_read

        self.p: PbacParams = declare_and_read(self, spec)
        if self.p.u_min >= self.p.u_max:
            raise ValueError(
                f"parameters u_min, u_max: got {self.p.u_min}, {self.p.u_max}, expected u_min < u_max")
        self.law: Any = None
        self.model: Any = None
        self.safety: SafetyMonitor | None = None
        self.vel = VelocityEstimator(self.p.velocity_cutoff_hz)
        self.q: np.ndarray | None = None
        self.qd: np.ndarray | None = None
        self.have_state = False
        self.ref: Any = None
        self.ref_t0: float | None = None
        self.last_tick: float | None = None
        self.ticks = 0
        self.last_out: Any = None
        self.last_ref: RefSample | None = None
        self.reported_fault = ""
        self.names: list[str] = []
        self.periods: deque[float] = deque(maxlen=2000)
        self.law_times: deque[float] = deque(maxlen=2000)
        self._last_mono: float | None = None

        self.pub_cmd = self.create_publisher(Float64MultiArray, "/pressure/command", 10)
        self.pub_par = self.create_publisher(Float64MultiArray, "/pbac/parameters", 10)
        self.pub_err = self.create_publisher(JointState, "/pbac/error", 10)
        self.pub_ref = self.create_publisher(JointState, "/pbac/reference", 10)
        self.pub_status = self.create_publisher(DiagnosticArray, "/pbac/status", 10)
        state_qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, "/joint_states", self._on_state, state_qos)
        if self.p.reference_type == "trajectory":
            self.create_subscription(JointTrajectory, "/reference", self._on_trajectory, 10)
        else:
            self.create_subscription(JointState, "/reference", self._on_ref_state, 10)
        self.create_subscription(String, "/pbac/reset", self._on_reset, 10)
        self.add_on_set_parameters_callback(self._on_params)
        if self.p.model_file:
            text = Path(self.p.model_file).read_text()
            self._set_model(load_model_text(text))
        else:
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                 reliability=ReliabilityPolicy.RELIABLE)
            self.create_subscription(String, "/robot_description", self._on_description, latched)
            self.get_logger().info("waiting for /robot_description (no model_file given)")
        set_realtime(self.get_logger(), self.p.rt_priority)
        self.timer = self.create_timer(1.0 / self.p.rate_hz, self._tick)

    # ------------------------------------------------------------------ setup
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _set_model(self, model: Any) -> None:
        self.model = model
        self.law = build_controller(model, self.p)
        self.names = model.description.joint_names()
        self.safety = SafetyMonitor(model.n_bellows, self.p.state_timeout)
        self._warm_up()
        self.get_logger().info(
            f"law {self.p.law}: {model.nq} joints, {model.n_bellows} bellows, "
            f"estimating {self.law.param_names() if self.p.law == 'pbac' else 'nothing'} "
            f"at {self.p.rate_hz:g} Hz")

    def _warm_up(self) -> None:
        """One law evaluation before the loop runs, then the estimates are reset.

        The first call compiles or loads the numba kernels of the model (seconds when the cache is cold);
        inside the loop it would stall the timer beyond ``state_timeout``.
        """
        nq = self.model.nq
        q = np.tile([0.01, 5.0, -3.0], nq // 3)[:nq]
        c0 = time.perf_counter()
        try:
            self.law.step(0.0, q, np.zeros(nq), SetPoint(q).sample(0.0), 1.0 / self.p.rate_hz)
        finally:
            self.law.reset()
        self.get_logger().info(f"warm-up: first law evaluation {1e3 * (time.perf_counter() - c0):.0f} ms")

    def _on_description(self, msg: String) -> None:
        if self.law is not None:
            return
        try:
            self._set_model(load_model_text(conv.string_data(msg), description_only=True))
        except ValueError as exc:
            self.get_logger().error(f"/robot_description: {exc}")

    def _builtin_reference(self, q_now: np.ndarray) -> Any:
        p = self.p
        nq = len(q_now)
        if p.reference == "setpoint":
            base: Any = SetPoint(_per_joint(p.setpoint, nq, "setpoint"))
        elif p.reference == "circle_3_61":
            base = Circle361(nq // 3, p.eps0, p.eps_amp, p.kappa_amp, p.omega)
        elif p.reference == "tip_circle":
            base = core_tip_circle(self.model.body, np.asarray(p.tip_center, float), p.tip_radius,
                                   max(p.omega, 1e-3), q_guess=q_now)
        else:
            return SetPoint(q_now)
        return Blend(base, q_now, p.ramp_time, 0.0)

    # ------------------------------------------------------------------ callbacks
    def _on_state(self, msg: JointState) -> None:
        if self.safety is None:
            return
        now = self._now()
        try:
            names, pos, vel = conv.joint_state_to_arrays(msg)
            idx = conv.joint_index(names, self.names)
        except ValueError as exc:
            self.safety.trip(f"bad /joint_states: {exc}")
            return
        have = idx >= 0
        if not np.any(have):
            return
        q_new = pos[idx[have]]
        qd_new = None if vel is None else vel[idx[have]]
        if not np.all(np.isfinite(q_new)) or (qd_new is not None and not np.all(np.isfinite(qd_new))):
            self.safety.on_state(now, np.array([np.nan]), np.zeros(1))
            return
        q = np.full(len(self.names), np.nan) if self.q is None else self.q.copy()
        q[have] = q_new
        if not np.all(np.isfinite(q)):
            self.q = q
            return  # not all joints seen yet
        t_meas = conv.header_stamp_ns(msg) * 1e-9 or now
        if qd_new is not None and np.all(have):
            qd = np.empty(len(self.names))
            qd[have] = qd_new
            self.vel.reset()
        else:
            qd = self.vel.update(t_meas, q)
        self.q, self.qd = q, qd
        self.have_state = self.safety.on_state(now, q, qd)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        if self.law is None or self.ref_t0 is None or not msg.points:
            return
        idx = conv.joint_index(list(msg.joint_names), self.names)
        if np.any(idx < 0):
            self.get_logger().warning("/reference: trajectory lacks some joints, ignored "
                                      f"(expected {self.names})")
            return
        now = self._now()
        stamp = conv.header_stamp_ns(msg) * 1e-9
        t_base = (stamp if stamp > 0.0 else now) - self.ref_t0
        times = np.array([t_base + pt.time_from_start.sec + 1e-9 * pt.time_from_start.nanosec
                          for pt in msg.points])
        pos = np.array([np.asarray(pt.positions, float)[idx] for pt in msg.points])
        vel = None
        if all(len(pt.velocities) == len(msg.joint_names) for pt in msg.points):
            vel = np.array([np.asarray(pt.velocities, float)[idx] for pt in msg.points])
        if not np.all(np.isfinite(pos)) or (vel is not None and not np.all(np.isfinite(vel))):
            self.get_logger().warning("/reference: non-finite values, ignored")
            return
        t_now = now - self.ref_t0
        cur = self.last_ref if self.last_ref is not None else RefSample(self.q, np.zeros_like(self.q),
                                                                        np.zeros_like(self.q))
        keep = times > t_now + 1e-6
        if np.any(~keep):
            times, pos = times[keep], pos[keep]
            vel = None if vel is None else vel[keep]
        if times.size == 0:
            self.ref = SetPoint(np.asarray(msg.points[-1].positions, float)[idx])
            return
        times = np.concatenate([[t_now], times])
        pos = np.vstack([cur.q, pos])
        if vel is not None:
            vel = np.vstack([cur.qd, vel])
        try:
            self.ref = SampledTrajectory(times, pos, vel)
        except ValueError as exc:
            self.get_logger().warning(f"/reference: {exc}")

    def _on_ref_state(self, msg: JointState) -> None:
        if self.law is None:
            return
        q, qd = conv.joint_state_to_q(msg, self.names)
        if not np.all(np.isfinite(q)):
            self.get_logger().warning("/reference: JointState lacks joints or has NaN, ignored")
            return
        self.ref = HeldSample(q, np.where(np.isfinite(qd), qd, 0.0))
        if self.ref_t0 is None:
            self.ref_t0 = self._now()

    def _do_reset(self, what: str) -> None:
        if what in ("", "fault", "all") and self.safety is not None:
            self.safety.reset()
            self.have_state = False
            self.ref_t0 = None
            self.ref = None
            self.vel.reset()
            self.get_logger().info("fault cleared; waiting for a fresh state")
        if what in ("estimates", "all") and self.law is not None:
            self.law.reset()
            self.get_logger().info("estimates reset")

    def _on_reset(self, msg: String) -> None:
        what = msg.data.strip().lower()
        if what not in ("", "fault", "estimates", "all"):
            self.get_logger().warning(f"/pbac/reset: got {msg.data!r}, expected '', fault, estimates or all")
            return
        self._do_reset(what)

    def _on_params(self, params: list[Any]) -> SetParametersResult:
        for prm in params:
            if prm.name == "reset":
                if prm.value is True:
                    self._do_reset("fault")
                continue
            return SetParametersResult(successful=False, reason=f"{prm.name} is read-only")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ the loop
    def _tick(self) -> None:
        n_u = self.model.n_bellows if self.model is not None else 0
        if self.law is None or self.safety is None or not self.context.ok():
            return
        mono = time.monotonic()
        if self._last_mono is not None:
            self.periods.append(mono - self._last_mono)
        self._last_mono = mono
        now = self._now()
        dt = 0.0 if self.last_tick is None else min(max(now - self.last_tick, 0.0), 5.0 / self.p.rate_hz)
        self.last_tick = now
        status = self.safety.check(now)
        u = np.zeros(n_u)
        if status.ok and self.have_state and self.q is not None and self.qd is not None:
            if self.ref_t0 is None:
                self.ref_t0 = now
                if self.ref is None:
                    self.ref = self._builtin_reference(self.q.copy())
            t = now - self.ref_t0
            try:
                ref = self.ref.sample(t)
                c0 = time.perf_counter()
                out = self.law.step(t, self.q, self.qd, ref, dt)
                self.law_times.append(time.perf_counter() - c0)
                self.last_out, self.last_ref = out, ref
                u = self.safety.filter(status, out.u)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
                self.safety.trip(f"control law failed: {exc}")
                u = np.zeros(n_u)
        msg = Float64MultiArray()
        conv.fill_pressure_command(msg, u)
        self.pub_cmd.publish(msg)
        if self.safety.fault and self.safety.fault != self.reported_fault:
            self.get_logger().error(f"FAULT (zero pressure until /pbac/reset): {self.safety.fault}")
        self.reported_fault = self.safety.fault
        self.ticks += 1
        if self.ticks % self.p.monitor_every == 0:
            self._publish_monitor(now)

    def _publish_monitor(self, now: float) -> None:
        t_ns = int(now * 1e9)
        out, ref = self.last_out, self.last_ref
        if out is not None and ref is not None:
            msg = Float64MultiArray()
            names = self.law.param_names()
            msg.layout.dim = [MultiArrayDimension(label=n, size=1, stride=1) for n in names]
            msg.data = [float(v) for v in out.theta]
            self.pub_par.publish(msg)
            e = JointState()
            conv.fill_joint_state(e, self.names, out.e, out.e_dot, t_ns=t_ns, frame_id="")
            e.effort = [float(v) for v in out.tau]
            self.pub_err.publish(e)
            r = JointState()
            conv.fill_joint_state(r, self.names, ref.q, ref.qd, t_ns=t_ns, frame_id="")
            r.effort = [float(v) for v in ref.qdd]
            self.pub_ref.publish(r)
        st = DiagnosticStatus()
        st.name = "pbac"
        st.hardware_id = self.model.description.name if self.model is not None else ""
        fault = self.safety.fault if self.safety is not None else ""
        if fault:
            st.level, st.message = DiagnosticStatus.ERROR, fault
        elif not self.have_state:
            st.level, st.message = DiagnosticStatus.WARN, "waiting for /joint_states"
        elif out is not None and out.saturated:
            st.level, st.message = DiagnosticStatus.WARN, "pressure saturated (adaptation frozen)"
        else:
            st.level, st.message = DiagnosticStatus.OK, "tracking"
        st.values = [KeyValue(key="law", value=self.p.law), KeyValue(key="fault", value=fault)]
        if out is not None:
            st.values.append(KeyValue(key="error_norm", value=f"{float(np.linalg.norm(out.e)):.6g}"))
        if len(self.periods) > 10:
            per = np.array(self.periods)
            nominal = 1.0 / self.p.rate_hz
            st.values += [
                KeyValue(key="rate_hz", value=f"{1.0 / float(np.mean(per)):.2f}"),
                KeyValue(key="period_p99_ms", value=f"{1e3 * float(np.percentile(per, 99)):.3f}"),
                KeyValue(key="jitter_p99_ms",
                         value=f"{1e3 * float(np.percentile(np.abs(per - nominal), 99)):.3f}"),
                KeyValue(key="ticks", value=str(self.ticks)),
            ]
        if self.law_times:
            st.values.append(KeyValue(key="law_us_mean", value=f"{1e6 * float(np.mean(self.law_times)):.1f}"))
        d = DiagnosticArray()
        conv.fill_header(d.header, t_ns)
        d.status = [st]
        self.pub_status.publish(d)

    def shutdown_safe(self) -> None:
        """Publish zero pressure once (best effort, the context may already be down)."""
        if self.model is None:
            return
        try:
            msg = Float64MultiArray()
            conv.fill_pressure_command(msg, np.zeros(self.model.n_bellows))
            self.pub_cmd.publish(msg)
        except Exception:  # noqa: BLE001 - shutting down: the context may be invalid
            pass
