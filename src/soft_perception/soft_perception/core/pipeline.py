"""One camera frame (and the IMU and pressure streams) -> configuration estimate; used online and offline.

:class:`Pipeline` owns the detectors and the filter. Feed it in time order:

* ``add_imu(t, quat_xyzw, omega_tip)``: tip orientation in soft_base and body angular velocity [rad/s];
* ``add_pressures(t, p)``: measured gauge pressures [Pa], (n_bellows,);
* ``process_frame(t, rgb, depth)``: ArUco (camera-to-base, averaged; every frame until converged, then
  every ``aruco_every`` frames to notice moved markers) + Hough marker + depth -> marker in soft_base,
  then one filter step at the frame time with the IMU orientation propagated to that time;
* ``step(t)``: a filter step between frames (IMU + pressures only), e.g. from a timer.

Each returns an :class:`Estimate` with a status string and per-sensor health for /diagnostics.
Image problems raise :class:`~soft_perception.core.camera.ImageError` (one line), never crash the state.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from soft_model.core.dynamics import Body

from .aruco import ArucoDetector, BaseFrameEstimator, MarkerLayout
from .camera import CameraIntrinsics, ImageError, check_color, check_depth
from .filter import ComplementaryFilter, FilterConfig
from .imu import quat_to_matrix
from .marker import MarkerConfig, MarkerDetector, to_base
from .quasi_static import LinearQuasiStatic, ModelQuasiStatic
from .tip import tip_pose

SENSORS = ("camera", "imu", "pressure")


@dataclass(frozen=True)
class PipelineConfig:
    """Pipeline settings.

    Attributes:
        use_camera, use_imu, use_pressure: which sensors the estimate uses.
        camera_timeout, imu_timeout, pressure_timeout: a sensor older than this is missing [s].
        aruco_min_frames: frames averaged before ArUco runs only every ``aruco_every`` frames.
        aruco_every: ArUco cadence once converged [frames].
        aruco_use_depth: RGB-D refinement of the ArUco pose (plate plane from depth).
        max_occlusion: marker detections more occluded than this fraction are not used.
        occlusion_std_gain: position std multiplied by (1 + gain * occlusion).
        marker: tip marker detector settings.
        layout: ArUco marker layout.
        filter: complementary filter settings.
    """

    use_camera: bool = True
    use_imu: bool = True
    use_pressure: bool = True
    camera_timeout: float = 0.5
    imu_timeout: float = 0.1
    pressure_timeout: float = 0.1
    aruco_min_frames: int = 30
    aruco_every: int = 15
    aruco_use_depth: bool = True
    max_occlusion: float = 0.4
    occlusion_std_gain: float = 10.0
    marker: MarkerConfig = MarkerConfig()
    layout: MarkerLayout = MarkerLayout()
    filter: FilterConfig = FilterConfig()


@dataclass
class FrameResult:
    """What one camera frame gave.

    Attributes:
        marker_base: marker centre in soft_base [m] (3,) or None.
        tip_base: measured backbone tip (marker minus offset along the tip axis) [m] (3,) or None.
        aruco_ran: ArUco ran on this frame; aruco_ids: markers seen.
        timings_ms: per stage processing time [ms] ("aruco", "marker", "ik", "total"; wall clock) and
            "total_cpu" (CPU time of this thread, insensitive to other load on the machine).
        note: why there is no measurement ("" if there is one).
    """

    marker_base: np.ndarray | None = None
    tip_base: np.ndarray | None = None
    aruco_ran: bool = False
    aruco_ids: list[int] = field(default_factory=list)
    timings_ms: dict[str, float] = field(default_factory=dict)
    note: str = ""


@dataclass
class Estimate:
    """Output of the pipeline at one time.

    Attributes:
        t: time [s].
        q, qd: configuration (3N,) and its rate (3N,).
        tip: backbone tip of the estimate [m] (3,).
        used: sensors used; missing: enabled sensors that are missing.
        status: one-line status ("fused camera+imu+pressure", "degraded: camera missing, ...").
        level: 0 OK, 1 WARN (degraded), 2 ERROR (no sensor: holding).
        frame: the frame result when the step came from a camera frame, else None.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tip: np.ndarray
    used: tuple[str, ...]
    missing: tuple[str, ...]
    status: str
    level: int
    frame: FrameResult | None = None


