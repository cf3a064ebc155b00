"""Output error: the simulated model output against every measured signal, as a residual vector.

Residuals are normalized by each signal's standard deviation; long experiments are cut into
segments re-anchored to the measurement (multiple shooting); an experiment that starts moving gets
its initial position and velocity of the measured joints as extra free parameters.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .executor import ResidualPool
from .experiment import Experiment
from .models import coarse_model, model_effects
from .parameters import ParamSpec, param_spec
from .signals import smooth_derivative
from .simulation import InitialState, initial_state, measured_output, simulate_states, static_q, tip_positions


@dataclass(frozen=True)
class FitSettings:
    """Settings of :func:`fit`.

    Attributes:
        f_s: integrator rate [Hz] (implicit trapezoid), raised per experiment to its output rate.
        out_hz: output-error sampling rate [Hz] (measurements subsampled to it).
        min_samples: at least this many output samples per experiment (short bags sample faster).
        segment_s: multiple shooting: cut experiments longer than this into segments [s]
            (None: one segment per experiment unless it is longer than 60 s).
        estimate_x0: "auto" (free initial state when an experiment starts moving), "always", "never".
        equation_error: run the equation-error stage first.
        max_nfev: maximum residual evaluations of the output-error stage per parameter (x p).
        max_iter_nfev: absolute cap on residual evaluations (None: no cap).
        ftol, xtol: least_squares tolerances.
        tip_weight: weight of the tip residual relative to one joint signal.
        n_workers: processes for the finite-difference Jacobian (1: serial).
        free_effects: fit only these effects' parameters (None: all).
        fixed: parameter or effect names held fixed.
        balance: weigh experiments equally whatever their number of samples.
        n_s_per_link: spatial steps per link used while fitting (PCC strain is constant along a
            link, so a few 4th-order steps are exact to ~1e-5; None: the model's own setting).
            The returned model keeps its own spatial settings.
        typical: (parameter name, typical magnitude) pairs used as scales where the start value
            is much smaller (e.g. a candidate effect started switched off).
        start_grid: for a free effect that declares ``start_grid(q)`` (start values of its
            nonlinear parameters, e.g. the tanh rates of ``hyperelastic_stiffening``), try every
            grid point with its free linear parameters re-estimated by the equation error, and
            start the output error from the best one if it simulates better than the start.
        broyden: between two finite-difference Jacobians (p simulations each), update the
            Jacobian this many times by Broyden's rank-1 formula along the accepted step (no
            simulation); 0: a finite-difference Jacobian at every iteration. The evaluation
            budget is the same, so more iterations fit in it.
    """

    f_s: float = 100.0
    out_hz: float = 50.0
    min_samples: int = 300
    segment_s: float | None = None
    estimate_x0: str = "auto"
    equation_error: bool = True
    max_nfev: int = 8
    max_iter_nfev: int | None = None
    ftol: float = 1e-6
    xtol: float = 1e-6
    tip_weight: float = 1.0
    n_workers: int = 1
    free_effects: tuple[str, ...] | None = None
    fixed: tuple[str, ...] = ()
    balance: bool = True
    n_s_per_link: int | None = 6
    typical: tuple[tuple[str, float], ...] = ()
    start_grid: bool = True
    broyden: int = 0


def replace_settings(s: FitSettings, **kw: Any) -> FitSettings:
    """dataclasses.replace for FitSettings (typed helper)."""
    return replace(s, **kw)


@dataclass
class Segment:
    exp_index: int
    t_u: np.ndarray
    U: np.ndarray
    t: np.ndarray  # output times (subsampled)
    y: np.ndarray  # (T, nq) measured
    mask: np.ndarray  # (T, nq) bool finite
    t_tip: np.ndarray | None
    tip: np.ndarray | None
    f_s: float
    q0: np.ndarray
    qd0: np.ndarray
    weight: float
    first: bool


@dataclass
class SegmentPlan:
    """Segments of the output-error problem and the initial states of the experiments.

    Attributes:
        segments: all segments, experiment by experiment.
        x0_free: per experiment, whether its initial state is fitted (it starts moving).
        x0: per experiment, the initial state estimated from the filtered measurements.
    """

    segments: list[Segment]
    x0_free: list[bool]
    x0: list[InitialState]


def prepare_segments(
    model: Any, exps: Sequence[Experiment], settings: FitSettings, scales: np.ndarray
) -> SegmentPlan:
    """Subsample, cut into segments, and estimate initial states from the measurements."""
    segs: list[Segment] = []
    x0_free: list[bool] = []
    x0_vals: list[InitialState] = []
    n_per = []
    nq = model.description.nq
    for k, e in enumerate(exps):
        rate = 1.0 / max(float(np.median(np.diff(e.t_q))), 1e-6) if len(e.t_q) > 1 else 1.0
        out_rate = min(rate, max(settings.out_hz, settings.min_samples / max(e.duration, 1e-6)))
        step = max(1, int(round(rate / out_rate)))
        qs = smooth_derivative(e.t_q, e.q, window_s=min(0.1, max(5.0 / rate, e.duration / 20)), deriv=0)
        qds = smooth_derivative(e.t_q, e.q, window_s=min(0.1, max(5.0 / rate, e.duration / 20)), deriv=1)
        seg_len = settings.segment_s
        if seg_len is None:
            seg_len = e.duration + 1.0 if e.duration <= 60.0 else 30.0
        starts = np.arange(e.t_q[0], e.t_q[-1], seg_len)
        if len(starts) > 1 and e.t_q[-1] - starts[-1] < 0.3 * seg_len:
            starts = starts[:-1]
        u0 = np.array([np.interp(e.t_q[0], e.t_p, e.pressures[:, b]) for b in range(e.pressures.shape[1])])
        qstat = static_q(model, u0)
        meas = e.measured
        q0 = np.where(meas, np.nan_to_num(qs[0]), qstat)
        qd0 = np.where(meas, np.nan_to_num(qds[0]), 0.0)
        speed = np.abs(qd0[meas]) / np.maximum(scales[meas], 1e-12)
        moving = bool(np.any(speed > 2.0))  # more than 2 signal-stds per second at the start
        fr = settings.estimate_x0 == "always" or (settings.estimate_x0 == "auto" and moving)
        x0_free.append(fr)
        x0_vals.append(InitialState(q0, qd0 if fr else np.zeros(nq)))
        for si, a in enumerate(starts):
            b = starts[si + 1] if si + 1 < len(starts) else e.t_q[-1] + 1e-9
            sel = np.where((e.t_q >= a) & (e.t_q < b + 1e-12))[0][::step]
            if len(sel) < 3:
                continue
            su = (e.t_p >= a - 0.05) & (e.t_p <= b + 0.05)
            i0 = sel[0]
            sq0 = np.where(meas, np.nan_to_num(qs[i0]), qstat)
            sqd0 = np.where(meas, np.nan_to_num(qds[i0]), 0.0) if (si > 0 or fr) else np.zeros(nq)
            tt, tp = None, None
            if e.t_tip is not None and e.tip is not None and len(e.t_tip):
                st = np.where((e.t_tip >= a) & (e.t_tip < b))[0]
                st = st[:: max(1, int(round(len(st) / max(1, len(sel)))))]
                if len(st) > 2:
                    tt, tp = e.t_tip[st], e.tip[st]
            y = e.q[sel]
            segs.append(
                Segment(
                    k,
                    e.t_p[su],
                    e.pressures[su],
                    e.t_q[sel],
                    y,
                    np.isfinite(y),
                    tt,
                    tp,
                    max(settings.f_s, out_rate),
                    sq0,
                    sqd0,
                    1.0,
                    si == 0,
                )
            )
        n_per.append(sum(int(s.mask.sum()) for s in segs if s.exp_index == k))
    if settings.balance and n_per:
        mean_n = float(np.mean(n_per))
        for s in segs:
            s.weight = math.sqrt(mean_n / max(n_per[s.exp_index], 1))
    return SegmentPlan(segs, x0_free, x0_vals)


class OutputErrorProblem:
    """Residual function of the output-error problem (picklable: sent once to worker processes)."""

    def __init__(
        self,
        model: Any,
        spec: ParamSpec,
        segs: list[Segment],
        scales: np.ndarray,
        settings: FitSettings,
        length: float,
    ) -> None:
        self.model = model
        self.spec = spec
        self.segs = segs
        self.scales = scales
        self.settings = settings
        self.length = length
        self.n_eval = 0
        self._cache: tuple[bytes, list[np.ndarray]] | None = None
        # entries of theta that only change the measurement map (no re-simulation needed)
        kinds = {n: e.kind for n, e in model_effects(model).items()}
        meas = np.zeros(len(spec.theta0), bool)
        k = 0
        for n, sz in zip(spec.effects, spec.sizes, strict=True):
            if kinds.get(n) == "measurement":
                meas[k : k + sz] = True
            k += sz
        self._sim_mask = ~meas

    def _dynamics_key(self, theta: np.ndarray) -> bytes:
        return np.asarray(theta, float)[self._sim_mask].tobytes()

    def full_theta(self, z_free: np.ndarray) -> np.ndarray:
        th = self.spec.theta0.copy()
        th[self.spec.free] = z_free * self.spec.scale[self.spec.free]
        return th

    def residuals(self, theta: np.ndarray, with_states: bool = False) -> np.ndarray | tuple[np.ndarray, list]:
        """Stacked normalized residuals (N,) for parameters ``theta`` (p,) (huge where a simulation fails)."""
        self.n_eval += 1
        spec = self.spec
        try:
            model = spec.model_with(self.model, theta)
        except ValueError:
            return self._failed(with_states)
        out = []
        states = []
        x0_over: dict[tuple[int, str], np.ndarray] = {}
        for (k, kind, j), val in zip(spec.x0_index, theta[spec.n_model :], strict=True):
            key = (k, kind)
            if key not in x0_over:
                seg0 = next(s for s in self.segs if s.exp_index == k and s.first)
                x0_over[key] = (seg0.q0 if kind == "q" else seg0.qd0).copy()
            x0_over[key][j] = val
        dyn_key = self._dynamics_key(theta)
        cached = self._cache if (self._cache is not None and self._cache[0] == dyn_key) else None
        sims = []
        for si, s in enumerate(self.segs):
            q0 = x0_over.get((s.exp_index, "q"), s.q0) if s.first else s.q0
            qd0 = x0_over.get((s.exp_index, "qd"), s.qd0) if s.first else s.qd0
            u0 = s.U[0] if len(s.U) else np.zeros(model.description.n_bellows)
            if cached is not None:
                x = cached[1][si]
            else:
                try:
                    x0 = initial_state(model, q0, qd0, u0)
                    x = simulate_states(model, s.t_u, s.U, x0, s.t, s.f_s)
                    if not np.all(np.isfinite(x)):
                        raise FloatingPointError("non-finite simulation")
                except (
                    FloatingPointError,
                    ValueError,
                    np.linalg.LinAlgError,
                    RuntimeError,
                    ZeroDivisionError,
                ):
                    return self._failed(with_states)
            sims.append(x)
            nq = model.description.nq
            y = measured_output(model, x[:, :nq])
            r = ((y - np.nan_to_num(s.y)) / self.scales)[s.mask] * s.weight
            out.append(r)
            if s.tip is not None and self.settings.tip_weight > 0:
                qt = np.array([np.interp(s.t_tip, s.t, x[:, j]) for j in range(nq)]).T
                tp = tip_positions(model, qt)
                sc = max(float(np.std(s.tip)), 1e-3 * self.length)
                out.append(((tp - s.tip) / sc).ravel() * s.weight * math.sqrt(self.settings.tip_weight / 3.0))
            states.append((y, x))
        self._cache = (dyn_key, sims)
        r = np.concatenate(out) if out else np.zeros(0)
        return (r, states) if with_states else r

    def _failed(self, with_states: bool) -> Any:
        n = self.n_residuals()
        r = np.full(n, 1e3)
        return (r, []) if with_states else r

    def n_residuals(self) -> int:
        n = 0
        for s in self.segs:
            n += int(s.mask.sum())
            if s.tip is not None and self.settings.tip_weight > 0:
                n += s.tip.size
        return n


def experiment_scales(exps: Sequence[Experiment], nq: int) -> np.ndarray:
    """(nq,) pooled std of each measured signal (1 for unmeasured), the residual normalization."""
    q = np.concatenate([e.q for e in exps], axis=0)
    out = np.ones(nq)
    for j in range(nq):
        c = q[:, j]
        c = c[np.isfinite(c)]
        if len(c) > 2:
            out[j] = max(float(np.std(c)), 1e-9)
    return out


def jacobian_fd(
    problem: OutputErrorProblem,
    pool: ResidualPool | None,
    z: np.ndarray,
    r0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    rel: float = 1e-3,
) -> np.ndarray:
    """Forward-difference Jacobian (N, p_free) in scaled coordinates (optionally in parallel)."""
    h = rel * np.maximum(1.0, np.abs(z))
    zp = z + h
    over = zp > hi
    zp[over] = z[over] - h[over]
    h = zp - z
    thetas = []
    for i in range(len(z)):
        zi = z.copy()
        zi[i] = zp[i]
        thetas.append(problem.full_theta(zi))
    rs = pool.map(thetas) if pool is not None else [np.asarray(problem.residuals(t)) for t in thetas]
    J = np.empty((len(r0), len(z)))
    for i, r in enumerate(rs):
        J[:, i] = (np.asarray(r) - r0) / h[i]
    return J


def simulated_on_experiment_grid(
    exps: Sequence[Experiment], segs: list[Segment], states: list, nq: int
) -> list[np.ndarray]:
    """Simulated q of each experiment interpolated to its full time base (T, nq)."""
    out = []
    for k, e in enumerate(exps):
        ts, qs = [], []
        for s, st in zip(segs, states, strict=False):
            if s.exp_index == k:
                ts.append(s.t)
                qs.append(st[1][:, :nq])
        if not ts:
            out.append(np.zeros((len(e.t_q), nq)))
            continue
        t = np.concatenate(ts)
        q = np.concatenate(qs)
        out.append(np.stack([np.interp(e.t_q, t, q[:, j]) for j in range(nq)], axis=1))
    return out


def segment_nrmse(problem: OutputErrorProblem, theta: np.ndarray) -> float:
    _, states = problem.residuals(theta, with_states=True)  # type: ignore[misc]
    if not states:
        return float("nan")
    errs: dict[int, list[np.ndarray]] = {}
    for s, (y, _x) in zip(problem.segs, states, strict=False):
        e = (y - s.y) / problem.scales
        for j in range(e.shape[1]):
            col = e[:, j][s.mask[:, j]]
            if len(col):
                errs.setdefault(j, []).append(col)
    vals = [float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for v in errs.values()]
    return float(np.mean(vals)) if vals else float("nan")


def fit_residuals(
    model: Any,
    exps: Sequence[Experiment],
    settings: FitSettings = FitSettings(),
    x0: Sequence[InitialState] | None = None,
) -> np.ndarray:
    """The normalized output-error residuals (N,) of ``model`` exactly as :func:`fit` stacks them
    (same subsampling, segments, weights) at ``settings.f_s``, from the initial states ``x0``
    (``FitResult.x0``: per experiment (q0, qd0)) if given, else from the filtered measurements.

    E.g. a model fitted at a coarse integrator rate, evaluated at the full one.
    """
    m = coarse_model(model, settings.n_s_per_link)
    nq = m.description.nq
    scales = experiment_scales(exps, nq)
    segs = prepare_segments(m, exps, settings, scales).segments
    if x0 is not None:
        for s in segs:
            if s.first:
                s.q0 = np.asarray(x0[s.exp_index].q0, float).copy()
                s.qd0 = np.asarray(x0[s.exp_index].qd0, float).copy()
    spec = param_spec(m)
    prob = OutputErrorProblem(m, spec, segs, scales, settings, m.description.total_length)
    return np.asarray(prob.residuals(spec.theta0))
