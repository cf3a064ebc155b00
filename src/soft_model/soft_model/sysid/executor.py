"""The one place through which parallel identification work runs.

Two kinds of work are parallel:

* **independent jobs** (a candidate fit, one start of a multi-start, one point of a start grid):
  typed, picklable job dataclasses mapped through a module-level function by :func:`map_jobs`,
  results in job order;
* **residual evaluations** of one output-error problem (the columns of a finite-difference
  Jacobian): :class:`ResidualPool` sends the problem once to each worker and then only the
  parameter vectors.

Both use local processes (``concurrent.futures.ProcessPoolExecutor``), or, after
:func:`use_scheduler` (``--scheduler ADDRESS`` of ``soft-identify`` / ``soft-diagnose``, CONTRACT
section 6), the workers of a running Dask distributed scheduler: jobs are submitted as Dask
futures (the costliest first, by priority), the residual problem is scattered once to every worker.
The functions and the jobs are the same, so the results are the same as a local run's. A worker
lost mid-run (killed, its machine gone) has its tasks rescheduled on the others by the scheduler
(Dask's ``allowed-failures``, 3 by default); a task that fails by itself raises here as locally.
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


_SCHEDULER: str | None = None
_CLIENT: Any = None
_TIMEOUT = 10.0


def use_scheduler(address: str | None, timeout: float = 10.0) -> None:
    """Run the parallel work of this process on the Dask scheduler at ``address`` (e.g.
    ``tcp://10.0.0.5:8786``); ``None``: local processes. Connects at once (ValueError, one line,
    if the scheduler cannot be reached within ``timeout`` s)."""
    global _SCHEDULER, _CLIENT, _TIMEOUT
    if _CLIENT is not None:
        _CLIENT.close()
    _SCHEDULER, _CLIENT, _TIMEOUT = address, None, float(timeout)
    if address:
        _client()


def _client() -> Any:
    """The Dask client of :func:`use_scheduler` (created on first use)."""
    global _CLIENT
    if _CLIENT is None:
        from distributed import Client

        try:
            _CLIENT = Client(_SCHEDULER, timeout=f"{_TIMEOUT}s")
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"--scheduler {_SCHEDULER}: no Dask scheduler reachable ({exc})") from None
    return _CLIENT


def scheduler() -> str | None:
    """The Dask scheduler address in use, or None (local processes)."""
    return _SCHEDULER


def default_workers() -> int:
    """Processes to use: min(2, CPUs), or the Dask cluster's worker threads (at least 2)."""
    if _SCHEDULER is not None:
        return max(2, sum(_client().nthreads().values()))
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
    if _SCHEDULER is not None and n > 1:
        return _map_dask(fn, jobs, cost, progress, label, f0, df)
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


def _map_dask(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    cost: Callable[[J], float] | None,
    progress: ProgressFn,
    label: Callable[[R], str],
    f0: float,
    df: float,
) -> list[R]:
    """:func:`map_jobs` on the Dask cluster: one future per job, results in job order."""
    from distributed import as_completed as dask_completed

    client = _client()
    n = len(jobs)
    prio = [cost(j) for j in jobs] if cost is not None else [0.0] * n
    futs = {
        client.submit(fn, j, pure=False, priority=float(pr)): i
        for i, (j, pr) in enumerate(zip(jobs, prio, strict=True))
    }
    done: dict[int, R] = {}
    for fu in dask_completed(list(futs)):
        r = fu.result()
        done[futs[fu]] = r
        progress(label(r), f0 + df * len(done) / n)
    return [done[i] for i in range(n)]


def _eval_problem(problem: ResidualProblem, theta: np.ndarray) -> np.ndarray:
    return np.asarray(problem.residuals(theta))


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
        self._scattered: Any = None
        if self.n_workers > 1 and _SCHEDULER is not None:
            self._scattered = _client().scatter(self.problem, broadcast=True)
        elif self.n_workers > 1:
            self._ex = ProcessPoolExecutor(
                max_workers=self.n_workers, initializer=_worker_init, initargs=(self.problem,)
            )
        return self

    def __exit__(self, *_exc: object) -> None:
        self._scattered = None
        if self._ex is not None:
            self._ex.shutdown()
            self._ex = None

    def map(self, thetas: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Residuals of each parameter vector, in order (counted in ``problem.n_eval``)."""
        if self._scattered is not None:
            client = _client()
            futs = [client.submit(_eval_problem, self._scattered, t, pure=False) for t in thetas]
            self.problem.n_eval += len(thetas)
            return [np.asarray(r) for r in client.gather(futs)]
        if self._ex is None:
            return [np.asarray(self.problem.residuals(t)) for t in thetas]
        out = list(self._ex.map(_worker_eval, thetas))
        self.problem.n_eval += len(thetas)
        return out
