"""Node ``plant``: the simulated soft manipulator, standing in for the regulators and the IMU.

Physics: the model file (``model_file``: robot description + any effects) integrated by the
implicit trapezoid (seed eq. 3.66-3.70) at ``rate_hz`` (default 500 Hz). ``time_mode``:

- ``realtime``: a wall timer at ``publish_rate_hz`` advances the simulation to the wall clock
  (several internal steps per tick);
- ``fast``: as fast as possible; the plant publishes ``/clock`` (run the other nodes with
  ``use_sim_time:=true``).

Regulator emulation (what ``pressure_regulators`` does): ``/pressure/command``
(std_msgs/Float64MultiArray [Pa]) is validated (NaN/inf or wrong length: rejected with an error
log, the last valid command kept), clamped to [``pressure_min``, ``pressure_max``] (throttled
warning), quantized to ``pressure_quantization``, and followed by a first-order lag
(``regulator_time_constant``); no valid command for ``command_timeout`` s vents every channel to 0 Pa.

Publishes: ``/bellow<k>/pressure`` (FluidPressure, at ``publish_rate_hz`` >= 100 Hz), ``/imu/data_raw``
and ``/imu/data`` (tip IMU, frame ``imu_frame_id``), ``/sim/joint_states`` (ground truth q, qd),
``/robot_description`` (String, transient local), ``/robot_markers`` (MarkerArray of the backbone),
optionally ``/joint_states`` (measured: the model's measurement effects + noise), ``/sim/imu``
(noise-free IMU, for the hardware-in-the-loop graph) and whatever the sensor plug-ins publish
(``sensors``: ``module:Class`` strings, constructed as ``Cls(node, model, params)`` with
``params = sensor_params[<module:Class>]`` from the YAML string ``sensor_params``, then called as
``update(t_ns, q, qd, pressures)`` at their ``rate_hz``).

Hardware-in-the-loop: with ``input_topic`` set (e.g. ``/pressure_regulators/sim_pressures`` from the
fake regulators' ``regulators_truth`` hook) the plant applies those pressures directly and, with
``publish_hardware_topics:=false``, leaves ``/bellow<k>/pressure`` and ``/imu/*`` to the drivers.
"""

from __future__ import annotations

import importlib
import math
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from soft_model.core.lie import exp_so3
from soft_model.ros import names
from soft_model.ros.node_main import MODEL_ERRORS, run_node, set_realtime
from soft_model.ros.params import (
    ParameterError,
    declare_and_read,
    describe,
    load_node_model,
    param,
)

USAGE_HEAD = """usage: plant [-h] [--ros-args -p NAME:=VALUE ... | --params-file FILE]

Simulated soft manipulator (see docs/ros_graph.md). Parameters:
"""


