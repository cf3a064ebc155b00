"""The robot's coordinate frames as a TF tree (pure: numpy/scipy and the core kinematics).

Tree (parent -> child), names fixed here and in docs/ros_graph.md ("TF"):

- ``soft_base`` -> ``link1_tip`` -> ``link2_tip`` -> ... -> ``link<N>_tip``: the slice frame at the
  tip of every link (seed eq. 3.18 per link), each relative to the tip of the link before; these move
  with q (``/tf``).
- ``link<N>_tip`` -> ``soft_tip``: the IMU's tip frame (identity; ``/tf_static``).
- ``soft_base`` / ``link<i-1>_tip`` -> ``bellow<k>``: the centre of bellow k at the base of its link
  (azimuth ``-phi_k``, CONTRACT section 1), the ``frame_id`` of ``/bellow<k>/pressure`` (``/tf_static``).
- ``soft_base`` -> the camera's optical frame: found by the estimator's ArUco step (``/tf_static``).

Rotations are ``scipy.spatial.transform.Rotation``; quaternions are ``(x, y, z, w)`` (scalar last,
scipy's and ROS's order) everywhere in this package.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from soft_model.core.kinematics import pose

BASE_FRAME = "soft_base"
TIP_FRAME = "soft_tip"


def link_tip_frame(i: int) -> str:
    """Name of the frame at the tip of link ``i`` (1-based): ``link<i>_tip``."""
    if i < 1:
        raise ValueError(f"link index: got {i!r}, expected an integer >= 1")
    return f"link{i}_tip"


@dataclass(frozen=True)
class FrameTransform:
    """One edge of the TF tree: the pose of ``child`` in ``parent``.

    Attributes:
        parent, child: frame names.
        translation: origin of ``child`` in ``parent`` (3,) [m].
        quat_xyzw: orientation of ``child`` in ``parent`` (4,), unit, (x, y, z, w).
    """

    parent: str
    child: str
    translation: np.ndarray
    quat_xyzw: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.translation, float)
        qn = np.asarray(self.quat_xyzw, float)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise ValueError(f"translation of {self.child}: got {t!r}, expected 3 finite values [m]")
        if qn.shape != (4,) or not np.isfinite(qn).all() or abs(np.linalg.norm(qn) - 1.0) > 1e-6:
            raise ValueError(f"quat_xyzw of {self.child}: got {qn!r}, expected a unit (x, y, z, w)")
        object.__setattr__(self, "translation", t)
        object.__setattr__(self, "quat_xyzw", qn)

    def matrix(self) -> np.ndarray:
        """Homogeneous transform (4, 4): X_parent = T @ X_child."""
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(self.quat_xyzw).as_matrix()
        T[:3, 3] = self.translation
        return T


def transform_from_matrix(parent: str, child: str, T: np.ndarray) -> FrameTransform:
    """:class:`FrameTransform` of a homogeneous (4, 4) pose of ``child`` in ``parent``."""
    T = np.asarray(T, float)
    if T.shape != (4, 4):
        raise ValueError(f"pose of {child} in {parent}: got shape {T.shape}, expected (4, 4)")
    return FrameTransform(parent, child, T[:3, 3].copy(), Rotation.from_matrix(T[:3, :3]).as_quat())


def link_frames(body: object, q: np.ndarray) -> tuple[FrameTransform, ...]:
    """The moving frames: ``soft_base -> link1_tip -> ... -> link<N>_tip`` at configuration q.

    Args:
        body: the core ``Body`` (``lengths`` (N,) [m], ``n_links``). q: configuration (3N,).

    Returns:
        N transforms, link i's tip in the tip of link i-1 (link 1's in ``soft_base``).
    """
    lengths = np.asarray(body.lengths, float)  # type: ignore[attr-defined]
    sigma = np.cumsum(lengths)
    out = []
    g_prev = np.eye(4)
    parent = BASE_FRAME
    for i, s in enumerate(sigma, start=1):
        g = pose(body, q, float(s))  # type: ignore[arg-type]
        out.append(transform_from_matrix(parent, link_tip_frame(i), np.linalg.solve(g_prev, g)))
        g_prev, parent = g, link_tip_frame(i)
    return tuple(out)


def static_frames(description: object) -> tuple[FrameTransform, ...]:
    """The fixed frames of a ``RobotDescription``: ``soft_tip`` and every ``bellow<k>``.

    Bellow k of a link with m bellows (numbered link by link) sits at azimuth ``-phi_k``,
    ``phi_k = (k-1) 2 pi / m``, at ``bellow_radius`` from the backbone in the base plane of its link
    (CONTRACT section 1); its frame has the link base's orientation.
    """
    links = description.links  # type: ignore[attr-defined]
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    out = [FrameTransform(link_tip_frame(len(links)), TIP_FRAME, np.zeros(3), ident)]
    k = 0
    for i, link in enumerate(links, start=1):
        parent = BASE_FRAME if i == 1 else link_tip_frame(i - 1)
        m = int(link.bellows)
        for j in range(m):
            k += 1
            phi = 2.0 * np.pi * j / m
            r = float(link.bellow_radius)
            p = np.array([r * np.cos(phi), -r * np.sin(phi), 0.0])
            out.append(FrameTransform(parent, f"bellow{k}", p, ident))
    return tuple(out)
