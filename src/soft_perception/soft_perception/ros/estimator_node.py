"""Estimator node (executable ``estimator``): camera + IMU + pressures -> /joint_states, /tip/position.

Subscribes (realsense2_camera 4.x names by default):
``/camera/camera/color/image_raw`` (rgb8/bgr8), ``/camera/camera/aligned_depth_to_color/image_raw``
(16UC1 mm), ``/camera/camera/color/camera_info``, ``/imu/data`` (tip orientation in soft_base),
``/bellow<k>/pressure`` (FluidPressure, k = 1..n_bellows) and ``/robot_description`` (latched).

Publishes ``/joint_states`` (q and qdot, contract names, stamped with the measurement time),
``/tip/position`` (PointStamped in soft_base, at the camera rate, measured), ``/diagnostics``
(one status per sensor: present/missing, message counts, dropouts, image errors; and the estimator)
and, once the ArUco step has converged, the camera's optical frame (``camera_info``'s frame id) in
``soft_base`` on ``/tf_static`` (again whenever the averaged pose moves by > 1 mm or 0.01 rad).

All logic is in :mod:`soft_perception.core.pipeline`; this node converts messages and calls it.
Time is data time: filter steps run at ``rate_hz`` at the newest IMU/pressure stamp, and at every
camera frame at its stamp, so the node works with the plant's simulated clock as with real sensors.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import time
import typing
from typing import Any

import numpy as np

from soft_model import conversions as cv
from soft_model.core.frames import BASE_FRAME, transform_from_matrix
from soft_model.ros import names
from soft_model.ros.node_main import BAD_PARAMETERS, run_node
from soft_model.ros.params import declare_and_read, describe, param

from ..core.camera import ImageError
from ..core.pipeline import SENSORS, Estimate, Pipeline
from ..settings import EstimatorParams, build_pipeline, camera_info_intrinsics, decode_image, param_doc

USAGE = """usage: estimator [--help] [--ros-args -p NAME:=VALUE ... | --params-file config/estimator.yaml]

Vision + IMU + pressure state estimator of a soft manipulator (seed section 3.8.1).
Subscribes the RealSense colour/aligned-depth/camera_info topics, /imu/data, /bellow<k>/pressure and
/robot_description; publishes /joint_states, /tip/position and /diagnostics.