@dataclass(frozen=True)
class PlantParams:
    """Parameters of the ``plant`` node (read once at start)."""

    model_file: str = param("", "model file (robot description + effects) to simulate")
    rate_hz: float = param(
        500.0, "internal integration rate of the trapezoid", unit="Hz", range=(50.0, 20000.0)
    )
    spatial_steps: int = param(
        60, "spatial steps of the body's sweep (SpatialSettings.n_s; fewer: faster)", range=(1, 2000)
    )
    time_mode: str = param(
        "realtime",
        "realtime: follow the wall clock; fast: as fast as possible, publish /clock",
        choices=("realtime", "fast"),
    )
    publish_rate_hz: float = param(
        200.0, "rate of /bellow<k>/pressure (and of the realtime timer)", unit="Hz", range=(100.0, 2000.0)
    )
    imu_rate_hz: float = param(200.0, "rate of /imu/data_raw and /imu/data", unit="Hz", range=(0.0, 2000.0))
    sim_joint_states_rate_hz: float = param(
        100.0, "rate of /sim/joint_states (ground truth)", unit="Hz", range=(0.0, 2000.0)
    )
    joint_states_rate_hz: float = param(
        100.0, "rate of the measured /joint_states (if publish_joint_states)", unit="Hz", range=(1.0, 2000.0)
    )
    markers_rate_hz: float = param(20.0, "rate of /robot_markers", unit="Hz", range=(0.0, 200.0))
    publish_joint_states: bool = param(
        False, "publish measured /joint_states (for graphs without the estimator)"
    )
    publish_hardware_topics: bool = param(True, "publish /bellow<k>/pressure and /imu/* (false: drivers do)")
    input_topic: str = param(
        "",
        "HIL: apply pressures [Pa] from this Float64MultiArray topic instead of "
        "emulating the regulators from /pressure/command",
    )
    regulator_time_constant: float = param(
        0.05, "first-order time constant of the regulators", unit="s", range=(0.0, 10.0)
    )
    pressure_min: float = param(-100_000.0, "lowest set-point; lower commands are clamped", unit="Pa")
    pressure_max: float = param(100_000.0, "highest set-point; higher commands are clamped", unit="Pa")
    pressure_quantization: float = param(
        50.0, "quantization step of set-points and readings (0: none)", unit="Pa", range=(0.0, 10_000.0)
    )
    pressure_noise: float = param(100.0, "std of the measured pressure noise", unit="Pa", range=(0.0, 1e5))
    command_timeout: float = param(
        0.2, "no valid command for this long vents every channel to 0 Pa", unit="s", range=(0.01, 60.0)
    )
    imu_frame_id: str = param("soft_tip", "frame of the IMU messages (the tip frame)")
    gyro_noise: float = param(0.002, "std of the gyro noise", unit="rad/s", range=(0.0, 10.0))
    accel_noise: float = param(0.02, "std of the accelerometer noise", unit="m/s^2", range=(0.0, 100.0))
    orientation_noise: float = param(
        0.005, "std of the /imu/data orientation noise (rotation angle)", unit="rad", range=(0.0, 1.0)
    )
    joint_noise_elongation: float = param(
        0.0005, "std of the measured elongation noise", unit="-", range=(0.0, 1.0)
    )
    joint_noise_curvature: float = param(
        0.05, "std of the measured curvature noise", unit="1/m", range=(0.0, 100.0)
    )
    q0: tuple[float, ...] = param((), "initial configuration (all joints, link by link; empty: straight)")
    sensors: tuple[str, ...] = param((), "sensor plug-ins as module:Class strings")
    sensor_params: str = param("{}", "YAML mapping module:Class -> parameters dict of that plug-in")
    jacobian_every: int = param(
        5, "rebuild the trapezoid's Newton matrix every this many steps", range=(1, 1000)
    )
    max_lag: float = param(
        0.05,
        "realtime: largest lag behind the wall clock before the sim clock slips",
        unit="s",
        range=(0.0, 10.0),
    )
    max_steps_per_tick: int = param(
        200, "realtime: at most this many internal steps per timer tick", range=(1, 100000)
    )
    seed: int = param(0, "seed of the noise generators", range=(0, 2**31 - 1))
    rt_priority: int = param(
        0,
        "realtime mode: run the simulation thread with SCHED_FIFO at this priority (0: normal)",
        range=(0, 99),
    )


# ---------------------------------------------------------------------------------------------- physics


def plant_stepper(model: Any, h: float, jacobian_every: int = 5) -> Any:
    """The core's ``TrapezoidStepper`` with the nodes' tolerances (rtol 1e-7, atol 1e-9, 8 iterations).

    Args:
        model: the SoftModel. h: step [s]. jacobian_every: rebuild the Newton matrix every this
        many steps. Call ``reset(t, x0, u0)`` before stepping with ``step(u)``.
    """
    from soft_model.core.integrate import TimeSettings, TrapezoidStepper

    settings = TimeSettings(
        f_s=1.0 / h, rtol=1e-7, atol=1e-9, max_newton=8, jacobian_every=int(jacobian_every)
    )
    return TrapezoidStepper(model, settings)


