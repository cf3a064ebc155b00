"""Start values of a fit: candidate seeds from the fitted model and the data, start grids, scale search."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from .equation_error import equation_error
from .experiment import Experiment
from .findings import actuation_rotation
from .models import model_effect_params, model_effects, rebuild, rebuild_params
from .output_error import FitSettings, OutputErrorProblem, Segment, simulated_on_experiment_grid
from .parameters import ParamSpec, param_spec
from .simulation import signal_sets


def seed_candidate(model: Any, name: str) -> dict[str, Any]:
    """Start parameters of candidate ``name`` consistent with the fitted ``model``.

    ``hyperelastic_stiffening`` starts from the fitted linear stiffness (k(0) = k_e, k_b); the
    others from the registry's initial guess.
    """
    from soft_model.core.effects import REGISTRY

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
    from soft_model.core.effects import REGISTRY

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


def data_seed(base_model: Any, name: str, train: Sequence[Any], f_s: float) -> dict[str, Any] | None:
    """Data-based start values: sensor offsets = mean error, misalignment = LS rotation angle."""

    params = seed_candidate(base_model, name)
    if name not in ("sensor_bias", "sensor_misalignment"):
        return params
    sets = signal_sets(base_model, train, f_s=f_s)
    e = np.concatenate([s.error() for s in sets])
    names = sets[0].names
    if name == "sensor_bias":
        off = {}
        for j, n in enumerate(names):
            col = e[:, j]
            col = col[np.isfinite(col)]
            if len(col) > 3:
                off[n] = float(np.mean(col))
        return {"offset": off}
    qm = np.concatenate([s.q_meas for s in sets])
    qs = np.concatenate([s.q_sim for s in sets])
    angles = []
    for i in range(len(names) // 3):
        jx, jy = 3 * i + 1, 3 * i + 2
        g = np.isfinite(qm[:, jx]) & np.isfinite(qm[:, jy])
        if g.sum() < 10:
            angles.append(0.0)
            continue
        mx, my, sx, sy = qm[g, jx], qm[g, jy], qs[g, jx], qs[g, jy]
        if float(np.sum(sx**2 + sy**2)) < 0.01 * float(np.sum(mx**2 + my**2)):
            # the model hardly bends (e.g. its gain collapsed because the axes are rotated):
            # compare with the direction the pressures push instead
            angles.append(actuation_rotation(train, base_model.description, i).angle)
            continue
        angles.append(math.atan2(float(np.sum(sx * my - sy * mx)), float(np.sum(sx * mx + sy * my))))
    return {"angle": angles}


def reseed_collapsed_bending(model: Any, exps: Sequence[Any]) -> Any:
    """If a link's bending gain a_kappa collapsed (< 1 % of the geometric value), restart it at the
    geometric value and set k_b so that the static gain matches the data (rotation allowed)."""

    eff = model_effect_params(model)
    if "pneumatic_actuation" not in eff or "linear_elasticity" not in eff:
        return model
    desc = model.description
    changed = False
    pa = {k: list(v) for k, v in eff["pneumatic_actuation"].items()}
    le = {k: list(v) for k, v in eff["linear_elasticity"].items()}
    for i, lk in enumerate(desc.links):
        if float(pa["a_kappa"][i]) < 0.01 * lk.a_kappa_geometric:
            rot = actuation_rotation(exps, desc, i)
            gain, frac = rot.gain, rot.explained
            if gain <= 0 or frac < 0.3:
                continue
            pa["a_kappa"][i] = lk.a_kappa_geometric
            le["k_b"][i] = lk.a_kappa_geometric / (gain * lk.length**2)
            changed = True
    if not changed:
        return model
    eff["pneumatic_actuation"], eff["linear_elasticity"] = pa, le
    return rebuild_params(model, eff)


def _misalignment_grid(e: Any) -> Callable[[np.ndarray], list[np.ndarray]]:
    """Start grid of ``sensor_misalignment``: every link's angle at -150, -120, ..., 180 deg.

    A rotation of the sensor axes far from the pushed direction (the thesis trunk's IMU: ~119 deg)
    is a minimum a fit started at 0 does not reach; one simulation per grid point finds its basin.
    """

    def grid(_q: np.ndarray) -> list[np.ndarray]:
        n = np.asarray(e.theta()).size
        return [np.full(n, math.radians(a)) for a in range(-150, 181, 30)]

    return grid


def _start_grid(name: str, e: Any) -> Callable[[np.ndarray], list[np.ndarray]]:
    """The start grid of effect ``e``: its own ``start_grid`` (empty: none), or, for
    ``sensor_misalignment`` without one, the angle grid defined here."""
    if name == "sensor_misalignment":
        own = e.start_grid

        def grid(q: np.ndarray) -> list[np.ndarray]:
            return list(own(q)) or _misalignment_grid(e)(q)

        return grid
    return e.start_grid


def neutral_params(model: Any, name: str, params: Mapping[str, Any] | None) -> dict[str, Any]:
    """Parameters of effect ``name`` that leave ``model``'s output unchanged ("switched off").

    No payload, zero offsets, no rotation, no asymmetry, no creep force, no friction, the
    hyper-elastic law at the fitted linear stiffness (a2 = a5 = 0), the shortest lag the bounds
    allow (0.1 ms). An effect unknown here starts nearly off (:func:`switched_off`).
    """
    from soft_model.core.effects import REGISTRY

    base = dict(params) if params is not None else seed_candidate(model, name)
    if name == "hyperelastic_stiffening":
        base = seed_candidate(model, name)
    e = REGISTRY[name].from_params(model.description, base)
    th = np.asarray(e.theta(), float).copy()
    names = e.theta_names()
    lo = np.asarray(e.bounds()[0], float)
    if name in ("tip_payload", "radial_asymmetry", "sensor_bias", "sensor_misalignment"):
        th[:] = 0.0
    elif name == "viscoelastic_creep":
        th[[i for i, t in enumerate(names) if t.startswith("K")]] = 0.0
    elif name == "coulomb_friction":
        th[[i for i, t in enumerate(names) if t.startswith("mu")]] = 0.0
    elif name == "actuator_lag":
        th[:] = lo
    elif name == "hyperelastic_stiffening":
        a = th.reshape(-1, 6)
        a[:, 0] -= a[:, 1]
        a[:, 3] -= a[:, 4]
        a[:, 1] = a[:, 4] = 0.0
        th = a.ravel()
    else:
        return switched_off(model, name, base)[0]
    return e.with_theta(np.maximum(th, lo)).to_params()


def grid_start(
    model: Any,
    exps: Sequence[Experiment],
    segs: list[Segment],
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
    q_meas = np.concatenate([e.q for e in exps], axis=0)
    gridded = []
    for n, e in model_effects(model).items():
        if not _start_grid(n, e)(q_meas):
            continue
        tn = e.theta_names()
        lin = np.asarray(e.linear_mask(), bool)
        free_e = np.array([f"{n}.{t}" in free_names for t in tn], bool)
        if (free_e & ~lin).any():
            gridded.append((n, free_e))
    if not gridded:
        return model, {}
    t0 = time.perf_counter()
    nq = model.description.nq

    def cost_of(m: Any) -> tuple[float, list]:
        sp = param_spec(m, exps, settings.free_effects, settings.fixed)
        r, st = OutputErrorProblem(m, sp, segs, scales, settings, length).residuals(
            sp.theta0, with_states=True
        )  # type: ignore[misc]
        return float(np.sum(np.asarray(r) ** 2)), st

    c_start, states = cost_of(model)
    sim_q = simulated_on_experiment_grid(exps, segs, states, nq)
    best, c_best = model, c_start
    info: dict[str, Any] = {"cost_start": 0.5 * c_start, "points": 0}
    for n, free_e in gridded:
        e = model_effects(best)[n]
        th_now = np.asarray(e.theta(), float)
        cand: list[tuple[float, Any]] = []
        for th in _start_grid(n, e)(q_meas):
            th = np.where(free_e, np.asarray(th, float), th_now)
            try:
                m = rebuild(best, {**model_effects(best), n: e.with_theta(th)})
                if e.kind != "measurement":
                    # a measurement effect does not enter the equation of motion
                    m, _ee = equation_error(m, exps, sim_q, free=free_names)
                c, _ = cost_of(m)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                continue
            info["points"] += 1
            if np.isfinite(c):
                cand.append((c, m))
        if not cand:
            continue
        c_g, m_g = min(cand, key=lambda x: x[0])
        spec_g = param_spec(m_g, exps, settings.free_effects, settings.fixed)
        m_sc, c_sc, _fac = scale_search(m_g, spec_g, segs, scales, settings, length, c_g)
        if c_sc < c_g:
            m_g, c_g = m_sc, c_sc
        if c_g < c_best:
            best, c_best = m_g, c_g
            info[n] = {k: v for k, v in model_effects(m_g)[n].to_params().items()}
    info.update(
        {
            "cost_best": 0.5 * c_best,
            "accepted": best is not model,
            "elapsed_s": round(time.perf_counter() - t0, 2),
        }
    )
    return best, info


def scale_search(
    model: Any,
    spec: ParamSpec,
    segs: list[Segment],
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
    prob = OutputErrorProblem(model, spec, segs, scales, settings, length)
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
