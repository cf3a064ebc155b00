"""What no library effect explains: the residual of a fitted model, its noise test and its form.

``analyze_residual(model, train, test)`` returns the ``residual`` block of CONTRACT section 6:

* ``noise_rms`` per measured joint signal, from the data alone: the standard deviation of the
  Gaussian core (3.5-sigma clipped, started from 1.4826 MAD) of the second difference of the
  measured signal at rest, divided by sqrt(6)
  (white noise of std s gives a second difference of std s sqrt(6); at rest the signal itself
  contributes almost nothing). "At rest" is the slowest 70 % of the samples by the smoothed speed
  (the fast ones, chirps and releases, add signal to the second difference).
* ``explained``: the residual r = measured - simulated of the model (simulated open loop on every
  bag as soft-sim does) is tested per joint against the null hypothesis "r is white noise of
  zero mean and std noise_rms". Two statistics: the variance ratio VR = mean(r^2) / noise_rms^2
  and a Ljung-Box statistic Q = N (N + 2) sum_k rho_k^2 / (N - k) over lags 1..``lags`` of the
  *uncentred* autocorrelation rho_k = sum r_t r_{t+k} / sum r_t^2 (so a constant offset counts as
  structure), chi-square with ``lags`` degrees of freedom per bag, summed over bags. A joint has
  structure left when Q is significant (p < ``alpha``) *and* the structure carries at least
  ``excess`` of the noise power (VR > 1 + excess, i.e. its RMS is above half the noise RMS for
  the default 0.25): the Ljung-Box test alone flags invisible structure on long bags, the
  variance ratio alone flags a misestimated noise level. ``explained`` is true when no joint has
  structure left.
* ``terms``: generalized-force terms of the vocabulary of ``core.effects.residual_force`` added to
  the equation of motion of one joint with a fitted coefficient, ranked by how much each lowers
  the held-out nrmse. Proposal: the equation-error residual (the generalized force the model
  lacks along the Savitzky-Golay filtered measured path, f = (M + M_a) qdd + C qd - sum forces)
  of each measured joint is regressed on every term by orthogonal matching pursuit (sparse
  regression, columns normalized); the first ``n_propose`` picks per joint are proposed. Score:
  output error. The output sensitivity s = dy/dc of the coefficient is the response of the model
  linearized along its simulated trajectory (finite-difference state Jacobians on a 25 Hz grid,
  implicit trapezoid at the output rate) to the term evaluated along that trajectory; c is the
  least-squares (Gauss-Newton) fit of r ~ c s on the training bags (errors normalized by each
  signal's std), and the score is the held-out nrmse reduction of r - c s. The model's own
  parameters are held at their fitted values. ``soft-identify --add-term`` then refits the
  model with the term by the full nonlinear output error.

Units: times [s], pressures [Pa], q link by link (eps [-], kappa [1/m]); coefficients in the
joint's generalized-force unit divided by the term's unit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats
from scipy.signal import savgol_filter
from threadpoolctl import threadpool_limits

from soft_model.core.effects.residual_force import (
    Term,
    make_term,
    parse_form,
    parse_term,
    term_value,
    vocabulary,
)
from soft_model.core.integrate import TimeSettings, simulate
from soft_model.core.model import SoftModel, evaluate, evaluate_forces, output

ProgressFn = Callable[[str, float], None]


def _noop(_msg: str, _frac: float) -> None:
    pass


@dataclass(frozen=True)
class ResidualSettings:
    """Settings of :func:`analyze_residual`.

    Attributes:
        lags: Ljung-Box lags.
        alpha: significance level of the Ljung-Box test.
        excess: structure power, as a fraction of the noise power, below which a joint counts as
            explained whatever the Ljung-Box test says (VR <= 1 + excess).
        n_propose: terms proposed per measured joint by the sparse regression.
        max_terms: terms listed (best first).
        window_s: Savitzky-Golay window [s] of the measured path (equation error).
        max_rows: equation-error rows per bag (evenly spread).
        jac_hz: rate [Hz] of the state Jacobians along the trajectory (linearly interpolated).
        f_s: integrator rate [Hz] of the simulations (raised to the bag's rate).
    """

    lags: int = 20
    alpha: float = 0.01
    excess: float = 0.25
    n_propose: int = 4
    max_terms: int = 6
    window_s: float = 0.12
    max_rows: int = 2000
    jac_hz: float = 25.0
    f_s: float = 100.0

    def __post_init__(self) -> None:
        for key in ("lags", "n_propose", "max_terms", "max_rows"):
            v = getattr(self, key)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"ResidualSettings.{key}: got {v!r}, expected an integer >= 1")
        for key in ("alpha", "excess", "window_s", "jac_hz", "f_s"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"ResidualSettings.{key}: got {v!r}, expected a number > 0")


@dataclass(frozen=True)
class JointTest:
    """The noise test of one joint signal.

    Attributes:
        joint: joint name; noise_rms, residual_rms: in the joint's unit.
        variance_ratio: mean(r^2) / noise_rms^2.
        ljung_box: Q summed over bags; dof: its degrees of freedom; p_value: chi-square p.
        structured: structure left (p < alpha and variance_ratio > 1 + excess).
    """

    joint: str
    noise_rms: float
    residual_rms: float
    variance_ratio: float
    ljung_box: float
    dof: int
    p_value: float
    structured: bool


@dataclass(frozen=True)
class ResidualTerm:
    """One generalized-force term scored on held-out data.

    Attributes:
        joint, term: where and which (``link1_curvature_x``, ``qd*abs(qd)``).
        coefficient: fitted on the training bags (force unit / term unit).
        error_reduction: held-out nrmse reduction (fraction).
        nrmse_heldout: held-out nrmse with the term (linearized prediction).
        reading: plain words.
    """

    joint: str
    term: str
    coefficient: float
    error_reduction: float
    nrmse_heldout: float
    reading: str

    @property
    def label(self) -> str:
        """``joint: term`` as ``soft-identify --add-term`` takes it."""
        return f"{self.joint}: {self.term}"

    def to_json(self) -> dict[str, Any]:
        return {
            "joint": self.joint,
            "term": self.term,
            "error_reduction": round(float(self.error_reduction), 4),
            "coefficient": float(self.coefficient),
            "nrmse_heldout": float(self.nrmse_heldout),
            "reading": self.reading,
        }


@dataclass(frozen=True)
class ResidualResult:
    """The ``residual`` block of CONTRACT section 6 plus its evidence.

    Attributes:
        noise_rms: joint -> estimated measurement noise std (joint unit).
        explained: no joint has structure left (see the module docstring).
        terms: best first.
        tests: per measured joint.
        nrmse_heldout: the model's held-out nrmse (what the terms' reductions refer to).
        test: the test in words.
        elapsed_s: compute time.
    """

    noise_rms: dict[str, float]
    explained: bool
    terms: tuple[ResidualTerm, ...]
    tests: tuple[JointTest, ...]
    nrmse_heldout: float
    test: str
    elapsed_s: float = 0.0
    timing_s: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """CONTRACT section 6 ``residual`` (``noise_rms``, ``explained``, ``terms``) plus evidence."""
        return {
            "noise_rms": {k: float(v) for k, v in self.noise_rms.items()},
            "explained": bool(self.explained),
            "terms": [t.to_json() for t in self.terms],
            "test": self.test,
            "nrmse_heldout": float(self.nrmse_heldout),
            "joints": [
                {
                    "joint": j.joint,
                    "noise_rms": j.noise_rms,
                    "residual_rms": j.residual_rms,
                    "variance_ratio": j.variance_ratio,
                    "ljung_box": j.ljung_box,
                    "dof": j.dof,
                    "p_value": j.p_value,
                    "structured": j.structured,
                }
                for j in self.tests
            ],
            "elapsed_s": round(float(self.elapsed_s), 2),
            "timing_s": {k: round(float(v), 2) for k, v in self.timing_s.items()},
        }


# ----------------------------------------------------------------------------------------------
# signals
# ----------------------------------------------------------------------------------------------


def _odd(n: int) -> int:
    return n if n % 2 else n + 1


def savgol(t: np.ndarray, y: np.ndarray, window_s: float, deriv: int = 0) -> np.ndarray:
    """Savitzky-Golay (cubic) smoothed signal or derivative of y (T,) or (T, k); NaN columns stay NaN."""
    y = np.asarray(y, dtype=float)
    cols = y.reshape(len(t), -1)
    out = np.full_like(cols, np.nan)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    win = min(_odd(max(5, int(round(window_s / dt)))), _odd(len(t)) - 2)
    for j in range(cols.shape[1]):
        c = cols[:, j]
        good = np.isfinite(c)
        if good.sum() < max(7, len(c) // 2) or win < 5:
            continue
        c = np.interp(t, t[good], c[good]) if not good.all() else c
        out[:, j] = savgol_filter(c, win, 3, deriv=deriv, delta=dt, mode="interp")
    return out.reshape(y.shape)


def noise_rms(t: np.ndarray, q: np.ndarray, rest_fraction: float = 0.7) -> np.ndarray:
    """Measurement noise std per column of q (T, k) from the data: clipped std of the second
    difference at rest / sqrt(6) (see the module docstring); (k,), NaN for unmeasured columns."""
    q = np.asarray(q, dtype=float).reshape(len(t), -1)
    out = np.full(q.shape[1], np.nan)
    if len(t) < 20:
        return out
    sm = savgol(t, q, 0.3, deriv=1)
    for j in range(q.shape[1]):
        c = q[:, j]
        good = np.isfinite(c[2:]) & np.isfinite(c[1:-1]) & np.isfinite(c[:-2])
        if good.sum() < 10:
            continue
        d2 = (c[2:] - 2 * c[1:-1] + c[:-2])[good]
        speed = np.abs(np.nan_to_num(sm[1:-1, j]))[good]
        rest = speed <= np.quantile(speed, rest_fraction)
        sel = d2[rest] if rest.sum() >= 50 else d2
        out[j] = clipped_std(sel) / math.sqrt(6.0)
    return out


def clipped_std(x: np.ndarray, c: float = 3.5, n_iter: int = 5) -> float:
    """Standard deviation of the Gaussian core of x (1-d): start from 1.4826 MAD, then the std of
    the samples within c std of the median, iterated, corrected for the truncation at +-c."""
    x = np.asarray(x, dtype=float)
    med = float(np.median(x))
    s = 1.4826 * float(np.median(np.abs(x - med)))
    if s <= 0:
        return 0.0
    a = math.erf(c / math.sqrt(2.0))
    factor = math.sqrt(1.0 - 2.0 * c * math.exp(-0.5 * c * c) / math.sqrt(2.0 * math.pi) / a)
    for _ in range(n_iter):
        keep = np.abs(x - med) <= c * s
        med = float(np.mean(x[keep]))
        s = float(np.std(x[keep])) / factor
    return s


def ljung_box(r: np.ndarray, lags: int) -> tuple[float, int]:
    """Ljung-Box Q over lags 1..lags of the uncentred autocorrelation of r (T,); (Q, dof)."""
    r = np.asarray(r, dtype=float)
    r = r[np.isfinite(r)]
    n = len(r)
    lags = min(lags, n // 4)
    if lags < 1:
        return 0.0, 0
    den = float(r @ r)
    if den <= 0:
        return 0.0, lags
    q = 0.0
    for k in range(1, lags + 1):
        rho = float(r[k:] @ r[:-k]) / den
        q += rho * rho / (n - k)
    return n * (n + 2) * q, lags


# ----------------------------------------------------------------------------------------------
# simulation along a bag
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The model simulated open loop on one bag, at the bag's joint-state times.

    Attributes:
        name: bag name; t: (T,) [s]; x: (T, nx) states; y: (T, nq) model output;
        q_meas: (T, nq) measured (NaN unmeasured); u: (T, n_bellows) measured pressures [Pa];
        p: (T, n_bellows) chamber pressures the actuation sees [Pa]; dpdt: (T, n_bellows) [Pa/s].
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    q_meas: np.ndarray
    u: np.ndarray
    p: np.ndarray
    dpdt: np.ndarray

    @property
    def residual(self) -> np.ndarray:
        """(T, nq) measured minus simulated."""
        return self.q_meas - self.y


def _static_q(model: SoftModel, u0: np.ndarray) -> np.ndarray:
    from soft_model.core.statics import equilibrium

    try:
        q = np.asarray(equilibrium(model, u0).q, dtype=float)
        return q if np.all(np.isfinite(q)) else np.zeros(model.nq)
    except (ValueError, FloatingPointError, np.linalg.LinAlgError, RuntimeError):
        return np.zeros(model.nq)


def trajectory(model: SoftModel, exp: Any, f_s: float = 100.0) -> Trajectory:
    """Simulate ``model`` on ``exp`` (an ``Experiment``: t_q, q, t_p, pressures, name) as soft-sim
    does: from the smoothed first measured state (velocity too when the bag starts moving;
    unmeasured joints at statics)."""
    t = np.asarray(exp.t_q, dtype=float)
    qm = np.asarray(exp.q, dtype=float)
    t_p, P = np.asarray(exp.t_p, dtype=float), np.asarray(exp.pressures, dtype=float)
    nb = model.n_bellows
    u = np.stack([np.interp(t, t_p, P[:, b]) for b in range(nb)], axis=1)
    meas = np.isfinite(qm).sum(axis=0) >= 3
    dur = float(t[-1] - t[0])
    qs = savgol(t, qm, min(0.05, dur / 10))
    qds = savgol(t, qm, min(0.1, dur / 10), deriv=1)
    q0 = np.where(meas, np.nan_to_num(qs[0]), _static_q(model, u[0]))
    sc = np.nanstd(np.where(meas, qm, np.nan), axis=0)
    qd0 = np.where(meas, np.nan_to_num(qds[0]), 0.0)
    if not np.any(np.abs(qd0[meas]) / np.maximum(sc[meas], 1e-12) > 2.0):
        qd0 = np.zeros(model.nq)
    rate = 1.0 / max(float(np.median(np.diff(t))), 1e-6)
    x0 = model.initial_state(q0, qd0, u[0])
    res = simulate(model, t_p - t[0], P, x0, t - t[0], TimeSettings(f_s=max(f_s, min(rate, 1000.0))))
    x = np.asarray(res.x, dtype=float)
    y = np.asarray(output(model, x[:, : model.nq]), dtype=float)
    p = _chamber_pressures(model, t - t[0], x, u)
    dpdt = savgol(t, p, 0.1, deriv=1)
    return Trajectory(str(exp.name), t, x, y, qm, u, p, np.nan_to_num(dpdt))


def _chamber_pressures(model: SoftModel, t: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Pressures after the input effects (= u without one), (T, n_bellows)."""
    if not any(e.kind == "input" for e in model.effects.values()):
        return u
    ws = model.workspace()
    out = np.empty_like(u)
    for i in range(len(t)):
        evaluate_forces(model, ws, float(t[i]), x[i], u[i])
        out[i] = ws.ctx.p
    return out


