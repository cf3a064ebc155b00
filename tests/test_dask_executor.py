"""The Dask backend of soft_model.sysid.executor: same results as local processes, a killed worker's
tasks rescheduled (a LocalCluster on this machine stands in for a cluster)."""

from __future__ import annotations

import os
import signal
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from soft_model.sysid import executor  # noqa: E402


@dataclass(frozen=True)
class Job:
    seed: int
    seconds: float


def work(job: Job) -> float:
    """A deterministic result of the job (singular values of a seeded matrix) after some time."""
    time.sleep(job.seconds)
    a = np.random.default_rng(job.seed).normal(size=(30, 30))
    return float(np.linalg.svd(a, compute_uv=False).sum())


class Quadratic:
    """Residuals r(theta) = A theta - b of a seeded linear problem (ResidualProblem)."""

    def __init__(self) -> None:
        rng = np.random.default_rng(3)
        self.a, self.b, self.n_eval = rng.normal(size=(50, 4)), rng.normal(size=50), 0

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        return self.a @ theta - self.b


@pytest.fixture(scope="module")
def cluster():
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers need not import tests/
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
    ) as c:
        executor.use_scheduler(c.scheduler_address)
        yield c
        executor.use_scheduler(None)


def test_dask_results_equal_local_and_survive_a_killed_worker(cluster) -> None:
    jobs = [Job(seed=i, seconds=0.2) for i in range(6)]
    expected = [work(j) for j in jobs]  # in this process, one by one
    killed: list[int] = []

    def progress(_msg: str, _frac: float) -> None:
        if not killed:  # after the first result: SIGKILL one worker process while tasks are queued on it
            proc = next(iter(cluster.workers.values())).process.process
            killed.append(proc.pid)
            os.kill(proc.pid, signal.SIGKILL)

    got = executor.map_jobs(work, jobs, n_workers=2, cost=lambda j: j.seed, progress=progress)
    assert killed, "no worker was killed"
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0], 0)  # it is gone
    assert got == expected  # same values, in job order


def test_residual_pool_on_dask_equals_local(cluster) -> None:
    thetas = [np.full(4, float(k)) for k in range(6)]
    local = [Quadratic().residuals(t) for t in thetas]
    problem = Quadratic()
    with executor.ResidualPool(problem, n_workers=2) as pool:
        got = pool.map(thetas)
    assert problem.n_eval == 6
    for a, b in zip(got, local, strict=True):
        np.testing.assert_array_equal(a, b)


def test_unreachable_scheduler_is_one_line() -> None:
    with pytest.raises(ValueError, match="no Dask scheduler reachable"):
        executor.use_scheduler("tcp://127.0.0.1:1", timeout=1.0)
    executor.use_scheduler(None)
