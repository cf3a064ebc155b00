"""Numerics below the noise: the integrator rate at which the model's own discretisation error is
well below the measurement noise of every signal, before any physics is blamed.

The implicit trapezoid is second order: the error of a run at step h is estimated by step
doubling, ``e_h ~ (y_h - y_{h/2}) / (1 - 2^-2)`` (Richardson). :func:`choose_rate` doubles the
rate until the RMS of that estimate is at most ``ratio`` times the measurement noise of each
measured signal (estimated from the data by :func:`signals.noise_std`), up to ``f_max``.

The noise of a signal is floored at ``NOISE_FLOOR`` (1 %) of its standard deviation: a recording
filtered before it was stored (the thesis trunk's IMU curvatures, its 1 kHz free oscillation) has a
second difference near zero, and its true measurement uncertainty (sensor accuracy, axis
alignment) is not in the data; no model is compared with a signal more finely than that.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .experiment import Experiment
from .signals import noise_std, signal_scales, smooth_derivative
from .simulation import initial_state, measured_output, simulate_states, static_q

NOISE_FLOOR = 0.01
"""Smallest noise credited to a signal, as a fraction of its standard deviation."""


@dataclass(frozen=True)
class RateCheck:
    """The integrator rate chosen for a model on experiments, and why.

    Attributes:
        f_s: the rate [Hz] (the lowest tried whose error bound is below ``ratio`` x noise, or
            ``f_max`` when none is).
        bound: joint name -> RMS discretisation error estimate at ``f_s`` (joint unit), the largest
            over the experiments.
        noise: joint name -> measurement noise std (joint unit), the smallest over the experiments.
        ratio: the target bound / noise.
        met: the bound is below ``ratio`` x noise for every measured signal.
        tried: (rate [Hz], worst bound / noise) of every rate tried.
    """

    f_s: float
    bound: dict[str, float]
    noise: dict[str, float]
    ratio: float
    met: bool
    tried: list[tuple[float, float]] = field(default_factory=list)

    @property
    def worst(self) -> float:
        """Largest bound / noise over the measured signals at ``f_s``."""
        r = [self.bound[k] / self.noise[k] for k in self.bound if self.noise.get(k, 0) > 0]
        return max(r) if r else 0.0

    def text(self) -> str:
        """One line for the console."""
        parts = ", ".join(f"{k} {self.bound[k]:.2g} (noise {self.noise[k]:.2g})" for k in self.bound)
        verdict = (
            f"at most {100 * self.worst:.0f}% of the noise"
            if self.met
            else f"{100 * self.worst:.0f}% of the noise: ABOVE the target {100 * self.ratio:.0f}% at the cap"
        )
        return f"integrator {self.f_s:g} Hz: discretisation error {verdict} [{parts}]"

    def to_json(self) -> dict[str, Any]:
        return {
            "f_s": self.f_s,
            "error_bound": self.bound,
            "noise": self.noise,
            "target_ratio": self.ratio,
            "met": self.met,
            "tried": [{"f_s": f, "worst_ratio": r} for f, r in self.tried],
        }


def _output(model: Any, exp: Experiment, f_s: float) -> np.ndarray:
    """Model output (T, nq) on ``exp.t_q`` integrated at exactly ``f_s`` from rest at the first
    measured state (unmeasured joints: statics), as soft-sim starts."""
    nq = model.description.nq
    u0 = np.array([np.interp(exp.t_q[0], exp.t_p, exp.pressures[:, b]) for b in range(exp.n_bellows)])
    qs = smooth_derivative(exp.t_q, exp.q, window_s=min(0.05, max(exp.duration, 1e-3) / 10), deriv=0)
    q0 = np.where(exp.measured, np.nan_to_num(qs[0]), static_q(model, u0))
    x0 = initial_state(model, q0, np.zeros(nq), u0)
    x = simulate_states(model, exp.t_p, exp.pressures, x0, exp.t_q, f_s)
    return measured_output(model, x[:, :nq])


def discretisation_error(y_h: np.ndarray, y_h2: np.ndarray) -> np.ndarray:
    """(nq,) RMS over time of the step-doubling error estimate of the run at step h (second order)."""
    e = (y_h - y_h2) / (1.0 - 0.25)
    return np.sqrt(np.nanmean(e * e, axis=0))


def choose_rate(
    model: Any,
    exps: Sequence[Experiment],
    f_s: float = 100.0,
    ratio: float = 0.25,
    f_max: float = 1600.0,
) -> RateCheck:
    """The lowest rate f_s * 2^k (<= ``f_max``) whose discretisation error bound is at most
    ``ratio`` times the measurement noise of every measured signal of every experiment.

    A simulation that fails at a rate counts as an infinite error there.
    """
    names = model.description.joint_names()
    noise = np.full(len(names), np.inf)
    for e in exps:
        n = np.maximum(noise_std(e.t_q, e.q), NOISE_FLOOR * signal_scales(e.q))
        noise = np.where(np.isfinite(n), np.minimum(noise, np.maximum(n, 1e-12)), noise)
    meas = np.isfinite(noise)
    rate = float(f_s)
    prev = [_safe_output(model, e, rate) for e in exps]
    tried: list[tuple[float, float]] = []
    while True:
        nxt = [_safe_output(model, e, 2 * rate) for e in exps]
        bound = np.zeros(len(names))
        for a, b in zip(prev, nxt, strict=True):
            bound = np.maximum(
                bound, discretisation_error(a, b) if a is not None and b is not None else np.inf
            )
        worst = float(np.max(bound[meas] / noise[meas])) if meas.any() else 0.0
        tried.append((rate, worst))
        if worst <= ratio or 2 * rate > f_max:
            break
        rate, prev = 2 * rate, nxt
    return RateCheck(
        f_s=rate,
        bound={names[j]: float(bound[j]) for j in np.where(meas)[0]},
        noise={names[j]: float(noise[j]) for j in np.where(meas)[0]},
        ratio=ratio,
        met=worst <= ratio,
        tried=tried,
    )


def _safe_output(model: Any, exp: Experiment, f_s: float) -> np.ndarray | None:
    try:
        y = _output(model, exp, f_s)
    except (FloatingPointError, ValueError, np.linalg.LinAlgError, RuntimeError, ZeroDivisionError):
        return None
    return y if np.all(np.isfinite(y[:, np.isfinite(exp.q).any(axis=0)])) else None