# ----------------------------------------------------------------------------------------------
# the noise test
# ----------------------------------------------------------------------------------------------


def noise_test(
    trajs: Sequence[Trajectory], names: Sequence[str], settings: ResidualSettings
) -> tuple[dict[str, float], tuple[JointTest, ...]]:
    """noise_rms per measured joint and the per-joint test of the residual (module docstring)."""
    nq = len(names)
    noise_parts = [noise_rms(tr.t, tr.q_meas) for tr in trajs]
    counts = [np.isfinite(tr.q_meas).sum(axis=0) for tr in trajs]
    noise: dict[str, float] = {}
    tests = []
    for j in range(nq):
        w = np.array([c[j] for c in counts], float)
        v = np.array([n[j] for n in noise_parts])
        ok = np.isfinite(v) & (w > 20)
        if not ok.any():
            continue
        sigma = float(np.sqrt(np.average(v[ok] ** 2, weights=w[ok])))
        noise[names[j]] = sigma
        sq, n_tot, q_sum, dof = 0.0, 0, 0.0, 0
        for tr in trajs:
            r = tr.residual[:, j]
            r = r[np.isfinite(r)]
            if len(r) < 4 * settings.lags:
                continue
            sq += float(r @ r)
            n_tot += len(r)
            qq, d = ljung_box(r, settings.lags)
            q_sum += qq
            dof += d
        if n_tot == 0:
            continue
        vr = sq / n_tot / max(sigma * sigma, 1e-300)
        p = float(stats.chi2.sf(q_sum, dof)) if dof else 1.0
        structured = bool(p < settings.alpha and vr > 1.0 + settings.excess)
        tests.append(JointTest(names[j], sigma, math.sqrt(sq / n_tot), vr, q_sum, dof, p, structured))
    return noise, tuple(tests)


