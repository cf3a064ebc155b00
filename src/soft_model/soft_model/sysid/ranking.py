"""Rank the effects a model lacks by how much each lowers the held-out error.

Every candidate is added to the refitted baseline, fitted on the training part (its own
parameters first, then the leaders with all parameters) and scored on the held-out part; the jobs
are typed (:class:`CandidateJob` -> :class:`CandidateFit`) and run through
:func:`~soft_model.sysid.executor.map_jobs`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .executor import map_jobs
from .experiment import Experiment, Split, split_train_test
from .fit import fit
from .models import ModelSpec, model_effect_params, model_effects, with_effect
from .output_error import FitSettings, fit_residuals
from .parameters import param_names
from .separation import parameter_contrast, separating_experiment
from .signals import noise_std, signal_scales
from .significance import significance
from .simulation import heldout_errors
from .starts import data_seed, reseed_collapsed_bending, switched_off
from .verdicts import Refit, decide

ProgressFn = Callable[[str, float], None]


def _noop(_msg: str, _frac: float) -> None:
    pass


@dataclass
class CandidateResult:
    """One candidate effect refitted on training data and scored on held-out data."""

    effect: str
    error_reduction: float
    significant: bool
    nrmse_train: float
    nrmse_test: float
    n_params_added: int
    evidence: dict[str, Any]
    params: dict[str, Any] = field(default_factory=dict)
    replaces: list[str] = field(default_factory=list)
    error: str | None = None
    elapsed_s: float = 0.0
    verdict: str = "not significant"
    ambiguous_with: list[str] = field(default_factory=list)
    separating_experiment: str | None = None
    verdict_reason: str = ""

    def to_json(self, full: bool = True) -> dict[str, Any]:
        d: dict[str, Any] = {
            "effect": self.effect,
            "error_reduction": round(float(self.error_reduction), 4),
            "significant": bool(self.significant),
            "verdict": self.verdict,
        }
        if self.verdict == "ambiguous":
            d["ambiguous_with"] = list(self.ambiguous_with)
            d["separating_experiment"] = self.separating_experiment
        if self.verdict_reason:
            d["verdict_reason"] = self.verdict_reason
        if full:
            d.update(
                {
                    "nrmse_train": self.nrmse_train,
                    "nrmse_heldout": self.nrmse_test,
                    "n_params_added": self.n_params_added,
                    "replaces": self.replaces,
                    "evidence": self.evidence,
                    "params": self.params,
                    "elapsed_s": round(float(self.elapsed_s), 2),
                }
            )
            if self.error:
                d["error"] = self.error
        return d


@dataclass(frozen=True)
class RankSettings:
    """Settings of :func:`rank_candidates`.

    Attributes:
        base_nfev, cand_nfev: output-error budget per parameter for the baseline refit and for
            each candidate's full refit (sysid.output_error.FitSettings.max_nfev).
        pre_nfev: budget per parameter of the candidate-only pre-fit.
        f_s, out_hz: integrator rate and output-error sampling [Hz].
        n_workers: processes over which candidates are fitted.
        min_reduction, alpha, t_min: significance thresholds (see :func:`significance`).
        block_s: block length [s] of the held-out test.
        train_frac: time split fraction when there is a single experiment.
        n_refine: the best candidates (by training cost of the candidate-only fit) whose fit is
            refined with all parameters free.
        restart: refine the leaders also from the start values of ``model`` (candidate at its
            initial guess, equation error first) and keep the fit with the lower training cost.
        pre_f_s: integrator rate [Hz] of the candidate-only pre-fit (at most ``f_s``; None:
            ``f_s``). The pre-fit ranks the candidates (the leaders are refitted at ``f_s``), and
            every held-out score is simulated at ``f_s`` or the bag's rate; at 50 Hz the
            trapezoid costs half as much. Used only if it changes the refitted baseline's training
            cost (the sum of squared residuals) by at most ``pre_tol``; candidates fitted at it get
            their training residuals (F-test, training cost) recomputed at ``f_s``.
        pre_tol: see ``pre_f_s`` (fast steps or chirps of 10 Hz need the full rate).
        broyden: Broyden updates between finite-difference Jacobians in the refinements of the
            leaders (sysid.output_error.FitSettings.broyden); their budget ``cand_nfev`` then buys more
            iterations.
        n_contest: besides the ``n_refine`` leaders, up to ``n_contest`` further candidates whose
            pre-fit is significant too are refined like the leaders: two effects that both
            explain the failure (creep and friction both leave slow after-effects) are told
            apart by their full refits, not by the pre-fits' training costs.
        suspect_p, n_suspect: besides the leaders, up to ``n_suspect`` candidates whose pre-fit
            the training data support (F-test p < ``suspect_p``) but that are not significant are
            refitted from the start values: the training data say the effect matters, the
            held-out check says its pre-fit does not help, the signature of a pre-fit stopped in a
            poor minimum (e.g. a tip mass collapsed to zero while the sag was absorbed elsewhere).
        reach, n_reach: every candidate within reach of the leader (its pre-fit lowers the
            training cost by at least ``reach`` times the leader's fall) is refined too, up to
            ``n_reach`` in all: the full refits, not the pre-fits, decide the ranking (a
            stiffening law whose pre-fit holds the actuation gains explains little until they move).
        leave_one_out: with two or more bags, a significant candidate must also hold (be
            significant again, refitted on the others) when each other bag is left out in turn.
        separate, n_separate: for the ``n_separate`` best ambiguous candidates, search the input
            that tells the competing models apart (:mod:`~soft_model.sysid.separation`).
    """

    base_nfev: int = 10
    cand_nfev: int = 15
    pre_nfev: int = 5
    f_s: float = 100.0
    out_hz: float = 50.0
    n_workers: int = 2
    min_reduction: float = 0.05
    alpha: float = 1e-3
    t_min: float = 3.0
    block_s: float = 1.0
    train_frac: float = 0.6
    n_refine: int = 1
    restart: bool = True
    pre_f_s: float | None = 50.0
    pre_tol: float = 0.02
    broyden: int = 2
    suspect_p: float = 0.05
    n_suspect: int = 1
    n_contest: int = 1
    reach: float = 0.25
    n_reach: int = 3
    leave_one_out: bool = True
    separate: bool = True
    n_separate: int = 2


def candidate_names(model: Any, registry: Mapping[str, Any] | None = None) -> list[str]:
    """Every registry effect the model lacks (effects it would replace count as lacking too), but not
    the generic ones that are no physical candidate (``candidate = False``: ``residual_force``)."""
    from soft_model.core.effects import REGISTRY

    reg = registry or REGISTRY
    have = set(model_effects(model))
    return [n for n in reg if n not in have and getattr(reg[n], "candidate", True)]


@dataclass(frozen=True)
class CandidateStart:
    """Where a candidate's fit starts: a model recipe and typical magnitudes of its parameters."""

    model: ModelSpec
    typical: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class CandidateJob:
    """One candidate fit: add ``effect`` to the fitted baseline, fit on ``train``, score on ``test``.

    Attributes:
        effect: candidate effect name.
        base: the baseline refitted on the training part.
        train, test: experiments.
        scales_test: (nq,) signal scales of the held-out experiments.
        settings: the ranking's settings.
        base_train_res: (N,) the baseline's normalized training residuals (full rate).
        p0: the baseline's number of fitted parameters (initial-state entries included).
        e0_test: (M,) the baseline's per-sample squared normalized held-out error.
        stage: "pre" (candidate parameters only, baseline held), "full" (all parameters, from
            ``start``, the pre-fit) or "restart" (all parameters, from ``start``, the caller's
            start values, with the candidate at its seeded initial guess).
        start: start of a "full" or "restart" fit (None for "pre").
        jacobian_workers: processes of the fit's finite-difference Jacobian.
    """

    effect: str
    base: ModelSpec
    train: list[Experiment]
    test: list[Experiment]
    scales_test: np.ndarray
    settings: RankSettings
    base_train_res: np.ndarray
    p0: int
    e0_test: np.ndarray
    stage: str
    start: CandidateStart | None = None
    jacobian_workers: int = 1

    def __post_init__(self) -> None:
        if self.stage not in ("pre", "full", "restart"):
            raise ValueError(f"CandidateJob.stage={self.stage!r}: expected 'pre', 'full' or 'restart'")
        if self.stage != "pre" and self.start is None:
            raise ValueError(f"CandidateJob {self.effect}: stage {self.stage!r} needs a start")


@dataclass(frozen=True)
class CandidateFit:
    """Outcome of a :class:`CandidateJob`: the public result plus what the ranking compares.

    Attributes:
        result: the :class:`CandidateResult`.
        train_cost: 0.5 * sum of squared training residuals at the full rate (inf if it failed).
        start: the fitted model as the start of a refinement (None if it failed).
    """

    result: CandidateResult
    train_cost: float
    start: CandidateStart | None
    e_test: np.ndarray | None = None


_STAGE_WORDS = {
    "pre": "candidate parameters only",
    "full": "all parameters refitted",
    "restart": "all parameters refitted from the start values",
}


def _candidate_start_model(job: CandidateJob) -> tuple[Any, dict[str, float]]:
    """(start model, typical magnitudes) of a candidate job."""
    name, rs = job.effect, job.settings
    if job.stage == "restart":
        # second start of the refinement: the fitted baseline may have absorbed the effect
        # (e.g. a pressure lag taken up by a large damping), a local minimum that a fit
        # started from it does not leave. Restart from the caller's start values with the
        # candidate at its own initial guess; the equation-error stage re-estimates the
        # linear parameters with the candidate present.
        m0 = job.start.model.build()  # type: ignore[union-attr]
        return with_effect(m0, name, data_seed(m0, name, job.train, rs.f_s)), {}
    if job.start is not None:
        return job.start.model.build(), dict(job.start.typical)
    base_model = job.base.build()
    params, typical = switched_off(base_model, name, data_seed(base_model, name, job.train, rs.f_s))
    m = with_effect(base_model, name, params)
    if name == "sensor_misalignment":
        m = reseed_collapsed_bending(m, job.train)
    return m, typical


def _candidate_settings(job: CandidateJob, fixed: tuple[str, ...], typical: dict[str, float]) -> FitSettings:
    """FitSettings of a candidate job's fit."""
    rs = job.settings
    if job.stage == "pre":
        return FitSettings(
            f_s=min(rs.pre_f_s, rs.f_s) if rs.pre_f_s else rs.f_s,
            out_hz=rs.out_hz,
            max_nfev=rs.pre_nfev,
            equation_error=False,
            free_effects=(job.effect,),
            fixed=fixed,
            typical=tuple(typical.items()),
        )
    return FitSettings(
        f_s=rs.f_s,
        out_hz=rs.out_hz,
        max_nfev=rs.cand_nfev,
        equation_error=job.stage == "restart",
        fixed=fixed,
        typical=tuple(typical.items()),
        n_workers=job.jacobian_workers,
        broyden=rs.broyden,
        # the pre-fit searched the start grid already; the restart searches it again
        start_grid=job.stage == "restart",
    )


def fit_candidate(job: CandidateJob) -> CandidateFit:
    """Worker: add one candidate to the fitted baseline, fit it on train, score on test."""
    name, rs = job.effect, job.settings
    t0 = time.perf_counter()
    try:
        base_model = job.base.build()
        m, typical = _candidate_start_model(job)
        fixed = ("viscoelastic_creep.a2",) if name == "viscoelastic_creep" else ()
        fixed_names = tuple(n for n in param_names(m) if any(n.startswith(f) for f in fixed))
        best = fit(m, job.train, _candidate_settings(job, fixed_names, typical))
        held = heldout_errors(best.model, job.test, job.scales_test, rs.f_s)
        r1 = best.residuals
        train_cost = best.cost
        if job.stage == "pre" and rs.pre_f_s and rs.pre_f_s < rs.f_s:
            # fitted at the coarse rate: its training residuals at the full rate, like the
            # baseline's, for the F-test and for comparing training costs with the refinements
            r1 = fit_residuals(best.model, job.train, FitSettings(f_s=rs.f_s, out_hz=rs.out_hz), best.x0)
            train_cost = 0.5 * float(np.sum(r1**2))
        r0 = job.base_train_res
        if len(r1) != len(r0):
            n = min(len(r1), len(r0))
            r0, r1 = r0[:n], r1[:n]
        # parameters of the candidate model = baseline's + the candidate's - those of what it replaces
        n_cand = sum(1 for n in param_names(best.model) if n.startswith(name + ".") and n not in fixed_names)
        n_gone = sum(1 for n in param_names(base_model) if n.split(".")[0] not in best.model.effects)
        p1 = job.p0 + n_cand - n_gone
        n_block = max(3, int(round(rs.block_s * rs.out_hz)))
        ok, ev = significance(
            r0, r1, job.p0, p1, job.e0_test, held.e2, n_block, rs.min_reduction, rs.alpha, rs.t_min
        )
        ev["fit_warnings"] = best.warnings
        ev["simulations"] = int(best.n_sims)
        ev["stage"] = _STAGE_WORDS[job.stage]
        eff = model_effect_params(best.model)
        res = CandidateResult(
            effect=name,
            error_reduction=ev["heldout_reduction"],
            significant=ok,
            nrmse_train=best.nrmse,
            nrmse_test=held.nrmse,
            n_params_added=p1 - job.p0,
            evidence=ev,
            params=eff,
            replaces=[r for r in model_effect_params(base_model) if r not in eff],
            error=None,
            elapsed_s=time.perf_counter() - t0,
        )
        return CandidateFit(res, train_cost, CandidateStart(ModelSpec.of(best.model), typical), held.e2)
    except Exception as exc:  # noqa: BLE001 - one failing candidate must not stop the ranking
        res = CandidateResult(
            effect=name,
            error_reduction=0.0,
            significant=False,
            nrmse_train=float("nan"),
            nrmse_test=float("nan"),
            n_params_added=0,
            evidence={"verdict": f"fit failed: {exc}"},
            error=f"{type(exc).__name__}: {exc}",
            elapsed_s=time.perf_counter() - t0,
        )
        return CandidateFit(res, float("inf"), None)


def job_cost(job: CandidateJob) -> float:
    """Rough relative cost of a candidate job: parameters x (20 on the Python path, else 1)."""
    try:
        from soft_model.core.compiled.pack import pack

        m = with_effect(job.base.build(), job.effect)
        slow = pack(m) is None
        n_p = sum(int(np.asarray(e.theta()).size) for e in m.effects.values())
    except Exception:  # noqa: BLE001 - an estimate only
        slow, n_p = False, 1
    return (20.0 if slow else 1.0) * (n_p + 1) * (1.0 if job.stage == "pre" else 3.0)


def _run_candidates(
    jobs: list[CandidateJob], n_workers: int, progress: ProgressFn, f0: float, df: float
) -> list[CandidateFit]:
    """Candidate jobs through the executor, longest first; a single job (the refined leader) uses
    the processes for its finite-difference Jacobian instead."""
    if len(jobs) == 1:
        jobs = [replace(jobs[0], jacobian_workers=n_workers)]
    return map_jobs(
        fit_candidate,
        jobs,
        n_workers,
        cost=job_cost,
        progress=progress,
        label=lambda r: f"candidate {r.result.effect}",
        f0=f0,
        df=df,
    )


@dataclass
class Ranking:
    """Outcome of :func:`rank_candidates`.

    Attributes:
        candidates: best first (significant ones first, then by held-out error reduction).
        split: how training and held-out data were chosen, in words.
        baseline_nrmse_train, baseline_nrmse_heldout: the refitted baseline's errors.
        baseline_params: its number of fitted model parameters.
        baseline_fit_warnings: its fit's warnings.
        baseline_model: the refitted baseline (SoftModel).
        prefit_rate: the integrator rate of the candidate-only pre-fits, in words.
        elapsed_s: wall time [s]; timing_s: per phase [s].
    """

    candidates: list[CandidateResult]
    split: str
    baseline_nrmse_train: float
    baseline_nrmse_heldout: float
    baseline_params: int
    baseline_fit_warnings: list[str]
    baseline_model: Any
    prefit_rate: str
    elapsed_s: float
    timing_s: dict[str, float]


def _refit_baseline(model: Any, train: list[Experiment], settings: RankSettings, progress: ProgressFn) -> Any:
    """The model refitted on the training part (baseline and candidates compared on equal terms)."""
    progress("refitting the model on the training part", 0.0)
    return fit(
        model,
        train,
        FitSettings(
            f_s=settings.f_s,
            out_hz=settings.out_hz,
            max_nfev=settings.base_nfev,
            n_workers=settings.n_workers,
        ),
        progress=lambda m, f: progress(f"baseline: {m}", 0.25 * f),
    )


def _prefit_rate(base: Any, train: list[Experiment], settings: RankSettings) -> tuple[RankSettings, str]:
    """The coarsest pre-fit rate (``pre_f_s``, then doubling below ``f_s``) that hardly changes the
    baseline's training residuals; the full rate if none does."""
    if not (settings.pre_f_s and settings.pre_f_s < settings.f_s):
        return settings, "full rate"
    c_f = float(np.sum(base.residuals**2))
    rate, dc = settings.pre_f_s, float("inf")
    while rate < settings.f_s:
        r_c = fit_residuals(base.model, train, FitSettings(f_s=rate, out_hz=settings.out_hz), base.x0)
        dc = abs(float(np.sum(r_c**2)) - c_f) / max(c_f, 1e-300)
        if dc <= settings.pre_tol:
            return replace(settings, pre_f_s=rate), (
                f"{rate:g} Hz (baseline training cost {100 * dc:.1f}% off the full rate {settings.f_s:g} Hz)"
            )
        rate *= 2
    return replace(settings, pre_f_s=None), (
        f"full rate {settings.f_s:g} Hz (at {rate / 2:g} Hz the baseline training cost {100 * dc:.0f}% off)"
    )


def _refine(
    model: Any, results: list[CandidateFit], job0: CandidateJob, settings: RankSettings, progress: ProgressFn
) -> list[CandidateFit]:
    """Refit the leaders (and contested and suspect candidates) with all parameters free; a
    refinement replaces a pre-fit when its training cost is not higher."""
    ranked = sorted([r for r in results if r.result.error is None], key=lambda r: r.train_cost)
    lead = list(ranked[: settings.n_refine])
    lead += [r for r in ranked[settings.n_refine :] if r.result.significant][: settings.n_contest]
    suspects = [
        r
        for r in ranked[settings.n_refine :]
        if not r.result.significant and r.result.evidence.get("p_value", 1.0) < settings.suspect_p
    ][: settings.n_suspect]
    lead += within_reach(ranked, job0, settings, {id(r) for r in lead + suspects})
    if not (lead or suspects):
        return results
    start = CandidateStart(ModelSpec.of(model))
    jobs = [replace(job0, effect=r.result.effect, stage="full", start=r.start) for r in lead]
    if settings.restart:
        jobs += [replace(job0, effect=r.result.effect, stage="restart", start=start) for r in lead]
    jobs += [replace(job0, effect=r.result.effect, stage="restart", start=start) for r in suspects]
    refined = _run_candidates(jobs, settings.n_workers, progress, 0.75, 0.25)
    by: dict[str, CandidateFit] = {}
    for r in refined:
        prev = by.get(r.result.effect)
        if r.result.error is None and (prev is None or r.train_cost < prev.train_cost):
            by[r.result.effect] = r
    out = []
    for r in results:
        nr = by.get(r.result.effect)
        if nr is not None and nr.train_cost <= r.train_cost:
            nr.result.elapsed_s += r.result.elapsed_s
            r = nr
        out.append(r)
    return out


def within_reach(
    ranked: Sequence[CandidateFit], job0: CandidateJob, settings: RankSettings, taken: set[int]
) -> list[CandidateFit]:
    """Candidates (by pre-fit training cost, best first) whose pre-fit lowers the training cost by
    at least ``settings.reach`` times the leader's fall, up to ``settings.n_reach`` with those
    already ``taken`` (ids)."""
    if not ranked:
        return []
    cost0 = 0.5 * float(np.sum(job0.base_train_res**2))
    top = cost0 - ranked[0].train_cost
    room = max(0, settings.n_reach - len(taken))
    out = [
        r
        for r in ranked
        if id(r) not in taken
        and np.isfinite(r.train_cost)
        and top > 0
        and cost0 - r.train_cost >= settings.reach * top
    ]
    return out[:room]


def _physical(model: Any) -> dict[str, Any]:
    """The registry's start values (physical values from the description) of the model's effects."""
    from soft_model.core.effects import REGISTRY

    desc = model.description
    return {n: REGISTRY[n].initial_guess(desc).to_params() for n in model_effects(model) if n in REGISTRY}


def judge(
    fits: list[CandidateFit], base: Any, held0: Any, job0: CandidateJob, settings: RankSettings
) -> None:
    """Verdicts (:func:`~soft_model.sysid.verdicts.decide`) of the ranked candidates, in place;
    a separating experiment for each ambiguous one."""
    block = max(3, int(round(settings.block_s * settings.out_hz)))
    refits = [
        Refit(f.result.effect, f.e_test, f.result.params, f.result.significant, f.result.error_reduction)
        for f in fits
        if f.e_test is not None
    ]
    base_params = model_effect_params(base.model)
    physical = _physical(base.model)
    noise = np.nanmedian(np.stack([noise_std(e.t_q, e.q) for e in job0.test]), axis=0)
    n_sep = 0
    pairs = sorted(
        zip([f for f in fits if f.e_test is not None], refits, strict=True),
        key=lambda p: -p[0].result.error_reduction,
    )
    for f, rf in pairs:
        v = decide(rf, refits, held0.e2, base_params, physical, block, settings.t_min)
        c = f.result
        c.verdict, c.ambiguous_with, c.verdict_reason = v.verdict, list(v.ambiguous_with), v.reason
        c.significant = v.verdict == "significant"
        if (
            v.verdict != "ambiguous"
            or not settings.separate
            or f.start is None
            or n_sep >= settings.n_separate
        ):
            continue
        n_sep += 1
        rivals = {g.result.effect: g.start for g in fits if g.result.effect in v.ambiguous_with and g.start}
        models = {c.effect: f.start.model.build()}
        models.update({n: st.model.build() for n, st in rivals.items()})
        if len(models) < 2:  # ambiguous with the model's own effects: the model without it
            models["without it"] = base.model
            c.verdict_reason = parameter_contrast(c.effect, c.params, base_params)
        try:
            c.separating_experiment = separating_experiment(models, noise, f_s=settings.f_s).text
        except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as exc:
            c.separating_experiment = f"no separating experiment found ({exc})"


def leave_one_out(
    fits: list[CandidateFit],
    exps: Sequence[Experiment],
    model: Any,
    settings: RankSettings,
    progress: ProgressFn,
) -> None:
    """With two or more bags: each significant candidate refitted with every other bag left out in
    turn (the default split left out the last) must be significant again, else its verdict
    becomes "not significant" with the reason. In place."""
    sig = [f for f in fits if f.result.significant and f.start is not None]
    for i, left in enumerate(exps[:-1]):
        if not sig:
            return
        train = [e for j, e in enumerate(exps) if j != i]
        scales = signal_scales(left.q)
        base = _refit_baseline(
            model, train, settings, lambda m, x, n=left.name: progress(f"{n} left out: {m}", 0.9)
        )
        held = heldout_errors(base.model, [left], scales, settings.f_s)
        job0 = CandidateJob(
            effect="",
            base=ModelSpec.of(base.model),
            train=train,
            test=[left],
            scales_test=scales,
            settings=settings,
            base_train_res=base.residuals,
            p0=base.n_params + base.n_x0,
            e0_test=held.e2,
            stage="pre",
        )
        jobs = [replace(job0, effect=f.result.effect, stage="full", start=f.start) for f in sig]
        again = _run_candidates(jobs, settings.n_workers, progress, 0.9, 0.1)
        for f, g in zip(sig, again, strict=True):
            c = f.result
            c.evidence[f"left_out_{left.name}"] = {
                "heldout_reduction": g.result.error_reduction,
                "significant": g.result.significant,
            }
            if not g.result.significant:
                c.significant, c.verdict = False, "not significant"
                c.verdict_reason = (
                    f"does not hold with {left.name} left out (held-out nrmse "
                    f"{100 * -g.result.error_reduction:+.0f}%)"
                )
        sig = [f for f in sig if f.result.significant]


def rank_candidates(
    model: Any,
    exps: Sequence[Experiment],
    candidates: Sequence[str] | None = None,
    settings: RankSettings | None = None,
    progress: ProgressFn = _noop,
    split: Split | None = None,
) -> Ranking:
    """Rank the effects the model lacks by how much each lowers the held-out error.

    The model is first refitted on the training part; each candidate is then added (seeded from
    the fitted baseline and the data), fitted on the training part (its own parameters first,
    then all for the leaders) and scored on the held-out part. See :func:`significance`.

    Args:
        model: SoftModel (its parameters are the start values).
        exps: experiments; with several, the last one is held out.
        candidates: effect names (default: :func:`candidate_names`).
        settings: :class:`RankSettings` (default ``RankSettings()``).
        progress: progress(message, fraction).
        split: explicit training and held-out experiments instead of the default split of ``exps``.
    """
    settings = settings or RankSettings()
    t0 = time.perf_counter()
    names = list(candidates) if candidates is not None else candidate_names(model)
    sp = split if split is not None else split_train_test(exps, settings.train_frac)
    train, test = list(sp.train), list(sp.test)
    scales_test = signal_scales(np.concatenate([e.q for e in test]))
    base = _refit_baseline(model, train, settings, progress)
    held0 = heldout_errors(base.model, test, scales_test, settings.f_s)
    settings, pre_note = _prefit_rate(base, train, settings)
    t_base = time.perf_counter()
    job0 = CandidateJob(
        effect="",
        base=ModelSpec.of(base.model),
        train=train,
        test=test,
        scales_test=scales_test,
        settings=settings,
        base_train_res=base.residuals,
        p0=base.n_params + base.n_x0,
        e0_test=held0.e2,
        stage="pre",
    )
    jobs = [replace(job0, effect=n) for n in names]
    results = _run_candidates(jobs, settings.n_workers, progress, 0.25, 0.5)
    t_pre = time.perf_counter()
    results = _refine(model, results, job0, settings, progress)
    judge(results, base, held0, job0, settings)
    if settings.leave_one_out and split is None and len(exps) >= 2:
        leave_one_out(results, exps, model, settings, progress)
    out = sorted((r.result for r in results), key=lambda c: (-int(c.significant), -c.error_reduction))
    return Ranking(
        candidates=out,
        split=sp.text,
        baseline_nrmse_train=base.nrmse,
        baseline_nrmse_heldout=held0.nrmse,
        baseline_params=base.n_params,
        baseline_fit_warnings=base.warnings,
        baseline_model=base.model,
        prefit_rate=pre_note,
        elapsed_s=time.perf_counter() - t0,
        timing_s={
            "baseline_refit": t_base - t0,
            "candidate_prefits": t_pre - t_base,
            "leader_refinements": time.perf_counter() - t_pre,
        },
    )
