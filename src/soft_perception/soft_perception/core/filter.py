"""Complementary filter of the seed (section 3.8.1): fuse ``q_dyn`` (IK of the camera tip marker and
the IMU tilt) with ``q_qs`` (quasi-static equilibrium of the measured pressures), estimate qdot.

One step at time t [s] with whatever measurements are available:

1. prediction ``q_pred = q_hat + (q_qs(t) - q_qs(t_prev))`` (the pressure-driven model carries the fast
   part; without pressures ``q_pred = q_hat``);
2. ``q_dyn = argmin |marker(q) - marker_meas|^2/s_p^2 + |z_tip(q) - z_imu|^2/s_t^2 + |q - q_pred|^2/s_q^2``
   (seed: inverse Jacobian solver on gamma_L; the IMU tilt and the weak prior keep it well posed when
   one sensor is missing: without the camera the elongation stays at the prediction);
3. ``q_hat = a q_pred + (1 - a) q_dyn`` with ``a = tau / (tau + dt)``: low-pass on q_dyn, high-pass on
   q_qs (``time_constant``); without pressures ``time_constant_no_pressure`` (default 0: no lag);
   with no camera and no IMU, ``q_hat`` relaxes to ``q_qs`` with ``qs_time_constant``;
4. ``qd_hat`` = first-order low-pass (``velocity_time_constant``) of the finite difference of q_hat.

Pure numpy; times are seconds. The filter never steps back: a measurement older than the last step (a
camera frame processed after newer IMU steps) is compared with the estimate of its own time (kept for
``HISTORY_S``) and its innovation is applied at the current time (delayed-measurement update).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from soft_model.core.dynamics import Body
from soft_model.core.kinematics import tip_position

from .tip import IkWeights, solve_ik


@dataclass(frozen=True)
class FilterConfig:
    """Filter gains and settings.

    Attributes:
        time_constant: complementary filter time constants with pressures (elongation, curvatures) [s]:
            the camera's elongation is noisier (it is the tip's distance along the robot, ~ 1/L of the
            position error), the curvatures are well observed by the IMU and lag more from the model error.
        time_constant_no_pressure: the same without pressures [s] (0: q_hat = q_dyn).
        qs_time_constant: relaxation of q_hat to q_qs when camera and IMU are both missing [s].
        velocity_time_constant: low-pass of the velocity estimate [s].
        position_std: marker position standard deviation [m].
        tilt_std: IMU tip-axis standard deviation [rad].
        prior_std: prior standard deviations (eps [-], kx [1/m], ky [1/m]) around the prediction.
        marker_offset: marker centre beyond the tip along the tip z axis [m].
        ik_iterations: maximum Levenberg-Marquardt iterations of the core IK.
    """

    time_constant: tuple[float, float] = (0.1, 0.02)
    time_constant_no_pressure: float = 0.0
    qs_time_constant: float = 1.0
    velocity_time_constant: float = 0.03
    position_std: float = 0.5e-3
    tilt_std: float = 0.01
    prior_std: tuple[float, float, float] = (0.2, 50.0, 50.0)
    marker_offset: float = 0.012
    ik_iterations: int = 10


@dataclass
class FilterOutput:
    """One filter step.

    Attributes:
        t: time [s].
        q: fused configuration (3N,).
        qd: velocity estimate (3N,) [1/s, 1/(m s)].
        q_dyn: IK estimate (3N,) or None (no camera and no IMU).
        q_qs: quasi-static estimate (3N,) or None (no pressures).
        used: sensors used in this step ("camera", "imu", "pressure").
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    q_dyn: np.ndarray | None
    q_qs: np.ndarray | None
    used: tuple[str, ...]


