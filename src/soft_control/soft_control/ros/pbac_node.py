"""Executable ``pbac``: passivity-based adaptive controller (or a baseline) as a ROS 2 node.

Names are node-relative, so a namespace moves a whole robot (``-r __ns:=/robot1``); in the root
namespace they are the contract's. Subscribes ``joint_states`` (contract names; velocity
optional, else a filtered difference), ``reference`` (``trajectory_msgs/JointTrajectory``, or
``sensor_msgs/JointState`` with ``reference_type:=joint_state``) and ``robot_description``
(transient local, used when ``model_file`` is empty). Publishes, from a timer at ``rate_hz`` on
the node's clock: ``pressure/command`` (``std_msgs/Float64MultiArray`` [Pa]); every
``monitor_every`` ticks ``~/parameters`` (``Float64MultiArray``, one layout dim per parameter,
label = parameter name), ``~/error`` (``JointState``: position e = q - q_d, velocity e_dot,
effort tau), ``~/reference`` (``JointState``: q_d, qd_d, effort qdd_d), ``~/status`` and
``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``; also at once on every change of the
safety mode). Service ``~/reset`` (``std_srvs/srv/Trigger``) clears a latched fault; the topic
``~/reset`` (``std_msgs/String``: ``""``/``fault``, ``estimates``, ``all``) and the writable
parameter ``reset`` do too. See docs/control.md.

Safety (``soft_control.core.safety``, all times on the node's clock, so ``use_sim_time`` and
replays at ``--rate 2`` behave): no valid state for ``state_timeout`` -> zero pressure at once
(a short gap: control resumes, re-blended from the measured state, when the state returns); for
``latch_after`` -> a latched fault. A NaN state sample is dropped; a failing law latches.
Model files are loaded and validated by ``soft_model.tools.modelfile``, as the plant does.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from soft_control.core.pbac import RefSample
from soft_control.core.reference import Blend, Circle361, SampledTrajectory, SetPoint, core_tip_circle
from soft_control.core.safety import FAULT, GAP, SafetyMonitor, SafetyStatus, VelocityEstimator
from soft_model import conversions as conv
from soft_model.ros.node_main import ExitOn, run_node, set_realtime
from soft_model.ros.params import declare_and_read, describe, param, resolve_file

USAGE = """usage: pbac [--ros-args -p law:=pbac|pd_gravity|computed_torque -p model_file:=MODEL.yaml ...]

