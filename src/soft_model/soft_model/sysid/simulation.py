"""Simulating a model on an experiment exactly as ``soft-sim`` does, and pairing it with the measurements."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .experiment import Experiment
from .metrics import compute_metrics
from .signals import SignalSet, signal_scales, smooth_derivative


@dataclass(frozen=True)
class InitialState:
    """Initial configuration q0 (nq,) and velocity qd0 (nq,) of one experiment."""

    q0: np.ndarray
    qd0: np.ndarray


@dataclass(frozen=True)
class SimulatedExperiment:
    """An open-loop simulation on an experiment's time bases.

    Attributes:
        y: (Tq, nq) model output after the measurement effects at ``t_q``.
        x: (Tq, nx) states at ``t_q``.
        tip: (Tt, 3) tip positions [m] at ``t_tip``, or None without a measured tip.
    """

    y: np.ndarray
    x: np.ndarray
    tip: np.ndarray | None


@dataclass(frozen=True)
class HeldoutErrors:
    """A model's error on held-out experiments.

    Attributes:
        e2: (M,) per-sample squared normalized error (mean over measured joints).
        nrmse: CONTRACT section 6 nrmse on those experiments.
    """

    e2: np.ndarray
    nrmse: float


def time_settings(f_s: float) -> Any:
    from soft_model.core.integrate import TimeSettings

    return TimeSettings(f_s=float(f_s))


def initial_state(model: Any, q0: np.ndarray, qd0: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """Full state x0 (model.nx,) = (q0, qd0, extra states at rest under u0)."""
    return np.asarray(model.initial_state(q0, qd0, u0), float)


def static_q(model: Any, u0: np.ndarray) -> np.ndarray:
    """Equilibrium configuration (nq,) under constant pressures u0 (zeros if statics fails)."""
    try:
        from soft_model.core.statics import equilibrium

        res = equilibrium(model, np.asarray(u0, float))
        q = getattr(res, "q", res)
        q = np.asarray(q, float)
        if q.shape == (model.description.nq,) and np.all(np.isfinite(q)):
            return q
    except Exception:  # noqa: BLE001 - statics is a start value only
        pass
    return np.zeros(model.description.nq)


def simulate_states(
    model: Any, t_u: np.ndarray, U: np.ndarray, x0: np.ndarray, t_out: np.ndarray, f_s: float
) -> np.ndarray:
    """Simulate and return the states x (T, nx) at ``t_out`` (times shifted to start at t_out[0])."""
    from soft_model.core.integrate import simulate

    t0 = float(t_out[0])
    res = simulate(model, t_u - t0, U, x0, t_out - t0, time_settings(f_s))
    x = getattr(res, "x", None)
    if x is None:
        x = np.concatenate([res.q, res.qd], axis=1)
    return np.asarray(x, float)


def measured_output(model: Any, q: np.ndarray) -> np.ndarray:
    """Model output y (T, nq): q through the measurement effects (sensor bias, misalignment)."""
    from soft_model.core.model import output

    return np.asarray(output(model, q), float)


def tip_positions(model: Any, q: np.ndarray) -> np.ndarray:
    """(T, 3) tip positions [m] of configurations q (T, nq)."""
    from soft_model.core.dynamics import Body
    from soft_model.core.kinematics import tip_position

    body = getattr(model, "body", None)
    if body is None:
        body = Body.from_description(model.description, model.spatial)
    return np.array([tip_position(body, qi) for qi in q])


def simulate_experiment(
    model: Any,
    exp: Experiment,
    f_s: float = 100.0,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
) -> SimulatedExperiment:
    """Open-loop simulation on the measurement time base, as ``soft-sim`` does.

    Starts from (q0, qd0) if given, else at rest from the first measured state (unmeasured
    joints: statics under the first pressures); integrator rate max(f_s, the bag's rate up to
    1000 Hz).
    """
    nq = model.description.nq
    u0 = np.array([np.interp(exp.t_q[0], exp.t_p, exp.pressures[:, b]) for b in range(exp.n_bellows)])
    if q0 is None:
        qs = smooth_derivative(exp.t_q, exp.q, window_s=min(0.05, exp.duration / 10), deriv=0)
        q0 = np.where(exp.measured, np.nan_to_num(qs[0]), static_q(model, u0))
    if qd0 is None:
        qd0 = np.zeros(nq)
    rate = 1.0 / max(float(np.median(np.diff(exp.t_q))), 1e-6)
    x0 = initial_state(model, q0, qd0, u0)
    x = simulate_states(model, exp.t_p, exp.pressures, x0, exp.t_q, max(f_s, min(rate, 1000.0)))
    y = measured_output(model, x[:, :nq])
    tip = None
    if exp.t_tip is not None and exp.tip is not None and len(exp.t_tip):
        qt = np.array([np.interp(exp.t_tip, exp.t_q, x[:, j]) for j in range(nq)]).T
        tip = tip_positions(model, qt)
    return SimulatedExperiment(y, x, tip)


def signal_sets(
    model: Any, exps: Sequence[Any], f_s: float = 100.0, estimate_x0: bool = True
) -> list[SignalSet]:
    """Simulate ``model`` on each experiment (as soft-sim does) and pair with the measurements.

    Args:
        model: SoftModel.
        exps: experiments.
        f_s: integrator rate [Hz].
        estimate_x0: start with the filtered measured velocity when an experiment starts moving
            (a bag that starts at rest is simulated from rest, exactly like soft-sim).
    """

    desc = model.description
    out = []
    for e in exps:
        qd0 = None
        if estimate_x0 and len(e.t_q) > 10:
            qd = smooth_derivative(e.t_q, e.q, window_s=min(0.1, e.duration / 10))
            qd0v = np.where(e.measured, np.nan_to_num(qd[0]), 0.0)
            sc = signal_scales(e.q)
            if np.any(np.abs(qd0v[e.measured]) / sc[e.measured] > 2.0):
                qd0 = qd0v
        sim = simulate_experiment(model, e, f_s=f_s, qd0=qd0)
        out.append(
            SignalSet(
                e.name,
                e.t_q,
                e.q,
                sim.y,
                desc.joint_names(),
                e.t_p,
                e.pressures,
                e.t_tip,
                e.tip,
                sim.tip,
                desc.total_length,
                np.array([lk.length for lk in desc.links]),
                tuple(lk.bellows for lk in desc.links),
            )
        )
    return out


def heldout_errors(model: Any, exps: Sequence[Any], scales: np.ndarray, f_s: float) -> HeldoutErrors:
    """Per-sample squared normalized error on held-out experiments and their nrmse."""
    sets = signal_sets(model, exps, f_s=f_s)
    e2 = []
    for s in sets:
        en = s.error()[:, s.measured] / scales[s.measured]
        e2.append(np.nanmean(en * en, axis=1))
    met = compute_metrics(sets, scales)
    return HeldoutErrors(np.concatenate(e2), float(met["nrmse"]))
