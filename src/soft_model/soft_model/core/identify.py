"""Fit the parameters of every effect of a model to measured experiments.

Two stages (numpy/scipy only):

1. **Equation error** for the parameters that enter the generalized forces linearly
   (``Effect.regressor`` / ``Effect.linear_mask``): with Savitzky-Golay filtered q, qd, qdd of the
   measured joints (unmeasured joints and extra states taken from a simulation of the current
   model), the equation of motion ``(M + M_a) qdd + C qd = sum force`` is linear in those
   parameters, so a bounded weighted linear least-squares problem (``scipy.optimize.lsq_linear``)
   gives start values in one shot. It is kept only if it lowers the simulation error.
2. **Output error** for all parameters: the simulated model output (after measurement effects)
   is compared with every measured signal, normalized by the signal's standard deviation, and
   ``scipy.optimize.least_squares`` (trust-region reflective, physical bounds, parameters scaled
   by their start values, ``x_scale='jac'``) minimizes it. Long experiments are cut into
   segments whose initial states are re-anchored to the measurement (multiple shooting); an
   experiment that starts moving gets its initial position and velocity of the measured joints
   as extra free parameters. The finite-difference Jacobian can be evaluated on several
   processes.

Uncertainty: ``cov = s^2 (J^T J)^-1`` at the solution (s^2 = RSS/(N - p), inflated by
(1 + rho)/(1 - rho) for the lag-1 autocorrelation rho of the residuals), the correlation
matrix, and identifiability warnings in plain words.

Units: times [s], pressures [Pa], q link by link (eps [-], kappa_x, kappa_y [1/m]), tip [m].
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares, lsq_linear

from .diagnose import smooth_derivative

ProgressFn = Callable[[str, float], None]

# Which effects a candidate effect replaces when it is added (CONTRACT section 5).
REPLACES: dict[str, tuple[str, ...]] = {"hyperelastic_stiffening": ("linear_elasticity",)}


def _noop(_msg: str, _frac: float) -> None:
    pass


# ----------------------------------------------------------------------------------------------
# experiments
# ----------------------------------------------------------------------------------------------


@dataclass
class Experiment:
    """One recorded experiment as arrays.

    Attributes:
        name: label (bag name).
        t_u: (Tu,) pressure sample times [s] from the bag's first message.
        U: (Tu, n_bellows) measured regulator pressures [Pa].
        t: (T,) configuration sample times [s].
        q: (T, nq) measured configuration, NaN where a joint is not measured.
        t_tip: (Tt,) tip sample times [s] or None.
        tip: (Tt, 3) measured tip position in soft_base [m] or None.
    """

    name: str
    t_u: np.ndarray
    U: np.ndarray
    t: np.ndarray
    q: np.ndarray
    t_tip: np.ndarray | None = None
    tip: np.ndarray | None = None

    @classmethod
    def from_data(cls, data: Any, name: str | None = None) -> Experiment:
        """From a ``bagio.ExperimentData`` (duck-typed: attributes named like ours, or the
        aliases ``t_pressure``/``pressures``, ``t_q``/``q``, ``t_tip``/``tip``)."""

        def get(*names: str) -> Any:
            for n in names:
                if hasattr(data, n) and getattr(data, n) is not None:
                    return getattr(data, n)
            return None

        t_u = np.asarray(get("t_u", "t_p", "t_pressure", "t_pressures"), float)
        U = np.asarray(get("U", "pressures", "pressure"), float)
        t = np.asarray(get("t", "t_q", "t_joint_states", "t_joints"), float)
        q = np.asarray(get("q", "q_meas", "positions"), float)
        t_tip = get("t_tip")
        tip = get("tip", "tip_position")
        if tip is not None and (np.asarray(tip).size == 0):
            tip, t_tip = None, None
        path = get("path")
        nm = (
            name
            or (getattr(path, "name", None) if path is not None else None)
            or str(get("name") or "experiment")
        )
        return cls(
            nm,
            t_u,
            U,
            t,
            q,
            None if t_tip is None else np.asarray(t_tip, float),
            None if tip is None else np.asarray(tip, float),
        )

    @property
    def measured(self) -> np.ndarray:
        """(nq,) bool: joints with at least 3 finite samples."""
        return np.isfinite(self.q).sum(axis=0) >= 3

    @property
    def duration(self) -> float:
        """Length of the configuration record [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    def window(self, t0: float, t1: float, name: str | None = None) -> Experiment:
        """The part with t0 <= t <= t1 (times kept as they are)."""
        s = (self.t >= t0) & (self.t <= t1)
        su = (self.t_u >= t0 - 0.05) & (self.t_u <= t1 + 0.05)
        tt, tp = None, None
        if self.t_tip is not None and self.tip is not None:
            st = (self.t_tip >= t0) & (self.t_tip <= t1)
            tt, tp = self.t_tip[st], self.tip[st]
        return Experiment(name or self.name, self.t_u[su], self.U[su], self.t[s], self.q[s], tt, tp)


def split_in_time(
    exps: Sequence[Experiment], train_frac: float = 0.6
) -> tuple[list[Experiment], list[Experiment]]:
    """Time split of each experiment into a training head and a held-out tail."""
    tr, te = [], []
    for e in exps:
        tc = e.t[0] + train_frac * e.duration
        tr.append(e.window(e.t[0], tc, e.name + "[train]"))
        te.append(e.window(tc, e.t[-1], e.name + "[test]"))
    return tr, te


# ----------------------------------------------------------------------------------------------
# adapters to the model core (H2's model/integrate/statics; H1's kinematics)
# ----------------------------------------------------------------------------------------------


def model_effects(model: Any) -> dict[str, Any]:
    """name -> Effect of a SoftModel, in model order."""
    eff = model.effects
    if isinstance(eff, Mapping):
        return dict(eff)
    return {e.name: e for e in eff}


def model_effect_params(model: Any) -> dict[str, dict[str, Any]]:
    """name -> YAML parameters of each effect (round-trips through build_model)."""
    return {n: e.to_params() for n, e in model_effects(model).items()}


def rebuild(model: Any, effects: Mapping[str, Any]) -> Any:
    """A model with the same description and spatial settings and the given Effect objects."""
    from .model import build_model

    params = {n: (e.to_params() if hasattr(e, "to_params") else dict(e)) for n, e in effects.items()}
    return build_model(model.description, params, model.spatial)


def rebuild_params(model: Any, params: Mapping[str, Mapping[str, Any]]) -> Any:
    """A model with the same description and spatial settings and the given effect parameters."""
    from .model import build_model

    return build_model(model.description, {k: dict(v) for k, v in params.items()}, model.spatial)


def with_effect(model: Any, name: str, params: Mapping[str, Any] | None = None) -> Any:
    """The model plus effect ``name`` (registry initial guess unless ``params``); removes what it replaces."""
    from .effects import REGISTRY

    cls = REGISTRY[name]
    eff = model_effect_params(model)
    for r in tuple(getattr(cls, "replaces", ())) or REPLACES.get(name, ()):
        eff.pop(r, None)
    eff[name] = dict(params) if params is not None else cls.initial_guess(model.description).to_params()
    from .model import build_model

    return build_model(model.description, eff, model.spatial)


def seed_candidate(model: Any, name: str) -> dict[str, Any]:
    """Start parameters of candidate ``name`` consistent with the fitted ``model``.

    ``hyperelastic_stiffening`` starts from the fitted linear stiffness (k(0) = k_e, k_b); the
    others from the registry's initial guess.
    """
    from .effects import REGISTRY

    g = REGISTRY[name].initial_guess(model.description).to_params()
    eff = model_effect_params(model)
    if name == "hyperelastic_stiffening" and "linear_elasticity" in eff:
        le = eff["linear_elasticity"]
        rows = []
        for i, row in enumerate(g["alpha"]):
            a = [float(v) for v in row]
            ke, kb = float(le["k_e"][i]), float(le["k_b"][i])
            # small stiffening: k(0) = a1 - a2 = fitted value, k(inf) = 1.3 x
            a[1] = 0.3 * ke
            a[0] = ke + a[1]
            a[4] = 0.3 * kb
            a[3] = kb + a[4]
            a[5] = max(abs(a[5]), 1.0)
            a[2] = max(abs(a[2]), 1.0)
            rows.append(a)
        g["alpha"] = rows
    return g


def switched_off(model: Any, name: str, params: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, float]]:
    """Start parameters of candidate ``name`` nearly switched off, and typical magnitudes as scales.

    A candidate started at its full initial guess can make the model worse than the baseline, and
    a short fit may not recover; started nearly off, the fit can only improve on the baseline.
    Returns (params, {"name.theta_name[i]": typical magnitude}).
    """
    from .effects import REGISTRY

    desc = model.description
    guess = REGISTRY[name].from_params(desc, params)
    names = [f"{name}.{t}" for t in guess.theta_names()]
    th = np.asarray(guess.theta(), float).copy()
    typ = np.abs(th).copy()
    eff = model_effect_params(model)
    if name == "viscoelastic_creep":
        k = np.array([n.startswith(f"{name}.K") for n in names])
        th[k] *= 0.02
    elif name == "actuator_lag":
        th[:] = 0.005
    elif name == "tip_payload":
        th[:] = 0.002 * sum(lk.mass for lk in desc.links)
        typ[:] = 0.3 * sum(lk.mass for lk in desc.links)
    elif name == "radial_asymmetry":
        th[:] = 0.02
    elif name == "coulomb_friction" and "pneumatic_actuation" in eff:
        pa = eff["pneumatic_actuation"]
        for i in range(desc.n_links):
            p_max = 3e4 * desc.links[i].bellows
            typ[3 * i] = 0.05 * abs(float(pa["a_eps"][i])) * p_max
            typ[3 * i + 1] = typ[3 * i + 2] = 0.05 * abs(float(pa["a_kappa"][i])) * p_max / 3
        th = 0.02 * typ
    elif name == "hyperelastic_stiffening":
        a = th.reshape(-1, 6)
        ta = typ.reshape(-1, 6)
        for i in range(a.shape[0]):
            ke, kb = a[i, 0] - a[i, 1], a[i, 3] - a[i, 4]
            ta[i, 1], ta[i, 4] = 0.3 * ke, 0.3 * kb
            a[i, 1], a[i, 4] = 0.02 * ke, 0.02 * kb
            a[i, 0], a[i, 3] = ke + a[i, 1], kb + a[i, 4]
        th, typ = a.ravel(), ta.ravel()
    else:
        return dict(params), {}
    out = guess.with_theta(th).to_params()
    return out, {n: float(v) for n, v in zip(names, typ, strict=True) if v > 0}