class RegulatorEmulator:
    """Proportional regulators as the plant sees them: limits, quantization, first-order lag, watchdog.

    Args:
        n: channels. tau: time constant [s]. p_min, p_max: limits [Pa]. quant: step [Pa] (0: none).
        timeout: watchdog [s] (no valid command -> set-points 0 Pa).
    """

    def __init__(self, n: int, tau: float, p_min: float, p_max: float, quant: float, timeout: float) -> None:
        self.n, self.tau, self.p_min, self.p_max, self.quant, self.timeout = (
            n,
            tau,
            p_min,
            p_max,
            quant,
            timeout,
        )
        self.setpoint = np.zeros(n)
        self.output = np.zeros(n)
        self.last_valid_t: float | None = None
        self.vented = True

    def _q(self, p: np.ndarray) -> np.ndarray:
        return np.round(p / self.quant) * self.quant if self.quant > 0 else p

    def command(self, p: np.ndarray, t: float) -> bool:
        """Accept a validated command (n,) [Pa] at time t [s]; returns True if it had to be clamped."""
        clamped = np.clip(p, self.p_min, self.p_max)
        self.setpoint = self._q(clamped)
        self.last_valid_t = t
        self.vented = False
        return bool(np.any(clamped != p))

    def watchdog(self, t: float) -> bool:
        """Vent if the last valid command is older than the timeout; returns True when it just vented."""
        if not self.vented and (self.last_valid_t is None or t - self.last_valid_t > self.timeout):
            self.setpoint = np.zeros(self.n)
            self.vented = True
            return True
        return False

    def advance(self, dt: float) -> np.ndarray:
        """Advance the lag by dt [s] (exact discretisation); returns the output pressures [Pa]."""
        if self.tau <= 0:
            self.output = self.setpoint.copy()
        else:
            a = math.exp(-dt / self.tau)
            self.output = self.setpoint + (self.output - self.setpoint) * a
        return self.output

    def measured(self, rng: np.random.Generator, noise: float) -> np.ndarray:
        """Readings: output + noise, quantized [Pa]."""
        return self._q(self.output + (rng.normal(0.0, noise, self.n) if noise > 0 else 0.0))


