"""ArUco markers on the base plate: layout, detection and the camera-to-base transform.

Four 30 x 30 mm markers (seed section 3.8.1) lie on the underside of the base plate (the plane
z = 0 of ``soft_base``, facing +z, i.e. towards the hanging robot and the camera). Their corners are
known in ``soft_base``; one ``solvePnP`` over all corners seen (jointly, 4 per marker) gives the
pose of ``soft_base`` in the camera optical frame. :class:`BaseFrameEstimator` averages the pose over
frames and starts a new average when the markers moved (consistently different poses).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from .camera import CameraIntrinsics, check_color, invert

DICTIONARIES = {
    "DICT_4X4_50": cv2.aruco.DICT_4X4_50,
    "DICT_4X4_100": cv2.aruco.DICT_4X4_100,
    "DICT_5X5_50": cv2.aruco.DICT_5X5_50,
    "DICT_6X6_50": cv2.aruco.DICT_6X6_50,
}


@dataclass(frozen=True)
class MarkerLayout:
    """Where the ArUco markers are on the base plate (all in ``soft_base``, plane z = 0).

    Attributes:
        dictionary: OpenCV predefined dictionary name.
        ids: marker ids, shape (M,).
        centers: marker centres (x, y) [m], one pair per id.
        size: marker side incl. the black border [m] (seed: 30 mm).

    A marker's image "up" direction is -y of soft_base and its "right" direction +x, seen from
    below (+z), so the markers read unmirrored from the camera.
    """

    dictionary: str = "DICT_4X4_50"
    ids: tuple[int, ...] = (0, 1, 2, 3)
    centers: tuple[tuple[float, float], ...] = ((0.07, 0.07), (-0.07, 0.07), (-0.07, -0.07), (0.07, -0.07))
    size: float = 0.03

    def __post_init__(self) -> None:
        if self.dictionary not in DICTIONARIES:
            raise ValueError(
                f"aruco.dictionary: got {self.dictionary!r}, expected one of {', '.join(DICTIONARIES)}"
            )
        if len(self.ids) != len(self.centers) or not self.ids:
            raise ValueError(
                f"aruco.ids/centers: got {len(self.ids)} ids and {len(self.centers)} centres, "
                "expected the same number >= 1"
            )
        if not self.size > 0:
            raise ValueError(f"aruco.marker_size: got {self.size!r}, expected > 0 m")

    def corners_base(self, marker_id: int) -> np.ndarray:
        """(4, 3) corners [m] in soft_base in ArUco order (top-left, top-right, bottom-right, bottom-left)."""
        cx, cy = self.centers[self.ids.index(marker_id)]
        h = self.size / 2.0
        # image right = +x, image down = +y... seen from +z looking at -z: right = +x, down = -y
        return np.array(
            [[cx - h, cy + h, 0.0], [cx + h, cy + h, 0.0], [cx + h, cy - h, 0.0], [cx - h, cy - h, 0.0]]
        )

    def cv_dictionary(self) -> cv2.aruco.Dictionary:
        """The OpenCV dictionary object."""
        return cv2.aruco.getPredefinedDictionary(DICTIONARIES[self.dictionary])


@dataclass
class BaseFrameEstimate:
    """Result of one ArUco frame.

    Attributes:
        T_cam_base: (4, 4) pose of soft_base in the camera optical frame (X_cam = R X_base + t).
        ids: ids of the markers used.
        reprojection_px: RMS reprojection error [px].
    """

    T_cam_base: np.ndarray
    ids: list[int]
    reprojection_px: float


class ArucoDetector:
    """Detect the layout's markers and solve the pose of soft_base in the camera frame."""

    def __init__(self, layout: MarkerLayout, intr: CameraIntrinsics) -> None:
        """Args: layout: marker layout; intr: colour camera intrinsics."""
        self.layout = layout
        self.intr = intr
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        params.cornerRefinementWinSize = 3
        params.cornerRefinementMinAccuracy = 0.01
        params.cornerRefinementMaxIterations = 50
        params.minDistanceToBorder = 0  # OpenCV 5 misses markers 15 px from the edge otherwise
        self._detector = cv2.aruco.ArucoDetector(layout.cv_dictionary(), params)
        self._k = intr.k
        self._dist = np.zeros(5)

    def detect(self, rgb: np.ndarray) -> tuple[list[int], list[np.ndarray]]:
        """Marker ids of the layout and their (4, 2) image corners [px] found in an RGB image."""
        check_color(rgb)
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        corners, ids, _ = self._detector.detectMarkers(gray)
        out_ids: list[int] = []
        out_c: list[np.ndarray] = []
        if ids is None:
            return out_ids, out_c
        for c, i in zip(corners, ids.reshape(-1), strict=True):
            if int(i) in self.layout.ids and int(i) not in out_ids:
                out_ids.append(int(i))
                out_c.append(np.asarray(c, dtype=np.float64).reshape(4, 2))
        return out_ids, out_c

    def estimate(
        self, rgb: np.ndarray, depth: np.ndarray | None = None, guess: np.ndarray | None = None
    ) -> BaseFrameEstimate | None:
        """Pose of soft_base in the camera frame from all markers seen jointly, or None if none is seen.

        Without depth: ``solvePnP`` over all corners (SQPnP, IPPE for a single marker), refined by
        Levenberg-Marquardt. With the aligned depth image (RGB-D refinement, used by default): at
        424 x 240 a 30 mm marker is ~ 4 px per bit and the detected corners carry ~ 0.5 px errors that
        do not average out over frames (they are the same every frame), i.e. ~ 0.5 deg of plate tilt
        and ~ 2 mm at the tip. The plate plane is therefore fitted to the depth pixels around the
        markers (thousands of points, 0.3 mm noise each), the marker centres (intersection of the quad
        diagonals, unbiased to ~ 0.05 px) are intersected with that plane, and the pose is the
        weighted rigid fit (Kabsch) of the layout's centres plus the plate normal.

        Args:
            rgb: (H, W, 3) uint8 image.
            depth: (H, W) uint16 aligned depth [mm] or None.
            guess: previous T_cam_base (4, 4) to start the iterative PnP from.
        """
        ids, corners = self.detect(rgb)
        if not ids:
            return None
        obj = np.concatenate([self.layout.corners_base(i) for i in ids])
        img = np.concatenate(corners)
        if guess is not None:
            rvec0, _ = cv2.Rodrigues(guess[:3, :3])
            ok, rvec, tvec = cv2.solvePnP(
                obj,
                img,
                self._k,
                self._dist,
                rvec0.copy(),
                guess[:3, 3].reshape(3, 1).copy(),
                useExtrinsicGuess=True,
                flags=cv2.SOLVEPNP_ITERATIVE,
            )
        else:
            ok, rvec, tvec = cv2.solvePnP(
                obj, img, self._k, self._dist, flags=cv2.SOLVEPNP_SQPNP if len(ids) > 1 else cv2.SOLVEPNP_IPPE
            )
        if not ok:
            return None
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, self._k, self._dist, rvec, tvec)
        t = np.eye(4)
        t[:3, :3], _ = cv2.Rodrigues(rvec)
        t[:3, 3] = tvec.reshape(3)
        if depth is not None:
            refined = self._refine_with_depth(t, ids, corners, depth)
            if refined is not None:
                t = refined
        rv, _ = cv2.Rodrigues(t[:3, :3])
        proj, _ = cv2.projectPoints(obj, rv, t[:3, 3].reshape(3, 1), self._k, self._dist)
        err = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
        return BaseFrameEstimate(t, ids, err)

    def _refine_with_depth(
        self, t0: np.ndarray, ids: list[int], corners: list[np.ndarray], depth: np.ndarray
    ) -> np.ndarray | None:
        """RGB-D refinement of T_cam_base (see :meth:`estimate`); None if the depth does not support it."""
        intr = self.intr
        h, w = depth.shape
        mask = np.zeros((h, w), np.uint8)
        centres_px = []
        for c in corners:
            # projective centre: intersection of the diagonals
            p1, p3, p2, p4 = (np.append(c[k], 1.0) for k in (0, 2, 1, 3))
            x = np.cross(np.cross(p1, p3), np.cross(p2, p4))
            if abs(x[2]) < 1e-9:
                return None
            ctr = x[:2] / x[2]
            centres_px.append(ctr)
            quad = (ctr + 1.25 * (c - ctr)).astype(np.int32)  # marker plus part of its white margin
            cv2.fillConvexPoly(mask, quad, 1)
        vv, uu = np.nonzero(mask & (depth > 0))
        if len(vv) < 50:
            return None
        z = depth[vv, uu].astype(np.float64) * 1e-3
        pts = np.stack([(uu - intr.cx) / intr.fx * z, (vv - intr.cy) / intr.fy * z, z], axis=1)
        n_c, d = None, 0.0
        keep = np.ones(len(z), bool)
        for _ in range(3):  # plane fit with outlier rejection
            m = pts[keep].mean(axis=0)
            _, _, vt = np.linalg.svd(pts[keep] - m, full_matrices=False)
            n_c = vt[2]
            d = float(n_c @ m)
            res = pts @ n_c - d
            keep = np.abs(res) < max(3.0 * np.std(res[keep]), 1e-3)
        assert n_c is not None
        if d > 0:  # normal towards the camera: n.X = d < 0
            n_c, d = -n_c, -d
        if float(n_c @ t0[:3, 2]) < 0.9:  # disagrees with the PnP tilt: keep PnP
            return None
        cam_pts, base_pts = [], []
        lift = self.layout.size * 2.0
        for mid, ctr in zip(ids, centres_px, strict=True):
            ray = np.array([(ctr[0] - intr.cx) / intr.fx, (ctr[1] - intr.cy) / intr.fy, 1.0])
            x = ray * (d / float(n_c @ ray))
            cb = np.append(np.asarray(self.layout.centers[self.layout.ids.index(mid)], dtype=float), 0.0)
            cam_pts += [x, x + lift * n_c]
            base_pts += [cb, cb + np.array([0.0, 0.0, lift])]
        a, b = np.asarray(base_pts), np.asarray(cam_pts)
        if len(ids) == 1:
            # one marker: in-plane rotation from the PnP estimate, position and tilt from depth
            r_pnp = t0[:3, :3]
            a = np.vstack([a, a[0] + np.array([lift, 0.0, 0.0])])
            b = np.vstack([b, b[0] + lift * r_pnp[:, 0]])
        ma, mb = a.mean(axis=0), b.mean(axis=0)
        # least-squares rotation with b - mb = r (a - ma) (Kabsch), scipy's implementation
        r = Rotation.align_vectors(b - mb, a - ma)[0].as_matrix()
        out = np.eye(4)
        out[:3, :3] = r
        out[:3, 3] = mb - r @ ma
        return out


