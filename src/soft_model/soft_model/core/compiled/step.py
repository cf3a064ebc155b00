"""The implicit trapezoid step (seed eq. 3.66-3.70), compiled: one step, or a whole grid in one call.

``step_relinearized`` (default, ``TimeSettings.newton = "relinearized"``: the Newton matrix at
every iterate, solved by the velocity Schur complement of ``evaluate.newton_solve``) and
``step_kernel`` (``"frozen"``: the seed's matrix at the step's start, inverted once);
``run_kernel`` loops either over a time grid. ``integrate.TrapezoidStepper`` is the Python
driver (and holds the Python reference of the same steps).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .evaluate import evaluate, newton_matrix, newton_solve
from .sweep import gravity_stiffness


@njit(cache=True)
def residual(nx, w, base, fw, half, scale, rtol, atol, e):
    """Trapezoid residual e = w - base - h/2 f(w) (in place) and its largest scaled size (nan-safe)."""
    r = 0.0
    for a in range(nx):
        e[a] = w[a] - base[a] - half * fw[a]
        sc = max(abs(w[a]), scale[a])
        ra = abs(e[a]) / (atol + rtol * sc)
        if ra > r or ra != ra:
            r = ra
    return r


@njit(cache=True)
def accept(nx, w, fw, x, f, scale, stats, it):
    """Take the converged iterate w (and f(w)) as the new state; -1 (state unchanged) if not finite."""
    for a in range(nx):
        if not np.isfinite(w[a]):
            stats[4] = 1
            return -1
    for a in range(nx):
        x[a] = w[a]
        f[a] = fw[a]
        if abs(w[a]) > scale[a]:
            scale[a] = abs(w[a])
    stats[0] += it
    if it > stats[1]:
        stats[1] = it
    return it


@njit(cache=True)
def step_relinearized(B, E, P, nq, nb, nx, t1, h, u1, x, f, scale, tol, max_it, rebuild, use_kg, W, stats):
    """One trapezoid step like ``step_kernel``, the Newton matrix re-linearized at every iterate.

    Each Newton correction solves with M, C (the sweep of the iterate's own evaluation), the
    effects' K, D at the iterate and, if use_kg, the gravity stiffness of the step's start (rebuilt
    when ``rebuild``), by the Schur complement of ``evaluate.newton_solve`` (an nq x nq LU, no sweep). The
    predictor is the same linearly implicit step from (x, f) at the step's start. Same stopping test.
    """
    rtol, atol, relax = tol
    half = 0.5 * h
    base, e, fw, w, d = W.base, W.e, W.fw, W.w, W.d
    if rebuild and use_kg:
        gravity_stiffness(B, x[:nq], W)
    for a in range(nx):
        base[a] = x[a] + half * f[a]
        e[a] = -h * f[a]
    if not newton_solve(B, E, P, nq, nb, nx, half, x, use_kg, W, e, d):
        stats[4] = 1
        return -1
    for a in range(nx):
        w[a] = x[a] - d[a]
    it = 0
    while True:
        it += 1
        evaluate(B, E, P, nq, nb, t1, w, u1, W, fw)
        r = residual(nx, w, base, fw, half, scale, rtol, atol, e)
        if r <= 1.0:
            break
        if it >= max_it:
            stats[2] += 1
            break
        if r != r or not newton_solve(B, E, P, nq, nb, nx, half, w, use_kg, W, e, d):
            stats[4] = 1
            return -1
        for a in range(nx):
            w[a] -= relax * d[a]
    return accept(nx, w, fw, x, f, scale, stats, it)


@njit(cache=True)
def step_kernel(B, E, P, nq, nb, nx, t1, h, u1, x, f, scale, tol, max_it, rebuild, use_kg, Hinv, W, stats):
    """One trapezoid step from (x, f) to t1 with pressures u1 (x, f, scale updated in place).

    tol = (rtol, atol, relax). stats (5,) int64: [iterations, max iterations, unconverged steps,
    Newton-matrix refreshes, failed (1 if the step gave non-finite values)] are accumulated.
    Returns the iterations of this step (-1 when it diverged; x, f are then left unchanged).
    """
    rtol, atol, relax = tol
    half = 0.5 * h
    base, e, fw, w = W.base, W.e, W.fw, W.w
    if rebuild:
        newton_matrix(B, E, P, nq, nb, nx, half, x, use_kg, W, Hinv)
    for a in range(nx):
        base[a] = x[a] + half * f[a]
    for a in range(nx):
        acc = 0.0
        for b in range(nx):
            acc += Hinv[a, b] * f[b]
        w[a] = x[a] + h * acc
    it = 0
    prev = np.inf
    refreshed = False
    while True:
        it += 1
        evaluate(B, E, P, nq, nb, t1, w, u1, W, fw)
        r = residual(nx, w, base, fw, half, scale, rtol, atol, e)
        if r <= 1.0:
            break
        if it >= max_it:
            stats[2] += 1
            break
        if r > 0.25 * prev and not refreshed:
            newton_matrix(B, E, P, nq, nb, nx, half, w, use_kg, W, Hinv)
            refreshed = True
            stats[3] += 1
        prev = r
        for a in range(nx):
            acc = 0.0
            for b in range(nx):
                acc += Hinv[a, b] * e[b]
            w[a] -= relax * acc
    return accept(nx, w, fw, x, f, scale, stats, it)


@njit(cache=True)
def run_kernel(
    B, E, P, nq, nb, nx, t_grid, Ug, X, Fd, i0, i1, n0, x, f, scale, tol, max_it, every, use_kg, Hinv, W,
    stats, relin=False,
):  # fmt: skip
    """Steps i0..i1-1 of the grid t_grid (n+1,) with pressures Ug (n+1, nb); fills X[i+1], Fd[i+1] (nx,).

    n0: steps since the last reset at step i0 (the Newton matrix is rebuilt when (n0 + i - i0) %
    every == 0). Returns the grid index of the step that diverged (> 0), else 0.
    """
    for i in range(i0, i1):
        h = t_grid[i + 1] - t_grid[i]
        rebuild = (n0 + i - i0) % every == 0
        if relin:
            it = step_relinearized(
                B, E, P, nq, nb, nx, t_grid[i + 1], h, Ug[i + 1], x, f, scale, tol, max_it, rebuild, use_kg,
                W, stats,
            )  # fmt: skip
        else:
            it = step_kernel(
                B, E, P, nq, nb, nx, t_grid[i + 1], h, Ug[i + 1], x, f, scale, tol, max_it, rebuild, use_kg,
                Hinv, W, stats,
            )  # fmt: skip
        if it < 0:
            return i + 1
        for a in range(nx):
            X[i + 1, a] = x[a]
            Fd[i + 1, a] = f[a]
    return 0
