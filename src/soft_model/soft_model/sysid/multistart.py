"""Fits that cannot get worse: several starts, the best training cost wins, collapses restarted.

``soft-identify`` calls :func:`identify`. A model that extends another (``--add``) is fitted from

1. **the parent's optimum with the new effects neutral** (no payload, no lag, zero offsets...):
   the fit starts at the parent's training cost and the optimizer only accepts steps that lower
   it, so the result is never above the parent's;
2. **the parent with the new effects seeded from the data** (offsets from the mean error, the
   rotation from the direction the pressures push) and every parameter the parent left on a bound
   released to the description's start value;
3. **the description's start values** for every effect (the registry's physical guesses), the
   new effects seeded, the equation error first.

Every fit also searches the start grids of its effects (``starts.grid_start``). Afterwards,
parameters that collapsed onto a bound they did not start on are detected and the fit is
restarted with them released; the restart is kept if its cost is lower. Every start, its cost
and whether it stopped at its evaluation budget are reported.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .executor import map_jobs
from .experiment import Experiment
from .fit import FitResult, fit
from .models import ModelSpec, model_effect_params, rebuild_params, with_effect
from .numerics import RateCheck, choose_rate
from .output_error import FitSettings, fit_residuals
from .parameters import param_spec
from .starts import data_seed, neutral_params, reseed_collapsed_bending

ProgressFn = Callable[[str, float], None]


def _noop(_msg: str, _frac: float) -> None:
    pass


@dataclass(frozen=True)
class StartJob:
    """One start of a multi-start fit (picklable: the model travels as its recipe)."""

    label: str
    model: ModelSpec
    exps: list[Experiment]
    settings: FitSettings


@dataclass(frozen=True)
class StartOutcome:
    """What one start gave: its label, training costs (0.5 * sum r^2), and how the fit ended."""

    label: str
    cost_start: float
    cost: float
    nrmse: float
    at_budget: bool
    n_sims: int
    message: str
    error: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "start": self.label,
            "cost_start": self.cost_start,
            "cost": self.cost,
            "nrmse": self.nrmse,
            "stopped_at_budget": self.at_budget,
            "simulations": self.n_sims,
            "optimizer": self.message,
            **({"error": self.error} if self.error else {}),
        }


@dataclass
class _StartFit:
    outcome: StartOutcome
    result: FitResult | None
    spec: ModelSpec | None


def _run_start(job: StartJob) -> _StartFit:
    """Worker: fit one start; a failing start is reported, never raised."""
    try:
        res = fit(job.model.build(), job.exps, job.settings)
    except (ValueError, FloatingPointError, np.linalg.LinAlgError, RuntimeError) as exc:
        out = StartOutcome(job.label, float("nan"), float("inf"), float("nan"), False, 0, "", str(exc))
        return _StartFit(out, None, None)
    at_budget = any("evaluation budget" in w for w in res.warnings)
    out = StartOutcome(job.label, res.cost_start, res.cost, res.nrmse, at_budget, res.n_sims, res.message)
    # the SoftModel holds compiled kernels: it travels back as its recipe
    return _StartFit(out, replace(res, model=None), ModelSpec.of(res.model))


@dataclass
class MultiStartFit:
    """Outcome of :func:`identify`.

    Attributes:
        result: the winning fit (lowest training cost).
        start: the label of its start.
        tried: every start, in the order tried (restarts last).
        parent_cost: training cost of the parent model (the model extended) on the same data and
            settings, or None without a parent.
        collapsed: parameters that ended on a bound they did not start on (after the restart).
        warnings: what the user must know: collapses, budgets, a cost above the parent's.
    """

    result: FitResult
    start: str
    tried: list[StartOutcome]
    parent_cost: float | None = None
    collapsed: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def fit_section(self) -> dict[str, Any]:
        """The multi-start part of the model file's ``fit:`` section."""
        return {
            "start": self.start,
            "starts_tried": [t.to_json() for t in self.tried],
            "parent_cost": self.parent_cost,
            "collapsed_parameters": list(self.collapsed),
            "multistart_warnings": list(self.warnings),
        }


def _released(model: Any) -> Any:
    """``model`` with every model parameter that sits on a bound reset to the description's start
    value (registry initial guess), and a collapsed bending gain re-seeded."""
    from soft_model.core.effects import REGISTRY

    eff = model_effect_params(model)
    for name in list(eff):
        cls = REGISTRY.get(name)
        if cls is None:
            continue
        e_now = cls.from_params(model.description, eff[name])
        th = np.asarray(e_now.theta(), float).copy()
        lo, hi = (np.asarray(b, float) for b in e_now.bounds())
        guess = np.asarray(cls.initial_guess(model.description).theta(), float)
        if guess.shape != th.shape:
            continue
        span = np.where(np.isfinite(hi - lo), hi - lo, np.maximum(np.abs(guess), 1e-12))
        stuck = (th - lo <= 1e-6 * span) | (hi - th <= 1e-6 * span)
        if stuck.any():
            th[stuck] = guess[stuck]
            eff[name] = e_now.with_theta(th).to_params()
    return rebuild_params(model, eff)


