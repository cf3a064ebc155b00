"""The one place through which parallel identification work runs.

Two kinds of work are parallel:

* **independent jobs** (a candidate fit, one start of a multi-start, one point of a start grid):
  typed, picklable job dataclasses mapped through a module-level function by :func:`map_jobs`,
  results in job order;
* **residual evaluations** of one output-error problem (the columns of a finite-difference
  Jacobian): :class:`ResidualPool` sends the problem once to each worker and then only the
  parameter vectors.

Both use local processes (``concurrent.futures.ProcessPoolExecutor``) today; a distributed
backend (Dask, ``--scheduler ADDRESS``) plugs in here and nowhere else.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any, Protocol, TypeVar

import numpy as np

J = TypeVar("J")
R = TypeVar("R")
ProgressFn = Callable[[str, float], None]


def _noop(_msg: str, _frac: float) -> None:
    pass


def default_workers() -> int:
    """Processes to use: min(2, CPUs)."""
    return max(1, min(2, os.cpu_count() or 1))


def map_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    n_workers: int = 1,
    cost: Callable[[J], float] | None = None,
    progress: ProgressFn = _noop,
    label: Callable[[R], str] = lambda _r: "job",
    f0: float = 0.0,
    df: float = 1.0,
) -> list[R]:
    """``[fn(j) for j in jobs]``, on ``n_workers`` processes when there is more than one job.

    Args:
        fn: a module-level (picklable) function of one job.
        jobs: typed job dataclasses (picklable).
        n_workers: processes (1: serial in this process).
        cost: optional relative cost of a job; the longest are submitted first so that a long
            job does not start last while the other workers are idle.
        progress: progress(message, fraction); called once per finished job with fractions in
            [f0, f0 + df].
        label: message for a finished job's result.

    Returns the results in job order.
    """
    n = len(jobs)
    if n_workers <= 1 or n <= 1:
        out: list[R] = []
        for j in jobs:
            out.append(fn(j))
            progress(label(out[-1]), f0 + df * len(out) / max(n, 1))
        return out
    order = sorted(range(n), key=lambda i: -cost(jobs[i])) if cost is not None else list(range(n))
    done: dict[int, R] = {}
    with ProcessPoolExecutor(max_workers=min(n_workers, n)) as ex:
        futs = {ex.submit(fn, jobs[i]): i for i in order}
        for fu in as_completed(futs):
            r = fu.result()
            done[futs[fu]] = r
            progress(label(r), f0 + df * len(done) / n)
    return [done[i] for i in range(n)]


class ResidualProblem(Protocol):
    """What :class:`ResidualPool` evaluates: residuals (N,) of a parameter vector (p,)."""

    n_eval: int

    def residuals(self, theta: np.ndarray) -> Any: ...


_WORKER_PROBLEM: ResidualProblem | None = None


def _worker_init(problem: ResidualProblem) -> None:
    global _WORKER_PROBLEM
    _WORKER_PROBLEM = problem


def _worker_eval(theta: np.ndarray) -> np.ndarray:
    if _WORKER_PROBLEM is None:
        raise RuntimeError("residual worker used before its problem was sent")
    return np.asarray(_WORKER_PROBLEM.residuals(theta))


class ResidualPool:
    """Residual evaluations of one problem on worker processes (the problem is sent once).

    Use as a context manager; with ``n_workers <= 1`` evaluations run in this process.
    """

    def __init__(self, problem: ResidualProblem, n_workers: int) -> None:
        self.problem = problem
        self.n_workers = int(n_workers)
        self._ex: Executor | None = None

    def __enter__(self) -> ResidualPool:
        if self.n_workers > 1:
            self._ex = ProcessPoolExecutor(
                max_workers=self.n_workers, initializer=_worker_init, initargs=(self.problem,)
            )
        return self

    def __exit__(self, *_exc: object) -> None:
        if self._ex is not None:
            self._ex.shutdown()
            self._ex = None

    def map(self, thetas: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Residuals of each parameter vector, in order (counted in ``problem.n_eval``)."""
        if self._ex is None:
            return [np.asarray(self.problem.residuals(t)) for t in thetas]
        out = list(self._ex.map(_worker_eval, thetas))
        self.problem.n_eval += len(thetas)
        return out