def imu_kinematics(
    body: Any, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, gravity: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ideal tip IMU: (R (3, 3) tip frame in soft_base, omega [rad/s] (3,), specific force [m/s^2] (3,)).

    Body twist eta = J qd = (omega, v); its rate eta_dot = J qdd + Jd qd. The acceleration of the
    tip origin in the tip frame is v_dot + omega x v; the accelerometer measures that minus gravity
    (``gravity`` in soft_base, rotated into the tip frame).
    """
    from soft_model.core.kinematics import jacobian, jacobian_dot, pose

    L = body.total_length
    g = pose(body, q, L)
    J = jacobian(body, q, L)
    Jd = jacobian_dot(body, q, qd, L)
    eta = J @ qd
    etad = J @ qdd + Jd @ qd
    omega, v = eta[:3], eta[3:]
    acc = etad[3:] + np.cross(omega, v)
    R = g[:3, :3]
    return R, omega, acc - R.T @ gravity


# ---------------------------------------------------------------------------------------------- node


def _make_node_class() -> type:
    """The Node subclass (built lazily so that ``--help`` needs no rclpy)."""
    from geometry_msgs.msg import Point
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Imu, JointState
    from std_msgs.msg import Float64MultiArray, String
    from visualization_msgs.msg import Marker, MarkerArray

    from soft_model import conversions as cv
    from soft_model.core.model import output as model_output
    from soft_model.tools.modelfile import description_to_yaml

    class PlantNode(Node):
        """The simulated plant; see the module docstring."""

        def __init__(self) -> None:
            super().__init__("plant")
            p = declare_and_read(self, PlantParams)
            self.p = p
            self.model = load_node_model(p.model_file, p.spatial_steps)
            self.desc = self.model.description
            self.body = self.model.body
            self.names = self.desc.joint_names()
            nq, nb = self.model.nq, self.model.n_bellows
            self.nq, self.nb = nq, nb
            q0 = np.zeros(nq) if not p.q0 else np.asarray(p.q0, float)
            if q0.size != nq:
                raise ParameterError(f"parameter q0: got {q0.size} values, expected {nq} (all joints)")
            self.h = 1.0 / p.rate_hz
            self.stepper = plant_stepper(self.model, self.h, p.jacobian_every)
            self.stepper.reset(0.0, self.model.initial_state(q0), np.zeros(nb))
            self.reg = RegulatorEmulator(
                nb,
                p.regulator_time_constant,
                p.pressure_min,
                p.pressure_max,
                p.pressure_quantization,
                p.command_timeout,
            )
            self.u = np.zeros(nb)
            self.rng = np.random.default_rng(p.seed)
            self.gravity = self.desc.gravity_vector
            self.t0_ns = time.time_ns()  # sim time 0 <-> this wall time (stamps, /clock)
            self.wall0 = time.monotonic()
            self.next_pub: dict[str, float] = {}
            self.stats_steps = 0
            self.slipped = 0.0
            self.rejected = 0

            # publishers
            self.hw = p.publish_hardware_topics
            if self.hw:
                self.pub_p = [
                    self.create_publisher(FluidPressure, names.bellow_pressure(k + 1), 10) for k in range(nb)
                ]
                self.pub_imu_raw = self.create_publisher(Imu, "imu/data_raw", 10)
                self.pub_imu = self.create_publisher(Imu, "imu/data", 10)
            else:
                self.pub_sim_imu = self.create_publisher(Imu, "sim/imu", 10)
            self.pub_truth = self.create_publisher(JointState, "sim/joint_states", 10)
            self.pub_js = (
                self.create_publisher(JointState, "joint_states", 10) if p.publish_joint_states else None
            )
            self.pub_markers = self.create_publisher(MarkerArray, "robot_markers", 10)
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.pub_desc = self.create_publisher(String, "robot_description", latched)
            self.pub_desc.publish(cv.fill_string(String(), description_to_yaml(self.desc)))
            self.pub_clock = self.create_publisher(Clock, "/clock", 10) if p.time_mode == "fast" else None
            self._msgs = (FluidPressure, Imu, JointState, Marker, MarkerArray, Point, Clock)

            # inputs
            if p.input_topic:
                self.sub = self.create_subscription(Float64MultiArray, p.input_topic, self.on_input, 10)
            else:
                self.sub = self.create_subscription(
                    Float64MultiArray, "pressure/command", self.on_command, 10
                )

            # sensor plug-ins
            try:
                sensor_params = yaml.safe_load(p.sensor_params) or {}
            except yaml.YAMLError as exc:
                raise ParameterError(f"parameter sensor_params: not YAML: {exc}".replace("\n", " ")) from None
            if not isinstance(sensor_params, dict):
                raise ParameterError("parameter sensor_params: expected a YAML mapping module:Class -> dict")
            self.sensors = []
            for spec in (s for s in p.sensors if s):
                mod, _, cls_name = spec.partition(":")
                try:
                    cls = getattr(importlib.import_module(mod), cls_name)
                except (ImportError, AttributeError) as exc:
                    raise ParameterError(f"parameter sensors: cannot load {spec!r}: {exc}") from None
                self.sensors.append(cls(self, self.model, dict(sensor_params.get(spec, {}) or {})))
                self.get_logger().info(f"sensor plug-in {spec} at {self.sensors[-1].rate_hz:g} Hz")

            self._warm_up(q0)
            self.wall0 = time.monotonic()  # after the JIT warm-up: no catch-up burst at start
            if p.time_mode == "realtime":
                self.timer = self.create_timer(1.0 / p.publish_rate_hz, self.on_timer)
                set_realtime(self.get_logger(), p.rt_priority)  # the executor thread only
            self.get_logger().info(
                f"model {p.model_file}: {self.desc.n_links} link(s), effects {', '.join(self.model.names)}; "
                f"{p.rate_hz:g} Hz trapezoid, {p.time_mode}, pressures at {p.publish_rate_hz:g} Hz"
            )

        def _warm_up(self, q0: np.ndarray) -> None:
            """Compile the numba kernels (step, IMU kinematics, backbone) and let every sensor
            plug-in with a ``warm_up(q, qd)`` method run once, before the clock starts."""
            from soft_model.core.kinematics import backbone

            trial = plant_stepper(self.model, self.h, 1)
            trial.reset(0.0, self.model.initial_state(q0), np.zeros(self.nb))
            trial.step(np.zeros(self.nb))
            x = trial.x
            imu_kinematics(self.body, x[: self.nq], x[self.nq : 2 * self.nq], trial.qdd, self.gravity)
            backbone(self.body, x[: self.nq], 30)
            exp_so3(np.full(3, 1e-3))  # orientation noise of the IMU
            for s in self.sensors:
                fn = getattr(s, "warm_up", None)
                if fn is not None:
                    fn(x[: self.nq].copy(), x[self.nq : 2 * self.nq].copy())

        # -- time ------------------------------------------------------------------------------
        @property
        def t(self) -> float:
            """Simulation time [s] since start."""
            return self.stepper.t

        def stamp_ns(self) -> int:
            """Header stamp of the current simulation instant [ns since epoch]."""
            return self.t0_ns + int(round(self.stepper.t * 1e9))

        # -- inputs ----------------------------------------------------------------------------
        def on_command(self, msg: Any) -> None:
            """Validate a /pressure/command and hand it to the regulators."""
            try:
                cmd = cv.pressure_command_to_array(msg, self.nb)
            except cv.CommandError as exc:
                self.rejected += 1
                self.get_logger().error(
                    f"rejected command: {exc}; keeping the last valid set-points", throttle_duration_sec=1.0
                )
                return
            if self.reg.command(cmd, self.t):
                self.get_logger().warning(
                    f"command clamped to [{self.p.pressure_min:g}, {self.p.pressure_max:g}] Pa",
                    throttle_duration_sec=1.0,
                )

        def on_input(self, msg: Any) -> None:
            """HIL: true regulator pressures [Pa] from the fake drivers."""
            try:
                self.u = cv.pressure_command_to_array(msg, self.nb)
            except cv.CommandError as exc:
                self.get_logger().error(f"{self.p.input_topic}: {exc}", throttle_duration_sec=1.0)

        # -- simulation ------------------------------------------------------------------------
        def advance(self, t_target: float, max_steps: int) -> int:
            """Integrate until sim time reaches t_target [s] (at most max_steps steps); publish on the way."""
            n = 0
            while self.stepper.t + 0.5 * self.h <= t_target and n < max_steps:
                if not self.p.input_topic:
                    if self.reg.watchdog(self.t):
                        self.get_logger().warning(
                            f"no valid command for {self.p.command_timeout:g} s: venting all channels to 0 Pa"
                        )
                    self.u = self.reg.advance(self.h)
                self.stepper.step(self.u)
                n += 1
                self.publish_due()
            self.stats_steps += n
            return n

        def _due(self, key: str, rate: float) -> bool:
            if rate <= 0:
                return False
            t = self.stepper.t
            nxt = self.next_pub.get(key, 0.0)
            if t + 1e-9 < nxt:
                return False
            self.next_pub[key] = max(nxt + 1.0 / rate, t - 0.5 / rate)
            return True

        def publish_due(self) -> None:
            """Publish every stream whose period has elapsed at the current sim time."""
            p = self.p
            FluidPressure, Imu, JointState, Marker, MarkerArray, Point, Clock = self._msgs
            t_ns = self.stamp_ns()
            nq = self.nq
            x = self.stepper.x
            q, qd = x[:nq], x[nq : 2 * nq]
            if self._due("clock", p.publish_rate_hz) and self.pub_clock is not None:
                self.pub_clock.publish(cv.fill_clock(Clock(), t_ns))
            if self.hw and self._due("pressure", p.publish_rate_hz):
                meas = self.reg.measured(self.rng, p.pressure_noise) if not p.input_topic else self.u
                var = max(p.pressure_noise**2, p.pressure_quantization**2 / 12.0)
                for k, pub in enumerate(self.pub_p):
                    pub.publish(
                        cv.fill_fluid_pressure(
                            FluidPressure(), float(meas[k]), var, t_ns=t_ns, frame_id=cv.bellow_frame(k + 1)
                        )
                    )
            if self._due("imu", p.imu_rate_hz):
                R, omega, acc = imu_kinematics(self.body, q, qd, self.stepper.qdd, self.gravity)
                if self.hw:
                    gyro = omega + self.rng.normal(0.0, p.gyro_noise, 3)
                    accm = acc + self.rng.normal(0.0, p.accel_noise, 3)
                    kw = dict(
                        gyro_cov=p.gyro_noise**2, acc_cov=p.accel_noise**2, t_ns=t_ns, frame_id=p.imu_frame_id
                    )
                    self.pub_imu_raw.publish(cv.fill_imu(Imu(), None, gyro, accm, **kw))
                    Rn = R @ exp_so3(self.rng.normal(0.0, p.orientation_noise, 3))
                    self.pub_imu.publish(
                        cv.fill_imu(
                            Imu(),
                            cv.matrix_to_quat_xyzw(Rn),
                            gyro,
                            accm,
                            quat_cov=p.orientation_noise**2,
                            **kw,
                        )
                    )
                else:
                    self.pub_sim_imu.publish(
                        cv.fill_imu(
                            Imu(), cv.matrix_to_quat_xyzw(R), omega, acc, t_ns=t_ns, frame_id=p.imu_frame_id
                        )
                    )
            if self._due("truth", p.sim_joint_states_rate_hz):
                self.pub_truth.publish(
                    cv.fill_joint_state(JointState(), self.names, q, qd, t_ns=t_ns, frame_id="soft_base")
                )
            if self.pub_js is not None and self._due("js", p.joint_states_rate_hz):
                y = np.asarray(model_output(self.model, q), float).copy()
                std = np.tile(
                    [p.joint_noise_elongation, p.joint_noise_curvature, p.joint_noise_curvature],
                    self.desc.n_links,
                )
                y = y + self.rng.normal(0.0, 1.0, nq) * std
                self.pub_js.publish(
                    cv.fill_joint_state(JointState(), self.names, y, None, t_ns=t_ns, frame_id="soft_base")
                )
            if self._due("markers", p.markers_rate_hz):
                self.pub_markers.publish(self._markers(q, t_ns))
            for i, s in enumerate(self.sensors):
                if self._due(f"sensor{i}", float(s.rate_hz)):
                    s.update(t_ns, q.copy(), qd.copy(), self.u.copy())

        def _markers(self, q: np.ndarray, t_ns: int) -> Any:
            from soft_model.core.kinematics import backbone

            _F, _I, _J, Marker, MarkerArray, Point, _C = self._msgs
            pts = backbone(self.body, q, 30)
            line = Marker()
            cv.fill_header(line.header, t_ns, "soft_base")
            line.ns, line.id, line.type, line.action = "backbone", 0, Marker.LINE_STRIP, Marker.ADD
            line.scale.x = 2.0 * float(self.desc.links[0].radius)
            line.color.r, line.color.g, line.color.b, line.color.a = 0.2, 0.6, 1.0, 0.8
            line.pose.orientation.w = 1.0
            line.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in pts]
            tip = Marker()
            cv.fill_header(tip.header, t_ns, "soft_base")
            tip.ns, tip.id, tip.type, tip.action = "tip", 1, Marker.SPHERE, Marker.ADD
            tip.pose.position = Point(x=float(pts[-1, 0]), y=float(pts[-1, 1]), z=float(pts[-1, 2]))
            tip.pose.orientation.w = 1.0
            tip.scale.x = tip.scale.y = tip.scale.z = 0.01
            tip.color.r, tip.color.g, tip.color.b, tip.color.a = 1.0, 0.3, 0.2, 1.0
            return MarkerArray(markers=[line, tip])

        def on_timer(self) -> None:
            """Realtime: advance the simulation to the wall clock.

            When the machine cannot keep up (lag > ``max_lag``), the simulation clock slips instead of
            catching up in a burst: streams keep their nominal rates and stamps stay close to the
            wall clock, the simulated motion runs slower than real time (warned, throttled).
            """
            target = time.monotonic() - self.wall0
            lag = target - self.stepper.t
            if lag > self.p.max_lag:
                slip = lag - self.p.max_lag
                self.wall0 += slip
                self.t0_ns += int(slip * 1e9)
                self.slipped += slip
                target -= slip
                self.get_logger().warning(
                    f"plant cannot keep real time: slipped {self.slipped:.2f} s so far (lower rate_hz)",
                    throttle_duration_sec=5.0,
                )
            self.advance(target, self.p.max_steps_per_tick)

    return PlantNode


def _spin(node: Any) -> None:
    """``rclpy.spin`` in realtime mode; in fast mode, spin once and advance one publish period."""
    import rclpy

    if node.p.time_mode == "fast":
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.0)
            node.advance(node.t + 1.0 / node.p.publish_rate_hz, 10**9)
    else:
        rclpy.spin(node)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``plant``; returns the exit status (2 on bad parameters or model file)."""
    # ParameterError is a ValueError; a diverging simulation (FloatingPointError) also exits 2
    return run_node("plant", lambda: _make_node_class()(), lambda: USAGE_HEAD + describe(PlantParams),
                    args, spin=_spin, errors=(MODEL_ERRORS,))


if __name__ == "__main__":
    sys.exit(main())
