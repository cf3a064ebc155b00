"""Render a simulated RGB-D camera bag from a known q(t), with ground truth (for tests and benchmarks).

``python -m soft_perception.tools.make_camera_bag OUT_BAG [--duration 10] [--camera-hz 30] [--stride 1]``

Writes, from :func:`soft_perception.core.simulate.heading_sweep` (or any ``q_of_t``):
``/robot_description``, ``/camera/camera/color/image_raw`` (rgb8),
``/camera/camera/aligned_depth_to_color/image_raw`` (16UC1 mm), ``/camera/camera/color/camera_info``,
``/imu/data`` (noisy tip orientation and gyro), ``/bellow<k>/pressure`` (pressures that hold q in a
linear quasi-static plant) and ``/sim/joint_states`` (true q and qdot) — no plant node needed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from soft_model import conversions as cv
from soft_model.bags import BagError, ContractBagWriter
from soft_model.core.description import RobotDescription, trunk_description
from soft_model.core.dynamics import Body

from ..core.camera import (
    CAMERA_INFO_TYPE,
    COLOR_INFO_TOPIC,
    COLOR_TOPIC,
    DEPTH_TOPIC,
    IMAGE_TYPE,
    OPTICAL_FRAME,
)
from ..core.quasi_static import LinearQuasiStatic
from ..core.simulate import SensorSimulator, heading_sweep


def make_camera_bag(
    path: str | Path,
    desc: RobotDescription | None = None,
    q_of_t: Callable[[np.ndarray], np.ndarray] | None = None,
    duration: float = 10.0,
    *,
    camera_hz: float = 30.0,
    imu_hz: float = 100.0,
    pressure_hz: float = 100.0,
    truth_hz: float = 100.0,
    stride: int = 1,
    seed: int = 0,
    t0_ns: int = 1_000_000_000,
) -> Path:
    """Write a simulated bag and return its path.

    Args:
        path: bag directory to create (must not exist).
        desc: robot (default: the seed's one-link trunk).
        q_of_t: trajectory t (T,) [s] -> q (T, 3N) (default: a heading sweep over ``duration``).
        duration: length [s].
        camera_hz, imu_hz, pressure_hz, truth_hz: stream rates [Hz].
        stride: write every n-th camera frame only (smaller, faster bags).
        seed: noise seed.
        t0_ns: time of the first message [ns].
    """
    desc = desc or trunk_description()
    chain = Body.from_description(desc)
    if q_of_t is None:

        def q_of_t(t: np.ndarray) -> np.ndarray:
            return heading_sweep(
                t,
                n_links=desc.n_links,
                length=chain.total_length / desc.n_links,
                duration=duration,
                turns=max(duration / 10.0, 1.0),
            )

    plant = LinearQuasiStatic.from_description(desc)
    sim = SensorSimulator(chain, plant_qs=plant, seed=seed)
    names = desc.joint_names()

    def q_qd(t: float) -> tuple[np.ndarray, np.ndarray]:
        h = 1e-4
        qa = q_of_t(np.array([t - h, t, t + h]))
        return qa[1], (qa[2] - qa[0]) / (2 * h)

    events: list[tuple[float, int]] = []
    for kind, rate in ((0, pressure_hz), (1, imu_hz), (2, camera_hz), (3, truth_hz)):
        ts = np.arange(0.0, duration, 1.0 / rate)
        events += [(float(t), kind) for k, t in enumerate(ts) if kind != 2 or k % stride == 0]
    events.sort()
    with ContractBagWriter(path) as bag:
        bag.write_description(desc, t0_ns)
        for t, kind in events:
            t_ns = t0_ns + int(round(t * 1e9))
            q, qd = q_qd(t)
            if kind == 0:
                bag.write_pressures(t_ns, sim.pressures(q), variance=sim.sensor_noise.pressure_std**2)
            elif kind == 1:
                quat, w = sim.imu(q, qd)
                bag.write_imu(
                    t_ns,
                    quat,
                    w,
                    np.zeros(3),
                    quat_cov=sim.sensor_noise.imu_tilt_std**2,
                    gyro_cov=sim.sensor_noise.gyro_std**2,
                )
            elif kind == 2:
                rgb, depth = sim.frame(q, qd)
                intr, fr = sim.intr, OPTICAL_FRAME
                info = cv.fill_camera_info(
                    bag.new(CAMERA_INFO_TYPE), intr.width, intr.height, intr.k, t_ns=t_ns, frame_id=fr
                )
                bag.write(COLOR_INFO_TOPIC, info, t_ns)
                for topic, img in ((COLOR_TOPIC, rgb), (DEPTH_TOPIC, depth)):
                    bag.write(topic, cv.fill_image(bag.new(IMAGE_TYPE), img, t_ns=t_ns, frame_id=fr), t_ns)
            else:
                bag.write_joint_state(t_ns, names, q, qd, topic="/sim/joint_states")
    return Path(path)


def main(argv: list[str] | None = None) -> int:
    """CLI entry point (``python -m soft_perception.tools.make_camera_bag``)."""
    ap = argparse.ArgumentParser(prog="make_camera_bag", description=__doc__.splitlines()[0])
    ap.add_argument("out", help="bag directory to create")
    ap.add_argument("--duration", type=float, default=10.0, help="length [s] (default 10)")
    ap.add_argument("--camera-hz", type=float, default=30.0, help="camera rate [Hz] (default 30)")
    ap.add_argument("--stride", type=int, default=1, help="keep every n-th frame (default 1)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if Path(a.out).exists():
        print(f"make_camera_bag: {a.out} exists, expected a new directory", file=sys.stderr)
        return 1
    try:
        make_camera_bag(a.out, duration=a.duration, camera_hz=a.camera_hz, stride=a.stride, seed=a.seed)
    except (BagError, ValueError, OSError) as exc:
        print(f"make_camera_bag: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
