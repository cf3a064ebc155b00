"""Plant sensor plug-in: a simulated RealSense D435 publishing colour, aligned depth and camera info.

Load it in the plant with ``sensors: ["soft_perception.ros.camera_sim:RgbdCameraSensor"]``; its
parameters come from the plant's ``sensor_params`` YAML under the same key (all optional)::

    rate_hz: 30.0                      # frame rate [Hz]
    width: 424                         # [px]
    height: 240                        # [px]
    camera_position: [0.16, 0.08, 0.33]  # [m] in soft_base
    camera_target: [0.0, 0.0, 0.02]      # [m] in soft_base
    marker_radius: 0.010               # [m]
    marker_offset: 0.012               # [m] beyond the tip along the tip z axis
    color_noise: 2.0                   # [DN]
    depth_noise_coeff: 3.6e-3          # [1/m], sigma_z = coeff z^2
    exposure: 0.0                      # [s], motion blur (0: off)
    seed: 0
    threaded: true                     # render in a worker thread (keeps the plant's loop on time)

Topics (realsense2_camera 4.x names, frame ``camera_color_optical_frame``):
``/camera/camera/color/image_raw`` (rgb8), ``/camera/camera/color/camera_info``,
``/camera/camera/aligned_depth_to_color/image_raw`` (16UC1, mm),
``/camera/camera/aligned_depth_to_color/camera_info``.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import numpy as np

from soft_model import conversions as cv
from soft_model.core.dynamics import Body
from soft_model.core.kinematics import backbone
from soft_model.ros.names import relative

from ..core.camera import (
    COLOR_INFO_TOPIC,
    COLOR_TOPIC,
    DEPTH_INFO_TOPIC,
    DEPTH_TOPIC,
    OPTICAL_FRAME,
    CameraIntrinsics,
    look_at,
)
from ..core.render import (
    DEFAULT_CAMERA_POSITION,
    DEFAULT_CAMERA_TARGET,
    NoiseConfig,
    RgbdRenderer,
    SceneConfig,
)
from ..core.tip import marker_position, tip_pose

_KNOWN = {
    "rate_hz",
    "width",
    "height",
    "camera_position",
    "camera_target",
    "marker_radius",
    "marker_offset",
    "color_noise",
    "depth_noise_coeff",
    "exposure",
    "seed",
    "threaded",
    "depth_dropout",
}


def _num(params: Mapping[str, Any], key: str, default: float, lo: float, hi: float) -> float:
    v = params.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= float(v) <= hi:
        raise ValueError(f"RgbdCameraSensor.{key}: got {v!r}, expected a number in [{lo:g}, {hi:g}]")
    return float(v)


def _vec3(
    params: Mapping[str, Any], key: str, default: tuple[float, float, float]
) -> tuple[float, float, float]:
    v = params.get(key, default)
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ValueError(f"RgbdCameraSensor.{key}: got {v!r}, expected 3 numbers [m]")
    return float(v[0]), float(v[1]), float(v[2])


class RgbdCameraSensor:
    """Simulated RGB-D camera for the plant (see module docstring)."""

    def __init__(self, node: Any, model: Any, params: Mapping[str, Any]) -> None:
        """Args:
            node: the plant's rclpy node (publishers are created on it).
            model: the plant's ``SoftModel`` (``description`` and ``body`` are used).
            params: plug-in parameters (module docstring).

        Raises:
            ValueError: unknown or invalid parameters (one line).
        """
        from sensor_msgs.msg import CameraInfo, Image

        unknown = set(params) - _KNOWN
        if unknown:
            raise ValueError(
                f"RgbdCameraSensor: unknown parameters {sorted(unknown)}, expected some of {sorted(_KNOWN)}"
            )
        self._Image, self._CameraInfo = Image, CameraInfo
        self.node = node
        self.model = model
        desc = model.description
        self.rate_hz = _num(params, "rate_hz", 30.0, 0.1, 120.0)
        width = int(_num(params, "width", 424, 16, 1920))
        height = int(_num(params, "height", 240, 16, 1080))
        self.intr = CameraIntrinsics.d435(width, height)
        scene = SceneConfig(
            tube_radius=float(desc.links[0].radius),
            marker_radius=_num(params, "marker_radius", 0.010, 1e-3, 0.1),
            marker_offset=_num(params, "marker_offset", 0.012, 0.0, 0.2),
        )
        noise = NoiseConfig(
            color_noise=_num(params, "color_noise", 2.0, 0.0, 50.0),
            depth_noise_coeff=_num(params, "depth_noise_coeff", 3.6e-3, 0.0, 1.0),
            depth_dropout=_num(params, "depth_dropout", 0.002, 0.0, 0.5),
            exposure=_num(params, "exposure", 0.0, 0.0, 0.1),
        )
        pose = look_at(
            _vec3(params, "camera_position", DEFAULT_CAMERA_POSITION),
            _vec3(params, "camera_target", DEFAULT_CAMERA_TARGET),
        )
        self.renderer = RgbdRenderer(self.intr, pose, scene, noise, seed=int(params.get("seed", 0)))
        body = getattr(model, "body", None)
        self.body: Body = body if isinstance(body, Body) else Body.from_description(desc)
        self.pub_color = node.create_publisher(Image, relative(COLOR_TOPIC), 5)
        self.pub_depth = node.create_publisher(Image, relative(DEPTH_TOPIC), 5)
        self.pub_color_info = node.create_publisher(CameraInfo, relative(COLOR_INFO_TOPIC), 5)
        self.pub_depth_info = node.create_publisher(CameraInfo, relative(DEPTH_INFO_TOPIC), 5)
        self.frames = 0
        self._threaded = bool(params.get("threaded", True))
        self._job: tuple[int, np.ndarray, np.ndarray] | None = None
        self._cond = threading.Condition()
        self._stop = False
        self._thread: threading.Thread | None = None
        if self._threaded:
            self._thread = threading.Thread(target=self._worker, name="rgbd_camera_sim", daemon=True)
            self._thread.start()

    def warm_up(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Render one frame of q (nq,) without publishing: the plant calls this before its clock
        starts, so that the first real frame does not stall it (kernels, OpenCV initialisation)."""
        self._render(np.asarray(q, float), np.asarray(qd, float))

    def update(self, t_ns: int, q: np.ndarray, qd: np.ndarray, pressures: np.ndarray) -> None:
        """Render and publish one frame of configuration q (nq,) moving with qd (nq,) at t_ns [ns]."""
        if not self._threaded:
            self._publish(int(t_ns), np.asarray(q, float), np.asarray(qd, float))
            return
        with self._cond:
            self._job = (int(t_ns), np.array(q, float), np.array(qd, float))  # latest frame only
            self._cond.notify()

    def _worker(self) -> None:
        while True:
            with self._cond:
                while self._job is None and not self._stop:
                    self._cond.wait(0.5)
                if self._stop:
                    return
                job, self._job = self._job, None
            assert job is not None
            try:
                self._publish(*job)
            except Exception as exc:  # noqa: BLE001 - a failed frame must not kill the plant's camera
                self.node.get_logger().error(f"RgbdCameraSensor: frame failed: {exc}")

    def _render(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rgb, depth) of configuration q moving with qd (motion blur if ``exposure``)."""
        pts, g_tip = backbone(self.body, q, 16), tip_pose(self.body, q)
        vel = None
        if self.renderer.noise.exposure > 0:
            off, h = self.renderer.scene.marker_offset, 1e-3
            vel = (marker_position(self.body, q + h * qd, off) - marker_position(self.body, q, off)) / h
        return self.renderer.render(pts, g_tip, vel)

    def _publish(self, t_ns: int, q: np.ndarray, qd: np.ndarray) -> None:
        rgb, depth = self._render(q, qd)
        self.pub_color.publish(cv.fill_image(self._Image(), rgb, t_ns=t_ns, frame_id=OPTICAL_FRAME))
        self.pub_depth.publish(cv.fill_image(self._Image(), depth, t_ns=t_ns, frame_id=OPTICAL_FRAME))
        intr = self.intr
        info = cv.fill_camera_info(
            self._CameraInfo(), intr.width, intr.height, intr.k, t_ns=t_ns, frame_id=OPTICAL_FRAME
        )
        self.pub_color_info.publish(info)
        self.pub_depth_info.publish(info)
        self.frames += 1

    def close(self) -> None:
        """Stop the worker thread."""
        with self._cond:
            self._stop = True
            self._cond.notify()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
