"""``soft-estimate BAG --out OUT_BAG``: run the estimator pipeline offline over a bag.

Reads the camera topics (colour, aligned depth, camera_info; realsense2_camera names), ``/imu/data``,
``/bellow<k>/pressure`` and ``/robot_description`` (or ``--description``) in time order, streams the
images (never all in memory), runs exactly the pipeline of the ``estimator`` node (same parameters:
``--params config/estimator.yaml``) and writes ``OUT_BAG`` with ``/joint_states`` (estimated q and
qdot, at the frames and at ``rate_hz`` between them) and ``/tip/position`` (measured, at the frames),
plus a copy of the bag's other non-image topics (``/robot_description``, pressures, IMU,
``/sim/joint_states``) so that the result is a contract bag on its own.

Exit status 0 on success; 1 with a one-line reason on standard error otherwise.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader

from soft_model import conversions as cv
from soft_model.bags import BagError, ContractBagWriter, typestore
from soft_model.tools.modelfile import description_from_yaml, load_description

from ..core.camera import ImageError
from ..core.pipeline import Estimate
from ..settings import EstimatorParams, build_pipeline, camera_info_intrinsics, decode_image, load_params


def run(
    bag: str | Path,
    out: str | Path,
    params: EstimatorParams,
    description: str | None = None,
    copy_inputs: bool = True,
) -> dict[str, Any]:
    """Run the pipeline over ``bag`` and write ``out``; returns a summary (frames, estimates, timings).

    Raises:
        BagError: unreadable bag, no description, no camera or IMU data.
    """
    store = typestore()
    desc = load_description(description) if description else None
    pipeline = None
    names: list[str] = []
    # the node's topic parameters are node-relative; a bag of the root namespace has them absolute
    color_t, depth_t, info_t, imu_t = (
        "/" + t.lstrip("/")
        for t in (params.color_topic, params.depth_topic, params.camera_info_topic, params.imu_topic)
    )
    image_topics = {color_t, depth_t, info_t}
    color: tuple[int, np.ndarray] | None = None
    depth: tuple[int, np.ndarray] | None = None
    pressures: np.ndarray | None = None
    p_stamp: np.ndarray | None = None
    t_data: float | None = None
    t_stepped: float | None = None
    n_frames = n_est = n_tip = n_img_err = 0
    frame_ms: list[float] = []
    step = 1.0 / params.rate_hz
    try:
        reader = Reader(Path(bag))
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several types; one line for the user
        raise BagError(
            f"{bag}: cannot open bag: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None
    try:
        with ContractBagWriter(out) as w:

            def publish(est: Estimate) -> None:
                nonlocal n_est, t_stepped
                t_ns = cv.s_to_ns(est.t)
                w.write_joint_state(t_ns, names, est.q, est.qd)
                n_est += 1
                t_stepped = est.t if t_stepped is None else max(t_stepped, est.t)

            def advance(t: float) -> None:
                """Timer steps of the node between frames: at most rate_hz, at data time."""
                if pipeline is None:
                    return
                if t_stepped is None or t >= t_stepped + step:
                    publish(pipeline.step(t))

            desc_written = False
            for conn, log_ns, raw in reader.messages():
                topic = conn.topic
                if topic in ("/joint_states", "/tip/position"):
                    continue  # replaced by the estimate
                if topic == "/robot_description":
                    if desc is None:
                        desc = description_from_yaml(cv.string_data(store.deserialize_cdr(raw, conn.msgtype)))
                    if not desc_written:
                        w.write_description(desc, log_ns)
                        desc_written = True
                    continue
                if copy_inputs and topic not in image_topics:
                    w.write_raw(topic, conn.msgtype, log_ns, raw)
                if desc is not None and not desc_written:
                    w.write_description(desc, log_ns)
                    desc_written = True
                if pipeline is None:
                    if desc is None:
                        continue
                    pipeline = build_pipeline(params, desc)
                    names = desc.joint_names()
                    pressures = np.full(desc.n_bellows, np.nan)
                    p_stamp = np.zeros(desc.n_bellows, dtype=np.int64)
                msg = store.deserialize_cdr(raw, conn.msgtype)
                stamp = cv.header_stamp_ns(msg) if hasattr(msg, "header") else 0
                stamp = stamp or log_ns
                t = cv.ns_to_s(stamp)
                if topic == imu_t:
                    imu = cv.imu_to_arrays(msg)
                    if imu.has_orientation:
                        pipeline.add_imu(t, imu.quat_xyzw, imu.gyro)
                        t_data = t if t_data is None else max(t_data, t)
                        advance(t_data)
                elif topic.startswith("/bellow") and topic.endswith("/pressure") and pressures is not None:
                    k = int(topic[len("/bellow") : -len("/pressure")]) - 1
                    if 0 <= k < len(pressures):
                        pressures[k] = cv.fluid_pressure_to_array(msg)[0]
                        p_stamp[k] = stamp  # type: ignore[index]
                        if k == len(pressures) - 1 and np.all(np.isfinite(pressures)):
                            tp = cv.ns_to_s(int(p_stamp.max()))  # type: ignore[union-attr]
                            pipeline.add_pressures(tp, pressures.copy())
                            t_data = tp if t_data is None else max(t_data, tp)
                            advance(t_data)
                elif topic == info_t:
                    pipeline.set_intrinsics(camera_info_intrinsics(msg))
                elif topic in (color_t, depth_t) and params.use_camera:
                    kind = "color" if topic == color_t else "depth"
                    try:
                        arr = decode_image(msg, kind)
                    except cv.ImageError as exc:
                        n_img_err += 1
                        pipeline.health["camera"].errors += 1
                        pipeline.health["camera"].last_error = str(exc)
                        continue
                    if kind == "color":
                        color = (stamp, arr)
                    else:
                        depth = (stamp, arr)
                    if color is not None and depth is not None and abs(color[0] - depth[0]) < 20_000_000:
                        (fs, rgb), (_, dimg) = color, depth
                        color = depth = None
                        try:
                            t0 = time.perf_counter()
                            est = pipeline.process_frame(cv.ns_to_s(fs), rgb, dimg)
                            frame_ms.append((time.perf_counter() - t0) * 1e3)
                        except ImageError:
                            n_img_err += 1
                            continue
                        n_frames += 1
                        publish(est)
                        if est.frame is not None and est.frame.tip_base is not None:
                            w.write_tip(fs, est.frame.tip_base)
                            n_tip += 1
    finally:
        reader.close()
    if desc is None:
        raise BagError(f"{bag}: no /robot_description in the bag, give --description")
    if n_est == 0:
        raise BagError(f"{bag}: no IMU, pressure or camera data the estimator could use")
    return {
        "frames": n_frames,
        "estimates": n_est,
        "tips": n_tip,
        "image_errors": n_img_err,
        "frame_ms_mean": float(np.mean(frame_ms)) if frame_ms else None,
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``soft-estimate``."""
    ap = argparse.ArgumentParser(prog="soft-estimate", description=__doc__.splitlines()[0])
    ap.add_argument("bag", help="input bag (camera topics, /imu/data, /bellow<k>/pressure)")
    ap.add_argument("--out", required=True, help="output bag directory (must not exist)")
    ap.add_argument("--params", default=None, help="estimator parameters YAML (config/estimator.yaml layout)")
    ap.add_argument("--description", default=None, help="robot description YAML if the bag has none")
    ap.add_argument("--no-camera", action="store_true", help="do not use the camera")
    ap.add_argument("--no-imu", action="store_true", help="do not use the IMU")
    ap.add_argument("--no-pressure", action="store_true", help="do not use the pressures")
    ap.add_argument("--no-copy", action="store_true", help="write only /joint_states and /tip/position")
    a = ap.parse_args(argv)
    if Path(a.out).exists():
        print(f"soft-estimate: {a.out} exists, expected a new directory", file=sys.stderr)
        return 1
    over: dict[str, Any] = {}
    if a.no_camera:
        over["use_camera"] = False
    if a.no_imu:
        over["use_imu"] = False
    if a.no_pressure:
        over["use_pressure"] = False
    try:
        params = load_params(a.params, over)
        summary = run(a.bag, a.out, params, a.description, copy_inputs=not a.no_copy)
    except (BagError, ValueError, OSError) as exc:
        print(
            f"soft-estimate: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr
        )
        return 1
    ms = summary["frame_ms_mean"]
    print(
        f"soft-estimate: {summary['frames']} frames, {summary['estimates']} estimates, {summary['tips']} tip "
        f"positions, {summary['image_errors']} bad images"
        + (f", {ms:.2f} ms per frame" if ms else "")
        + f" -> {a.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
