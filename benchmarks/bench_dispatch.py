"""Why ``core/compiled/dispatch.py`` is generated source: numba's ways to call one of several kernels.

Two toy effect kernels (``F -= c P q``) called for 4 effects, three ways:

- ``static``: a switch on the effect code calling module-level ``@njit`` functions (what the
  generated ``dispatch.py`` does);
- ``first_class``: a tuple of kernels with one explicit signature passed as an argument and
  indexed by the code (numba's first-class functions, cacheable), called from Python each step;
- per call from Python (what ``TrapezoidStepper.step`` does once per step) and per iteration of
  a loop inside numba (what ``run_kernel`` does).

Prints microseconds; writes ``benchmarks/results/dispatch.json``. Usage::

    python benchmarks/bench_dispatch.py [--calls 2000]
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numba
import numpy as np
from numba import njit, types

ROOT = Path(__file__).resolve().parents[1]
SIG = types.void(types.float64[::1], types.float64[::1], types.float64[::1])


@njit(SIG)
def _damp(P, q, F):
    for a in range(q.size):
        F[a] -= P[a] * q[a]


@njit(SIG)
def _spring(P, q, F):
    for a in range(q.size):
        F[a] -= 2.0 * P[a] * q[a]


@njit
def _first_class(ks, codes, P, q, F, n):
    for _ in range(n):
        for j in range(codes.size):
            ks[codes[j]](P, q, F)


@njit
def _static(codes, P, q, F, n):
    for _ in range(n):
        for j in range(codes.size):
            if codes[j] == 0:
                _damp(P, q, F)
            else:
                _spring(P, q, F)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "dispatch.json")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")  # first-class functions are "experimental"
    ks = (_damp, _spring)
    codes = np.array([0, 1, 0, 1])
    P, q, F = np.ones(18), np.ones(18), np.zeros(18)
    _first_class(ks, codes, P, q, F, 1)
    _static(codes, P, q, F, 1)
    out: dict = {"numba": numba.__version__, "load_avg": os.getloadavg()}
    for name, fn, pre in (("first_class", _first_class, (ks,)), ("static", _static, ())):
        t0 = time.perf_counter()
        for _ in range(a.calls):
            fn(*pre, codes, P, q, F, 1)
        per_call = (time.perf_counter() - t0) / a.calls * 1e6
        t0 = time.perf_counter()
        fn(*pre, codes, P, q, F, 100000)
        inner = (time.perf_counter() - t0) / 100000 * 1e6
        out[name] = {"per_call_from_python_us": per_call, "per_inner_iteration_us": inner}
        print(f"{name:12s} per call from Python {per_call:8.1f} us, per iteration in numba {inner:6.3f} us")
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(out, indent=2))
    print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
