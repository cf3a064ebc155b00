"""Complementary filter and pipeline: static convergence, tracking, sensor dropouts, malformed images."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from soft_model.core.description import trunk_description
from soft_model.core.dynamics import Body
from soft_perception.core import camera
from soft_perception.core.camera import ImageError
from soft_perception.core.filter import ComplementaryFilter, FilterConfig
from soft_perception.core.pipeline import Pipeline, PipelineConfig
from soft_perception.core.quasi_static import LinearQuasiStatic
from soft_perception.core.simulate import SensorSimulator, heading_sweep, run_pipeline
from soft_perception.core.tip import marker_position, tip_pose

pytestmark = pytest.mark.no_rclpy

DESC = trunk_description()
CHAIN = Body.from_description(DESC)
PLANT = LinearQuasiStatic.from_description(DESC)
MODEL = LinearQuasiStatic.from_description(DESC, k_e=13.0 * 1.15, k_b=0.06 * 0.85)  # 15 % model error


def _pipeline(**kw: object) -> Pipeline:
    return Pipeline(CHAIN, PipelineConfig(**kw), intr=camera.CameraIntrinsics.d435(), quasi_static=MODEL)


def test_filter_converges_on_a_static_pose() -> None:
    q_true = np.array([0.05, 9.0, -5.0])
    f = ComplementaryFilter(CHAIN, FilterConfig(time_constant=(0.1, 0.05)))
    rng = np.random.default_rng(0)
    marker = marker_position(CHAIN, q_true, 0.012)
    tip_z = tip_pose(CHAIN, q_true)[:3, 2]
    q_qs = q_true * 1.15  # biased model: the filter removes the bias
    for k in range(100):
        out = f.step(0.01 * k, marker=marker + rng.normal(0, 2e-4, 3), tip_z=tip_z, q_qs=q_qs)
    assert np.allclose(out.q, q_true, atol=[2e-3, 0.2, 0.2])
    assert np.all(np.abs(out.qd) < [0.2, 20.0, 20.0])
    assert out.used == ("camera", "imu", "pressure")


def test_pipeline_tracks_a_moving_pose_from_rendered_frames() -> None:
    sim = SensorSimulator(CHAIN, plant_qs=PLANT, seed=1)
    pl = _pipeline()
    res = run_pipeline(pl, sim, lambda t: heading_sweep(t, duration=3.0, turns=1.0), 3.0, step_hz=50.0)
    m = res.t > 0.8
    tip_err = np.linalg.norm(res.tip_est[m] - res.tip_true[m], axis=1)
    assert np.sqrt(np.mean(tip_err**2)) < 1.0e-3
    q_err = np.sqrt(np.mean((res.q_est[m] - res.q_true[m]) ** 2, axis=0))
    assert q_err[0] < 0.004 and np.all(q_err[1:] < 0.4)
    # the velocity follows the true rate of the sweep
    qd_err = np.sqrt(np.mean((res.qd_est[m] - res.qd_true[m]) ** 2, axis=0))
    assert np.all(qd_err[1:] < 0.5 * np.sqrt(np.mean(res.qd_true[m, 1:] ** 2, axis=0)) + 2.0)
    assert all(s == "fused camera+imu+pressure" for s in np.asarray(res.status)[m])
    assert np.median(res.frame_ms["total_cpu"]) < 10.0  # CPU time: the wall time grows with machine load


def test_dropped_camera_stream_does_not_stop_the_estimate() -> None:
    sim = SensorSimulator(CHAIN, plant_qs=PLANT, seed=2)
    pl = _pipeline(camera_timeout=0.2)
    res = run_pipeline(
        pl, sim, lambda t: heading_sweep(t, duration=4.0, turns=1.0), 4.0, step_hz=50.0, camera_gap=(1.5, 2.8)
    )
    status = np.asarray(res.status)
    gap = (res.t > 1.8) & (res.t < 2.8)
    assert gap.sum() > 20  # estimates keep coming without the camera
    assert all(s.startswith("degraded: imu+pressure (camera missing)") for s in status[gap])
    assert pl.health["camera"].dropouts >= 1
    # IMU + pressures still give the curvatures during the gap
    q_err = np.abs(res.q_est[gap] - res.q_true[gap])
    assert np.sqrt(np.mean(q_err[:, 1:] ** 2)) < 0.6
    after = res.t > 3.3
    assert all(s == "fused camera+imu+pressure" for s in status[after])
    assert np.sqrt(np.mean(np.sum((res.tip_est[after] - res.tip_true[after]) ** 2, axis=1))) < 1.0e-3


def test_missing_imu_gives_camera_only_and_no_sensor_holds() -> None:
    sim = SensorSimulator(CHAIN, plant_qs=None, seed=3)
    pl = Pipeline(CHAIN, PipelineConfig(), intr=camera.CameraIntrinsics.d435(), quasi_static=None)
    res = run_pipeline(
        pl, sim, lambda t: heading_sweep(t, duration=2.0), 1.5, step_hz=0.0, imu_gap=(0.0, 10.0)
    )
    assert res.status[-1] == "degraded: camera (imu missing)"
    m = res.t > 0.5
    assert np.sqrt(np.mean(np.sum((res.tip_est[m] - res.tip_true[m]) ** 2, axis=1))) < 1.0e-3
    held = pl.step(5.0)  # everything stale
    assert held.level == 2 and held.status.startswith("no sensor")
    assert np.allclose(held.q, res.q_est[-1])


@pytest.mark.parametrize(
    "rgb,depth,match",
    [
        (np.zeros((240, 424), np.uint8), np.zeros((240, 424), np.uint16), "colour image"),  # mono8 as colour
        (np.zeros((240, 424, 3), np.uint8), np.zeros((240, 424), np.float32), "depth image"),  # float depth
        (
            np.zeros((480, 848, 3), np.uint8),
            np.zeros((480, 848), np.uint16),
            "expected 424x240",
        ),  # wrong size
        (np.zeros((0, 0, 3), np.uint8), np.zeros((240, 424), np.uint16), "empty"),
    ],
)
def test_malformed_images_raise_a_clear_error(rgb: np.ndarray, depth: np.ndarray, match: str) -> None:
    pl = _pipeline()
    before = pl.filter.q.copy()
    with pytest.raises(ImageError, match=match) as info:
        pl.process_frame(0.0, rgb, depth)
    assert "\n" not in str(info.value)
    assert pl.health["camera"].errors == 1 and np.array_equal(pl.filter.q, before)


def test_core_does_not_import_rclpy() -> None:
    code = (
        "import sys; import soft_perception.core.pipeline, soft_perception.core.render, "
        "soft_perception.core.simulate; sys.exit('rclpy' in sys.modules)"
    )
    env_path = ":".join(sys.path)
    out = subprocess.run(
        [sys.executable, "-c", code], env={"PYTHONPATH": env_path}, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr


def test_late_camera_frame_is_carried_forward_not_fused_as_current() -> None:
    """A frame processed after newer IMU steps (camera latency in the ROS graph) updates the estimate with
    its innovation against the estimate of its own time; the estimate's time never goes back."""
    rate = np.array([0.0, 20.0, -10.0])  # [1/s, 1/(m s)]: bending fast, as on the eq. 3.61 circle
    q_of = lambda t: np.array([0.02, 5.0, 2.0]) + rate * t  # noqa: E731

    def run(late: float) -> tuple[float, float]:
        f = ComplementaryFilter(CHAIN, FilterConfig(time_constant=(0.1, 0.02)))
        worst, last_t = 0.0, -1.0
        for k in range(1, 200):
            t = 0.005 * k
            if k % 7 == 0:  # a frame taken `late` s ago, with the IMU axis of that time (as the pipeline)
                tf = t - late
                qf = q_of(tf)
                out = f.step(tf, marker=marker_position(CHAIN, qf, 0.012), tip_z=tip_pose(CHAIN, qf)[:3, 2])
            else:
                out = f.step(t, tip_z=tip_pose(CHAIN, q_of(t))[:3, 2])
            assert out.t >= last_t
            last_t = out.t
            if t > 0.3:
                worst = max(worst, float(np.abs(out.q - q_of(out.t))[1:].max()))
        return worst, last_t

    on_time, _ = run(0.0)
    late, t_last = run(0.06)
    assert t_last == pytest.approx(0.995)
    # without the carry-forward a 60 ms late frame lags 20 1/(m s) x 0.06 s = 1.2 1/m
    assert late < 0.5 and late < on_time + 0.4, (on_time, late)