@dataclass
class SensorHealth:
    """Per-sensor bookkeeping for /diagnostics.

    Attributes:
        last_t: newest sample time [s]; count: samples; dropouts: present -> missing transitions;
        errors: malformed inputs (images, pressures); present: present at the last estimate;
        last_error: text of the last error; misses: camera frames without a marker measurement;
        note: why the last camera frame gave no measurement ("" if it did).
    """

    last_t: float | None = None
    count: int = 0
    dropouts: int = 0
    errors: int = 0
    present: bool = False
    last_error: str = ""
    misses: int = 0
    note: str = ""


class Pipeline:
    """Camera + IMU + pressures -> q, qd (see module docstring)."""

    def __init__(
        self,
        chain: Body,
        cfg: PipelineConfig = PipelineConfig(),
        intr: CameraIntrinsics | None = None,
        quasi_static: LinearQuasiStatic | ModelQuasiStatic | None = None,
    ) -> None:
        """Args:
        chain: the robot (core ``Body``, e.g. ``Body.from_description(desc)``).
        cfg: settings.
        intr: camera intrinsics (or later from camera_info via :meth:`set_intrinsics`).
        quasi_static: q_qs source (None: pressures are not used).
        """
        self.chain = chain
        self.cfg = cfg
        self.quasi_static = quasi_static
        self.filter = ComplementaryFilter(chain, cfg.filter)
        self.base = BaseFrameEstimator()
        self.health = {name: SensorHealth() for name in SENSORS}
        self._imu: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=50)
        self._p: tuple[float, np.ndarray] | None = None
        self._frames = 0
        self.intr: CameraIntrinsics | None = None
        self._aruco: ArucoDetector | None = None
        self._marker: MarkerDetector | None = None
        if intr is not None:
            self.set_intrinsics(intr)

    # ---------------------------------------------------------------- inputs
    def set_intrinsics(self, intr: CameraIntrinsics) -> None:
        """Set (or change) the camera intrinsics; rebuilds the detectors when they change."""
        if intr == self.intr:
            return
        self.intr = intr
        self._aruco = ArucoDetector(self.cfg.layout, intr)
        self._marker = MarkerDetector(intr, self.cfg.marker)

    def add_imu(self, t: float, quat_xyzw: np.ndarray, omega_tip: np.ndarray | None = None) -> None:
        """Tip orientation (x, y, z, w) in soft_base and angular velocity (tip frame) [rad/s] at t [s]."""
        r = quat_to_matrix(*np.asarray(quat_xyzw, dtype=float))
        w = np.zeros(3) if omega_tip is None else np.nan_to_num(np.asarray(omega_tip, dtype=float))
        self._imu.append((float(t), r, w))
        self._mark("imu", t)

    def add_pressures(self, t: float, pressures: np.ndarray) -> None:
        """Measured gauge pressures [Pa] (n_bellows,) at t [s]."""
        p = np.asarray(pressures, dtype=float).reshape(-1)
        if not np.all(np.isfinite(p)):
            self.health["pressure"].errors += 1
            self.health["pressure"].last_error = "non-finite pressure"
            return
        self._p = (float(t), p)
        self._mark("pressure", t)

    def _mark(self, name: str, t: float) -> None:
        h = self.health[name]
        h.last_t = float(t) if h.last_t is None else max(h.last_t, float(t))
        h.count += 1

    # ---------------------------------------------------------------- helpers
    def _imu_at(self, t: float) -> np.ndarray | None:
        """Tip z axis at t from the IMU sample nearest in time (propagated with its angular velocity)."""
        if not self.cfg.use_imu or not self._imu:
            return None
        ts, r, w = min(self._imu, key=lambda s: abs(s[0] - t))
        if abs(t - ts) > self.cfg.imu_timeout:
            return None
        phi = w * (t - ts)  # body-frame rotation vector over the gap
        ang = float(np.linalg.norm(phi))
        if ang > 1e-12:
            k = phi / ang
            kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
            r = r @ (np.eye(3) + np.sin(ang) * kx + (1.0 - np.cos(ang)) * (kx @ kx))
        return r[:, 2] / np.linalg.norm(r[:, 2])

    def _q_qs(self, t: float) -> np.ndarray | None:
        if not self.cfg.use_pressure or self.quasi_static is None or self._p is None:
            return None
        if abs(t - self._p[0]) > self.cfg.pressure_timeout:
            return None
        try:
            return self.quasi_static(self._p[1])
        except ValueError as exc:
            self.health["pressure"].errors += 1
            self.health["pressure"].last_error = str(exc)
            return None

    def _finish(self, t: float, out_used: tuple[str, ...], frame: FrameResult | None) -> Estimate:
        enabled = [
            n
            for n, on in zip(
                SENSORS, (self.cfg.use_camera, self.cfg.use_imu, self.cfg.use_pressure), strict=True
            )
            if on and (n != "pressure" or self.quasi_static is not None)
        ]
        timeouts = {
            "camera": self.cfg.camera_timeout,
            "imu": self.cfg.imu_timeout,
            "pressure": self.cfg.pressure_timeout,
        }
        missing = []
        for n in enabled:
            h = self.health[n]
            present = h.last_t is not None and t - h.last_t <= timeouts[n]
            if n == "camera" and present and self.base.T_cam_base is None:
                present = False
            if h.present and not present:
                h.dropouts += 1
            h.present = present
            if not present:
                missing.append(n)
        avail = [n for n in enabled if n not in missing]
        if not avail:
            status, level = "no sensor: holding the last estimate", 2
        elif missing:
            status, level = f"degraded: {'+'.join(avail)} ({', '.join(missing)} missing)", 1
        else:
            status, level = f"fused {'+'.join(avail)}", 0
        f = self.filter
        # the filter's time: a frame older than the last step is fused into the current state (the filter
        # never steps back), so the estimate is stamped with the filter's time, never earlier
        t_est = t if f.t is None else max(t, float(f.t))
        return Estimate(
            t_est, f.q.copy(), f.qd.copy(), f.tip_position(), out_used, tuple(missing), status, level, frame
        )

    # ---------------------------------------------------------------- steps
    def process_frame(self, t: float, rgb: np.ndarray, depth: np.ndarray) -> Estimate:
        """Process one colour + aligned depth frame taken at t [s] and step the filter.

        Raises:
            ImageError: malformed images or no intrinsics yet (the filter state is unchanged).
        """
        if self.intr is None or self._aruco is None or self._marker is None:
            raise ImageError("camera: no camera_info received yet, cannot use the images")
        try:
            check_color(rgb, self.intr)
            check_depth(depth, self.intr)
        except ImageError as exc:
            self.health["camera"].errors += 1
            self.health["camera"].last_error = str(exc)
            raise
        fr = FrameResult()
        c0 = time.thread_time()
        t0 = time.perf_counter()
        self._frames += 1
        if self.base.n_frames < self.cfg.aruco_min_frames or self._frames % self.cfg.aruco_every == 0:
            est = self._aruco.estimate(
                rgb, depth if self.cfg.aruco_use_depth else None, guess=self.base.T_cam_base
            )
            self.base.add(est)
            fr.aruco_ran = True
            fr.aruco_ids = [] if est is None else est.ids
        t1 = time.perf_counter()
        det = self._marker.detect(rgb, depth)
        t2 = time.perf_counter()
        t_cb = self.base.T_cam_base
        marker_b = None
        pos_std = None
        if t_cb is None:
            fr.note = "no ArUco markers seen yet"
        elif det is None:
            fr.note = "tip marker not found"
        elif not np.isfinite(det.depth):
            fr.note = "no depth at the tip marker"
        elif det.occlusion > self.cfg.max_occlusion:
            fr.note = f"tip marker {100 * det.occlusion:.0f}% occluded"
        else:
            marker_b = to_base(t_cb, det.p_cam)
            occ = 0.0 if not np.isfinite(det.occlusion) else det.occlusion
            pos_std = self.cfg.filter.position_std * (1.0 + self.cfg.occlusion_std_gain * occ)
            self._mark("camera", t)
        if marker_b is None:
            self.health["camera"].misses += 1
        self.health["camera"].note = fr.note
        fr.marker_base = marker_b
        tip_z = self._imu_at(t)
        use_marker = marker_b if self.cfg.use_camera else None
        out = self.filter.step(t, marker=use_marker, tip_z=tip_z, q_qs=self._q_qs(t), position_std=pos_std)
        t3 = time.perf_counter()
        c3 = time.thread_time()
        if marker_b is not None:
            z_axis = tip_z if tip_z is not None else self._tip_axis_of_estimate()
            fr.tip_base = marker_b - self.cfg.filter.marker_offset * z_axis
        fr.timings_ms = {
            "aruco": (t1 - t0) * 1e3,
            "marker": (t2 - t1) * 1e3,
            "ik": (t3 - t2) * 1e3,
            "total": (t3 - t0) * 1e3,
            "total_cpu": (c3 - c0) * 1e3,
        }
        return self._finish(t, out.used, fr)

    def step(self, t: float) -> Estimate:
        """Filter step at t [s] without a new frame (IMU + pressures)."""
        out = self.filter.step(t, tip_z=self._imu_at(t), q_qs=self._q_qs(t))
        return self._finish(t, out.used, None)

    def _tip_axis_of_estimate(self) -> np.ndarray:
        return tip_pose(self.chain, self.filter.q)[:3, 2]
