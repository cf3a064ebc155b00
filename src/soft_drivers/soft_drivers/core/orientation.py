"""Quaternion helpers and a complementary (Mahony-type) attitude filter, numpy only.

Quaternions are (w, x, y, z), unit norm, and ``q`` is the orientation of the sensor (tip)
frame in the reference frame: a vector v_s in sensor coordinates is ``R(q) @ v_s`` in the
reference frame (``soft_base`` for the tip IMU).

The IMU node's default filter is :class:`VqfFilter`, the maintained VQF (Laidig & Seel 2023,
``vqf`` on PyPI, C++ core) in ``soft_base``: on the simulated bending trunk it has about half the
tilt error of our :class:`ComplementaryFilter` without a gyro bias and a lower 95th percentile with
an uncalibrated one, estimates the gyro bias itself at rest and in motion, and costs ~2 us per
sample instead of ~70 us (``benchmarks/bench_orientation.py``, docs/drivers.md). The complementary
filter stays as the numpy-only option (``filter:=complementary``) and as the reference the tests
check the adapter against.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (= inverse of a unit quaternion)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix R(q) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_rotvec(rv: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation vector [rad] (axis * angle)."""
    rv = np.asarray(rv, dtype=float)
    angle = float(np.linalg.norm(rv))
    if angle < 1e-12:
        return np.array([1.0, 0.5 * rv[0], 0.5 * rv[1], 0.5 * rv[2]]) / np.sqrt(1.0 + 0.25 * angle**2)
    axis = rv / angle
    return np.concatenate(([np.cos(angle / 2.0)], np.sin(angle / 2.0) * axis))