def _time_settings(f_s: float) -> Any:
    from .integrate import TimeSettings

    return TimeSettings(f_s=float(f_s))


def initial_state(model: Any, q0: np.ndarray, qd0: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """Full state x0 (model.nx,) = (q0, qd0, extra states at rest under u0)."""
    if hasattr(model, "initial_state"):
        return np.asarray(model.initial_state(q0, qd0, u0), float)
    nq = len(q0)
    x0 = np.zeros(model.nx)
    x0[:nq] = q0
    x0[nq : 2 * nq] = qd0
    return x0


def static_q(model: Any, u0: np.ndarray) -> np.ndarray:
    """Equilibrium configuration (nq,) under constant pressures u0 (zeros if statics fails)."""
    try:
        from .statics import equilibrium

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
    from .integrate import simulate

    t0 = float(t_out[0])
    res = simulate(model, t_u - t0, U, x0, t_out - t0, _time_settings(f_s))
    x = getattr(res, "x", None)
    if x is None:
        x = np.concatenate([res.q, res.qd], axis=1)
    return np.asarray(x, float)


def measured_output(model: Any, q: np.ndarray) -> np.ndarray:
    """Model output y (T, nq): q through the measurement effects (sensor bias, misalignment)."""
    from .model import output

    return np.asarray(output(model, q), float)


def simulate_output(
    model: Any, t_u: np.ndarray, U: np.ndarray, x0: np.ndarray, t_out: np.ndarray, f_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Simulate and return (y (T, nq) measured-model output, x (T, nx) states) at ``t_out``."""
    x = simulate_states(model, t_u, U, x0, t_out, f_s)
    return measured_output(model, x[:, : model.description.nq]), x


def tip_positions(model: Any, q: np.ndarray) -> np.ndarray:
    """(T, 3) tip positions [m] of configurations q (T, nq)."""
    from .dynamics import Body
    from .kinematics import tip_position

    body = getattr(model, "body", None)
    if body is None:
        body = Body.from_description(model.description, model.spatial)
    return np.array([tip_position(body, qi) for qi in q])


# ----------------------------------------------------------------------------------------------
# parameters
# ----------------------------------------------------------------------------------------------


@dataclass
class ParamSpec:
    """Flat parameter vector over the effects of a model plus free initial states.

    Attributes:
        effects: effect names, in model order (only those with parameters).
        sizes: theta size per effect.
        names: (p,) names like ``linear_elasticity.k_b[0]`` and ``x0[bag].q[link1_curvature_x]``.
        theta0: (p,) start values; lo, hi: (p,) bounds; scale: (p,) positive scales.
        free: (p,) bool, which are fitted.
        n_model: number of model parameters (the first n_model entries), the rest are x0 entries.
        x0_index: (exp index, 'q'|'qd', joint index) for every x0 entry.
    """

    effects: list[str]
    sizes: list[int]
    names: list[str]
    theta0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    scale: np.ndarray
    free: np.ndarray
    n_model: int
    x0_index: list[tuple[int, str, int]] = field(default_factory=list)

    def model_with(self, model: Any, theta: np.ndarray) -> Any:
        """The model with the model part of ``theta`` (p,) (Body reused, effects re-bound)."""
        th = np.asarray(theta[: self.n_model], float)
        if hasattr(model, "with_theta"):
            return model.with_theta(th)
        effs = model_effects(model)
        k = 0
        new = {}
        for n, e in effs.items():
            if n in self.effects:
                sz = self.sizes[self.effects.index(n)]
                new[n] = e.with_theta(th[k : k + sz])
                k += sz
            else:
                new[n] = e
        return rebuild(model, new)


def param_spec(
    model: Any,
    exps: Sequence[Experiment] | None = None,
    free_effects: Sequence[str] | None = None,
    fixed: Sequence[str] = (),
    x0_free: Sequence[bool] | None = None,
    x0_values: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
    typical: Mapping[str, float] | None = None,
) -> ParamSpec:
    """Build the parameter vector of ``model`` (and free initial states of experiments)."""
    names: list[str] = []
    th, lo, hi, sc, free = [], [], [], [], []
    effects, sizes = [], []
    for n, e in model_effects(model).items():
        t = np.asarray(e.theta(), float).ravel()
        if t.size == 0:
            continue
        effects.append(n)
        sizes.append(t.size)
        b_lo, b_hi = (np.asarray(b, float).ravel() for b in e.bounds())
        tn = e.theta_names()
        for i in range(t.size):
            full = f"{n}.{tn[i]}"
            names.append(full)
            th.append(t[i])
            lo.append(b_lo[i])
            hi.append(b_hi[i])
            s = abs(t[i])
            if typical and full in typical:
                s = max(s, abs(float(typical[full])))
            if s == 0.0:
                if np.isfinite(b_hi[i]) and np.isfinite(b_lo[i]):
                    s = 0.05 * (b_hi[i] - b_lo[i])
                else:
                    s = 0.1
            sc.append(s)
            f = (free_effects is None or n in free_effects) and full not in fixed and n not in fixed
            free.append(f)
    n_model = len(names)
    x0_index: list[tuple[int, str, int]] = []
    if exps is not None and x0_free is not None and x0_values is not None:
        for k, (e, fr) in enumerate(zip(exps, x0_free, strict=True)):
            if not fr:
                continue
            q0, qd0 = x0_values[k]
            meas = np.where(e.measured)[0]
            sig = np.nanstd(e.q[:, meas], axis=0)
            for jj, j in enumerate(meas):
                for kind, val, s in (
                    ("q", q0[j], max(0.05 * sig[jj], 1e-6)),
                    ("qd", qd0[j], max(5.0 * sig[jj], 1e-5)),
                ):
                    names.append(f"x0[{e.name}].{kind}[{j}]")
                    th.append(val)
                    lo.append(-np.inf)
                    hi.append(np.inf)
                    sc.append(s)
                    free.append(True)
                    x0_index.append((k, kind, int(j)))
    theta0 = np.array(th, float)
    lo_a, hi_a = np.array(lo, float), np.array(hi, float)
    theta0 = np.clip(theta0, lo_a, hi_a)
    return ParamSpec(
        effects,
        sizes,
        names,
        theta0,
        lo_a,
        hi_a,
        np.array(sc, float),
        np.array(free, bool),
        n_model,
        x0_index,
    )


# ----------------------------------------------------------------------------------------------
# fit settings and the output-error problem
# ----------------------------------------------------------------------------------------------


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


@dataclass
class _Segment:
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


def _prepare_segments(
    model: Any, exps: Sequence[Experiment], settings: FitSettings, scales: np.ndarray
) -> tuple[list[_Segment], list[bool], list[tuple[np.ndarray, np.ndarray]]]:
    """Subsample, cut into segments, and estimate initial states from the measurements."""
    segs: list[_Segment] = []
    x0_free: list[bool] = []
    x0_vals: list[tuple[np.ndarray, np.ndarray]] = []
    n_per = []
    nq = model.description.nq
    for k, e in enumerate(exps):
        rate = 1.0 / max(float(np.median(np.diff(e.t))), 1e-6) if len(e.t) > 1 else 1.0
        out_rate = min(rate, max(settings.out_hz, settings.min_samples / max(e.duration, 1e-6)))
        step = max(1, int(round(rate / out_rate)))
        qs = smooth_derivative(e.t, e.q, window_s=min(0.1, max(5.0 / rate, e.duration / 20)), deriv=0)
        qds = smooth_derivative(e.t, e.q, window_s=min(0.1, max(5.0 / rate, e.duration / 20)), deriv=1)
        seg_len = settings.segment_s
        if seg_len is None:
            seg_len = e.duration + 1.0 if e.duration <= 60.0 else 30.0
        starts = np.arange(e.t[0], e.t[-1], seg_len)
        if len(starts) > 1 and e.t[-1] - starts[-1] < 0.3 * seg_len:
            starts = starts[:-1]
        u0 = np.array([np.interp(e.t[0], e.t_u, e.U[:, b]) for b in range(e.U.shape[1])])
        qstat = static_q(model, u0)
        meas = e.measured
        q0 = np.where(meas, np.nan_to_num(qs[0]), qstat)
        qd0 = np.where(meas, np.nan_to_num(qds[0]), 0.0)
        speed = np.abs(qd0[meas]) / np.maximum(scales[meas], 1e-12)
        moving = bool(np.any(speed > 2.0))  # more than 2 signal-stds per second at the start
        fr = settings.estimate_x0 == "always" or (settings.estimate_x0 == "auto" and moving)
        x0_free.append(fr)
        x0_vals.append((q0, qd0 if fr else np.zeros(nq)))
        for si, a in enumerate(starts):
            b = starts[si + 1] if si + 1 < len(starts) else e.t[-1] + 1e-9
            sel = np.where((e.t >= a) & (e.t < b + 1e-12))[0][::step]
            if len(sel) < 3:
                continue
            su = (e.t_u >= a - 0.05) & (e.t_u <= b + 0.05)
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
                _Segment(
                    k,
                    e.t_u[su],
                    e.U[su],
                    e.t[sel],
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
    return segs, x0_free, x0_vals


class _Problem:
    """Residual function of the output-error problem (picklable: sent once to worker processes)."""

    def __init__(
        self,
        model: Any,
        spec: ParamSpec,
        segs: list[_Segment],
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
        kinds = {n: getattr(e, "kind", "dynamics") for n, e in model_effects(model).items()}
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


_WORKER_PROBLEM: _Problem | None = None


def _worker_init(problem: _Problem) -> None:
    global _WORKER_PROBLEM
    _WORKER_PROBLEM = problem


def _worker_eval(theta: np.ndarray) -> np.ndarray:
    assert _WORKER_PROBLEM is not None
    return _WORKER_PROBLEM.residuals(theta)  # type: ignore[return-value]


# ----------------------------------------------------------------------------------------------
# equation error
# ----------------------------------------------------------------------------------------------


def equation_error(
    model: Any,
    exps: Sequence[Experiment],
    sim_q: Sequence[np.ndarray] | None = None,
    max_rows: int = 4000,
    window_s: float = 0.12,
    quasi_static: bool = True,
    ridge: float = 1e-2,
    free: Collection[str] | None = None,
    path_window_s: float = 0.5,
) -> tuple[Any, dict[str, Any]]:
    """Weighted bounded linear least squares of the linear parameters on the equation of motion.

    Args:
        model: SoftModel with start values (the nonlinear parameters stay as they are).
        exps: experiments; measured joints are filtered with Savitzky-Golay (q, qd, qdd).
        sim_q: per experiment (T, nq) simulated configuration at exp.t used for unmeasured joints.
        max_rows: samples used per experiment (evenly spread).
        window_s: Savitzky-Golay window [s].
        quasi_static: use only the slowest 35 % of the samples (inertia terms are then small, so
            noisy or under-resolved accelerations do not bias the stiffness and gains).
        ridge: Tikhonov weight pulling each scaled parameter towards its start value (keeps
            parameters the rows do not determine, e.g. damping at rest, where they were).
        free: full parameter names (``effect.theta_name``) that may change (None: every linear
            parameter); the other linear parameters are held at their values.
        path_window_s: Savitzky-Golay window [s] of the path along which the states of effects
            with ``path_states`` (friction) are integrated: a hysteresis reacts to every small
            reversal, so measurement noise must be smoothed well below its pre-sliding width.

    Returns (model with the fitted linear parameters, info dict).
    """
    from .dynamics import Body, Workspace, lagrangian
    from .effects.base import EvalContext

    effs = model_effects(model)
    # effects with states: those driven by the motion alone (friction) are integrated along the
    # measured path; the others (creep, lag) need the simulation and are left to the output error
    stateful = {n for n, e in effs.items() if e.n_states()}
    on_path = {n for n in stateful if getattr(effs[n], "has_path_states", False)}
    skipped = stateful - on_path
    lin = []  # (name, effect, indices in theta of the free linear params, their regressor columns)
    for n, e in effs.items():
        if n in skipped:
            continue
        mask = np.asarray(e.linear_mask(), bool)
        if mask.size and mask.any():
            ix = np.where(mask)[0]
            if free is not None:
                tn = e.theta_names()
                cols = np.array([c for c, i in enumerate(ix) if f"{n}.{tn[i]}" in free], int)
            else:
                cols = np.arange(len(ix))
            if len(cols):
                lin.append((n, e, ix[cols], cols))
    if not lin:
        return model, {"rows": 0, "note": "no linear parameters"}
    desc = model.description
    nq = desc.nq
    body = getattr(model, "body", None) or Body.from_description(desc, model.spatial)
    ws = Workspace(body)
    rows_A, rows_b, rows_w = [], [], []
    rows_j: list[np.ndarray] = []
    for k, e in enumerate(exps):
        meas = e.measured
        if not meas.any() or len(e.t) < 11:
            continue
        rate = 1.0 / float(np.median(np.diff(e.t)))
        w = min(window_s, e.duration / 4)
        q = smooth_derivative(e.t, e.q, window_s=w, deriv=0)
        qd = smooth_derivative(e.t, e.q, window_s=w, deriv=1)
        qdd = smooth_derivative(e.t, e.q, window_s=w, deriv=2)
        fill = sim_q[k] if sim_q is not None else np.zeros_like(e.q)
        fill_d = smooth_derivative(e.t, fill, window_s=w, deriv=1)
        fill_dd = smooth_derivative(e.t, fill, window_s=w, deriv=2)
        q = np.where(meas, q, fill)
        qd = np.where(meas, qd, fill_d)
        qdd = np.where(meas, qdd, fill_dd)
        edge = max(1, int(round(w * rate)))
        idx = np.arange(edge, len(e.t) - edge)
        if quasi_static:
            # rows where the robot is nearly at rest: the balance of elastic, actuation and gravity
            # forces is then free of the (poorly filtered) inertia terms
            sc = np.nanstd(np.where(meas, q, np.nan), axis=0)
            sc = np.where(np.isfinite(sc) & (sc > 0), sc, 1.0)
            speed = np.sqrt(np.mean((qd[:, meas] / sc[meas]) ** 2, axis=1))
            thr = np.quantile(speed[idx], 0.35)
            idx = idx[speed[idx] <= thr]
        idx = idx[:: max(1, len(idx) // max_rows)]
        U = np.stack([np.interp(e.t[idx], e.t_u, e.U[:, b]) for b in range(e.U.shape[1])], axis=1)
        # their states along a more strongly filtered path
        path_z: dict[str, np.ndarray] = {}
        if on_path:
            wp = min(path_window_s, e.duration / 4)
            qp = np.where(meas, smooth_derivative(e.t, e.q, window_s=wp, deriv=0), fill)
            qdp = np.where(meas, smooth_derivative(e.t, e.q, window_s=wp, deriv=1), fill_d)
            path_z = {n: effs[n].path_states(e.t, qp, qdp) for n in on_path}
        for r, i in enumerate(idx):
            lagrangian(body, ws, q[i], qd[i])
            M = np.array(ws.M, float)
            ctx = EvalContext(
                body=body, ws=ws, t=float(e.t[i]), q=q[i], qd=qd[i], u=U[r], p=U[r], z=np.zeros(0)
            )
            lhs = M @ qdd[i] + np.asarray(ws.C) @ qd[i]
            cols = []
            for n, eff in effs.items():
                if n in skipped:
                    continue
                ctx.z = path_z[n][i] if n in on_path else np.zeros(0)
                am = eff.added_mass(ctx)
                if am is not None:
                    lhs = lhs + np.asarray(am) @ qdd[i]
                f = np.asarray(eff.force(ctx), float)
                entry = next((x for x in lin if x[0] == n), None)
                if entry is not None:
                    R = np.asarray(eff.regressor(ctx), float)[:, entry[3]]
                    th = np.asarray(eff.theta(), float)[entry[2]]
                    lhs = lhs - (f - R @ th)
                    cols.append(R)
                else:
                    lhs = lhs - f
            A = np.concatenate(cols, axis=1) if cols else np.zeros((nq, 0))
            rows_A.append(A[meas])
            rows_b.append(lhs[meas])
            rows_j.append(np.where(meas)[0])
    if not rows_A:
        return model, {"rows": 0, "note": "no usable samples"}
    A = np.concatenate(rows_A)
    b = np.concatenate(rows_b)
    # weight rows joint-wise: the equations of different joints have different units
    J = np.concatenate(rows_j)
    w = np.ones(len(b))
    for j in np.unique(J):
        s_j = float(np.std(b[J == j])) or 1.0
        w[J == j] = 1.0 / s_j
    rows_w.append(w)
    theta_lin0 = np.concatenate([np.asarray(eff.theta(), float)[ix] for _, eff, ix, _c in lin])
    lo = np.concatenate([np.asarray(eff.bounds()[0], float)[ix] for _, eff, ix, _c in lin])
    hi = np.concatenate([np.asarray(eff.bounds()[1], float)[ix] for _, eff, ix, _c in lin])
    sc = np.where(np.abs(theta_lin0) > 0, np.abs(theta_lin0), 1.0)
    Aw = A * w[:, None] * sc[None, :]
    bw = b * w
    keep_col = np.linalg.norm(Aw, axis=0) > 1e-12 * max(1.0, float(np.linalg.norm(Aw)))
    if not keep_col.any():
        return model, {"rows": int(len(b)), "note": "regressor empty for the measured joints"}
    Ak = Aw[:, keep_col]
    lam = ridge * float(np.linalg.norm(Ak)) / math.sqrt(Ak.shape[1])
    Aa = np.concatenate([Ak, lam * np.eye(Ak.shape[1])])
    ba = np.concatenate([bw, lam * theta_lin0[keep_col] / sc[keep_col]])
    lo_k, hi_k = lo[keep_col] / sc[keep_col], hi[keep_col] / sc[keep_col]
    sol = lsq_linear(Aa, ba, bounds=(lo_k, hi_k), lsmr_tol="auto")
    theta_lin = theta_lin0.copy()
    theta_lin[keep_col] = sol.x * sc[keep_col]
    new = {}
    k = 0
    for n, e in effs.items():
        entry = next((x for x in lin if x[0] == n), None)
        if entry is None:
            new[n] = e
            continue
        th = np.asarray(e.theta(), float).copy()
        th[entry[2]] = theta_lin[k : k + len(entry[2])]
        k += len(entry[2])
        new[n] = e.with_theta(th)
    try:
        out = rebuild(model, new)
    except ValueError as exc:
        return model, {"rows": int(len(b)), "note": f"equation-error solution rejected: {exc}"}
    return out, {"rows": int(len(b)), "cost": float(sol.cost), "status": int(sol.status)}


# ----------------------------------------------------------------------------------------------
# the fit
# ----------------------------------------------------------------------------------------------


@dataclass
class FitResult:
    """Outcome of :func:`fit`.

    Attributes:
        model: the fitted SoftModel.
        names, theta, stderr: (p,) fitted model parameters (free ones) and standard errors.
        corr: (p, p) correlation matrix of the free model parameters.
        warnings: identifiability and convergence warnings in plain words.
        nrmse: mean over measured signals of RMS normalized training error.
        cost_start, cost: 0.5 * sum of squared residuals before/after.
        residuals: (N,) final normalized residual vector (training).
        n_params: number of free model parameters (x0 entries excluded).
        n_x0: number of free initial-state entries.
        x0: per experiment (q0, qd0) used at the start (nq,) each.
        n_sims, elapsed_s, message: bookkeeping.
    """

    model: Any
    names: list[str]
    theta: np.ndarray
    stderr: np.ndarray
    corr: np.ndarray
    warnings: list[str]
    nrmse: float
    cost_start: float
    cost: float
    residuals: np.ndarray
    n_params: int
    n_x0: int
    x0: list[tuple[np.ndarray, np.ndarray]]
    n_sims: int
    elapsed_s: float
    message: str
    equation_error: dict[str, Any] = field(default_factory=dict)

    def fit_section(self, bags: Sequence[str] = ()) -> dict[str, Any]:
        """YAML-ready ``fit:`` section of the model file."""
        params = {}
        for n, v, s in zip(self.names, self.theta, self.stderr, strict=True):
            rel = abs(s / v) if v != 0 and np.isfinite(s) else None
            params[n] = {
                "value": float(v),
                "stderr": float(s) if np.isfinite(s) else None,
                "rel_stderr": float(rel) if rel is not None else None,
            }
        strong = []
        for i in range(len(self.names)):
            for j in range(i + 1, len(self.names)):
                c = self.corr[i, j]
                if np.isfinite(c) and abs(c) >= 0.9:
                    strong.append({"a": self.names[i], "b": self.names[j], "corr": round(float(c), 4)})
        return {
            "bags": [str(b) for b in bags],
            "nrmse": float(self.nrmse),
            "cost_start": float(self.cost_start),
            "cost": float(self.cost),
            "n_residuals": int(len(self.residuals)),
            "n_params": int(self.n_params),
            "n_initial_state_params": int(self.n_x0),
            "parameters": params,
            "correlations": strong,
            "correlation_matrix": {
                "names": list(self.names),
                "values": [[round(float(c), 4) for c in row] for row in self.corr],
            },
            "warnings": list(self.warnings),
            "simulations": int(self.n_sims),
            "elapsed_s": round(float(self.elapsed_s), 2),
            "optimizer": self.message,
            "equation_error": self.equation_error,
        }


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


def _jac_fd(
    problem: _Problem,
    executor: Executor | None,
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
    if executor is not None:
        rs = list(executor.map(_worker_eval, thetas))
        problem.n_eval += len(thetas)
    else:
        rs = [problem.residuals(t) for t in thetas]
    J = np.empty((len(r0), len(z)))
    for i, r in enumerate(rs):
        J[:, i] = (np.asarray(r) - r0) / h[i]
    return J


def fit(
    model: Any,
    exps: Sequence[Experiment],
    settings: FitSettings = FitSettings(),
    progress: ProgressFn = _noop,
    executor: Executor | None = None,
) -> FitResult:
    """Fit all (free) parameters of ``model`` to ``exps``: equation error, then output error.

    Args:
        model: SoftModel with start values.
        exps: one or more experiments (partial measurements: NaN columns).
        settings: :class:`FitSettings`.
        progress: called as progress(message, fraction done in [0, 1]).
        executor: optional process pool for the Jacobian (made here when settings.n_workers > 1).

    Returns a :class:`FitResult`.
    """
    t_start = time.perf_counter()
    desc = model.description
    nq = desc.nq
    original = model
    model = coarse_model(model, settings.n_s_per_link)
    scales = experiment_scales(exps, nq)
    progress("preparing", 0.0)
    segs, x0_free, x0_vals = _prepare_segments(model, exps, settings, scales)
    eqinfo: dict[str, Any] = {}
    # stage 1: equation error on the linear parameters, kept only if it lowers the simulation error
    if settings.equation_error:
        spec0 = param_spec(model, exps, settings.free_effects, settings.fixed)
        prob0 = _Problem(model, spec0, segs, scales, settings, desc.total_length)
        r_before, states = prob0.residuals(spec0.theta0, with_states=True)  # type: ignore[misc]
        sim_q = _sim_on_exp_grid(exps, segs, states, nq)
        try:
            m_ee, eqinfo = equation_error(model, exps, sim_q)
            if settings.free_effects is not None or settings.fixed:
                m_ee = _restore_fixed(model, m_ee, spec0)
            spec1 = param_spec(m_ee, exps, settings.free_effects, settings.fixed)
            r_after = _Problem(m_ee, spec1, segs, scales, settings, desc.total_length).residuals(spec1.theta0)
            c0, c1 = float(np.sum(r_before**2)), float(np.sum(np.asarray(r_after) ** 2))
            # the equation error fixes the ratios of the linear parameters well; their common
            # magnitude (set by gravity and inertia, whose terms are attenuated by noise) is
            # found by a line search on one factor, a few simulations
            m_sc, c_sc, fac = _scale_search(m_ee, spec1, segs, scales, settings, desc.total_length, c1)
            eqinfo.update(
                {
                    "cost_before": 0.5 * c0,
                    "cost_after": 0.5 * c1,
                    "scale_factor": fac,
                    "cost_after_scale": 0.5 * c_sc,
                    "accepted": bool(min(c1, c_sc) < c0),
                }
            )
            if c_sc < min(c0, c1):
                model = m_sc
            elif c1 < c0:
                model = m_ee
        except (ValueError, np.linalg.LinAlgError) as exc:
            eqinfo = {"note": f"equation error skipped: {exc}"}
        progress("equation error done", 0.1)
    if settings.start_grid:
        model, ginfo = _grid_start(model, exps, segs, scales, settings, desc.total_length)
        if ginfo:
            eqinfo["start_grid"] = ginfo
    spec = param_spec(model, exps, settings.free_effects, settings.fixed, x0_free, x0_vals,
                      typical=dict(settings.typical))
    problem = _Problem(model, spec, segs, scales, settings, desc.total_length)
    free = spec.free
    z0 = spec.theta0[free] / spec.scale[free]
    lo = spec.lo[free] / spec.scale[free]
    hi = spec.hi[free] / spec.scale[free]
    # keep strictly inside the bounds (trf needs an interior start)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    z0 = np.clip(z0, lo + 1e-9 * span, hi - 1e-9 * span)
    own_pool = None
    if executor is None and settings.n_workers > 1 and free.sum() > 1:
        own_pool = ProcessPoolExecutor(
            max_workers=settings.n_workers, initializer=_worker_init, initargs=(problem,)
        )
        executor = own_pool
    elif executor is not None:
        # a caller-provided executor must have been initialized with this problem
        executor = None
    p = int(free.sum())
    budget = settings.max_nfev * max(1, p) + 1
    if settings.max_iter_nfev is not None:
        budget = min(budget, settings.max_iter_nfev)
    cache: dict[bytes, np.ndarray] = {}

    def fun(z: np.ndarray) -> np.ndarray:
        key = z.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = np.asarray(problem.residuals(problem.full_theta(z)))
        frac = min(0.99, 0.1 + 0.9 * problem.n_eval / max(budget, 1))
        progress(f"output error: {problem.n_eval} simulations", frac)
        return cache[key]

    last: dict[str, Any] = {"J": None, "n": 0}

    def jac(z: np.ndarray) -> np.ndarray:
        r = fun(z)
        k = settings.broyden
        if k > 0 and last["J"] is not None and last["n"] < k:
            # Broyden rank-1 update along the accepted step (trf asks for J only after one)
            dz = z - last["z"]
            nz = float(dz @ dz)
            if nz > 0.0:
                J = last["J"] + np.outer(r - last["r"] - last["J"] @ dz, dz / nz)
                last.update(z=z.copy(), r=r.copy(), J=J, n=last["n"] + 1)
                return J
        J = _jac_fd(problem, executor, z, r, lo, hi)
        last.update(z=z.copy(), r=r.copy(), J=J, n=0)
        return J

    r0 = fun(z0)
    cost_start = 0.5 * float(np.sum(r0**2))
    message = "no free parameters"
    z = z0
    J = np.zeros((len(r0), 0))
    try:
        if p > 0:
            n_iter = max(2, int(budget // (1 + p / (1 + max(0, settings.broyden)))))
            sol = least_squares(
                fun,
                z0,
                jac=jac,
                bounds=(lo, hi),
                x_scale="jac",
                method="trf",
                ftol=settings.ftol,
                xtol=settings.xtol,
                gtol=1e-8,
                max_nfev=n_iter,
            )
            z = sol.x
            J = np.asarray(sol.jac)
            if last["J"] is not None and last["n"] > 0:
                # the uncertainty needs a true Jacobian, not a Broyden estimate
                J = _jac_fd(problem, executor, z, fun(z), lo, hi)
            message = f"{sol.message} (status {sol.status}, {sol.nfev} iterations)"
    finally:
        if own_pool is not None:
            own_pool.shutdown()
    theta = problem.full_theta(z)
    fitted = spec.model_with(_same_effects(original, model), theta)
    r = np.asarray(problem.residuals(theta))
    cost = 0.5 * float(np.sum(r**2))
    # uncertainty of the model parameters
    mfree = free.copy()
    mfree[spec.n_model :] = False
    idx_model = np.where(mfree[free])[0]
    names = [spec.names[i] for i in np.where(mfree)[0]]
    th_m = theta[mfree]
    stderr, corr, warns = _uncertainty(
        J, z, spec.scale[free], r, idx_model, names, th_m, spec.lo[mfree], spec.hi[mfree]
    )
    if "status 0" in message:
        warns.append("the output-error fit stopped at its evaluation budget: it may not have converged")
    x0_used = []
    for k in range(len(exps)):
        q0, qd0 = x0_vals[k]
        q0, qd0 = q0.copy(), qd0.copy()
        for (kk, kind, j), val in zip(spec.x0_index, theta[spec.n_model :], strict=True):
            if kk == k:
                (q0 if kind == "q" else qd0)[j] = val
        x0_used.append((q0, qd0))
    nr = _nrmse_from_segments(problem, theta)
    progress("done", 1.0)
    return FitResult(
        fitted,
        names,
        th_m,
        stderr,
        corr,
        warns,
        nr,
        cost_start,
        cost,
        r,
        int(mfree.sum()),
        len(spec.x0_index),
        x0_used,
        problem.n_eval,
        time.perf_counter() - t_start,
        message,
        eqinfo,
    )


def _grid_start(
    model: Any,
    exps: Sequence[Experiment],
    segs: list[_Segment],
    scales: np.ndarray,
    settings: FitSettings,
    length: float,
) -> tuple[Any, dict[str, Any]]:
    """Start values from the start grids the free effects declare (variable projection on a grid).

    For every grid point of an effect's nonlinear parameters, the free linear parameters are
    re-estimated by :func:`equation_error` (a linear problem for fixed nonlinear parameters) and
    the model is simulated once; the best point gets the one-factor scale search on its linear
    parameters. Effects with a grid are treated one after the other. Returns (the model, with the
    best grid point if it simulates better than ``model``, else ``model``; info, {} without grid).
    """
    spec0 = param_spec(model, exps, settings.free_effects, settings.fixed)
    free_names = {n for n, f in zip(spec0.names, spec0.free, strict=True) if f}
    gridded = []
    for n, e in model_effects(model).items():
        fn = getattr(e, "start_grid", None)
        if fn is None:
            continue
        tn = e.theta_names()
        lin = np.asarray(e.linear_mask(), bool)
        free_e = np.array([f"{n}.{t}" in free_names for t in tn], bool)
        if (free_e & ~lin).any():
            gridded.append((n, free_e))
    if not gridded:
        return model, {}
    t0 = time.perf_counter()
    q_meas = np.concatenate([e.q for e in exps], axis=0)
    nq = model.description.nq

    def cost_of(m: Any) -> tuple[float, list]:
        sp = param_spec(m, exps, settings.free_effects, settings.fixed)
        r, st = _Problem(m, sp, segs, scales, settings, length).residuals(sp.theta0, with_states=True)  # type: ignore[misc]
        return float(np.sum(np.asarray(r) ** 2)), st

    c_start, states = cost_of(model)
    sim_q = _sim_on_exp_grid(exps, segs, states, nq)
    best, c_best = model, c_start
    info: dict[str, Any] = {"cost_start": 0.5 * c_start, "points": 0}
    for n, free_e in gridded:
        e = model_effects(best)[n]
        th_now = np.asarray(e.theta(), float)
        cand: list[tuple[float, Any]] = []
        for th in e.start_grid(q_meas):
            th = np.where(free_e, np.asarray(th, float), th_now)
            try:
                m = rebuild(best, {**model_effects(best), n: e.with_theta(th)})
                m_ee, ee = equation_error(m, exps, sim_q, free=free_names)
                c, _ = cost_of(m_ee)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                continue
            info["points"] += 1
            if np.isfinite(c):
                cand.append((c, m_ee))
        if not cand:
            continue
        c_g, m_g = min(cand, key=lambda x: x[0])
        spec_g = param_spec(m_g, exps, settings.free_effects, settings.fixed)
        m_sc, c_sc, _fac = _scale_search(m_g, spec_g, segs, scales, settings, length, c_g)
        if c_sc < c_g:
            m_g, c_g = m_sc, c_sc
        if c_g < c_best:
            best, c_best = m_g, c_g
            info[n] = {k: v for k, v in model_effects(m_g)[n].to_params().items()}
    info.update({"cost_best": 0.5 * c_best, "accepted": best is not model,
                 "elapsed_s": round(time.perf_counter() - t0, 2)})
    return best, info


def _scale_search(
    model: Any,
    spec: ParamSpec,
    segs: list[_Segment],
    scales: np.ndarray,
    settings: FitSettings,
    length: float,
    cost0: float,
) -> tuple[Any, float, float]:
    """Scale all free linear parameters by one factor c in [1/4, 4] minimizing the simulation error."""
    from scipy.optimize import minimize_scalar

    effs = model_effects(model)
    lin = np.zeros(spec.n_model, bool)
    k = 0
    for n, sz in zip(spec.effects, spec.sizes, strict=True):
        lin[k : k + sz] = np.asarray(effs[n].linear_mask(), bool)
        k += sz
    lin &= spec.free[: spec.n_model]
    if not lin.any():
        return model, cost0, 1.0
    prob = _Problem(model, spec, segs, scales, settings, length)
    th0 = spec.theta0.copy()

    def cost(logc: float) -> float:
        th = th0.copy()
        th[: spec.n_model][lin] *= math.exp(logc)
        th = np.clip(th, spec.lo, spec.hi)
        return float(np.sum(np.asarray(prob.residuals(th)) ** 2))

    res = minimize_scalar(
        cost, bounds=(math.log(0.25), math.log(4.0)), method="bounded", options={"xatol": 0.03, "maxiter": 12}
    )
    c = math.exp(float(res.x))
    th = th0.copy()
    th[: spec.n_model][lin] *= c
    th = np.clip(th, spec.lo, spec.hi)
    return spec.model_with(model, th), float(res.fun), c


def coarse_model(model: Any, n_s_per_link: int | None) -> Any:
    """The model with ``n_s_per_link`` spatial steps per link (same effects); itself if None or coarser."""
    if n_s_per_link is None:
        return model
    from .dynamics import SpatialSettings

    n_s = int(n_s_per_link) * model.description.n_links
    sp = model.spatial
    if getattr(sp, "n_s", 0) <= n_s:
        return model
    from .model import build_model

    return build_model(
        model.description,
        model_effect_params(model),
        replace(sp, n_s=n_s) if hasattr(sp, "__dataclass_fields__") else SpatialSettings(n_s=n_s),
    )


def _same_effects(original: Any, fitted_space: Any) -> Any:
    """``original`` with the effects (and parameters) of ``fitted_space``, its own spatial settings kept."""
    if set(model_effects(original)) == set(model_effects(fitted_space)):
        return original
    from .model import build_model

    return build_model(original.description, model_effect_params(fitted_space), original.spatial)


def _restore_fixed(model: Any, m_new: Any, spec: ParamSpec) -> Any:
    """Undo equation-error changes of parameters that are not free."""
    th_old = spec.theta0
    sp_new = param_spec(m_new)
    th = np.where(spec.free[: spec.n_model], sp_new.theta0[: spec.n_model], th_old[: spec.n_model])
    return spec.model_with(model, th)


def _sim_on_exp_grid(
    exps: Sequence[Experiment], segs: list[_Segment], states: list, nq: int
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
            out.append(np.zeros((len(e.t), nq)))
            continue
        t = np.concatenate(ts)
        q = np.concatenate(qs)
        out.append(np.stack([np.interp(e.t, t, q[:, j]) for j in range(nq)], axis=1))
    return out


def _nrmse_from_segments(problem: _Problem, theta: np.ndarray) -> float:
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


def _uncertainty(
    J: np.ndarray,
    z: np.ndarray,
    scale: np.ndarray,
    r: np.ndarray,
    idx: np.ndarray,
    names: list[str],
    theta: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Standard errors, correlations and plain-word warnings from the Jacobian in scaled coordinates."""
    p = len(idx)
    warns: list[str] = []
    if p == 0 or J.shape[1] == 0:
        return np.zeros(0), np.zeros((0, 0)), warns
    n = len(r)
    Jt = J / scale[None, :]  # d r / d theta
    dof = max(1, n - J.shape[1])
    s2 = float(np.sum(r**2)) / dof
    rc = r - np.mean(r)
    rho = float(np.sum(rc[1:] * rc[:-1]) / max(np.sum(rc * rc), 1e-300)) if n > 2 else 0.0
    rho = min(max(rho, 0.0), 0.99)
    inflate = (1 + rho) / (1 - rho)
    JtJ = Jt.T @ Jt
    # normalize before inverting (columns differ by orders of magnitude)
    d = np.sqrt(np.maximum(np.diag(JtJ), 1e-300))
    Jn = JtJ / d[:, None] / d[None, :]
    cov_n = np.linalg.pinv(Jn, rcond=1e-12)
    cov = cov_n / d[:, None] / d[None, :] * s2 * inflate
    cov = cov[np.ix_(idx, idx)]
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / se[:, None] / se[None, :]
    corr = np.clip(np.nan_to_num(corr), -1.0, 1.0)
    np.fill_diagonal(corr, 1.0)
    insens = np.diag(JtJ)[idx] <= 1e-20 * max(1e-300, float(np.max(np.diag(JtJ))))
    for i in range(p):
        if insens[i]:
            warns.append(
                f"{names[i]} does not change the simulated signals of these bags: it is not identifiable "
                "from them (kept at its start value)"
            )
    for i in range(p):
        for j in range(i + 1, p):
            c = corr[i, j]
            if abs(c) >= 0.95 and not (insens[i] or insens[j]):
                both_pos = theta[i] > 0 and theta[j] > 0
                what = (
                    ("only their ratio is identifiable" if c > 0 else "only their product is identifiable")
                    if both_pos
                    else "only a combination of them is identifiable"
                )
                warns.append(f"{names[i]} and {names[j]} are {abs(c):.2f} correlated: {what} from these bags")
    for i in range(p):
        if theta[i] != 0 and np.isfinite(se[i]) and se[i] > 0.5 * abs(theta[i]) and not insens[i]:
            warns.append(
                f"{names[i]} is poorly determined (+-{100 * se[i] / abs(theta[i]):.0f}%): "
                "these bags barely excite it"
            )
        span = hi[i] - lo[i]
        tol = 1e-6 * (span if np.isfinite(span) else abs(theta[i]))
        if (np.isfinite(lo[i]) and theta[i] - lo[i] <= tol) or (
            np.isfinite(hi[i]) and hi[i] - theta[i] <= tol
        ):
            warns.append(f"{names[i]} ended at its bound ({theta[i]:.3g})")
    return se, corr, warns


# ----------------------------------------------------------------------------------------------
# evaluation (simulate like soft-sim)
# ----------------------------------------------------------------------------------------------


def fit_residuals(
    model: Any,
    exps: Sequence[Experiment],
    settings: FitSettings = FitSettings(),
    x0: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
) -> np.ndarray:
    """The normalized output-error residuals (N,) of ``model`` exactly as :func:`fit` stacks them
    (same subsampling, segments, weights) at ``settings.f_s``, from the initial states ``x0``
    (``FitResult.x0``: per experiment (q0, qd0)) if given, else from the filtered measurements.

    E.g. a model fitted at a coarse integrator rate, evaluated at the full one.
    """
    m = coarse_model(model, settings.n_s_per_link)
    nq = m.description.nq
    scales = experiment_scales(exps, nq)
    segs, _free, _vals = _prepare_segments(m, exps, settings, scales)
    if x0 is not None:
        for s in segs:
            if s.first:
                s.q0 = np.asarray(x0[s.exp_index][0], float).copy()
                s.qd0 = np.asarray(x0[s.exp_index][1], float).copy()
    spec = param_spec(m)
    prob = _Problem(m, spec, segs, scales, settings, m.description.total_length)
    return np.asarray(prob.residuals(spec.theta0))


def simulate_experiment(
    model: Any,
    exp: Experiment,
    f_s: float = 100.0,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Open-loop simulation on the measurement time base, as ``soft-sim`` does.

    Starts from (q0, qd0) if given, else at rest from the first measured state (unmeasured
    joints: statics under the first pressures). Returns (y (T, nq) model output after the
    measurement effects, tip (Tt, 3) [m] at exp.t_tip or None).
    """
    nq = model.description.nq
    u0 = np.array([np.interp(exp.t[0], exp.t_u, exp.U[:, b]) for b in range(exp.U.shape[1])])
    if q0 is None:
        qs = smooth_derivative(exp.t, exp.q, window_s=min(0.05, exp.duration / 10), deriv=0)
        q0 = np.where(exp.measured, np.nan_to_num(qs[0]), static_q(model, u0))
    if qd0 is None:
        qd0 = np.zeros(nq)
    rate = 1.0 / max(float(np.median(np.diff(exp.t))), 1e-6)
    x0 = initial_state(model, q0, qd0, u0)
    y, x = simulate_output(model, exp.t_u, exp.U, x0, exp.t, max(f_s, min(rate, 1000.0)))
    tip = None
    if exp.t_tip is not None and exp.tip is not None and len(exp.t_tip):
        qt = np.array([np.interp(exp.t_tip, exp.t, x[:, j]) for j in range(nq)]).T
        tip = tip_positions(model, qt)
    return y, tip


def default_workers() -> int:
    """Processes to use: min(2, CPUs)."""
    return max(1, min(2, os.cpu_count() or 1))


def replace_settings(s: FitSettings, **kw: Any) -> FitSettings:
    """dataclasses.replace for FitSettings (typed helper)."""
    return replace(s, **kw)
