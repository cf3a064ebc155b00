"""Seed eq. 3.70 keeps grad_q f_g in the Newton matrix: does ``TimeSettings.gravity_stiffness`` pay?

For the cases of ``bench_integrate.py`` (one link 60 s at 100 Hz; six links, Table 3.2 cells
(60, 50 Hz) and (24, 25 Hz)) on the compiled path and the default Newton (``relinearized``):
CPU s (best of ``--repeat``), Newton iterations per step and the largest state difference between
the two runs (both solve the same trapezoid to the Newton tolerance), with the gravity stiffness
off (the default) and on. Writes ``benchmarks/results/gravity_stiffness.json``. Usage::

    python benchmarks/bench_gravity_stiffness.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "soft_model"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_integrate import CASES, MODELS, arm_inputs, one_link_inputs  # noqa: E402

from soft_model.core.dynamics import SpatialSettings  # noqa: E402
from soft_model.core.integrate import TimeSettings, simulate  # noqa: E402
from soft_model.tools.modelfile import load_model  # noqa: E402


def run_case(name: str, repeat: int) -> dict:
    file, ns, fs, T = CASES[name]
    model = load_model(MODELS / file, SpatialSettings(ns))
    t_u, U = arm_inputs(model.n_bellows, T) if name.startswith("arm6") else one_link_inputs(T)
    x0 = model.initial_state(np.zeros(model.nq), None, U[0])
    t_out = np.linspace(0.0, T, int(round(T * fs)) + 1)
    out: dict = {"case": name, "Ns": ns, "fs": fs, "T_s": T}
    X = {}
    for kg in (False, True):
        st = TimeSettings(f_s=fs, fast=True, gravity_stiffness=kg)
        simulate(model, t_u, U, x0, t_out[:3], st)  # warm up
        runs = [simulate(model, t_u, U, x0, t_out, st) for _ in range(repeat)]
        best = min(r.info["cpu_s"] for r in runs)
        r = runs[0]
        X[kg] = r.x
        key = "on" if kg else "off"
        out[key] = {"cpu_s": best, "realtime_factor": T / best,
                    "newton_per_step": r.info["newton_iterations"] / max(r.info["n_steps"], 1),
                    "unconverged_steps": r.info["unconverged_steps"]}  # fmt: skip
        print(f"{name:28s} gravity_stiffness {key:3s}: {best:7.3f} s CPU, {T / best:6.1f}x real time, "
              f"{out[key]['newton_per_step']:.2f} Newton it/step", flush=True)  # fmt: skip
    out["cpu_ratio_on_over_off"] = out["on"]["cpu_s"] / out["off"]["cpu_s"]
    out["max_state_difference"] = float(np.max(np.abs(X[True] - X[False])))
    out["max_state_magnitude"] = float(np.max(np.abs(X[False])))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "gravity_stiffness.json")
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    cases = [run_case(c, a.repeat) for c in a.cases.split(",")]
    res = {"command": "python benchmarks/bench_gravity_stiffness.py " + " ".join(argv or sys.argv[1:]),
           "loadavg_start": load0, "loadavg_end": os.getloadavg(), "cases": cases}  # fmt: skip
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(res, indent=2))
    print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