def quat_from_two_vectors(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation q with R(q) a/|a| = b/|b|."""
    a = np.asarray(a, dtype=float) / np.linalg.norm(a)
    b = np.asarray(b, dtype=float) / np.linalg.norm(b)
    c = float(np.dot(a, b))
    if c < -1.0 + 1e-9:  # opposite: rotate pi about any axis orthogonal to a
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return np.array([0.0, *axis])
    q = np.array([1.0 + c, *np.cross(a, b)])
    return q / np.linalg.norm(q)


def tilt_error(q_est: np.ndarray, q_true: np.ndarray, down: Sequence[float] = (0.0, 0.0, 1.0)) -> float:
    """Angle [rad] between the reference direction ``down`` seen in the two sensor frames
    (the part of an attitude error that gravity makes observable; yaw about ``down`` is not)."""
    d = np.asarray(down, dtype=float) / np.linalg.norm(down)
    u = quat_to_matrix(q_est).T @ d
    v = quat_to_matrix(q_true).T @ d
    return float(np.arccos(np.clip(np.dot(u, v), -1.0, 1.0)))


class ComplementaryFilter:
    """Explicit complementary filter on SO(3) (Mahony et al. 2008) with gyro-bias integral.

    The gyro is integrated; the tilt is pulled towards the accelerometer's direction with gain
    ``kp`` [1/s] (time constant ~1/kp) while |accel| is within ``accel_gate`` (fraction of
    |gravity|, to ignore strong accelerations). ``ki`` [1/s^2] estimates a residual gyro bias.
    ``gravity`` [m/s^2] is the gravity vector in the reference frame; at rest the accelerometer
    senses ``-gravity`` rotated into the sensor frame.
    """

    def __init__(
        self,
        gravity: Sequence[float] = (0.0, 0.0, 9.81),
        kp: float = 2.0,
        ki: float = 0.0,
        accel_gate: tuple[float, float] = (0.8, 1.2),
    ) -> None:
        g = np.asarray(gravity, dtype=float)
        if not np.linalg.norm(g) > 0.0:
            raise ValueError("gravity must be a non-zero vector")
        self.g_norm = float(np.linalg.norm(g))
        self.d_ref = -g / self.g_norm  # direction of the specific force at rest, reference frame
        self.kp = float(kp)
        self.ki = float(ki)
        self.accel_gate = accel_gate
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.bias = np.zeros(3)
        self.initialized = False

    def reset(self, accel: np.ndarray | None = None) -> None:
        """Start from the tilt of ``accel`` [m/s^2] (smallest rotation, no yaw), or identity."""
        self.bias = np.zeros(3)
        if accel is None or not np.linalg.norm(accel) > 0.0:
            self.q = np.array([1.0, 0.0, 0.0, 0.0])
        else:
            self.q = quat_from_two_vectors(np.asarray(accel, dtype=float), self.d_ref)
        self.initialized = True

    def update(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
        """One step with gyro [rad/s] and accel [m/s^2] in the sensor frame, dt [s]; returns q."""
        gyro = np.asarray(gyro, dtype=float)
        accel = np.asarray(accel, dtype=float)
        if not self.initialized:
            self.reset(accel)
            return self.q.copy()
        omega = gyro - self.bias
        a_n = float(np.linalg.norm(accel))
        if self.accel_gate[0] * self.g_norm <= a_n <= self.accel_gate[1] * self.g_norm:
            v_meas = accel / a_n
            v_est = quat_to_matrix(self.q).T @ self.d_ref
            e = np.cross(v_meas, v_est)
            omega = omega + self.kp * e
            self.bias = self.bias - self.ki * e * dt
        self.q = quat_multiply(self.q, quat_from_rotvec(omega * dt))
        self.q /= np.linalg.norm(self.q)
        if self.q[0] < 0.0:
            self.q = -self.q
        return self.q.copy()


class VqfFilter:
    """VQF 6D (gyro + accelerometer) orientation of the sensor in ``soft_base``.

    VQF's earth frame has z along the specific force at rest (up) and the heading of its first
    sample; ``soft_base``'s gravity is a parameter (z down for a hanging robot). The output is
    ``C * q_vqf`` with C fixed at the first sample so that the output starts where
    :class:`ComplementaryFilter` starts: the smallest rotation taking the first accelerometer
    reading to ``-gravity/|gravity|`` (no yaw: tip frame = base frame for a robot at rest). Then at
    rest ``R(q).T @ (-gravity)`` is the accelerometer reading; yaw about gravity is gyro-only.

    Args:
        gravity: gravity vector in ``soft_base`` [m/s^2]. sample_period: sensor period [s] (VQF
        assumes a fixed rate). tau_acc: accelerometer time constant [s] (VQF's tauAcc, default 3).
        bias_estimation: VQF's rest and motion gyro-bias estimation.
    """

    def __init__(
        self,
        gravity: Sequence[float] = (0.0, 0.0, 9.81),
        sample_period: float = 0.005,
        tau_acc: float = 3.0,
        bias_estimation: bool = True,
    ) -> None:
        g = np.asarray(gravity, dtype=float)
        if not np.linalg.norm(g) > 0.0:
            raise ValueError("gravity must be a non-zero vector")
        if not sample_period > 0.0:
            raise ValueError(f"sample_period: got {sample_period!r}, expected > 0 s")
        self.ts, self.tau_acc, self.bias_estimation = float(sample_period), float(tau_acc), bias_estimation
        self.d_ref = -g / np.linalg.norm(g)
        self._new()

    def _new(self) -> None:
        from vqf import VQF

        self.vqf = VQF(self.ts, tauAcc=self.tau_acc, restBiasEstEnabled=self.bias_estimation,
                       motionBiasEstEnabled=self.bias_estimation)
        self.c: np.ndarray | None = None  # fixed at the first sample
        self.q = np.array([1.0, 0.0, 0.0, 0.0])

    @property
    def bias(self) -> np.ndarray:
        """VQF's gyro-bias estimate (3,) [rad/s] in the sensor frame."""
        return np.asarray(self.vqf.getBiasEstimate()[0], dtype=float)

    def reset(self, accel: np.ndarray | None = None) -> None:
        """Start again (VQF aligns its tilt to the accelerometer within its first samples)."""
        self._new()

    def update(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
        """One sample: gyro [rad/s] and accel [m/s^2] in the sensor frame (``dt`` is the fixed
        ``sample_period``); returns q (w, x, y, z) of the sensor in ``soft_base``."""
        accel = np.ascontiguousarray(accel, dtype=float)
        self.vqf.update(np.ascontiguousarray(gyro, dtype=float), accel)
        q_vqf = np.asarray(self.vqf.getQuat6D(), dtype=float)
        if self.c is None:
            start = quat_from_two_vectors(accel, self.d_ref) if np.linalg.norm(accel) > 0 else self.q
            self.c = quat_multiply(start, quat_conj(q_vqf))
        q = quat_multiply(self.c, q_vqf)
        self.q = q / np.linalg.norm(q)
        if self.q[0] < 0.0:
            self.q = -self.q
        return self.q.copy()