def _description_start(model: Any) -> Any:
    """Every effect of ``model`` at the registry's physical start values."""
    from soft_model.core.effects import REGISTRY

    eff = {}
    for name, params in model_effect_params(model).items():
        cls = REGISTRY.get(name)
        eff[name] = cls.initial_guess(model.description).to_params() if cls is not None else params
    return rebuild_params(model, eff)


def extension_starts(
    parent: Any, added: Sequence[str], exps: Sequence[Experiment], f_s: float
) -> list[tuple[str, Any, bool]]:
    """(label, start model, run the equation error first) of each start of ``parent`` + ``added``."""
    neutral, seeded = parent, _released(parent)
    for n in added:
        neutral = with_effect(neutral, n, neutral_params(neutral, n, data_seed(neutral, n, exps, f_s)))
        seeded = with_effect(seeded, n, data_seed(seeded, n, exps, f_s))
    seeded = reseed_collapsed_bending(seeded, exps)
    desc = _description_start(parent)
    for n in added:
        desc = with_effect(desc, n, data_seed(desc, n, exps, f_s))
    desc = reseed_collapsed_bending(desc, exps)
    return [
        ("parent optimum, added effects neutral", neutral, False),
        ("parent, added effects seeded from the data, parameters on bounds released", seeded, True),
        ("description start values, added effects seeded from the data", desc, True),
    ]


def collapsed_parameters(start: Any, fitted: Any) -> list[str]:
    """Model parameters of ``fitted`` on a bound (within 1e-6 of the span) that ``start`` had inside."""
    s0, s1 = param_spec(start), param_spec(fitted)
    pos0 = dict(zip(s0.names, s0.theta0, strict=True))
    out = []
    for n, v, lo, hi in zip(s1.names, s1.theta0, s1.lo, s1.hi, strict=True):
        span = hi - lo if np.isfinite(hi - lo) else max(abs(pos0.get(n, v)), 1e-12)
        on = (v - lo <= 1e-6 * span) or (hi - v <= 1e-6 * span)
        was = n in pos0 and ((pos0[n] - lo <= 1e-6 * span) or (hi - pos0[n] <= 1e-6 * span))
        if on and not was:
            out.append(n)
    return out


def _fit_all(
    jobs: list[StartJob], n_workers: int, progress: ProgressFn, f0: float, df: float
) -> list[_StartFit]:
    """The starts through the executor: one per process, or the Jacobian on the processes for one."""
    if len(jobs) == 1:
        jobs = [replace(jobs[0], settings=replace(jobs[0].settings, n_workers=n_workers))]
    else:
        jobs = [replace(j, settings=replace(j.settings, n_workers=1)) for j in jobs]
    return map_jobs(
        _run_start, jobs, n_workers, progress=progress, label=lambda r: r.outcome.label, f0=f0, df=df
    )


