"""Passivity-based adaptive control (Slotine-Li) of the seed's section 3.7 (eq. 3.53-3.55).

Sign conventions (seed, eq. 3.25): the plant is ``M qdd + C qd + f_g + f_e = tau + delta`` with
``tau = G u``. The law computes, with the current estimates theta,

    e      = q - q_d,          qd_r  = qd_d - Lambda e,     qdd_r = qdd_d - Lambda (qd - qd_d)
    e_r    = qd - qd_r = e_dot + Lambda e
    tau    = M qdd_r + C qd_r + f_g + f_e - K_p e - K_d e_r  =  h0 + Y theta - K_p e - K_d e_r      (3.54)
    dtheta = -K_pi Y^T e_r                                                                         (3.55)
    u      = sat(G^+ tau)

With exact parameters and no saturation the closed loop is
``M de_r/dt + (C + K_d) e_r + K_p e = 0`` and ``V = 1/2 e_r^T M e_r + 1/2 e^T K_p e`` has
``dV/dt = -e_r^T K_d e_r - e^T Lambda K_p e <= 0`` (skew-symmetry of dM/dt - 2C); with adaptation
``V + 1/2 theta_err^T K_pi^-1 theta_err`` is non-increasing. The estimate of the disturbance
delta is zero (unmodelled effects such as creep act as disturbances).

Composite / concurrent-learning adaptation (optional, :class:`CompositeSettings`; off by default):
the update becomes

    dtheta = -K_pi (Y^T e_r + k_c sum_j Y_j^T W (Y_j theta - tau_j))

over a small history stack of (Y_j, tau_j) pairs: Y_j the regressor of the equation of motion
``M qdd + C qd + f_g + f_e = G u`` at a past sample (qd_r = qd, qdd_r = qdd from the measured
velocities, midpoint rule over one control period) and tau_j = G u_j - h0_j the applied
generalized force minus the known terms; ``W = (G^+)^T G^+`` measures residuals in Pa. See
:class:`HistoryStack`. With exact data ``tau_j = Y_j theta_true`` the extra term adds
``-k_c theta_err^T R theta_err <= 0`` (``R = sum_j Y_j^T W Y_j``) to ``dV/dt``, so the Lyapunov
argument is kept, and once R has full rank the estimates converge without persistent excitation
of the current signal (Slotine and Li 1989, composite adaptation; Chowdhary and Johnson 2010,
concurrent learning). The stack term is integrated implicitly (``(I + dt k_c K_pi R)`` solve), so
a large k_c does not destabilise the sampled update.

Anti-windup: while any pressure is clipped, the adaptation is frozen (the stack term, whose torque
is the applied one, keeps running). Projection: after each
update theta is projected (in the K_pi^-1 metric, which keeps the Lyapunov argument) onto the
box of physical bounds and the half-spaces ``A theta <= b`` of the model (e.g. k_e(0) > 0).

Units: q per link (eps [-], kappa_x [1/m], kappa_y [1/m]); generalized forces [J] for eps and
[N m^2] for kappa; K_p in [J] and [N m^3], K_d in [J s] and [N m^3 s], Lambda [1/s],
pressures [Pa], K_pi [theta^2 / W] per parameter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from soft_control.core.terms import ControlModel


@dataclass(frozen=True)
class RefSample:
    """Desired trajectory at one time: q_d, its rate and acceleration, each shape (nq,)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True)
class PressureLimits:
    """Box limits of the bellow gauge pressures [Pa], each shape (n_u,)."""

    u_min: np.ndarray
    u_max: np.ndarray

    @classmethod
    def uniform(cls, n_u: int, u_min: float, u_max: float) -> PressureLimits:
        """The same limits [Pa] for every bellow."""
        if not u_min < u_max:
            raise ValueError(f"pressure limits: got u_min={u_min}, u_max={u_max}, expected u_min < u_max")
        return cls(np.full(n_u, float(u_min)), np.full(n_u, float(u_max)))


@dataclass
class ControlOutput:
    """Result of one controller step.

    Attributes:
        u: pressure command [Pa], shape (n_u,), inside the limits.
        tau: desired generalized force (seed sign), shape (nq,).
        tau_applied: G u, the force the clipped command produces, shape (nq,).
        e: q - q_d, shape (nq,).
        e_dot: qd - qd_d, shape (nq,).
        e_r: qd - qd_r, shape (nq,) (equals e_dot for laws without Lambda).
        saturated: True if any pressure was clipped.
        theta: parameter estimates after this step, shape (p,).
    """

    u: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    e_r: np.ndarray
    saturated: bool
    theta: np.ndarray


