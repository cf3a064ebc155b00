"""Small dense linear algebra of the compiled path, without allocation where it runs per step.

``chol_solve`` (M qdd = b, M symmetric positive definite), ``lu_solve`` (the Newton matrix's
velocity Schur complement), ``solve_dense`` and ``inverse`` (the Python path's dense Newton
matrices), ``accelerations`` (qdd = M^-1 (F - C qd) of ``model.evaluate``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def chol_solve(A, b, L, out):
    """out = A^-1 b by Cholesky (A symmetric positive definite), no allocation; False if A is not SPD."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
    return True


@njit(cache=True)
def lu_solve(S, piv, b):
    """b <- S^-1 b by LU with partial pivoting, S (n, n) overwritten by its factors (no allocation).

    Returns False when S is singular (b is then left partly solved)."""
    n = S.shape[0]
    for k in range(n):
        p = k
        big = abs(S[k, k])
        for i in range(k + 1, n):
            if abs(S[i, k]) > big:
                big = abs(S[i, k])
                p = i
        if not big > 0.0:
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = S[k, j]
                S[k, j] = S[p, j]
                S[p, j] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        d = 1.0 / S[k, k]
        for i in range(k + 1, n):
            f = S[i, k] * d
            if f != 0.0:
                S[i, k] = f
                for j in range(k + 1, n):
                    S[i, j] -= f * S[k, j]
                b[i] -= f * b[k]
            else:
                S[i, k] = 0.0
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= S[i, j] * b[j]
        b[i] = acc / S[i, i]
    return True


@njit(cache=True)
def solve_dense(J, half, e):
    """(I - half J)^-1 e for a dense Newton matrix J (nx, nx) (the Python path's relinearized solve)."""
    n = J.shape[0]
    H = np.eye(n)
    for a in range(n):
        for b in range(n):
            H[a, b] -= half * J[a, b]
    return np.linalg.solve(H, e)


@njit(cache=True)
def inverse(A: np.ndarray) -> np.ndarray:
    """np.linalg.inv for the small dense matrices of the integrator, (n, n)."""
    return np.linalg.inv(A)


@njit(cache=True)
def accelerations(M: np.ndarray, F: np.ndarray, C: np.ndarray, x: np.ndarray, nq: int, xd: np.ndarray) -> None:  # noqa: E501
    """xd[nq:2nq] = M^-1 (F - C qd) with qd = x[nq:2nq]."""
    qd = x[nq : 2 * nq]
    b = F - C @ qd
    xd[nq : 2 * nq] = np.linalg.solve(M, b)