class ComplementaryFilter:
    """State of the complementary filter (see module docstring)."""

    HISTORY_S = 0.5
    """[s] past estimates kept for late measurements (older frames are fused at the current time)."""

    def __init__(
        self, chain: Body, cfg: FilterConfig = FilterConfig(), q0: np.ndarray | None = None
    ) -> None:
        """Args: chain: the robot (core ``Body``); cfg: gains; q0: initial estimate (default 0, (3N,))."""
        self.chain = chain
        self.cfg = cfg
        self.q = np.zeros(chain.nq) if q0 is None else np.asarray(q0, dtype=float).copy()
        self.qd = np.zeros(chain.nq)
        self.t: float | None = None
        self._qs_prev: np.ndarray | None = None
        self._t_dyn: float | None = None
        self._weights = IkWeights(cfg.position_std, cfg.tilt_std, cfg.prior_std)
        self._history: deque[tuple[float, np.ndarray]] = deque()

    def _estimate_at(self, t: float) -> np.ndarray | None:
        """The filter's estimate at an earlier time t (linear between stored steps; None: too old)."""
        h = self._history
        if not h or t < h[0][0]:
            return None
        ts = np.array([s[0] for s in h])
        k = int(np.searchsorted(ts, t))
        if k >= len(h):
            return h[-1][1].copy()
        if k == 0 or ts[k] == t:
            return h[k][1].copy()
        (t0, q0), (t1, q1) = h[k - 1], h[k]
        w = (t - t0) / (t1 - t0)
        return (1.0 - w) * q0 + w * q1

    def reset(self, q0: np.ndarray | None = None) -> None:
        """Forget the state."""
        self.q = np.zeros(self.chain.nq) if q0 is None else np.asarray(q0, dtype=float).copy()
        self.qd[:] = 0.0
        self.t = None
        self._qs_prev = None
        self._t_dyn = None
        self._history.clear()

    def step(
        self,
        t: float,
        marker: np.ndarray | None = None,
        tip_z: np.ndarray | None = None,
        q_qs: np.ndarray | None = None,
        position_std: float | None = None,
    ) -> FilterOutput:
        """One filter step.

        Args:
            t: time [s].
            marker: measured marker centre in soft_base [m], (3,), or None.
            tip_z: measured tip z axis in soft_base (unit), (3,), or None.
            q_qs: quasi-static estimate (3N,) from the current pressures, or None.
            position_std: override of the marker position standard deviation for this step [m].

        Returns:
            The fused estimate.
        """
        cfg = self.cfg
        first = self.t is None
        t_eff = t if first or t >= self.t else self.t  # type: ignore[operator]
        dt = 0.0 if first else t_eff - self.t  # type: ignore[operator]
        q_prev = self.q.copy()
        q_pred = self.q.copy()
        if q_qs is not None:
            q_qs = np.asarray(q_qs, dtype=float)
            if first:
                q_pred = q_qs.copy()
            elif self._qs_prev is not None:
                q_pred = q_pred + (q_qs - self._qs_prev)
        used = tuple(n for n, m in (("camera", marker), ("imu", tip_z), ("pressure", q_qs)) if m is not None)
        q_dyn = None
        if marker is not None or tip_z is not None:
            w = (
                self._weights
                if position_std is None
                else IkWeights(position_std, cfg.tilt_std, cfg.prior_std)
            )
            # a late measurement (a camera frame processed after newer IMU steps) is compared with the
            # estimate of its own time; its innovation is applied now (delayed-measurement update), so a
            # lagging configuration is never fused as the current one
            q_then = self._estimate_at(t) if not first and t < t_eff else None
            q_lin = q_pred if q_then is None else q_then
            q_dyn, _ = solve_ik(
                self.chain,
                marker=marker,
                tip_z=tip_z,
                q_prior=q_lin,
                q0=q_lin,
                marker_offset=cfg.marker_offset,
                weights=w,
                iterations=cfg.ik_iterations,
            )
            if q_then is not None:
                q_dyn = q_pred + (q_dyn - q_then)
            if q_qs is not None:
                tau = np.tile(
                    np.array([cfg.time_constant[0], cfg.time_constant[1], cfg.time_constant[1]]),
                    self.chain.n_links,
                )
            else:
                tau = np.full(self.chain.nq, cfg.time_constant_no_pressure)
            # blend over the time since the last measurement update (not since the last prediction step),
            # so that a 30 Hz camera between 100 Hz prediction steps keeps its designed weight
            dt_dyn = dt if self._t_dyn is None else t_eff - self._t_dyn
            a = (
                np.zeros(self.chain.nq)
                if first
                else np.where(tau > 0.0, tau / np.maximum(tau + dt_dyn, 1e-12), 0.0)
            )
            self.q = a * q_pred + (1.0 - a) * q_dyn
            self._t_dyn = t_eff
        elif q_qs is not None:
            a = 0.0 if first else cfg.qs_time_constant / (cfg.qs_time_constant + dt)
            self.q = a * q_pred + (1.0 - a) * q_qs
        # else: hold
        if q_qs is not None:
            self._qs_prev = q_qs.copy()
        if not first and dt > 0.0:
            b = cfg.velocity_time_constant / (cfg.velocity_time_constant + dt)
            self.qd = b * self.qd + (1.0 - b) * (self.q - q_prev) / dt
        self.t = t_eff
        self._history.append((t_eff, self.q.copy()))
        while len(self._history) > 2 and self._history[0][0] < t_eff - self.HISTORY_S:
            self._history.popleft()
        return FilterOutput(t_eff, self.q.copy(), self.qd.copy(), q_dyn, q_qs, used)

    def tip_position(self) -> np.ndarray:
        """Backbone tip (3,) [m] in soft_base of the current estimate."""
        return tip_position(self.chain, self.q)