Passivity-based adaptive controller of a pneumatic soft manipulator (seed eq. 3.53-3.55).
Topics (node-relative): joint_states, reference, robot_description -> pressure/command,
~/parameters, ~/error, ~/reference, ~/status, /diagnostics; reset a latched fault: service ~/reset
(std_srvs/srv/Trigger), topic ~/reset (std_msgs/String) or -p reset:=true.
Example config: config/pbac.yaml (section pbac: ros__parameters:). Parameters:
"""


@dataclass(frozen=True)
class PbacParams:
    """Parameters of the ``pbac`` node (declared with descriptors)."""

    law: str = param("pbac", "control law", choices=("pbac", "pd_gravity", "computed_torque"))
    rate_hz: float = param(250.0, "controller timer rate", unit="Hz", range=(10.0, 2000.0))
    rt_priority: int = param(0, "run the controller process with SCHED_FIFO at this priority (0: normal; "
                             "needs CAP_SYS_NICE or an rtprio limit)", range=(0, 99))
    model_file: str = param(
        "", "model file YAML (robot + effects); empty: /robot_description + baseline guesses")
    adapt: tuple[str, ...] = param(("stiffness", "payload"), "estimated parameters: groups or full names")
    Lambda: tuple[float, ...] = param((3.0, 3.0, 3.0), "Lambda per joint of a link (or nq values)",
                                      unit="1/s", range=(0.0, 1e4))
    kp: tuple[float, ...] = param((0.5, 5e-5, 5e-5), "K_p per joint of a link (or nq values)",
                                  unit="J | N m^3", range=(0.0, 1e6))
    kd: tuple[float, ...] = param((0.0, 1e-5, 1e-5), "K_d per joint of a link (or nq values)",
                                  unit="J s | N m^3 s", range=(0.0, 1e6))
    kpi: tuple[float, ...] = param((-1.0,), "adaptation rate per parameter; [-1]: kpi_relative * theta0^2",
                                   unit="theta^2/W")
    kpi_relative: float = param(10.0, "automatic adaptation rate K_pi,i = kpi_relative * theta0_i^2",
                                unit="1/W", range=(0.0, 1e12))
    ct_omega: float = param(10.0, "computed torque: natural frequency", unit="rad/s", range=(0.01, 1e4))
    ct_zeta: float = param(1.0, "computed torque: damping ratio", range=(0.01, 100.0))
    u_min: float = param(-60e3, "lowest gauge pressure command", unit="Pa", range=(-101325.0, 1e6))
    u_max: float = param(100e3, "highest gauge pressure command", unit="Pa", range=(-101325.0, 1e6))
    compensation: str = param("desired", "model terms at the measured state (seed) or at the reference",
                              choices=("state", "desired"))
    composite_gain: float = param(
        0.0, "composite / concurrent-learning adaptation gain k_c (0: the seed's gradient law, eq. 3.55)",
        unit="J/(Pa^2 s^2)", range=(0.0, 1e6))
    composite_size: int = param(40, "slots of the concurrent-learning history stack", range=(1, 1000))
    composite_window: int = param(
        12, "control periods averaged per stack point (noisy measured velocities: 10-20)", range=(1, 10000))
    freeze_when_saturated: bool = param(True, "anti-windup: no adaptation while a pressure is clipped")
    state_timeout: float = param(0.1, "zero pressure when no valid state for this long (a short gap: "
                                 "control resumes when the state returns)", unit="s", range=(1e-3, 10.0))
    latch_after: float = param(1.0, "a state gap longer than this latches a fault (zero pressure until "
                               "~/reset)", unit="s", range=(2e-3, 60.0))
    velocity_cutoff_hz: float = param(20.0, "low-pass of the differentiated position (no velocity in state)",
                                      unit="Hz", range=(0.1, 1000.0))
    reference: str = param("setpoint", "built-in reference until a /reference message arrives",
                           choices=("setpoint", "circle_3_61", "tip_circle", "topic"))
    reference_type: str = param("trajectory", "message type on /reference",
                                choices=("trajectory", "joint_state"))
    setpoint: tuple[float, ...] = param((0.0, 0.0, 0.0), "set-point per link (or nq values)",
                                        unit="- | 1/m")
    eps0: float = param(0.01, "eq. 3.61 mean elongation", range=(-0.5, 1.0))
    eps_amp: float = param(0.01, "eq. 3.61 elongation amplitude", range=(0.0, 1.0))
    kappa_amp: float = param(30.0, "eq. 3.61 curvature amplitude", unit="1/m", range=(0.0, 1e3))
    omega: float = param(1.0, "angular frequency of the circles", unit="rad/s", range=(0.0, 100.0))
    tip_center: tuple[float, ...] = param((0.0, 0.0, 0.06), "tip circle centre in soft_base", unit="m")
    tip_radius: float = param(0.01, "tip circle radius", unit="m", range=(0.0, 1.0))
    ramp_time: float = param(2.0, "smooth blend from the measured state into the reference", unit="s",
                             range=(0.0, 100.0))
    monitor_every: int = param(5, "publish estimates, error, status every n controller ticks",
                               range=(1, 10000))
    reset: bool = param(False, "set true to clear a latched fault (writable; or the ~/reset Trigger service)",
                        read_only=False)


def _per_joint(values: tuple[float, ...], nq: int, what: str) -> np.ndarray:
    """Expand 3 values per link (or nq values) to (nq,)."""
    v = np.asarray(values, dtype=float)
    if v.size == nq:
        return v
    if v.size == 3 and nq % 3 == 0:
        return np.tile(v, nq // 3)
    if v.size == 1:
        return np.full(nq, float(v[0]))
    raise ValueError(f"parameter {what}: got {v.size} values, expected 1, 3 (per link) or {nq}")


def load_controller_model(model_file: str) -> Any:
    """The ``SoftModel`` of a model file, read and validated by ``soft_model.tools.modelfile``.

    The same loader as the plant's (``load_model_file``): a file the plant refuses is refused here
    with the same one-line ValueError. Relative paths: working directory, then ``share/soft_model``.
    """
    from soft_model.tools.modelfile import load_model_file

    return load_model_file(resolve_file(model_file)).build()


def model_from_description(text: str) -> Any:
    """A ``SoftModel`` from the ``robot_description`` YAML: the baseline effects with their initial
    guesses (CONTRACT section 5), validated by ``soft_model.tools.modelfile``."""
    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.tools.modelfile import description_from_yaml, make_model_file

    desc = description_from_yaml(text, "robot_description")
    return make_model_file(desc, {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE}).build()


def build_controller(model: Any, p: PbacParams) -> Any:
    """The law of ``p.law`` on ``model`` with the node's gains."""
    from soft_control.core.baselines import ComputedTorque, CTGains, PDGains, PDGravity
    from soft_control.core.core_model import CoreControlModel
    from soft_control.core.pbac import PBAC, CompositeSettings, PBACGains, PressureLimits

    adapt = tuple(a for a in p.adapt if a)
    cm = CoreControlModel(model, adapt if p.law == "pbac" else ())  # baselines estimate nothing
    nq = cm.nq
    limits = PressureLimits.uniform(cm.n_u, p.u_min, p.u_max)
    if p.law == "pd_gravity":
        return PDGravity(cm, PDGains(_per_joint(p.kp, nq, "kp"), _per_joint(p.kd, nq, "kd")), limits)
    if p.law == "computed_torque":
        return ComputedTorque(cm, CTGains(np.full(nq, p.ct_omega), np.full(nq, p.ct_zeta)), limits)
    th0 = cm.theta_nominal()
    if len(p.kpi) == 1 and p.kpi[0] < 0:
        kpi = p.kpi_relative * th0**2
    else:
        kpi = np.asarray(p.kpi, dtype=float)
        if kpi.size != th0.size:
            raise ValueError(
                f"parameter kpi: got {kpi.size} values, expected {th0.size} ({cm.param_names()})")
    gains = PBACGains(_per_joint(p.Lambda, nq, "Lambda"), _per_joint(p.kp, nq, "kp"),
                      _per_joint(p.kd, nq, "kd"), kpi)
    return PBAC(cm, gains, limits, freeze_when_saturated=p.freeze_when_saturated,
                compensation=p.compensation,
                composite=CompositeSettings(gain=p.composite_gain, size=p.composite_size,
                                            window=p.composite_window))


