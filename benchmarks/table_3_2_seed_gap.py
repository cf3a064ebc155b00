"""Why the seed's Table 3.2 errors (2.2-19 % of L) are far above ours: what each candidate cause gives.

Candidates measured on the same arm, input and error (eq. 3.59, last period) as
``benchmarks/table_3_2.py``, with the seed's scheme (``rk2``) at three cells, against the magnus4
trapezoid at 1000 Hz (its own error is below 1e-4 % of L, see table_3_2.md):

* the plain cell (Newton to the default tolerance);
* a time misalignment of one cell step between cell and reference samples;
* the error over the whole run [0, T] instead of the last period (transient included);
* Newton capped at 1 or 2 iterations per step (the seed: "until ||e|| << 1", alpha^+ <= 1);
* loose Newton tolerances (1e-2, 1e-1 relative and absolute).

Usage: ``python benchmarks/table_3_2_seed_gap.py`` (writes benchmarks/results/table_3_2_seed_gap.json).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import table_3_2 as tb  # noqa: E402

from soft_model.core.dynamics import SpatialSettings  # noqa: E402
from soft_model.core.integrate import TimeSettings, simulate  # noqa: E402
from soft_model.tools.modelfile import load_model  # noqa: E402

T = 10.0
CELLS = ((24, 25), (60, 50), (180, 250))


def sim(ns: int, fs: float, scheme: str, t_out: np.ndarray | None = None, **kw):
    model = load_model(tb.MODEL, SpatialSettings(ns, scheme))
    t_u, U = tb.inputs(model.n_bellows, T)
    x0 = model.initial_state(np.zeros(model.nq), None, U[0])
    res = simulate(model, t_u, U, x0, tb.grid(fs, T) if t_out is None else t_out, TimeSettings(f_s=fs, **kw))
    return res, model


def main() -> int:
    load = [round(x, 2) for x in os.getloadavg()]
    ref, rm = sim(60, 1000, "magnus4")
    rtip = tb.tips(rm, ref.q)
    L = rm.description.total_length

    def err(res, m, shift: float = 0.0, t0: float = T - 1.0) -> float:
        sel = res.t >= t0 - 1e-9
        tip = tb.tips(m, res.q[sel])
        r = np.stack([np.interp(res.t[sel] + shift, ref.t, rtip[:, k]) for k in range(3)], 1)
        return float(np.mean(np.linalg.norm(tip - r, axis=1)) / L * 100.0)

    extent = np.ptp(rtip[ref.t >= T - 1.0], axis=0) * 1e3
    out: dict = {"command": "python benchmarks/table_3_2_seed_gap.py", "scheme": "rk2",
                 "reference": "magnus4 trapezoid N_s 60 at 1000 Hz", "tip_path_extent_mm": extent.tolist(),
                 "cells": [], "loadavg_start": load}
    print(f"tip path extent in the last period [mm]: {np.round(extent, 1)}")
    for ns, fs in CELLS:
        res, m = sim(ns, fs, "rk2")
        row = {"Ns": ns, "fs": fs, "seed_percent": tb.SEED[(ns, fs)][0], "plain": err(res, m),
               "shift_one_step": err(res, m, shift=-1.0 / fs), "whole_run": err(res, m, t0=0.0)}
        for mn in (1, 2):
            r2, m2 = sim(ns, fs, "rk2", max_newton=mn)
            row[f"max_newton_{mn}"] = err(r2, m2)
        for tol in (1e-2, 1e-1):
            r2, m2 = sim(ns, fs, "rk2", rtol=tol, atol=tol)
            row[f"newton_tol_{tol:g}"] = err(r2, m2)
        out["cells"].append(row)
        print(f"rk2 {ns}x{fs} Hz (seed {row['seed_percent']} %): "
              + ", ".join(f"{k} {v:.3g} %" for k, v in row.items() if k not in ("Ns", "fs", "seed_percent")),
              flush=True)
    out["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    path = ROOT / "benchmarks" / "results" / "table_3_2_seed_gap.json"
    path.write_text(json.dumps(out, indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
