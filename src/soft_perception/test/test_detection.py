"""ArUco and tip-marker detection on rendered images with known poses; deprojection against geometry."""

from __future__ import annotations

import time

import numpy as np
import pytest

from soft_model.core.description import trunk_description
from soft_model.core.dynamics import Body
from soft_model.core.kinematics import backbone
from soft_perception.core import camera
from soft_perception.core.aruco import ArucoDetector, BaseFrameEstimator, MarkerLayout
from soft_perception.core.marker import MarkerDetector, to_base
from soft_perception.core.render import NoiseConfig, RgbdRenderer, default_camera_pose
from soft_perception.core.tip import marker_position, tip_pose

pytestmark = pytest.mark.no_rclpy

CHAIN = Body.from_description(trunk_description())  # one link, L = 64.4 mm
INTR = camera.CameraIntrinsics.d435()


def _rot_err_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0))))


@pytest.fixture(scope="module")
def renderer() -> RgbdRenderer:
    return RgbdRenderer(INTR, default_camera_pose(), seed=3)


def _render(r: RgbdRenderer, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return r.render(backbone(CHAIN, q, 16), tip_pose(CHAIN, q))


@pytest.mark.parametrize(
    "pos,target", [((0.16, 0.08, 0.33), (0.0, 0.0, 0.02)), ((-0.12, 0.12, 0.30), (0.0, 0.0, 0.03))]
)
def test_aruco_pose_matches_known_camera_pose(pos: tuple, target: tuple) -> None:
    t_base_cam = camera.look_at(pos, target)
    r = RgbdRenderer(INTR, t_base_cam, seed=1)
    rgb, depth = _render(r, np.array([0.02, 5.0, -3.0]))
    det = ArucoDetector(MarkerLayout(), INTR)
    truth = camera.invert(t_base_cam)
    est = det.estimate(rgb, depth)
    assert est is not None and len(est.ids) >= 2
    assert np.linalg.norm(est.T_cam_base[:3, 3] - truth[:3, 3]) < 1.0e-3
    assert _rot_err_deg(est.T_cam_base[:3, :3], truth[:3, :3]) < 0.15
    # colour only (no depth refinement) is coarser but still close
    est_rgb = det.estimate(rgb)
    assert est_rgb is not None
    assert np.linalg.norm(est_rgb.T_cam_base[:3, 3] - truth[:3, 3]) < 3.0e-3
    assert _rot_err_deg(est_rgb.T_cam_base[:3, :3], truth[:3, :3]) < 1.5


def test_base_frame_average_restarts_when_markers_move() -> None:
    from soft_perception.core.aruco import BaseFrameEstimate

    avg = BaseFrameEstimator(window=10, move_frames=3)
    t0 = np.eye(4)
    t0[:3, 3] = (0.0, 0.0, 0.3)
    for _ in range(5):
        avg.add(BaseFrameEstimate(t0.copy(), [0], 0.1))
    assert np.allclose(avg.T_cam_base, t0)
    moved = t0.copy()
    moved[0, 3] = 0.02
    avg.add(BaseFrameEstimate(moved.copy(), [0], 0.1))
    assert np.allclose(avg.T_cam_base, t0)  # one odd frame does not move the average
    for _ in range(3):
        avg.add(BaseFrameEstimate(moved.copy(), [0], 0.1))
    assert avg.restarts == 1 and np.allclose(avg.T_cam_base, moved)
    avg.add(None)  # markers not seen: the average is kept
    assert np.allclose(avg.T_cam_base, moved)


def test_marker_detection_and_deprojection_match_geometry(renderer: RgbdRenderer) -> None:
    md = MarkerDetector(INTR)
    t_cam_base = camera.invert(renderer.T_base_cam)
    rng = np.random.default_rng(0)
    errs = []
    for _ in range(12):
        beta, phi, eps = rng.uniform(0.0, 1.2), rng.uniform(-np.pi, np.pi), rng.uniform(-0.03, 0.1)
        k = beta / 0.0644
        q = np.array([eps, k * np.cos(phi), k * np.sin(phi)])
        rgb, depth = _render(renderer, q)
        det = md.detect(rgb, depth)
        assert det is not None
        truth = marker_position(CHAIN, q, renderer.scene.marker_offset)
        # pixel centre within a pixel of the projection of the sphere centre
        uv = camera.project(INTR, t_cam_base[:3, :3] @ truth + t_cam_base[:3, 3])
        if det.occlusion < 0.1:
            assert np.hypot(det.u - uv[0], det.v - uv[1]) < 0.7
            errs.append(to_base(t_cam_base, det.p_cam) - truth)
    errs = np.array(errs)
    assert len(errs) >= 6
    assert np.sqrt(np.mean(np.sum(errs**2, axis=1))) < 1.0e-3


def test_depth_image_matches_plate_plane_and_deprojection_round_trip(renderer: RgbdRenderer) -> None:
    p_cam = np.array([0.01, -0.02, 0.3])
    uv = camera.project(INTR, p_cam)
    assert np.allclose(camera.deproject(INTR, uv[0], uv[1], 0.3), p_cam)
    _, depth = _render(renderer, np.zeros(3))
    # a pixel on marker 1's white margin: deproject with the depth and land on the plate (z = 0 in soft_base)
    layout = MarkerLayout()
    t_cb = camera.invert(renderer.T_base_cam)
    corner = layout.corners_base(1)[0] + np.array([-0.004, 0.004, 0.0])
    u, v = camera.project(INTR, t_cb[:3, :3] @ corner + t_cb[:3, 3])
    z = depth[int(round(v)), int(round(u))] * 1e-3
    x_base = (
        renderer.T_base_cam[:3, :3] @ camera.deproject(INTR, round(u), round(v), z)
        + renderer.T_base_cam[:3, 3]
    )
    assert abs(x_base[2]) < 2.5e-3


def test_no_marker_in_an_empty_scene() -> None:
    r = RgbdRenderer(INTR, camera.look_at((0.5, 0.0, -0.3), (1.0, 0.0, -0.3)), noise=NoiseConfig(), seed=0)
    rgb, depth = _render(r, np.zeros(3))
    assert MarkerDetector(INTR).detect(rgb, depth) is None
    assert ArucoDetector(MarkerLayout(), INTR).estimate(rgb, depth) is None


def test_render_is_real_time_at_default_resolution(renderer: RgbdRenderer) -> None:
    q = np.array([0.05, 10.0, -6.0])
    bb, tp = backbone(CHAIN, q, 16), tip_pose(CHAIN, q)
    renderer.render(bb, tp)
    t0 = time.thread_time()  # CPU time of this thread: the wall time depends on the machine's load
    for _ in range(10):
        rgb, depth = renderer.render(bb, tp)
    dt = (time.thread_time() - t0) / 10
    assert rgb.shape == (240, 424, 3) and rgb.dtype == np.uint8
    assert depth.shape == (240, 424) and depth.dtype == np.uint16
    assert dt < 1.0 / 30.0, f"render took {dt * 1e3:.1f} ms"


def test_motion_blur_smears_the_robot_only_and_the_marker_is_still_found() -> None:
    t_base_cam = default_camera_pose()
    sharp = RgbdRenderer(INTR, t_base_cam, noise=NoiseConfig(color_noise=0.0), seed=0)
    blurred = RgbdRenderer(INTR, t_base_cam, noise=NoiseConfig(color_noise=0.0, exposure=0.02), seed=0)
    q = np.array([0.03, 10.0, 5.0])
    args = (backbone(CHAIN, q, 16), tip_pose(CHAIN, q), np.array([0.3, 0.0, 0.0]))
    rgb0, _ = sharp.render(*args)
    rgb1, depth1 = blurred.render(*args)
    diff = np.abs(rgb1.astype(int) - rgb0.astype(int)).sum(axis=2) > 10
    assert diff.sum() > 50  # the robot and the marker are smeared ...
    layout = MarkerLayout()
    t_cb = camera.invert(t_base_cam)
    for mid in layout.ids:  # ... the ArUco markers are not
        u, v = camera.project(INTR, t_cb[:3, :3] @ layout.corners_base(mid).mean(axis=0) + t_cb[:3, 3])
        assert not diff[int(v) - 3 : int(v) + 4, int(u) - 3 : int(u) + 4].any()
    det = MarkerDetector(INTR).detect(rgb1, depth1)
    assert det is not None
    err = to_base(t_cb, det.p_cam) - marker_position(CHAIN, q, blurred.scene.marker_offset)
    assert np.linalg.norm(err) < 1.0e-3


def test_pose_average_of_symmetric_perturbations_is_the_centre() -> None:
    """Rotations R0 exp(+w) and R0 exp(-w) about the same axis average to R0 (chordal mean, by symmetry),
    translations to their arithmetic mean; a single pose is returned as it is."""
    from scipy.spatial.transform import Rotation

    from soft_perception.core.aruco import _average_poses

    r0 = Rotation.from_rotvec([0.3, -1.1, 0.7])
    poses = []
    for w in ([0.2, 0.0, 0.0], [0.0, 0.15, 0.05], [0.05, -0.1, 0.3]):
        for sgn in (1.0, -1.0):
            t = np.eye(4)
            t[:3, :3] = (r0 * Rotation.from_rotvec(sgn * np.array(w))).as_matrix()
            t[:3, 3] = [0.1 * sgn, 0.2, -0.3 + 0.05 * sgn]
            poses.append(t)
    mean = _average_poses(poses)
    assert np.allclose(mean[:3, :3], r0.as_matrix(), atol=1e-12)
    assert np.allclose(mean[:3, 3], [0.0, 0.2, -0.3], atol=1e-15)
    assert np.allclose(_average_poses(poses[:1]), poses[0], atol=1e-12)
