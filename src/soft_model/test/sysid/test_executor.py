"""sysid.executor: jobs in order on one or two processes; residual pools equal serial evaluation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soft_model.sysid.executor import ResidualPool, map_jobs


@dataclass(frozen=True)
class _Job:
    k: int


def _square(job: _Job) -> int:
    return job.k * job.k


class _Quadratic:
    def __init__(self) -> None:
        self.n_eval = 0

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        self.n_eval += 1
        return np.array([theta[0] ** 2, theta[0] * theta[1], 3.0])


def test_map_jobs_keeps_job_order_serial_and_parallel() -> None:
    jobs = [_Job(k) for k in range(5)]
    seen: list[float] = []
    serial = map_jobs(_square, jobs, 1, progress=lambda m, f: seen.append(f))
    # longest first (by cost) must not change the order of the results
    par = map_jobs(_square, jobs, 2, cost=lambda j: float(j.k))
    assert serial == par == [0, 1, 4, 9, 16]
    assert seen == sorted(seen) and seen[-1] == 1.0


def test_residual_pool_equals_serial_and_counts() -> None:
    thetas = [np.array([1.0, 2.0]), np.array([-2.0, 0.5])]
    expected = [np.array([1.0, 2.0, 3.0]), np.array([4.0, -1.0, 3.0])]
    for n in (1, 2):
        prob = _Quadratic()
        with ResidualPool(prob, n) as pool:
            out = pool.map(thetas)
        for a, b in zip(out, expected, strict=True):
            np.testing.assert_allclose(a, b)
        assert prob.n_eval == 2