def identify(
    model: Any,
    exps: Sequence[Experiment],
    settings: FitSettings | None = None,
    added: Sequence[str] = (),
    parent: Any = None,
    n_workers: int = 1,
    progress: ProgressFn = _noop,
) -> MultiStartFit:
    """Fit ``model`` (or, with ``added``, ``parent`` extended by those effects) from several starts.

    Args:
        model: the start (used as is when nothing is added).
        exps: training experiments.
        settings: the fit's settings (default ``FitSettings()``); ``n_workers`` of the settings is
            replaced: several starts run on ``n_workers`` processes, a single one uses them for
            its Jacobian.
        added: effect names added to ``parent``.
        parent: the model extended (required with ``added``).
        n_workers: processes.
        progress: progress(message, fraction).
    """
    settings = settings or FitSettings()
    exps = list(exps)
    if added and parent is None:
        raise ValueError("identify: added effects need the parent model they extend")
    if added:
        starts = extension_starts(parent, added, exps, settings.f_s)
    else:
        starts = [("the given start", model, settings.equation_error)]
    jobs = [
        StartJob(lbl, ModelSpec.of(m), exps, replace(settings, equation_error=ee and settings.equation_error))
        for lbl, m, ee in starts
    ]
    fits = _fit_all(jobs, n_workers, progress, 0.0, 0.85)
    best_i = _best(fits)
    collapsed = (
        collapsed_parameters(starts[best_i][1], fits[best_i].spec.build()) if fits[best_i].spec else []
    )
    warns: list[str] = []
    if collapsed:
        # restart once with the collapsed parameters released to the description's values
        m_best = fits[best_i].spec.build()  # type: ignore[union-attr]
        restart = reseed_collapsed_bending(_released(m_best), exps)
        job = StartJob(
            f"restart of '{jobs[best_i].label}' with {', '.join(collapsed)} released",
            ModelSpec.of(restart),
            exps,
            replace(settings, equation_error=True),
        )
        fits += _fit_all([job], n_workers, progress, 0.85, 0.15)
        jobs.append(job)
        starts.append((job.label, restart, True))
        best_i = _best(fits)
        still = collapsed_parameters(starts[best_i][1], fits[best_i].spec.build())  # type: ignore[union-attr]
        again = [c for c in collapsed if c in still or fits[-1].outcome.cost >= fits[best_i].outcome.cost]
        warns.append(
            f"{', '.join(collapsed)} collapsed onto a bound; restarted from the description's values: "
            + (
                f"{', '.join(again)} collapsed again or the restart fitted no better: the model cannot "
                "explain these data with them (run soft-diagnose)"
                if again
                else "the restart fitted better"
            )
        )
        collapsed = still
    win = fits[best_i]
    if win.result is None:
        raise ValueError(
            "every start of the fit failed: "
            + "; ".join(f"{f.outcome.label}: {f.outcome.error}" for f in fits)
        )
    result = replace(win.result, model=win.spec.build())  # type: ignore[union-attr]
    tried = [f.outcome for f in fits]
    if win.outcome.at_budget:
        warns.append(
            f"the winning start ('{win.outcome.label}') stopped at its evaluation budget "
            f"({win.outcome.n_sims} simulations); starts tried: "
            + "; ".join(f"{t.label}: cost {t.cost:.4g}{' (budget)' if t.at_budget else ''}" for t in tried)
            + ". Raise --max-nfev to let it converge"
        )
    parent_cost = None
    if parent is not None:
        r = fit_residuals(parent, exps, replace(settings, n_workers=1))
        parent_cost = 0.5 * float(np.sum(r**2))
        if result.cost > parent_cost * (1 + 1e-6):
            warns.append(
                f"the extended model's training cost {result.cost:.4g} is above "
                f"its parent's {parent_cost:.4g}"
            )
    result.warnings = list(result.warnings) + warns
    return MultiStartFit(result, win.outcome.label, tried, parent_cost, collapsed, warns)


def _best(fits: Sequence[_StartFit]) -> int:
    """Index of the lowest training cost (failed starts last)."""
    costs = [f.outcome.cost if f.result is not None and np.isfinite(f.outcome.cost) else np.inf for f in fits]
    return int(np.argmin(costs))


@dataclass
class RatedFit:
    """Outcome of :func:`identify_below_noise`: the multi-start fit and the integrator check of
    the fitted model at the rate it was fitted at."""

    fit: MultiStartFit
    rate: RateCheck


def identify_below_noise(
    model: Any,
    exps: Sequence[Experiment],
    settings: FitSettings | None = None,
    added: Sequence[str] = (),
    parent: Any = None,
    n_workers: int = 1,
    progress: ProgressFn = _noop,
    ratio: float = 0.25,
) -> RatedFit:
    """What ``soft-identify`` runs: :func:`identify` at the lowest rate (from ``settings.f_s``
    doubling) whose discretisation error is at most ``ratio`` x the measurement noise of every
    signal (:func:`numerics.choose_rate`).

    With a parent (a fitted model), the rate is chosen for the parent, checked again on the fitted
    extension, and every start is fitted again at the finer rate if the extension needs one (so
    that the comparison with the parent stays fair). Without one (a fit from start values, whose
    dynamics may be far from the robot's), the fit runs at ``settings.f_s`` first; the fitted
    model's rate is then checked and, if finer, the fit is repeated from its result there.
    """
    settings = settings or FitSettings()
    if added:
        rate = choose_rate(parent, exps, settings.f_s, ratio)
        ms = identify(model, exps, replace(settings, f_s=rate.f_s), added, parent, n_workers, progress)
        check = choose_rate(ms.result.model, exps, rate.f_s, ratio)
        if check.f_s > rate.f_s:
            ms = identify(model, exps, replace(settings, f_s=check.f_s), added, parent, n_workers, progress)
            check = choose_rate(ms.result.model, exps, check.f_s, ratio)
    else:
        ms = identify(model, exps, settings, (), None, n_workers, progress)
        check = choose_rate(ms.result.model, exps, settings.f_s, ratio)
        if check.f_s > settings.f_s:
            coarse = ms
            ms = identify(
                ms.result.model, exps, replace(settings, f_s=check.f_s), (), None, n_workers, progress
            )
            ms.tried = [replace(t, label=f"{t.label} at {settings.f_s:g} Hz") for t in coarse.tried] + [
                replace(t, label=f"{t.label} (the {settings.f_s:g} Hz fit) at {check.f_s:g} Hz")
                for t in ms.tried
            ]
            ms.start = f"{ms.start} (the {settings.f_s:g} Hz fit) at {check.f_s:g} Hz"
            check = choose_rate(ms.result.model, exps, check.f_s, ratio)
    if not check.met:
        ms.warnings.append(check.text())
        ms.result.warnings.append(check.text())
    return RatedFit(ms, check)