class HeldSample:
    """A reference sample held until the next message (sensor_msgs/JointState on /reference)."""

    def __init__(self, q: np.ndarray, qd: np.ndarray) -> None:
        self.s = RefSample(q, qd, np.zeros_like(q))

    def sample(self, t: float) -> RefSample:
        """The held sample."""
        return self.s


class PbacNode(Node):
    """Controller node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("pbac")
        self.p: PbacParams = declare_and_read(self, PbacParams)
        if self.p.latch_after <= self.p.state_timeout:
            raise ValueError(f"parameters state_timeout, latch_after: got {self.p.state_timeout}, "
                             f"{self.p.latch_after}, expected state_timeout < latch_after")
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

        self.mode = ""
        self.last_gap = 0.0
        self.last_status: SafetyStatus | None = None
        self.base_ref: Any = None  # the built-in reference (re-blended after a state gap)
        self.pub_cmd = self.create_publisher(Float64MultiArray, "pressure/command", 10)
        self.pub_par = self.create_publisher(Float64MultiArray, "~/parameters", 10)
        self.pub_err = self.create_publisher(JointState, "~/error", 10)
        self.pub_ref = self.create_publisher(JointState, "~/reference", 10)
        self.pub_status = self.create_publisher(DiagnosticArray, "~/status", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        state_qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, "joint_states", self._on_state, state_qos)
        if self.p.reference_type == "trajectory":
            self.create_subscription(JointTrajectory, "reference", self._on_trajectory, 10)
        else:
            self.create_subscription(JointState, "reference", self._on_ref_state, 10)
        self.create_subscription(String, "~/reset", self._on_reset, 10)
        self.create_service(Trigger, "~/reset", self._on_reset_service)
        self.add_on_set_parameters_callback(self._on_params)
        if self.p.model_file:
            self._set_model(load_controller_model(self.p.model_file))
        else:
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                 reliability=ReliabilityPolicy.RELIABLE)
            self.create_subscription(String, "robot_description", self._on_description, latched)
            self.get_logger().info("waiting for robot_description (no model_file given)")
        set_realtime(self.get_logger(), self.p.rt_priority)
        self.timer = self.create_timer(1.0 / self.p.rate_hz, self._tick)

    # ------------------------------------------------------------------ setup
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _set_model(self, model: Any) -> None:
        self.model = model
        self.law = build_controller(model, self.p)
        self.names = model.description.joint_names()
        self.safety = SafetyMonitor(model.n_bellows, self.p.state_timeout, self.p.latch_after)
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
            self._set_model(model_from_description(conv.string_data(msg)))
        except ValueError as exc:
            self.get_logger().error(f"robot_description: {exc}")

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
        self.base_ref = base
        return Blend(base, q_now, p.ramp_time, 0.0)

    # ------------------------------------------------------------------ callbacks
    def _drop_state(self, why: str) -> None:
        """A state sample that cannot be used: counted, warned (throttled); the gap clock runs on."""
        if self.safety is not None:
            self.safety.dropped += 1
        self.get_logger().warning(f"joint_states: {why}: sample dropped", throttle_duration_sec=2.0)

    def _on_state(self, msg: JointState) -> None:
        if self.safety is None:
            return
        now = self._now()
        try:
            names, pos, vel = conv.joint_state_to_arrays(msg)
            idx = conv.joint_index(names, self.names)
        except ValueError as exc:
            self._drop_state(f"malformed ({exc})")
            return
        have = idx >= 0
        if not np.any(have):
            self._drop_state(f"none of the joints {self.names} in {list(names)} (a model for another robot?)")
            return
        q_new = pos[idx[have]]
        qd_new = None if vel is None else vel[idx[have]]
        if not np.all(np.isfinite(q_new)) or (qd_new is not None and not np.all(np.isfinite(qd_new))):
            self._drop_state("non-finite value (NaN or inf)")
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

    def _on_reset_service(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        """``~/reset`` (Trigger): clear a latched fault; control resumes with the next valid state."""
        fault = self.safety.fault if self.safety is not None else ""
        self._do_reset("fault")
        resp.success = self.safety is not None
        resp.message = (f"cleared: {fault}; waiting for a fresh state" if fault else "no fault latched")
        if self.safety is None:
            resp.message = "no model yet (waiting for robot_description)"
        return resp

    def _on_reset(self, msg: String) -> None:
        what = msg.data.strip().lower()
        if what not in ("", "fault", "estimates", "all"):
            self.get_logger().warning(f"~/reset: got {msg.data!r}, expected '', fault, estimates or all")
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
    def _on_mode(self, status: SafetyStatus, now: float) -> None:
        """Log and publish a change of the safety mode (and the end of a gap) at once."""
        if status.recovered > 0.0:
            self.last_gap = status.recovered
            if self.base_ref is not None and self.q is not None and self.ref_t0 is not None:
                # re-blend the built-in reference from where the robot is now (no jump after the gap)
                self.ref = Blend(self.base_ref, self.q.copy(), self.p.ramp_time, now - self.ref_t0)
            self.get_logger().info(status.message)
        elif status.mode == self.mode:
            return
        elif status.mode == GAP:
            self.vel.reset()
            self.get_logger().warning(status.message)
        elif status.mode == FAULT:
            self.get_logger().error(status.message)
        self.mode = status.mode
        self._publish_status(now, status)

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
        self.last_status = status
        self._on_mode(status, now)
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
            if self.safety.fault:
                self._on_mode(self.safety.check(now), now)
        msg = Float64MultiArray()
        conv.fill_pressure_command(msg, u)
        self.pub_cmd.publish(msg)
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
        self._publish_status(now, self.last_status, out)

    def _status(self, status: SafetyStatus | None, out: Any) -> DiagnosticStatus:
        """The controller's DiagnosticStatus: level and message from the safety mode, then the figures."""
        st = DiagnosticStatus()
        st.name = self.get_fully_qualified_name()
        st.hardware_id = self.model.description.name if self.model is not None else ""
        mode = status.mode if status is not None else "waiting"
        if status is None or mode == "waiting":
            st.level, st.message = DiagnosticStatus.WARN, "waiting for joint_states"
        elif mode == FAULT:
            st.level, st.message = DiagnosticStatus.ERROR, status.message
        elif mode == GAP:
            st.level, st.message = DiagnosticStatus.WARN, status.message
        elif out is not None and out.saturated:
            st.level, st.message = DiagnosticStatus.WARN, "pressure saturated (adaptation frozen)"
        else:
            st.level, st.message = DiagnosticStatus.OK, status.message or "tracking"
        sm = self.safety
        st.values = [
            KeyValue(key="law", value=self.p.law),
            KeyValue(key="mode", value=mode),
            KeyValue(key="fault", value=sm.fault if sm is not None else ""),
            KeyValue(key="state_age_s", value=f"{status.gap:.4f}" if status is not None else ""),
            KeyValue(key="gaps", value=str(sm.gaps if sm is not None else 0)),
            KeyValue(key="last_gap_s", value=f"{self.last_gap:.4f}"),
            KeyValue(key="dropped_states", value=str(sm.dropped if sm is not None else 0)),
        ]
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
        return st

    def _publish_status(self, now: float, status: SafetyStatus | None, out: Any = None) -> None:
        """``~/status`` and ``/diagnostics`` (one DiagnosticArray)."""
        d = DiagnosticArray()
        conv.fill_header(d.header, int(now * 1e9))
        d.status = [self._status(status, out if out is not None else self.last_out)]
        self.pub_status.publish(d)
        self.pub_diag.publish(d)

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


def main(argv: list[str] | None = None) -> int:
    """Entry point: prints usage on --help (before rclpy.init), else spins the node.

    ``argv`` includes the program name (default ``sys.argv``); ``-h`` / ``--help`` is honoured
    anywhere after it. A ``ValueError`` or an unreadable model file (at start or while spinning)
    exits 2 with one line; zero pressure is published on every exit after the node started.
    """
    args = list(sys.argv if argv is None else argv)
    return run_node(
        "pbac",
        PbacNode,
        lambda: USAGE + describe(PbacParams),
        args[1:],
        cleanup=lambda node: node.shutdown_safe(),
        errors=(ExitOn((ValueError, OSError), 2, during_spin=True),),
        help_anywhere=True,
        prog=args[0] if args else None,
    )


if __name__ == "__main__":
    sys.exit(main())