def _average_poses(poses: list[np.ndarray]) -> np.ndarray:
    """Mean of rigid transforms (4, 4): arithmetic mean of translations, chordal mean of rotations
    (``scipy.spatial.transform.Rotation.mean``)."""
    t = np.eye(4)
    t[:3, 3] = np.mean([p[:3, 3] for p in poses], axis=0)
    t[:3, :3] = Rotation.from_matrix(np.array([p[:3, :3] for p in poses])).mean().as_matrix()
    return t


@dataclass
class BaseFrameEstimator:
    """Running average of the camera-to-base transform, restarted when the markers move.

    Attributes:
        window: number of frames averaged.
        move_threshold_m, move_threshold_rad: a frame differs from the average when its translation
            or rotation differs by more than these.
        move_frames: that many consecutive differing frames restart the average (markers moved).
        max_reprojection_px: frames with a larger RMS reprojection error are rejected.
    """

    window: int = 30
    move_threshold_m: float = 0.004
    move_threshold_rad: float = 0.02
    move_frames: int = 5
    max_reprojection_px: float = 2.0
    _poses: deque = field(default_factory=deque, repr=False)
    _differing: list = field(default_factory=list, repr=False)
    _mean: np.ndarray | None = field(default=None, repr=False)
    restarts: int = 0

    def add(self, est: BaseFrameEstimate | None) -> None:
        """Add one frame's estimate (None: markers not seen; the average is kept)."""
        if est is None or est.reprojection_px > self.max_reprojection_px:
            return
        pose = est.T_cam_base
        if self._mean is not None and self._differs(pose):
            self._differing.append(pose)
            if len(self._differing) >= self.move_frames:
                self._poses = deque(self._differing, maxlen=self.window)
                self._differing = []
                self.restarts += 1
                self._mean = _average_poses(list(self._poses))
            return
        self._differing = []
        if self._poses.maxlen != self.window:
            self._poses = deque(self._poses, maxlen=self.window)
        self._poses.append(pose)
        self._mean = _average_poses(list(self._poses))

    def _differs(self, pose: np.ndarray) -> bool:
        assert self._mean is not None
        dt = np.linalg.norm(pose[:3, 3] - self._mean[:3, 3])
        dr = np.arccos(np.clip((np.trace(self._mean[:3, :3].T @ pose[:3, :3]) - 1.0) / 2.0, -1.0, 1.0))
        return bool(dt > self.move_threshold_m or dr > self.move_threshold_rad)

    @property
    def n_frames(self) -> int:
        """Frames in the current average."""
        return len(self._poses)

    @property
    def T_cam_base(self) -> np.ndarray | None:
        """(4, 4) averaged pose of soft_base in the camera frame, or None before the first detection."""
        return None if self._mean is None else self._mean.copy()

    @property
    def T_base_cam(self) -> np.ndarray | None:
        """(4, 4) averaged camera pose in soft_base, or None."""
        return None if self._mean is None else invert(self._mean)

    def reset(self) -> None:
        """Forget the average."""
        self._poses.clear()
        self._differing = []
        self._mean = None