def _diag_vector(name: str, value: np.ndarray | float | list[float], n: int, *, positive: bool) -> np.ndarray:
    """Broadcast a scalar or length-n list to a finite vector (n,), checking the sign."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,):
        raise ValueError(f"{name}: got shape {v.shape}, expected ({n},)")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: got {v.tolist()}, expected finite numbers")
    if positive and np.any(v <= 0.0):
        raise ValueError(f"{name}: got {v.tolist()}, expected numbers > 0")
    if not positive and np.any(v < 0.0):
        raise ValueError(f"{name}: got {v.tolist()}, expected numbers >= 0")
    return v


@dataclass(frozen=True)
class PBACGains:
    """Diagonal gains of eq. 3.54-3.55 (see module docstring for units).

    Attributes:
        Lambda: (nq,) [1/s], > 0.
        Kp: (nq,), >= 0.
        Kd: (nq,), >= 0.
        Kpi: (p,) adaptation rates, >= 0 (0 freezes that parameter).
    """

    Lambda: np.ndarray
    Kp: np.ndarray
    Kd: np.ndarray
    Kpi: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def checked(self, nq: int, p: int) -> PBACGains:
        """Validated copy with every gain as a vector of the right length."""
        return PBACGains(
            Lambda=_diag_vector("Lambda", self.Lambda, nq, positive=True),
            Kp=_diag_vector("Kp", self.Kp, nq, positive=False),
            Kd=_diag_vector("Kd", self.Kd, nq, positive=False),
            Kpi=_diag_vector("Kpi", self.Kpi, p, positive=False) if p else np.zeros(0),
        )


class Allocator:
    """Pressure allocation ``u = sat(G^+ tau)`` for a configuration-independent actuation map.

    Args:
        G: actuation map (nq, n_u) [generalized force / Pa].
        limits: pressure box [Pa].
    """

    def __init__(self, G: np.ndarray, limits: PressureLimits) -> None:
        self.G = np.array(G, dtype=float)
        self.G_pinv = np.linalg.pinv(self.G)
        self.limits = limits
        if limits.u_min.shape != (self.G.shape[1],) or limits.u_max.shape != (self.G.shape[1],):
            raise ValueError(f"pressure limits: expected {self.G.shape[1]} values per bound")

    def __call__(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """Pressures [Pa] (n_u,) and whether any of them was clipped."""
        u_raw = self.G_pinv @ tau
        u = np.clip(u_raw, self.limits.u_min, self.limits.u_max)
        return u, bool(np.any(u != u_raw))


def project(theta: np.ndarray, lo: np.ndarray, hi: np.ndarray, A: np.ndarray, b: np.ndarray,
            kpi: np.ndarray, feasible: np.ndarray | None = None, iterations: int = 50) -> np.ndarray:
    """Project theta onto ``{lo <= theta <= hi, A theta <= b}`` in the metric ``K_pi^-1``.

    The box is separable in a diagonal metric (clipping is exact); each half-space is projected
    exactly, ``theta -= K_pi a (a^T theta - b) / (a^T K_pi a)``; cycling over the sets converges
    to a feasible point (alternating projections). If a violation is left after ``iterations``
    and a feasible point is given, theta is pulled back along the segment towards it until
    every constraint holds (exact for a convex set). Parameters with zero rate do not move
    in the half-space step.

    Args:
        theta: (p,) estimates. lo, hi: (p,) bounds. A: (c, p), b: (c,). kpi: (p,) diagonal of K_pi.
        feasible: (p,) a point inside the set (e.g. the initial estimates), or None.
    """
    th = np.clip(theta, lo, hi)
    if A.shape[0] == 0:
        return th
    tol = 1e-12 * (1.0 + np.abs(b))
    for _ in range(iterations):
        viol = A @ th - b
        if np.all(viol <= tol):
            return th
        for i in np.nonzero(viol > 0.0)[0]:
            a = A[i]
            w = kpi * a
            den = float(a @ w)
            if den > 0.0:
                th = th - w * (float(a @ th) - b[i]) / den
        th = np.clip(th, lo, hi)
    viol = A @ th - b
    if feasible is not None and np.any(viol > tol) and np.all(A @ feasible - b <= 0.0):
        d = th - feasible
        ad = A @ d
        slack = b - A @ feasible
        s = 1.0
        for i in np.nonzero(ad > 0.0)[0]:
            s = min(s, float(slack[i] / ad[i]))
        th = np.clip(feasible + max(s, 0.0) * d, lo, hi)
    return th


@dataclass
class _Window:
    """A recording window of the composite term: start time [s] and rate, the time integrals of
    q, qd and the applied force over the periods so far, and their number."""

    t0: float
    qd0: np.ndarray
    int_q: np.ndarray
    int_qd: np.ndarray
    int_tau: np.ndarray
    periods: int = 0


@dataclass(frozen=True)
class CompositeSettings:
    """Composite / concurrent-learning adaptation (see module docstring and :class:`HistoryStack`).

    Attributes:
        gain: k_c [J / (Pa^2 s^2)] (0: off, the seed's gradient law).
        size: slots of the history stack.
        window: control periods per stack point. The point is the equation of motion averaged over
            the window: the regressor at the window's mean state, the acceleration
            ``(qd_end - qd_start) / T`` and the mean applied force. With measured velocities of
            noise sigma the acceleration's noise is ``sqrt(2) sigma / T``: one period (1, the
            default) suits exact or simulated states; over DDS with an estimator, 10-20 periods
            (40-80 ms at 250 Hz) cut it 10-20x at an O(T^2) bias on smooth motion.
        record_every: a new point is offered every n-th window (one extra model sweep).
        min_novelty: a point is offered only if its scaled regressor differs from the last recorded
            one by this relative amount (Frobenius norm).
        max_accel_jump: reject a point when the acceleration changes between the two last control
            periods by more than this fraction of the pressure-equivalent force it implies relative
            to the point's torque (finite-difference accelerations are only accurate on smooth motion).
            Measured as ``|G^+ M (a_k - a_{k-1})| / (|G^+ (tau - h0)| + p_floor)``.
        p_floor: pressure floor [Pa] of that ratio.
    """

    gain: float = 0.0
    size: int = 40
    window: int = 1
    record_every: int = 5
    min_novelty: float = 0.02
    max_accel_jump: float = 0.02
    p_floor: float = 100.0

    def checked(self) -> CompositeSettings:
        """Validated copy."""
        if not (np.isfinite(self.gain) and self.gain >= 0.0):
            raise ValueError(f"composite gain: got {self.gain}, expected a finite number >= 0")
        if self.size < 1 or self.record_every < 1 or self.window < 1:
            raise ValueError(f"composite stack: got size={self.size}, record_every={self.record_every}, "
                             f"window={self.window}, expected >= 1")
        if self.min_novelty < 0.0 or self.max_accel_jump <= 0.0 or self.p_floor < 0.0:
            raise ValueError("composite: min_novelty >= 0, max_accel_jump > 0, p_floor >= 0 expected")
        return self


class HistoryStack:
    """History stack of concurrent learning with singular-value-maximising recording.

    Each point is ``(Z_j, z_j) = (Wh Y_j, Wh tau_j)`` with ``Wh = G^+`` (residuals in Pa). The stack
    keeps ``R = sum Z_j^T Z_j`` and ``r = sum Z_j^T z_j``, so its term ``R theta - r`` costs one
    (p, p) product. Recording (Chowdhary and Johnson 2011): while the stack has free slots a point is
    appended; once it is full, the new point replaces the slot that maximises the minimum
    eigenvalue of ``S R S`` (S = diag(scale), parameters relative to their initial estimates),
    if that increases it. :meth:`information` is ``sigma_min`` of the scaled stack matrix.

    Args:
        p: number of parameters. scale: (p,) parameter scale (e.g. |theta0|). size: slots.
    """

    def __init__(self, p: int, scale: np.ndarray, size: int) -> None:
        self.p, self.size = p, int(size)
        s = np.abs(np.asarray(scale, dtype=float))
        self.scale = np.where(s > 0.0, s, 1.0)
        self.clear()

    def clear(self) -> None:
        """Empty the stack."""
        self.Z: list[np.ndarray] = []
        self.z: list[np.ndarray] = []
        self.times: list[float] = []
        self.R = np.zeros((self.p, self.p))
        self.r = np.zeros(self.p)
        self._last: np.ndarray | None = None
        self.replacements = 0

    def __len__(self) -> int:
        return len(self.Z)

    def _scaled_R(self) -> np.ndarray:
        return self.R * np.outer(self.scale, self.scale)

    def information(self) -> float:
        """sigma_min of the scaled stack matrix ``[Z_1 S; ...; Z_n S]`` (0 when rank deficient)."""
        if not self.Z:
            return 0.0
        lam = float(np.linalg.eigvalsh(self._scaled_R())[0])
        return float(np.sqrt(max(lam, 0.0)))

    def novelty(self, Z: np.ndarray) -> float:
        """Relative Frobenius distance of the scaled Z from the last recorded point (inf if none)."""
        Zs = Z * self.scale
        if self._last is None:
            return float("inf")
        return float(np.linalg.norm(Zs - self._last) / max(np.linalg.norm(Zs), 1e-300))

    def offer(self, Z: np.ndarray, z: np.ndarray, t: float = 0.0) -> bool:
        """Record the point (Z (m, p), z (m,)) if there is room or it raises the information."""
        Z = np.asarray(Z, dtype=float)
        z = np.asarray(z, dtype=float)
        if len(self.Z) < self.size:
            self.Z.append(Z.copy())
            self.z.append(z.copy())
            self.times.append(float(t))
            self.R += Z.T @ Z
            self.r += Z.T @ z
            self._last = Z * self.scale
            return True
        Zs = Z * self.scale
        new = Zs.T @ Zs
        Rs = self._scaled_R()
        old = np.array([(Zi * self.scale).T @ (Zi * self.scale) for Zi in self.Z])
        cand = Rs[None] - old + new[None]
        lam = np.linalg.eigvalsh(cand)[:, 0]
        i = int(np.argmax(lam))
        if lam[i] <= float(np.linalg.eigvalsh(Rs)[0]):
            return False
        Zi, zi = self.Z[i], self.z[i]
        self.R += Z.T @ Z - Zi.T @ Zi
        self.r += Z.T @ z - Zi.T @ zi
        self.Z[i], self.z[i], self.times[i] = Z.copy(), z.copy(), float(t)
        self.R = 0.5 * (self.R + self.R.T)
        self._last = Zs
        self.replacements += 1
        return True

    def rate(self, theta: np.ndarray) -> np.ndarray:
        """``R theta - r`` (p,): the gradient of 1/2 sum |Z_j theta - z_j|^2."""
        return self.R @ theta - self.r


class PBAC:
    """Slotine-Li passivity-based adaptive controller (eq. 3.54-3.55) with saturation and projection.

    Args:
        model: the control model (seed sign convention).
        gains: Lambda, K_p, K_d, K_pi (K_pi has one entry per estimated parameter).
        limits: pressure box [Pa].
        theta0: initial estimates (p,); the model's nominal values if None.
        bounds: (lo, hi) of the estimates; the model's physical bounds if None (intersected).
        freeze_when_saturated: anti-windup, stop the adaptation while any pressure is clipped.
        compensation: ``"state"`` (the seed's eq. 3.54: model terms and regressor at the measured
            q, qd) or ``"desired"`` (at q_d, qd_d: the desired-compensation variant of Sadegh and
            Horowitz, robust to measurement noise and delay; needs K_p above the local stiffness
            variation). Default ``"state"``.
        composite: composite / concurrent-learning adaptation (None or gain 0: the seed's gradient law).
    """

    name = "pbac"

    def __init__(
        self,
        model: ControlModel,
        gains: PBACGains,
        limits: PressureLimits,
        theta0: np.ndarray | None = None,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        freeze_when_saturated: bool = True,
        compensation: str = "state",
        composite: CompositeSettings | None = None,
    ) -> None:
        if compensation not in ("state", "desired"):
            raise ValueError(f"compensation: got {compensation!r}, expected 'state' or 'desired'")
        self.compensation = compensation
        self.model = model
        self.p = len(model.param_names())
        self.gains = gains.checked(model.nq, self.p)
        self.allocator = Allocator(model.actuation_matrix(np.zeros(model.nq)), limits)
        lo, hi = model.theta_bounds()
        if bounds is not None:
            lo, hi = np.maximum(lo, bounds[0]), np.minimum(hi, bounds[1])
        if np.any(lo > hi):
            raise ValueError(f"parameter bounds: empty box lo={lo.tolist()} hi={hi.tolist()}")
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.A, self.b = model.theta_constraints()
        self.freeze_when_saturated = freeze_when_saturated
        self._theta0 = np.array(model.theta_nominal() if theta0 is None else theta0, dtype=float)
        if self._theta0.shape != (self.p,):
            raise ValueError(f"theta0: got shape {self._theta0.shape}, expected ({self.p},)")
        self.theta = self._theta0.copy()
        self._feasible = self._theta0.copy() if self._is_feasible(self._theta0) else None
        self.adapting = True
        self.composite = (composite or CompositeSettings()).checked()
        self.stack = HistoryStack(self.p, self._theta0, self.composite.size)
        self._Wh = self.allocator.G_pinv
        self._prev: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._prev_acc: np.ndarray | None = None
        self._win: _Window | None = None
        self._n_windows = 1

    @property
    def composite_on(self) -> bool:
        """Whether the concurrent-learning term is active."""
        return self.p > 0 and self.composite.gain > 0.0

    def _is_feasible(self, th: np.ndarray) -> bool:
        """Whether th satisfies the box and the half-spaces."""
        return bool(np.all(th >= self.lo) and np.all(th <= self.hi)
                    and (self.A.shape[0] == 0 or np.all(self.A @ th <= self.b)))

    def param_names(self) -> list[str]:
        """Names of the estimated parameters (p,)."""
        return self.model.param_names()

    def reset(self, theta0: np.ndarray | None = None) -> None:
        """Back to the initial estimates (or the given ones)."""
        if theta0 is not None:
            self._theta0 = np.array(theta0, dtype=float)
            self._feasible = self._theta0.copy() if self._is_feasible(self._theta0) else None
            self.stack = HistoryStack(self.p, self._theta0, self.composite.size)
        self.theta = self._theta0.copy()
        self.stack.clear()
        self._prev = None
        self._prev_acc = None
        self._win = None
        self._n_windows = 1

    def restart_data(self) -> None:
        """Forget the last sample (call after a gap in the measurements); the stack is kept."""
        self._prev = None
        self._prev_acc = None
        self._win = None

    def _record(self, t: float, q: np.ndarray, qd: np.ndarray, dt_nominal: float) -> None:
        """Add the period [t_prev, t] to the current window; a full window is offered to the stack:
        mean state (trapezoid rule), qdd = (qd_end - qd_start) / T, mean applied tau (held per period)."""
        prev = self._prev
        if prev is None:
            self._win = None
            return
        tp, qp, qdp, taup = prev
        h = t - tp
        if not (h > 0.0) or (dt_nominal > 0.0 and abs(h - dt_nominal) > 0.25 * dt_nominal):
            self._prev_acc = None
            self._win = None
            return
        w = self._win
        if w is None:
            w = self._win = _Window(tp, qdp.copy(), np.zeros(qp.size), np.zeros(qp.size), np.zeros(taup.size))
        w.int_q += 0.5 * h * (qp + q)
        w.int_qd += 0.5 * h * (qdp + qd)
        w.int_tau += h * taup
        w.periods += 1
        if w.periods < self.composite.window:
            return
        self._win = None
        T = t - w.t0
        t_mid = w.t0 + 0.5 * T
        qm, qdm, tau0 = w.int_q / T, w.int_qd / T, w.int_tau / T
        acc = (qd - w.qd0) / T
        acc_prev = self._prev_acc
        self._prev_acc = acc
        n_win = self._n_windows
        self._n_windows += 1
        if acc_prev is None or n_win % self.composite.record_every:
            return
        h0, Y = self.model.slotine_li(t_mid, qm, qdm, qdm, acc)
        Z = self._Wh @ Y
        z = self._Wh @ (tau0 - h0)
        if self.stack.novelty(Z) < self.composite.min_novelty:
            return
        # smoothness: the force of the acceleration change, M (a_k - a_{k-1}), in Pa vs the point's force
        # (the terms are affine in qdd_r: their difference at qdd_r = a_k and a_{k-1} is M (a_k - a_{k-1}))
        h1, Y1 = self.model.slotine_li(t_mid, qm, qdm, qdm, acc_prev)
        jump = float(np.linalg.norm(self._Wh @ ((h0 - h1) + (Y - Y1) @ self.theta)))
        if jump > self.composite.max_accel_jump * (float(np.linalg.norm(z)) + self.composite.p_floor):
            return
        self.stack.offer(Z, z, t_mid)

    def evaluate(self, t: float, q: np.ndarray, qd: np.ndarray, ref: RefSample, theta: np.ndarray
                 ) -> tuple[ControlOutput, np.ndarray]:
        """The law as a function of (t, q, qd, theta), without side effects.

        Returns:
            The output (with ``theta`` as given) and the adaptation rate dtheta/dt (p,), zero
            while saturated (anti-windup) or when adaptation is switched off. The rate is the
            unprojected one; :meth:`step` integrates and projects it.
        """
        g = self.gains
        e = q - ref.q
        e_dot = qd - ref.qd
        qd_r = ref.qd - g.Lambda * e
        qdd_r = ref.qdd - g.Lambda * e_dot
        e_r = qd - qd_r
        if self.compensation == "state":
            h0, Y = self.model.slotine_li(t, q, qd, qd_r, qdd_r)
        else:
            h0, Y = self.model.slotine_li(t, ref.q, ref.qd, ref.qd, ref.qdd)
        tau = h0 + Y @ theta - g.Kp * e - g.Kd * e_r
        u, saturated = self.allocator(tau)
        if self.p and self.adapting and not (saturated and self.freeze_when_saturated):
            dtheta = -g.Kpi * (Y.T @ e_r)
        else:
            dtheta = np.zeros(self.p)
        if self.composite_on and self.adapting and len(self.stack):
            dtheta = dtheta - g.Kpi * self.composite.gain * self.stack.rate(np.asarray(theta, dtype=float))
        out = ControlOutput(
            u=u, tau=tau, tau_applied=self.allocator.G @ u, e=e, e_dot=e_dot, e_r=e_r,
            saturated=saturated, theta=np.array(theta, dtype=float),
        )
        return out, dtheta

    def step(self, t: float, q: np.ndarray, qd: np.ndarray, ref: RefSample, dt: float) -> ControlOutput:
        """One control period: pressures for the state (q, qd) at time t, then adapt over dt [s].

        The command uses the estimates held at the start of the step; the update
        ``theta <- Proj(theta - dt K_pi Y^T e_r)`` (explicit Euler) is applied afterwards
        and reported in the output. With composite adaptation the interval since the previous step
        is first offered to the history stack, and the stack term is integrated implicitly:
        ``theta <- Proj((I + dt k_c K_pi R)^-1 (theta - dt K_pi (Y^T e_r - k_c r)))``.
        """
        if self.composite_on and self.adapting:
            self._record(t, q, qd, dt)
        out, dtheta = self.evaluate(t, q, qd, ref, self.theta)
        if self.composite_on:
            self._prev = (float(t), np.array(q, dtype=float), np.array(qd, dtype=float),
                          out.tau_applied.copy())
        if self.composite_on and self.adapting and len(self.stack) and dt > 0.0:
            kc = self.composite.gain * self.gains.Kpi
            grad = dtheta + kc * self.stack.rate(self.theta)  # the gradient part alone
            A = np.eye(self.p) + dt * kc[:, None] * self.stack.R
            rhs = self.theta + dt * (grad + kc * self.stack.r)
            self.theta = project(np.linalg.solve(A, rhs), self.lo, self.hi, self.A, self.b, self.gains.Kpi,
                                 self._feasible)
        elif self.p and dt > 0.0 and np.any(dtheta != 0.0):
            self.theta = project(self.theta + dt * dtheta, self.lo, self.hi, self.A, self.b, self.gains.Kpi,
                                 self._feasible)
        out.theta = self.theta.copy()
        return out


def lyapunov(M: np.ndarray, e: np.ndarray, e_r: np.ndarray, Kp: np.ndarray,
             theta_err: np.ndarray | None = None, Kpi: np.ndarray | None = None) -> float:
    """``V = 1/2 e_r^T M e_r + 1/2 e^T K_p e (+ 1/2 theta_err^T K_pi^-1 theta_err)`` [J].

    Args:
        M: (nq, nq) true inertia at q (including the payload). e, e_r: (nq,). Kp: (nq,).
        theta_err, Kpi: (p,) estimate error and adaptation rates; parameters with zero rate are skipped.
    """
    v = 0.5 * float(e_r @ M @ e_r) + 0.5 * float(np.sum(Kp * e * e))
    if theta_err is not None and Kpi is not None:
        m = Kpi > 0
        v += 0.5 * float(np.sum(theta_err[m] ** 2 / Kpi[m]))
    return v
