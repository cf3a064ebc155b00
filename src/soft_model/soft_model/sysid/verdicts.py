"""Verdicts of the candidate ranking: significant, ambiguous, absorbed or not significant.

A candidate whose full refit lowers the held-out error significantly is not yet the answer: a
second candidate (or the model's own effects with other parameters) may explain the same error
within noise, and then the data cannot tell them apart ("ambiguous", CONTRACT section 6). A
candidate can also be absorbed: the model's own parameters took the effect up (a bending
stiffness that falls 6x below the description's physical value), and the candidate's refit
brings them back. These functions decide that from the refits' per-sample held-out errors and
fitted parameters; they simulate nothing.

Shapes: per-sample squared normalized held-out errors (M,); parameters as the model file's
mapping effect -> parameter -> number or nested list.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

VERDICTS = ("significant", "ambiguous", "absorbed", "not significant")
"""The verdicts of CONTRACT section 6."""

MOVED_FACTOR = 1.5
"""A model parameter counts as traded for a candidate when the candidate's refit changes it by
more than this factor."""

ABSORBED_FACTOR = 3.0
"""A fitted parameter this many times off the description's physical value has absorbed
something."""


@dataclass(frozen=True)
class Refit:
    """One candidate's full refit as the verdicts need it.

    Attributes:
        effect: candidate name.
        e_test: (M,) per-sample squared normalized held-out error of the refitted model.
        params: effect -> parameters of the refitted model (with the candidate).
        significant: the significance test's verdict (:func:`diagnose.significance`).
        reduction: fractional fall of the held-out nrmse.
    """

    effect: str
    e_test: np.ndarray
    params: Mapping[str, Any]
    significant: bool
    reduction: float


@dataclass(frozen=True)
class Verdict:
    """``verdict`` (one of :data:`VERDICTS`), ``ambiguous_with`` (effect names, possibly the
    model's own) and the reason in words."""

    verdict: str
    ambiguous_with: tuple[str, ...] = ()
    reason: str = ""
    absorbed_in: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict: got {self.verdict!r}, expected one of {VERDICTS}")


def blockwise_t(e_a: np.ndarray, e_b: np.ndarray, block: int) -> float:
    """t statistic of the mean of e_a - e_b (M,) over blocks of ``block`` samples (positive: a
    has the larger error); 0 with fewer than three blocks."""
    n = min(len(e_a), len(e_b))
    d = np.asarray(e_a[:n], float) - np.asarray(e_b[:n], float)
    nb = n // max(1, block)
    if nb < 3:
        return 0.0
    db = d[: nb * block].reshape(nb, block).mean(axis=1)
    sd = float(np.std(db, ddof=1))
    if sd == 0:
        return 0.0 if float(np.mean(db)) == 0 else math.copysign(math.inf, float(np.mean(db)))
    return float(np.mean(db) / (sd / math.sqrt(nb)))


def numbers(v: Any) -> np.ndarray:
    """Flatten a parameter value (number, nested list, mapping name -> number) to (n,)."""
    if isinstance(v, Mapping):
        return np.concatenate([numbers(v[k]) for k in sorted(v)]) if v else np.zeros(0)
    return np.asarray(v, float).ravel()


def log_ratios(a: Mapping[str, Any], b: Mapping[str, Any]) -> dict[str, float]:
    """Largest |log(|a| / |b|)| per parameter ``effect.name`` present in both (finite, non-zero)."""
    out: dict[str, float] = {}
    for eff, params in a.items():
        for p, v in params.items():
            if p not in b.get(eff, {}):
                continue
            x, y = numbers(v), numbers(b[eff][p])
            if x.shape != y.shape or not x.size:
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.log(np.abs(x) / np.abs(y))
            r = r[np.isfinite(r)]
            if r.size:
                out[f"{eff}.{p}"] = float(r[np.argmax(np.abs(r))])
    return out


def moved_effects(
    with_cand: Mapping[str, Any], without: Mapping[str, Any], factor: float = MOVED_FACTOR
) -> list[str]:
    """The model's own effects whose parameters the candidate's refit changed by > ``factor``
    (largest change first)."""
    lr = log_ratios(without, with_cand)
    big = sorted(((abs(v), k) for k, v in lr.items() if abs(v) > math.log(factor)), reverse=True)
    out: list[str] = []
    for _, k in big:
        e = k.split(".")[0]
        if e not in out:
            out.append(e)
    return out


def absorbed_parameters(
    fitted: Mapping[str, Any], physical: Mapping[str, Any], factor: float = ABSORBED_FACTOR
) -> dict[str, float]:
    """Parameters ``effect.name`` of the fitted model more than ``factor`` off the description's
    physical value (``physical``: the registry's initial guesses) -> the factor (fitted / physical)."""
    return {k: math.exp(v) for k, v in log_ratios(fitted, physical).items() if abs(v) > math.log(factor)}


def decide(
    cand: Refit,
    others: Sequence[Refit],
    base_e_test: np.ndarray,
    base_params: Mapping[str, Any],
    physical: Mapping[str, Any],
    block: int,
    t_min: float = 3.0,
) -> Verdict:
    """The verdict of one refitted candidate against the others and the model without it.

    - significant, and no other significant candidate within noise of it: "significant";
    - significant, but another significant refit explains the held-out error as well (|t| of the
      blockwise error difference < ``t_min``): "ambiguous" with those;
    - not significant, the model's own parameters far from physical (> :data:`ABSORBED_FACTOR`)
      and the candidate's refit brings them at least half-way back, held-out no worse beyond
      noise: "absorbed";
    - not significant, no worse on held-out data beyond noise, but the candidate's refit trades
      the model's own parameters (> :data:`MOVED_FACTOR`): "ambiguous" with those effects (a lag or
      a larger damping);
    - else "not significant".
    """
    if cand.significant:
        rivals = [
            o.effect
            for o in others
            if o.effect != cand.effect
            and o.significant
            and abs(blockwise_t(cand.e_test, o.e_test, block)) < t_min
        ]
        if rivals:
            return Verdict("ambiguous", tuple(rivals), "explain the held-out error equally (within noise)")
        return Verdict("significant")
    t_vs_base = blockwise_t(cand.e_test, base_e_test, block)
    if t_vs_base >= t_min:  # worse than the model without it beyond noise
        return Verdict("not significant")
    off_base = absorbed_parameters(base_params, physical)
    if off_base:
        lr_c = log_ratios(cand.params, physical)
        back = [k for k, f in off_base.items() if k in lr_c and abs(lr_c[k]) <= 0.5 * abs(math.log(f))]
        if back:
            where = tuple(sorted({k.split(".")[0] for k in back}))
            txt = ", ".join(f"{k} {off_base[k]:.2g}x the physical value" for k in back)
            return Verdict("absorbed", (), f"the model's own parameters took it up ({txt})", where)
    moved = moved_effects(cand.params, base_params)
    if moved:
        return Verdict("ambiguous", tuple(moved), "explain the data as well as the model without it")
    return Verdict("not significant")
