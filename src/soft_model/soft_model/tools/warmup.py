"""Compile the numba kernels once (``make setup`` runs this), so that later runs load them from cache.

numba caches compiled kernels next to the sources (``cache=True``). The first simulation on a fresh
machine compiles them, which takes about a minute of CPU; nodes started by tests or by a user in
the meantime would each compile on their own. This command pays that cost once, up front.

Usage: ``python -m soft_model.tools.warmup`` (prints the time it took).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[4]


def warm(models: list[Path]) -> float:
    """Run a few steps of every model on both integration paths, both Newton variants, stepwise
    and in one run, and both spatial schemes, plus kinematics, IK and statics; CPU s."""
    from soft_model.core import lie
    from soft_model.core.dynamics import SpatialSettings
    from soft_model.core.ik import inverse_kinematics
    from soft_model.core.integrate import TimeSettings, TrapezoidStepper, simulate
    from soft_model.core.kinematics import backbone, tip_position
    from soft_model.core.statics import equilibrium
    from soft_model.tools.modelfile import load_model

    t0 = time.process_time()
    for path in models:
        for scheme in ("magnus4", "rk2"):
            model = load_model(path, spatial=SpatialSettings(n_s=12, scheme=scheme))
            t_u = np.array([0.0, 0.05])
            U = np.full((2, model.n_bellows), 1.0e4)
            x0 = model.initial_state(np.zeros(model.description.nq), None, U[0])
            for fast in (None, False):
                simulate(model, t_u, U, x0, np.array([0.0, 0.05]), TimeSettings(f_s=100.0, fast=fast))
                # the nodes step one at a time (plant, model_monitor, the controller's model)
                for newton in ("relinearized", "frozen"):
                    st = TrapezoidStepper(model, TimeSettings(f_s=100.0, fast=fast, newton=newton))
                    st.reset(0.0, x0, U[0])
                    st.step(U[1])
                    st.step(U[1], 0.004)
        # what the estimator and the camera simulation call on the first frames
        q = np.tile([0.01, 5.0, -3.0], model.description.n_links)
        tip = tip_position(model.body, q)
        backbone(model.body, q, 20)
        inverse_kinematics(model.body, position=tip)
        equilibrium(model, U[0])
    # the Lie group helpers the nodes call directly (e.g. the plant's IMU orientation noise)
    w = np.array([0.1, -0.2, 0.3])
    xi = np.array([0.1, -0.2, 0.3, 0.01, 0.02, -0.03])
    g = lie.exp_se3(xi)
    lie.log_so3(lie.exp_so3(w))
    lie.log_se3(g)
    lie.vee3(lie.hat3(w))
    lie.vee6(lie.hat6(xi))
    lie.Ad(lie.inv_se3(g))
    lie.Ad_inv(g)
    lie.coad(xi)
    lie.ad(xi)
    return time.process_time() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="soft-warmup", description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", type=Path, help="model files (default: config/models/*.yaml)")
    args = ap.parse_args(argv)
    models = args.models or sorted((ROOT / "config" / "models").glob("*.yaml"))
    if not models:
        print("warmup: no model files found", file=sys.stderr)
        return 1
    cpu = warm(models)
    print(f"warmup: numba kernels compiled or loaded from cache in {cpu:.1f} s CPU ({len(models)} models)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