# ----------------------------------------------------------------------------------------------
# proposing terms: sparse regression on the equation-error residual
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Rows:
    """Equation-error rows of the training bags: the missing force and the path it was taken on."""

    f: np.ndarray  # (n, nq) missing generalized force
    R: np.ndarray  # (n, nq, P) regressor of the model's own linear parameters
    q: np.ndarray  # (n, nq)
    qd: np.ndarray
    p: np.ndarray  # (n, n_bellows)
    dpdt: np.ndarray
    t: np.ndarray  # (n,) [s] from the bag's start


def model_columns(model: SoftModel) -> list[tuple[Any, slice | None, np.ndarray]]:
    """(effect, its state slice, indices of its linear parameters) of the dynamics effects whose
    linear parameters have a regressor and no added mass: the parameters re-adjusted with a term."""
    out = []
    for n, e in model.effects.items():
        if e.kind != "dynamics" or e.has_added_mass:
            continue
        mask = np.asarray(e.linear_mask(), bool)
        if mask.size and mask.any():
            out.append((e, model.state_slices.get(n), np.where(mask)[0]))
    return out


def _regressor(model: SoftModel, ws: Any, cols: list, x: np.ndarray) -> np.ndarray:
    """(nq, P) regressor of ``model_columns`` at the state last evaluated in ``ws``."""
    ctx = ws.ctx
    parts = []
    for e, sl, _ix in cols:
        ctx.z = x[sl] if sl is not None else x[0:0]
        R = e.regressor(ctx)
        parts.append(np.zeros((model.nq, 0)) if R is None else np.asarray(R, float))
    return np.concatenate(parts, axis=1) if parts else np.zeros((model.nq, 0))


