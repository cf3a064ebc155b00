"""Estimator settings shared by the ``estimator`` node and ``soft-estimate`` (no ROS layer here).

:class:`EstimatorParams` is the one parameter table: a frozen dataclass whose fields carry their
description, unit, range and choices (:class:`ParamDoc`, made by :func:`param`). Only the node
(``ros/estimator_node.py``) turns it into a ``soft_model.ros.params`` spec and calls
``declare_and_read`` on it; the offline tool reads the same YAML (``config/estimator.yaml``) with
:func:`load_params`. Nothing here imports a ROS-layer module, so tools can import it.
:func:`build_pipeline` turns the parameters and a robot description into a
:class:`~soft_perception.core.pipeline.Pipeline`; :func:`decode_image` and :func:`camera_info_intrinsics`
are the camera message inputs of both (through ``soft_model.conversions``).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from soft_model import conversions as cv
from soft_model.core.dynamics import Body

from .core.aruco import MarkerLayout
from .core.camera import COLOR_INFO_TOPIC, COLOR_TOPIC, DEPTH_TOPIC, CameraIntrinsics
from .core.filter import FilterConfig
from .core.marker import MarkerConfig
from .core.pipeline import Pipeline, PipelineConfig
from .core.quasi_static import LinearQuasiStatic, ModelQuasiStatic

_DOC = "soft_perception_param"


@dataclass(frozen=True)
class ParamDoc:
    """What a parameter means (the arguments of ``soft_model.ros.params.param`` besides the default).

    Attributes:
        description: one sentence; unit: SI unit ("" if dimensionless);
        range: inclusive (low, high) for numbers, or None; choices: allowed values, or None.
    """

    description: str
    unit: str = ""
    range: tuple[float, float] | None = None
    choices: tuple[Any, ...] | None = None


def param(
    default: Any,
    description: str,
    *,
    unit: str = "",
    range: tuple[float, float] | None = None,  # noqa: A002 - the ROS word
    choices: Sequence[Any] | None = None,
) -> Any:
    """A dataclass field with its :class:`ParamDoc` (same arguments as ``soft_model.ros.params.param``)."""
    doc = ParamDoc(description, unit, range, None if choices is None else tuple(choices))
    return dataclasses.field(default=default, metadata={_DOC: doc})


def param_doc(f: dataclasses.Field) -> ParamDoc:
    """The :class:`ParamDoc` of a field of :class:`EstimatorParams`."""
    return f.metadata.get(_DOC) or ParamDoc(f.name)


@dataclass(frozen=True)
class EstimatorParams:
    """Parameters of the estimator node (see config/estimator.yaml)."""

    color_topic: str = param(COLOR_TOPIC.lstrip("/"), "colour image topic (rgb8 or bgr8)")
    depth_topic: str = param(DEPTH_TOPIC.lstrip("/"), "aligned depth image topic (16UC1 mm or 32FC1 m)")
    camera_info_topic: str = param(COLOR_INFO_TOPIC.lstrip("/"), "colour camera_info topic")
    imu_topic: str = param("imu/data", "tip IMU topic (orientation of the tip frame in soft_base)")
    rate_hz: float = param(
        100.0, "filter step and /joint_states rate between camera frames", unit="Hz", range=(1.0, 1000.0)
    )
    use_camera: bool = param(True, "use the camera (tip marker)")
    use_imu: bool = param(True, "use the IMU (tip tilt)")
    use_pressure: bool = param(True, "use the measured pressures (quasi-static estimate)")
    camera_timeout: float = param(0.5, "camera considered missing after", unit="s", range=(0.01, 60.0))
    imu_timeout: float = param(0.1, "IMU considered missing after", unit="s", range=(0.001, 60.0))
    pressure_timeout: float = param(0.1, "pressures considered missing after", unit="s", range=(0.001, 60.0))
    time_constant_elongation: float = param(
        0.1, "complementary filter time constant, elongation", unit="s", range=(0.0, 100.0)
    )
    time_constant_curvature: float = param(
        0.02, "complementary filter time constant, curvatures", unit="s", range=(0.0, 100.0)
    )
    time_constant_no_pressure: float = param(
        0.0, "filter time constant without pressures", unit="s", range=(0.0, 100.0)
    )
    qs_time_constant: float = param(
        1.0, "relaxation to the quasi-static estimate without camera and IMU", unit="s", range=(0.001, 100.0)
    )
    velocity_time_constant: float = param(
        0.03, "low-pass of the velocity estimate", unit="s", range=(0.0, 10.0)
    )
    position_std: float = param(0.5e-3, "tip marker position standard deviation", unit="m", range=(1e-6, 1.0))
    tilt_std: float = param(0.01, "IMU tilt standard deviation", unit="rad", range=(1e-5, 1.0))
    marker_radius: float = param(0.010, "tip marker sphere radius", unit="m", range=(1e-3, 0.1))
    marker_offset: float = param(
        0.012, "marker centre beyond the tip along the tip z axis", unit="m", range=(0.0, 0.2)
    )
    marker_hue_min: int = param(45, "marker hue range low (OpenCV hue 0..180)", range=(0, 180))
    marker_hue_max: int = param(85, "marker hue range high (OpenCV hue 0..180)", range=(0, 180))
    aruco_dictionary: str = param(
        "DICT_4X4_50",
        "ArUco dictionary",
        choices=("DICT_4X4_50", "DICT_4X4_100", "DICT_5X5_50", "DICT_6X6_50"),
    )
    aruco_ids: tuple[int, ...] = param((0, 1, 2, 3), "ArUco marker ids on the base plate")
    aruco_centers: tuple[float, ...] = param(
        (0.07, 0.07, -0.07, 0.07, -0.07, -0.07, 0.07, -0.07),
        "marker centres x1, y1, x2, y2, ... in soft_base (plane z = 0)",
        unit="m",
    )
    aruco_marker_size: float = param(0.03, "ArUco marker side", unit="m", range=(0.001, 1.0))
    aruco_every: int = param(
        15, "ArUco cadence once the base frame converged", unit="frames", range=(1, 10000)
    )
    aruco_min_frames: int = param(30, "frames averaged for the base frame", unit="frames", range=(1, 10000))
    aruco_use_depth: bool = param(True, "refine the ArUco pose with the plate plane from depth")
    quasi_static: str = param("linear", "source of q_qs", choices=("linear", "model", "none"))
    model_file: str = param("", "model file for quasi_static: model (full statics, with gravity)")
    k_e: tuple[float, ...] = param(
        (13.0,), "linear quasi-static: elongation stiffness per link (one value: all)", unit="J"
    )
    k_b: tuple[float, ...] = param((0.06,), "linear quasi-static: bending stiffness per link", unit="N m/rad")
    a_eps: tuple[float, ...] = param(
        (), "linear quasi-static: a_eps per link (empty: L * bellow_area)", unit="m^3"
    )
    a_kappa: tuple[float, ...] = param(
        (), "linear quasi-static: a_kappa per link (empty: geometric)", unit="m^4"
    )
    diagnostics_rate_hz: float = param(1.0, "/diagnostics rate", unit="Hz", range=(0.01, 100.0))


def build_pipeline(p: EstimatorParams, desc: Any) -> Pipeline:
    """Pipeline from the node parameters and a RobotDescription (also used by soft-estimate)."""
    n = desc.n_links
    if len(p.aruco_centers) != 2 * len(p.aruco_ids):
        raise ValueError(
            f"parameter aruco_centers: got {len(p.aruco_centers)} numbers, expected "
            f"{2 * len(p.aruco_ids)} (x, y per id)"
        )
    layout = MarkerLayout(
        p.aruco_dictionary,
        tuple(int(i) for i in p.aruco_ids),
        tuple((p.aruco_centers[2 * k], p.aruco_centers[2 * k + 1]) for k in range(len(p.aruco_ids))),
        p.aruco_marker_size,
    )
    fcfg = FilterConfig(
        time_constant=(p.time_constant_elongation, p.time_constant_curvature),
        time_constant_no_pressure=p.time_constant_no_pressure,
        qs_time_constant=p.qs_time_constant,
        velocity_time_constant=p.velocity_time_constant,
        position_std=p.position_std,
        tilt_std=p.tilt_std,
        marker_offset=p.marker_offset,
    )
    cfg = PipelineConfig(
        use_camera=p.use_camera,
        use_imu=p.use_imu,
        use_pressure=p.use_pressure,
        camera_timeout=p.camera_timeout,
        imu_timeout=p.imu_timeout,
        pressure_timeout=p.pressure_timeout,
        aruco_min_frames=p.aruco_min_frames,
        aruco_every=p.aruco_every,
        aruco_use_depth=p.aruco_use_depth,
        marker=MarkerConfig(radius=p.marker_radius, hue_range=(p.marker_hue_min, p.marker_hue_max)),
        layout=layout,
        filter=fcfg,
    )

    def per_link(v: tuple[float, ...], what: str) -> tuple[float, ...] | None:
        if not v:
            return None
        if len(v) == 1:
            return v * n
        if len(v) != n:
            raise ValueError(f"parameter {what}: got {len(v)} values, expected 1 or {n} (links)")
        return v

    qs: LinearQuasiStatic | ModelQuasiStatic | None = None
    if p.quasi_static == "linear":
        qs = LinearQuasiStatic.from_description(
            desc,
            per_link(p.k_e, "k_e"),
            per_link(p.k_b, "k_b"),
            per_link(p.a_eps, "a_eps"),
            per_link(p.a_kappa, "a_kappa"),
        )
    elif p.quasi_static == "model":
        qs = model_quasi_static(p.model_file)
    return Pipeline(Body.from_description(desc), cfg, quasi_static=qs)


def model_quasi_static(model_file: str) -> ModelQuasiStatic:
    """q_qs from the model file's statics (``soft_model.core.statics.equilibrium``), warm-started, cached."""
    if not model_file:
        raise ValueError("parameter model_file: empty, expected a model file for quasi_static: model")
    from soft_model.tools.modelfile import load_model

    return ModelQuasiStatic(load_model(model_file), reuse_pa=50.0, max_nfev=50)