parameters:
"""


@functools.cache
def ros_spec() -> type:
    """:class:`EstimatorParams` as a ``soft_model.ros.params`` spec (same names, types, defaults, docs)."""
    hints = typing.get_type_hints(EstimatorParams)
    fields = []
    for f in dataclasses.fields(EstimatorParams):
        d = param_doc(f)
        spec = param(f.default, d.description, unit=d.unit, range=d.range, choices=d.choices)
        fields.append((f.name, hints[f.name], spec))
    return dataclasses.make_dataclass("EstimatorParamSpec", fields, frozen=True)


def read_params(node: Any) -> EstimatorParams:
    """Declare the estimator's parameters on ``node`` (descriptors, read-only) and read them once."""
    return EstimatorParams(**dataclasses.asdict(declare_and_read(node, ros_spec())))


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``--help`` prints usage and exits 0 before rclpy.init.

    ``argv`` includes the program name (default ``sys.argv``); ``-h`` / ``--help`` is honoured
    anywhere after it, also after ``--ros-args``.
    """
    args = list(sys.argv if argv is None else argv)
    return run_node("estimator", _make_node, lambda: USAGE + describe(ros_spec()), args[1:],
                    errors=(BAD_PARAMETERS,), help_anywhere=True, prog=args[0] if args else None)


def _make_node() -> Any:
    """Create the node (imports rclpy and the messages lazily so ``--help`` needs none)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PointStamped
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import CameraInfo, FluidPressure, Image, Imu, JointState
    from std_msgs.msg import String

    from soft_model.tools.modelfile import description_from_yaml

    class EstimatorNode(Node):
        """Thin node around :class:`Pipeline`."""

        def __init__(self) -> None:
            super().__init__("estimator")
            self.p: EstimatorParams = read_params(self)
            self.pipeline: Pipeline | None = None
            self.names: list[str] = []
            self._color: tuple[int, np.ndarray] | None = None
            self._depth: tuple[int, np.ndarray] | None = None
            self._pressures: np.ndarray | None = None
            self._p_stamp: np.ndarray | None = None
            self._t_data: float | None = None
            self._t_stepped: float | None = None
            self._wall: dict[str, float] = {}
            self._last_status = ""
            self._last: Estimate | None = None
            self._pressure_subs: list[Any] = []
            self._camera_frame = "camera_color_optical_frame"
            self._camera_tf: np.ndarray | None = None
            self.pub_js = self.create_publisher(JointState, "joint_states", 10)
            self.pub_tip = self.create_publisher(PointStamped, "tip/position", 10)
            self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
            latched = QoSProfile(
                depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
            )
            self.create_subscription(String, "robot_description", self._on_description, latched)
            img_qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
            self.create_subscription(Image, self.p.color_topic, self._on_color, img_qos)
            self.create_subscription(Image, self.p.depth_topic, self._on_depth, img_qos)
            self.create_subscription(CameraInfo, self.p.camera_info_topic, self._on_info, img_qos)
            self.create_subscription(Imu, self.p.imu_topic, self._on_imu, qos_profile_sensor_data)
            self._Fluid = FluidPressure
            self._msgs = (JointState, PointStamped, DiagnosticArray, DiagnosticStatus, KeyValue)
            self.create_timer(1.0 / self.p.rate_hz, self._on_timer)
            self.create_timer(1.0 / self.p.diagnostics_rate_hz, self._on_diagnostics)
            self._description_from_yaml = description_from_yaml
            from soft_model.ros.tf import TfPublisher

            self.tf = TfPublisher(self)
            self.get_logger().info("estimator: waiting for /robot_description")

        # ------------------------------------------------------------ inputs
        def _on_description(self, msg: Any) -> None:
            try:
                desc = self._description_from_yaml(cv.string_data(msg))
                pipeline = build_pipeline(self.p, desc)
            except ValueError as exc:
                self.get_logger().error(f"estimator: bad robot description or parameters: {exc}")
                return
            if self.pipeline is not None and self.names == desc.joint_names():
                return
            self.pipeline = pipeline
            self.names = desc.joint_names()
            for s in self._pressure_subs:
                self.destroy_subscription(s)
            n_b = desc.n_bellows
            self._pressures = np.full(n_b, np.nan)
            self._p_stamp = np.zeros(n_b, dtype=np.int64)
            self._pressure_subs = [
                self.create_subscription(
                    self._Fluid,
                    names.bellow_pressure(k),
                    lambda m, i=k - 1: self._on_pressure(i, m),
                    qos_profile_sensor_data,
                )
                for k in range(1, n_b + 1)
            ]
            self.get_logger().info(f"estimator: robot {desc.name}, {desc.n_links} link(s), {n_b} bellows")

        def _data_time(self, t: float) -> None:
            self._t_data = t if self._t_data is None else max(self._t_data, t)

        def _on_info(self, msg: Any) -> None:
            if self.pipeline is None:
                return
            try:
                self.pipeline.set_intrinsics(camera_info_intrinsics(msg))
            except (cv.ImageError, ImageError) as exc:
                self._image_error(str(exc))

        def _on_imu(self, msg: Any) -> None:
            if self.pipeline is None:
                return
            imu = cv.imu_to_arrays(msg)
            if not imu.has_orientation:
                return
            t = cv.ns_to_s(cv.header_stamp_ns(msg))
            try:
                self.pipeline.add_imu(t, imu.quat_xyzw, imu.gyro)
            except ValueError as exc:
                self.pipeline.health["imu"].errors += 1
                self.pipeline.health["imu"].last_error = str(exc)
                return
            self._wall["imu"] = time.monotonic()
            self._data_time(t)

        def _on_pressure(self, i: int, msg: Any) -> None:
            if self.pipeline is None or self._pressures is None or self._p_stamp is None:
                return
            self._pressures[i] = cv.fluid_pressure_to_array(msg)[0]
            self._p_stamp[i] = cv.header_stamp_ns(msg)
            if i == len(self._pressures) - 1 and np.all(np.isfinite(self._pressures)):
                t = cv.ns_to_s(int(self._p_stamp.max()))
                self.pipeline.add_pressures(t, self._pressures.copy())
                self._wall["pressure"] = time.monotonic()
                self._data_time(t)

        def _image_error(self, text: str) -> None:
            if self.pipeline is not None:
                self.pipeline.health["camera"].errors += 1
                self.pipeline.health["camera"].last_error = text
            self.get_logger().warning(text, throttle_duration_sec=5.0)

        def _on_color(self, msg: Any) -> None:
            self._on_image(msg, "color")

        def _on_depth(self, msg: Any) -> None:
            self._on_image(msg, "depth")

        def _on_image(self, msg: Any, kind: str) -> None:
            if self.pipeline is None or not self.p.use_camera:
                return
            try:
                arr = decode_image(msg, kind)
            except cv.ImageError as exc:
                self._image_error(str(exc))
                return
            stamp = cv.header_stamp_ns(msg)
            if kind == "color":
                self._color = (stamp, arr)
            else:
                self._depth = (stamp, arr)
            if (
                self._color is not None
                and self._depth is not None
                and abs(self._color[0] - self._depth[0]) < 20_000_000
            ):
                (stamp, rgb), (_, depth) = self._color, self._depth
                self._color = self._depth = None
                self._process_frame(stamp, rgb, depth)

        def _process_frame(self, stamp: int, rgb: np.ndarray, depth: np.ndarray) -> None:
            assert self.pipeline is not None
            t = cv.ns_to_s(stamp)
            try:
                est = self.pipeline.process_frame(t, rgb, depth)
            except ImageError as exc:
                self._image_error(str(exc))
                return
            self._wall["camera"] = time.monotonic()
            self._data_time(t)
            self._publish(est)
            self._publish_camera_frame(stamp)
            if est.frame is not None and est.frame.tip_base is not None:
                _, PointStamped_, *_ = self._msgs
                self.pub_tip.publish(
                    cv.fill_point_stamped(
                        PointStamped_(), est.frame.tip_base, t_ns=stamp, frame_id="soft_base"
                    )
                )

        # ------------------------------------------------------------ outputs
        def _publish_camera_frame(self, stamp: int) -> None:
            """/tf_static soft_base -> camera optical frame once the ArUco average has converged."""
            assert self.pipeline is not None
            base = self.pipeline.base
            T = base.T_base_cam
            if T is None or base.n_frames < self.p.aruco_min_frames:
                return
            if self._camera_tf is not None:
                dt = np.linalg.norm(T[:3, 3] - self._camera_tf[:3, 3])
                cos = (np.trace(self._camera_tf[:3, :3].T @ T[:3, :3]) - 1.0) / 2.0
                if dt <= 1e-3 and np.arccos(np.clip(cos, -1.0, 1.0)) <= 0.01:
                    return
            self._camera_tf = T
            self.tf.publish_static([transform_from_matrix(BASE_FRAME, self._camera_frame, T)], stamp)
            self.get_logger().info(
                f"camera {self._camera_frame} at {np.round(T[:3, 3], 4).tolist()} m in soft_base (/tf_static)"
            )

        def _on_timer(self) -> None:
            if self.pipeline is None or self._t_data is None:
                return
            if self._t_stepped is not None and self._t_data <= self._t_stepped:
                return
            self._publish(self.pipeline.step(self._t_data))

        def _publish(self, est: Estimate) -> None:
            self._t_stepped = est.t if self._t_stepped is None else max(self._t_stepped, est.t)
            self._last = est
            JointState_, *_ = self._msgs
            self.pub_js.publish(
                cv.fill_joint_state(
                    JointState_(), self.names, est.q, est.qd, t_ns=cv.s_to_ns(est.t), frame_id="soft_base"
                )
            )
            if est.status != self._last_status:
                if est.level == 0:
                    self.get_logger().info(f"estimator: {est.status}")
                else:
                    self.get_logger().warning(f"estimator: {est.status}")
                self._last_status = est.status

        def _on_diagnostics(self) -> None:
            _, _, DiagnosticArray_, DiagnosticStatus_, KeyValue_ = self._msgs
            arr = DiagnosticArray_()
            arr.header.stamp = self.get_clock().now().to_msg()
            now = time.monotonic()
            if self.pipeline is None:
                st = DiagnosticStatus_(
                    level=DiagnosticStatus_.WARN,
                    name="estimator",
                    hardware_id="soft_perception",
                    message="waiting for /robot_description",
                )
                arr.status.append(st)
                self.pub_diag.publish(arr)
                return
            est = self._last
            stale = all(now - self._wall.get(n, -1e9) > 2.0 for n in SENSORS)
            level = 2 if stale else (0 if est is None else est.level)
            message = "no sensor data" if stale or est is None else est.status
            arr.status.append(
                DiagnosticStatus_(
                    level=bytes([level]), name="estimator", hardware_id="soft_perception", message=message
                )
            )
            for n in SENSORS:
                h = self.pipeline.health[n]
                age = now - self._wall[n] if n in self._wall else float("inf")
                missing = est is not None and n in est.missing
                lvl = 0 if not missing else 1
                values = [
                    KeyValue_(key="messages", value=str(h.count)),
                    KeyValue_(key="dropouts", value=str(h.dropouts)),
                    KeyValue_(key="errors", value=str(h.errors)),
                    KeyValue_(key="age_s", value=f"{age:.3f}"),
                ]
                if n == "camera":
                    values.append(KeyValue_(key="frames_without_marker", value=str(h.misses)))
                    if h.note:
                        values.append(KeyValue_(key="note", value=h.note))
                if h.last_error:
                    values.append(KeyValue_(key="last_error", value=h.last_error))
                arr.status.append(
                    DiagnosticStatus_(
                        level=bytes([lvl]),
                        name=f"estimator: {n}",
                        hardware_id="soft_perception",
                        message="missing" if missing else "ok",
                        values=values,
                    )
                )
            self.pub_diag.publish(arr)

    return EstimatorNode()


if __name__ == "__main__":
    sys.exit(main())