def equation_error_rows(model: SoftModel, trajs: Sequence[Trajectory], settings: ResidualSettings) -> _Rows:
    """f = (M + M_a) qdd + C qd - sum forces along the filtered measured path (extra states and
    unmeasured joints from the simulation), at up to ``max_rows`` samples per bag."""
    nq = model.nq
    ws = model.workspace()
    cols = model_columns(model)
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("f", "R", "q", "qd", "p", "dpdt", "t")}
    for tr in trajs:
        meas = np.isfinite(tr.q_meas).sum(axis=0) >= 3
        w = min(settings.window_s, float(tr.t[-1] - tr.t[0]) / 4)
        q = np.where(meas, savgol(tr.t, tr.q_meas, w), tr.x[:, :nq])
        qd = np.where(meas, savgol(tr.t, tr.q_meas, w, 1), tr.x[:, nq : 2 * nq])
        qdd = np.where(meas, savgol(tr.t, tr.q_meas, w, 2), np.gradient(tr.x[:, nq : 2 * nq], tr.t, axis=0))
        dt = float(np.median(np.diff(tr.t)))
        edge = max(1, int(round(w / dt)))
        idx = np.arange(edge, len(tr.t) - edge)
        idx = idx[:: max(1, len(idx) // settings.max_rows)]
        for i in idx:
            x = tr.x[i].copy()
            x[:nq], x[nq : 2 * nq] = q[i], qd[i]
            F = evaluate_forces(model, ws, float(tr.t[i] - tr.t[0]), x, tr.u[i])
            parts["f"].append(ws.M_total @ qdd[i] + ws.dyn.C @ qd[i] - F)
            parts["R"].append(_regressor(model, ws, cols, x))
        parts["q"].append(q[idx])
        parts["qd"].append(qd[idx])
        parts["p"].append(tr.p[idx])
        parts["dpdt"].append(tr.dpdt[idx])
        parts["t"].append(tr.t[idx] - tr.t[0])
    f = np.array(parts["f"]).reshape(-1, nq)
    R = np.array(parts["R"]).reshape(len(f), nq, -1)
    return _Rows(f, R, *(np.concatenate(parts[k]) for k in ("q", "qd", "p", "dpdt", "t")))


def _features(
    terms: Sequence[Term], q: np.ndarray, qd: np.ndarray, p: np.ndarray, t: np.ndarray, dpdt: np.ndarray
) -> np.ndarray:
    """(n, len(terms)) term values on their joints' columns."""
    return np.stack([term_value(tm, q[:, tm.index], qd[:, tm.index], p, t, dpdt) for tm in terms], axis=1)


def _orthonormal(A: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the column space of A (n, k) (columns normalized first; rank-revealing)."""
    if A.shape[1] == 0:
        return np.zeros((A.shape[0], 0))
    nrm = np.linalg.norm(A, axis=0)
    A = A[:, nrm > 0] / nrm[nrm > 0]
    U, sv, _ = np.linalg.svd(A, full_matrices=False)
    return U[:, sv > 1e-8 * max(1.0, float(sv.max(initial=0.0)))]


def propose_terms(model: SoftModel, rows: _Rows, joints: Sequence[int], n_propose: int) -> list[Term]:
    """Orthogonal matching pursuit of the missing force over the vocabulary, per joint, with the
    model's own linear parameters always in the active set (a term is proposed for what it adds
    beyond a refit of them). The equations of all measured joints are stacked, each weighted by
    1 / std of its missing force."""
    desc = model.description
    names = desc.joint_names()
    joints = list(joints)
    good = np.all(np.isfinite(rows.f[:, joints]), axis=1)
    f = rows.f[good][:, joints]
    wts = 1.0 / np.maximum(np.std(f, axis=0), 1e-300)
    b = (f * wts).ravel()
    base = (rows.R[good][:, joints, :] * wts[None, :, None]).reshape(len(b), -1)
    out: list[Term] = []
    for jj, j in enumerate(joints):
        terms = [make_term(desc, names[j], form) for form in vocabulary(desc.n_bellows)]
        X = _features(terms, rows.q[good], rows.qd[good], rows.p[good], rows.t[good], rows.dpdt[good])
        cols = np.zeros((len(f), len(joints), len(terms)))
        cols[:, jj, :] = X * wts[jj]
        cols = cols.reshape(len(b), -1)
        chosen: list[int] = []
        for _ in range(n_propose):
            Q = _orthonormal(np.concatenate([base, cols[:, chosen]], axis=1))
            r = b - Q @ (Q.T @ b)
            Cp = cols - Q @ (Q.T @ cols)
            nn = np.einsum("ij,ij->j", Cp, Cp)
            gain = np.where(
                nn > 1e-12 * max(1.0, float(nn.max(initial=0.0))),
                (Cp.T @ r) ** 2 / np.maximum(nn, 1e-300),
                0.0,
            )
            gain[chosen] = 0.0
            k = int(np.argmax(gain))
            if gain[k] <= 1e-9 * float(r @ r):
                break
            chosen.append(k)
        out += [terms[k] for k in chosen]
    return out


# ----------------------------------------------------------------------------------------------
# scoring terms: output sensitivities of the linearized model
# ----------------------------------------------------------------------------------------------


def state_jacobian(model: SoftModel, ws: Any, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """d xdot / d x (nx, nx) by forward differences of the model's right-hand side."""
    f0 = evaluate(model, ws, t, x, u).copy()
    n = len(x)
    A = np.empty((n, n))
    for k in range(n):
        h = 1e-6 * max(1.0, abs(x[k]))
        xk = x.copy()
        xk[k] += h
        A[:, k] = (evaluate(model, ws, t, xk, u) - f0) / h
    return A


def _forces_along(model: SoftModel, tr: Trajectory, terms: Sequence[Term]) -> np.ndarray:
    """(T, nq, P + K) generalized force per unit of each model linear parameter (their regressor)
    and of each term, along the simulated trajectory."""
    nq = model.nq
    t = tr.t - tr.t[0]
    ws = model.workspace()
    cols = model_columns(model)
    R = []
    for i in range(len(t)):
        evaluate_forces(model, ws, float(t[i]), tr.x[i], tr.u[i])
        R.append(_regressor(model, ws, cols, tr.x[i]))
    phi = _features(terms, tr.x[:, :nq], tr.x[:, nq : 2 * nq], tr.p, t, tr.dpdt)
    E = np.zeros((len(t), nq, len(terms)))
    for k, tm in enumerate(terms):
        E[:, tm.index, k] = phi[:, k]
    return np.concatenate([np.array(R).reshape(len(t), nq, -1), E], axis=2)


def sensitivities(model: SoftModel, tr: Trajectory, terms: Sequence[Term], jac_hz: float) -> np.ndarray:
    """Output sensitivities dy/dc (T, nq, P + K) of the model's linear parameters (``model_columns``
    order) and of a force c_k phi_k on each term's joint, along the simulated trajectory (the model
    linearized about it, implicit trapezoid on the bag's time base)."""
    nq, nx = model.nq, model.nx
    t = tr.t - tr.t[0]
    T = len(t)
    ws = model.workspace()
    stride = max(1, int(round((1.0 / max(float(np.median(np.diff(t))), 1e-6)) / jac_hz)))
    grid = np.unique(np.r_[np.arange(0, T, stride), T - 1])
    A_g = np.array([state_jacobian(model, ws, float(t[i]), tr.x[i], tr.u[i]) for i in grid])
    Minv = []
    for i in grid:
        evaluate_forces(model, ws, float(t[i]), tr.x[i], tr.u[i])
        Minv.append(np.linalg.inv(ws.M_total))
    Minv_g = np.array(Minv)
    F = _forces_along(model, tr, terms)
    K = F.shape[2]
    C = _output_map(model, tr.x[0, :nq])

    def at(i: int, arr: np.ndarray) -> np.ndarray:
        g = np.searchsorted(grid, i, side="right") - 1
        if g >= len(grid) - 1:
            return arr[-1]
        w = (i - grid[g]) / (grid[g + 1] - grid[g])
        return (1 - w) * arr[g] + w * arr[g + 1]

    def forcing(i: int) -> np.ndarray:
        Bx = np.zeros((nx, K))
        Bx[nq : 2 * nq] = at(i, Minv_g) @ F[i]
        return Bx

    S = np.zeros((T, nq, K))
    dx = np.zeros((nx, K))
    A0, B0 = at(0, A_g), forcing(0)
    eye = np.eye(nx)
    for i in range(1, T):
        h = float(t[i] - t[i - 1])
        A1, B1 = at(i, A_g), forcing(i)
        dx = np.linalg.solve(eye - 0.5 * h * A1, (eye + 0.5 * h * A0) @ dx + 0.5 * h * (B0 + B1))
        S[i] = C @ dx[:nq]
        A0, B0 = A1, B1
    return S


def _output_map(model: SoftModel, q: np.ndarray) -> np.ndarray:
    """d output / d q (nq, nq) (the measurement effects are affine)."""
    nq = model.nq
    y0 = np.asarray(output(model, q), float)
    return np.stack([np.asarray(output(model, q + np.eye(nq)[k]), float) - y0 for k in range(nq)], axis=1)


def _nrmse(e: Sequence[np.ndarray], scales: np.ndarray, meas: np.ndarray) -> float:
    """Mean over measured joints of RMS(e_j) / scale_j, errors pooled over bags."""
    ee = np.concatenate(e)
    vals = []
    for j in np.where(meas)[0]:
        c = ee[:, j][np.isfinite(ee[:, j])]
        if len(c):
            vals.append(math.sqrt(float(np.mean(c * c))) / scales[j])
    return float(np.mean(vals)) if vals else float("nan")


def _stack(
    trajs: Sequence[Trajectory],
    S: Sequence[np.ndarray],
    cols: Sequence[int],
    scales: np.ndarray,
    meas: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(A (N, len(cols)), r (N,)): normalized sensitivities and residuals of the measured samples."""
    A, r = [], []
    for tr, s in zip(trajs, S, strict=True):
        ok = np.isfinite(tr.q_meas) & meas[None, :]
        A.append((s[:, :, cols] / scales[None, :, None])[ok])
        r.append((tr.residual / scales)[ok])
    return np.concatenate(A), np.concatenate(r)


def score_terms(
    model: SoftModel,
    train: Sequence[Trajectory],
    test: Sequence[Trajectory],
    terms: Sequence[Term],
    settings: ResidualSettings,
) -> tuple[list[ResidualTerm], float]:
    """Fit each term's coefficient on ``train`` together with a re-adjustment of the model's own
    linear parameters (linearized output error), and score it on ``test``.

    The reference is the better of the model as it is and the model with only its linear
    parameters re-adjusted (so a term is not credited with a refit of the model).
    Returns (terms with a positive held-out reduction, best first; the model's held-out nrmse)."""
    if not terms or not test:
        return [], float("nan")
    meas = np.any([np.isfinite(tr.q_meas).sum(axis=0) >= 3 for tr in test], axis=0)
    qt = np.concatenate([tr.q_meas for tr in test])
    scales = np.array([max(float(np.nanstd(qt[:, j])), 1e-12) if meas[j] else 1.0 for j in range(model.nq)])
    S_tr = [sensitivities(model, tr, terms, settings.jac_hz) for tr in train]
    S_te = [sensitivities(model, tr, terms, settings.jac_hz) for tr in test]
    P = S_tr[0].shape[2] - len(terms)
    nr0 = _nrmse([tr.residual for tr in test], scales, meas)

    def heldout(cols: list[int]) -> tuple[float, np.ndarray]:
        A, r = _stack(train, S_tr, cols, scales, meas)
        nrm = np.linalg.norm(A, axis=0)
        nrm = np.where(nrm > 0, nrm, 1.0)
        coef = np.linalg.lstsq(A / nrm, r, rcond=1e-10)[0] / nrm
        pred = [
            tr.residual - np.einsum("tjk,k->tj", s[:, :, cols], coef)
            for tr, s in zip(test, S_te, strict=True)
        ]
        return _nrmse(pred, scales, meas), coef

    ref = min(nr0, heldout(list(range(P)))[0]) if P else nr0
    out = []
    for k, tm in enumerate(terms):
        nr1, coef = heldout(list(range(P)) + [P + k])
        red = 1.0 - nr1 / ref if ref > 0 else 0.0
        if red > 0:
            out.append(
                ResidualTerm(tm.joint, tm.name, float(coef[-1]), red, nr1, reading(tm, float(coef[-1])))
            )
    out.sort(key=lambda r: -r.error_reduction)
    return out, nr0


# ----------------------------------------------------------------------------------------------
# plain words
# ----------------------------------------------------------------------------------------------


def reading(term: Term, coefficient: float) -> str:
    """What a term with this coefficient does, in plain words (force on the right-hand side)."""
    neg = coefficient < 0
    k = term.bellow + 1
    words = {
        "1": "a constant generalized force (an unmodelled load, or an offset of the actuation)",
        "t": "a force that drifts with time (slow drift: temperature, leakage, a slow creep)",
        "q": "an extra linear stiffness" if neg else "a softening (the model is too stiff)",
        "qd": "an extra viscous damping" if neg else "a negative damping (the model dissipates too much)",
        "q^2": "a force even in the deformation: stiffer on one side than on the other",
        "q^3": "a stiffness that grows with the square of the deformation (hardening spring)"
        if neg
        else "a stiffness that falls with the deformation (softening spring)",
        "abs(q)*q": "a stiffness that grows in proportion to |q| (progressive hardening)"
        if neg
        else "a stiffness that falls in proportion to |q| (progressive softening)",
        "qd*abs(qd)": "a dissipation that grows with the square of the speed, like fluid drag"
        if neg
        else "a force along the motion growing with the speed squared (the model overdamps fast motion)",
        "qd^3": "a damping that grows with the square of the speed (cubic damping)"
        if neg
        else "less damping at high speed than the model has",
        "sign(qd)": "a force of constant size opposing the motion, like dry (Coulomb) friction"
        if neg
        else "a force of constant size along the motion (the model has too much friction)",
        "q*qd": "a damping that changes sign with the deformation (asymmetric damping)",
        "q^2*qd": "a damping that grows with the square of the deformation"
        if neg
        else "a damping that falls with the deformation",
        "p": f"a force proportional to bellow {k}'s pressure: the actuation gain of bellow {k} on this "
        "joint is off (or a cross-coupling)",
        "dp": f"a force proportional to the rate of bellow {k}'s pressure: actuator or flow dynamics "
        "(a lag or a lead of the actuation)",
        "qp": f"a stiffness that {'grows' if neg else 'falls'} with bellow {k}'s pressure "
        "(pressure-dependent stiffness)",
    }[term.form]
    return f"`{term.name}` on {term.joint}: {words}"


# ----------------------------------------------------------------------------------------------
# the whole analysis
# ----------------------------------------------------------------------------------------------


TEST_TEXT = (
    "per joint: Ljung-Box on the uncentred residual (lags {lags}, p < {alpha:g}) and variance ratio "
    "mean(r^2)/noise_rms^2 > {vr:g}: structure left when both hold"
)


def analyze_residual(
    model: SoftModel,
    train: Sequence[Any],
    test: Sequence[Any],
    settings: ResidualSettings = ResidualSettings(),
    progress: ProgressFn = _noop,
) -> ResidualResult:
    """The residual block of ``model`` (fitted on ``train``) on bags ``train`` and ``test``.

    Args:
        model: the fitted model (its parameters are held).
        train, test: ``Experiment`` lists (``t_q``, ``q``, ``t_p``, ``pressures``): coefficients are fitted
            on ``train``, scored on ``test``; the noise test uses both.
        settings: :class:`ResidualSettings`.
        progress: progress(message, fraction).
    """
    # small dense matrices: a multi-threaded BLAS only adds overhead (25x slower on a loaded machine)
    with threadpool_limits(limits=1, user_api="blas"):
        return _analyze(model, train, test, settings, progress)


def _analyze(
    model: SoftModel,
    train: Sequence[Any],
    test: Sequence[Any],
    settings: ResidualSettings,
    progress: ProgressFn,
) -> ResidualResult:
    t0 = time.perf_counter()
    names = model.description.joint_names()
    progress("residual: simulating", 0.0)
    tr_train = [trajectory(model, e, settings.f_s) for e in train]
    tr_test = [trajectory(model, e, settings.f_s) for e in test]
    t_sim = time.perf_counter()
    noise, tests = noise_test(tr_train + tr_test, names, settings)
    explained = not any(j.structured for j in tests)
    progress("residual: proposing terms", 0.2)
    rows = equation_error_rows(model, tr_train, settings)
    meas = [names.index(j.joint) for j in tests]
    terms = propose_terms(model, rows, meas, settings.n_propose)
    t_prop = time.perf_counter()
    progress("residual: scoring terms", 0.4)
    scored, nr0 = score_terms(model, tr_train, tr_test, terms, settings)
    progress("residual: done", 1.0)
    t_end = time.perf_counter()
    return ResidualResult(
        noise,
        explained,
        tuple(scored[: settings.max_terms]),
        tests,
        nr0,
        TEST_TEXT.format(lags=settings.lags, alpha=settings.alpha, vr=1.0 + settings.excess),
        t_end - t0,
        {"simulate": t_sim - t0, "propose": t_prop - t_sim, "score": t_end - t_prop},
    )


# ----------------------------------------------------------------------------------------------
# from a term to the model: soft-identify --add-term
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SeededTerms:
    """The model with ``residual_force`` terms added and seeded from the data.

    Attributes:
        model: the model with the terms (coefficients at their equation-error estimates).
        typical: parameter name -> typical magnitude (the output error's scale of each coefficient).
        coefficients: term label -> start coefficient.
    """

    model: SoftModel
    typical: dict[str, float]
    coefficients: dict[str, float]


def add_terms(model: SoftModel, texts: Sequence[str], exps: Sequence[Any], f_s: float = 100.0) -> SeededTerms:
    """``model`` plus the terms ``texts`` ("JOINT: FORM", one-line ValueError for a bad one) in its
    ``residual_force`` effect, each coefficient started at its equation-error estimate (the missing
    force of the bags regressed on the term together with the model's own linear parameters)."""
    from soft_model.core.model import build_model

    desc = model.description
    terms = [parse_term(tx, desc) for tx in texts]
    params = model.effect_params()
    old = params.get("residual_force", {"terms": []})["terms"]
    have = {(d["joint"], parse_form(d["term"], desc.n_bellows)) for d in old}
    new = [tm for tm in terms if (tm.joint, (tm.form, tm.bellow)) not in have]
    if not new:
        return SeededTerms(model, {}, {})
    settings = ResidualSettings()
    with threadpool_limits(limits=1, user_api="blas"):
        rows = equation_error_rows(model, [trajectory(model, e, f_s) for e in exps], settings)
        coef = _equation_error_coefficients(model, rows, new)
    entries = [
        {
            "joint": tm.joint,
            "term": tm.name,
            "coefficient": float(c),
            **({"v_eps": tm.v_eps} if tm.v_eps else {}),
        }
        for tm, c in zip(new, coef, strict=True)
    ]
    params["residual_force"] = {"terms": list(old) + entries}
    out = build_model(desc, params, model.spatial)
    typical = {
        f"residual_force.coefficient[{tm.label}]": abs(float(c)) for tm, c in zip(new, coef, strict=True)
    }
    return SeededTerms(
        out,
        {k: v for k, v in typical.items() if v > 0},
        {tm.label: float(c) for tm, c in zip(new, coef, strict=True)},
    )


def _equation_error_coefficients(model: SoftModel, rows: _Rows, terms: Sequence[Term]) -> np.ndarray:
    """Least-squares coefficients of ``terms`` on the missing force, the model's linear parameters
    re-adjusted alongside (joint equations weighted by 1 / std of their missing force)."""
    joints = sorted({tm.index for tm in terms})
    good = np.all(np.isfinite(rows.f[:, joints]), axis=1)
    f = rows.f[good][:, joints]
    w = 1.0 / np.maximum(np.std(f, axis=0), 1e-300)
    b = (f * w).ravel()
    X = _features(terms, rows.q[good], rows.qd[good], rows.p[good], rows.t[good], rows.dpdt[good])
    cols = np.zeros((len(f), len(joints), len(terms)))
    for k, tm in enumerate(terms):
        cols[:, joints.index(tm.index), k] = X[:, k] * w[joints.index(tm.index)]
    A = np.concatenate(
        [(rows.R[good][:, joints, :] * w[None, :, None]).reshape(len(b), -1), cols.reshape(len(b), -1)],
        axis=1,
    )
    nrm = np.linalg.norm(A, axis=0)
    nrm = np.where(nrm > 0, nrm, 1.0)
    sol = np.linalg.lstsq(A / nrm, b, rcond=1e-10)[0] / nrm
    return sol[-len(terms) :]
