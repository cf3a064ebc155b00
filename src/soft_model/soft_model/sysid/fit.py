"""The fit: equation error for start values, start grids, then output error on all free parameters.

``scipy.optimize.least_squares`` (trust-region reflective, physical bounds, parameters scaled by
their start values, ``x_scale='jac'``) minimizes the output error; the finite-difference Jacobian
runs on :class:`~soft_model.sysid.executor.ResidualPool`.

Units: times [s], pressures [Pa], q link by link (eps [-], kappa_x, kappa_y [1/m]), tip [m].
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from .equation_error import equation_error
from .executor import ResidualPool
from .experiment import Experiment
from .models import coarse_model, same_effects
from .output_error import (
    FitSettings,
    OutputErrorProblem,
    experiment_scales,
    jacobian_fd,
    prepare_segments,
    segment_nrmse,
    simulated_on_experiment_grid,
)
from .parameters import ParamSpec, param_spec
from .simulation import InitialState
from .starts import grid_start, scale_search
from .uncertainty import parameter_uncertainty

ProgressFn = Callable[[str, float], None]


def _noop(_msg: str, _frac: float) -> None:
    pass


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
        x0: per experiment, the initial state used.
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
    x0: list[InitialState]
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


def _equation_error_stage(
    model: Any, exps: Sequence[Experiment], problem: OutputErrorProblem, settings: FitSettings
) -> tuple[Any, dict[str, Any]]:
    """Equation error on the linear parameters plus a one-factor scale search; the result is kept
    only if it simulates better than ``model``. Returns (model, info)."""
    segs, scales, length = problem.segs, problem.scales, problem.length
    nq = model.description.nq
    spec0 = problem.spec
    r_before, states = problem.residuals(spec0.theta0, with_states=True)  # type: ignore[misc]
    sim_q = simulated_on_experiment_grid(exps, segs, states, nq)
    try:
        m_ee, info = equation_error(model, exps, sim_q)
        if settings.free_effects is not None or settings.fixed:
            m_ee = restore_fixed(model, m_ee, spec0)
        spec1 = param_spec(m_ee, exps, settings.free_effects, settings.fixed)
        r_after = OutputErrorProblem(m_ee, spec1, segs, scales, settings, length).residuals(spec1.theta0)
        c0, c1 = float(np.sum(r_before**2)), float(np.sum(np.asarray(r_after) ** 2))
        # the equation error fixes the ratios of the linear parameters well; their common
        # magnitude (set by gravity and inertia, whose terms are attenuated by noise) is
        # found by a line search on one factor, a few simulations
        m_sc, c_sc, fac = scale_search(m_ee, spec1, segs, scales, settings, length, c1)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return model, {"note": f"equation error skipped: {exc}"}
    info.update(
        {
            "cost_before": 0.5 * c0,
            "cost_after": 0.5 * c1,
            "scale_factor": fac,
            "cost_after_scale": 0.5 * c_sc,
            "accepted": bool(min(c1, c_sc) < c0),
        }
    )
    if c_sc < min(c0, c1):
        return m_sc, info
    return (m_ee if c1 < c0 else model), info


@dataclass(frozen=True)
class LeastSquaresOutcome:
    """The output-error minimization in scaled coordinates.

    Attributes:
        z: (p_free,) solution; J: (N, p_free) finite-difference Jacobian there.
        cost_start: 0.5 * sum of squared residuals at the start.
        message: optimizer message with status and iterations.
        at_budget: the optimizer stopped at its evaluation budget.
    """

    z: np.ndarray
    J: np.ndarray
    cost_start: float
    message: str
    at_budget: bool


def _least_squares_stage(
    problem: OutputErrorProblem, settings: FitSettings, progress: ProgressFn
) -> LeastSquaresOutcome:
    """Trust-region reflective least squares of the free parameters (Jacobian on a ResidualPool)."""
    spec = problem.spec
    free = spec.free
    lo = spec.lo[free] / spec.scale[free]
    hi = spec.hi[free] / spec.scale[free]
    # keep strictly inside the bounds (trf needs an interior start)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    z0 = np.clip(spec.theta0[free] / spec.scale[free], lo + 1e-9 * span, hi - 1e-9 * span)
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

    r0 = fun(z0)
    cost_start = 0.5 * float(np.sum(r0**2))
    if p == 0:
        return LeastSquaresOutcome(z0, np.zeros((len(r0), 0)), cost_start, "no free parameters", False)
    with ResidualPool(problem, settings.n_workers if p > 1 else 1) as pool:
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
            J = jacobian_fd(problem, pool, z, r, lo, hi)
            last.update(z=z.copy(), r=r.copy(), J=J, n=0)
            return J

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
        J = np.asarray(sol.jac)
        if last["J"] is not None and last["n"] > 0:
            # the uncertainty needs a true Jacobian, not a Broyden estimate
            J = jacobian_fd(problem, pool, sol.x, fun(sol.x), lo, hi)
    message = f"{sol.message} (status {sol.status}, {sol.nfev} iterations)"
    return LeastSquaresOutcome(sol.x, J, cost_start, message, sol.status == 0)


def fit(
    model: Any,
    exps: Sequence[Experiment],
    settings: FitSettings | None = None,
    progress: ProgressFn = _noop,
) -> FitResult:
    """Fit all (free) parameters of ``model`` to ``exps``: equation error, start grid, output error.

    Args:
        model: SoftModel with start values.
        exps: one or more experiments (partial measurements: NaN columns).
        settings: :class:`FitSettings` (default: ``FitSettings()``).
        progress: called as progress(message, fraction done in [0, 1]).

    Returns a :class:`FitResult`.
    """
    settings = settings or FitSettings()
    t_start = time.perf_counter()
    desc = model.description
    original = model
    model = coarse_model(model, settings.n_s_per_link)
    scales = experiment_scales(exps, desc.nq)
    progress("preparing", 0.0)
    plan = prepare_segments(model, exps, settings, scales)
    segs = plan.segments
    eqinfo: dict[str, Any] = {}
    if settings.equation_error:
        spec0 = param_spec(model, exps, settings.free_effects, settings.fixed)
        prob0 = OutputErrorProblem(model, spec0, segs, scales, settings, desc.total_length)
        model, eqinfo = _equation_error_stage(model, exps, prob0, settings)
        progress("equation error done", 0.1)
    if settings.start_grid:
        model, ginfo = grid_start(model, exps, segs, scales, settings, desc.total_length)
        if ginfo:
            eqinfo["start_grid"] = ginfo
    spec = param_spec(
        model,
        exps,
        settings.free_effects,
        settings.fixed,
        plan.x0_free,
        plan.x0,
        typical=dict(settings.typical),
    )
    problem = OutputErrorProblem(model, spec, segs, scales, settings, desc.total_length)
    ls = _least_squares_stage(problem, settings, progress)
    theta = problem.full_theta(ls.z)
    fitted = spec.model_with(same_effects(original, model), theta)
    r = np.asarray(problem.residuals(theta))
    # uncertainty of the model parameters
    free = spec.free
    mfree = free.copy()
    mfree[spec.n_model :] = False
    names = [spec.names[i] for i in np.where(mfree)[0]]
    th_m = theta[mfree]
    unc = parameter_uncertainty(
        ls.J, spec.scale[free], r, np.where(mfree[free])[0], names, th_m, spec.lo[mfree], spec.hi[mfree]
    )
    warns = list(unc.warnings)
    if ls.at_budget:
        warns.append("the output-error fit stopped at its evaluation budget: it may not have converged")
    progress("done", 1.0)
    return FitResult(
        model=fitted,
        names=names,
        theta=th_m,
        stderr=unc.stderr,
        corr=unc.corr,
        warnings=warns,
        nrmse=segment_nrmse(problem, theta),
        cost_start=ls.cost_start,
        cost=0.5 * float(np.sum(r**2)),
        residuals=r,
        n_params=int(mfree.sum()),
        n_x0=len(spec.x0_index),
        x0=_initial_states_used(spec, theta, plan.x0),
        n_sims=problem.n_eval,
        elapsed_s=time.perf_counter() - t_start,
        message=ls.message,
        equation_error=eqinfo,
    )


def _initial_states_used(
    spec: ParamSpec, theta: np.ndarray, x0: Sequence[InitialState]
) -> list[InitialState]:
    """Per experiment the initial state of the fit: the estimate with the fitted x0 entries set."""
    out = []
    for k, st in enumerate(x0):
        q0, qd0 = st.q0.copy(), st.qd0.copy()
        for (kk, kind, j), val in zip(spec.x0_index, theta[spec.n_model :], strict=True):
            if kk == k:
                (q0 if kind == "q" else qd0)[j] = val
        out.append(InitialState(q0, qd0))
    return out


def restore_fixed(model: Any, m_new: Any, spec: ParamSpec) -> Any:
    """Undo equation-error changes of parameters that are not free."""
    th_old = spec.theta0
    sp_new = param_spec(m_new)
    th = np.where(spec.free[: spec.n_model], sp_new.theta0[: spec.n_model], th_old[: spec.n_model])
    return spec.model_with(model, th)
