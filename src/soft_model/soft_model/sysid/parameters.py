"""The flat parameter vector over the effects of a model plus free initial states."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .experiment import Experiment
from .models import model_effects
from .simulation import InitialState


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
        return model.with_theta(np.asarray(theta[: self.n_model], float))


def param_spec(
    model: Any,
    exps: Sequence[Experiment] | None = None,
    free_effects: Sequence[str] | None = None,
    fixed: Sequence[str] = (),
    x0_free: Sequence[bool] | None = None,
    x0_values: Sequence[InitialState] | None = None,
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
            q0, qd0 = x0_values[k].q0, x0_values[k].qd0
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


def param_names(model: Any) -> list[str]:

    return param_spec(model).names