def load_params(path: str | None, overrides: dict[str, Any] | None = None) -> EstimatorParams:
    """EstimatorParams from a ROS params file (``estimator: ros__parameters:`` or ``/**:``) plus overrides.

    Raises:
        ValueError: unknown parameter names, wrong types, or an unreadable file (one line).
    """
    values: dict[str, Any] = {}
    if path:
        try:
            data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"--params {path}: {str(exc).splitlines()[0]}") from None
        for key in ("estimator", "/estimator", "/**"):
            if isinstance(data.get(key), dict) and "ros__parameters" in data[key]:
                values.update(data[key]["ros__parameters"] or {})
    values.update(overrides or {})
    fields = {f.name.replace("__", "."): f for f in dataclasses.fields(EstimatorParams)}
    hints = typing.get_type_hints(EstimatorParams)
    kwargs: dict[str, Any] = {}
    for name, v in values.items():
        if name not in fields:
            raise ValueError(f"parameter {name}: unknown, expected one of {', '.join(sorted(fields))}")
        f = fields[name]
        tp = hints[f.name]
        if typing.get_origin(tp) is tuple:
            v = tuple(v) if isinstance(v, (list, tuple)) else (v,)
        elif tp is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        kwargs[f.name] = v
    return EstimatorParams(**kwargs)


def decode_image(msg: Any, kind: str) -> np.ndarray:
    """Image message -> (H, W, 3) uint8 RGB (``kind`` "color") or (H, W) uint16 depth [mm] ("depth").

    Raises:
        soft_model.conversions.ImageError: wrong encoding for the stream, empty, or a bad buffer.
    """
    expect = cv.COLOR_ENCODINGS if kind == "color" else cv.DEPTH_ENCODINGS
    return cv.image_to_array(msg, expect, f"{kind} image")


def camera_info_intrinsics(msg: Any) -> CameraIntrinsics:
    """CameraInfo message -> intrinsics (K; distortion ignored). Raises an ImageError (ValueError)."""
    return CameraIntrinsics.from_k(*cv.camera_info_to_k(msg))
