"""``soft-sim``: simulate a model open loop, driven by a bag's measured pressures (CONTRACT sec. 6).

    soft-sim --model MODEL.yaml --bag BAG --out OUT_BAG [--q0 Q ...] [--f-s HZ] [--method M] [--n-s N]

The run starts at the first ``/joint_states`` time, from ``--q0`` (all joints, link by link, at rest)
or else from the bag's first measured state (joints not measured there: the static equilibrium under
the first pressures; measurement effects inverted; velocities if recorded, else 0). ``OUT_BAG`` gets
``/sim/joint_states`` (position and velocity of every joint) at the times of the bag's
``/joint_states``, stamped like them, plus ``/robot_description`` (the model's robot), the measured
``/joint_states`` and the driving ``/bellow<k>/pressure`` so the bag is self-contained. Bad input:
one line on standard error, exit status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.dynamics import SpatialSettings
from ..core.integrate import TimeSettings, simulate
from ..core.model import SoftModel, output_inverse
from ..core.statics import equilibrium
from .modelfile import load_model_file

PROG = "soft-sim"


class CliError(Exception):
    """A one-line user error."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Simulate a soft-manipulator model open loop, driven by "
        "the measured pressures of a contract bag; writes /sim/joint_states.",
    )
    p.add_argument("--model", required=True, help="model file (robot + effects, CONTRACT section 5)")
    p.add_argument("--bag", required=True, help="contract bag with /bellow<k>/pressure and /joint_states")
    p.add_argument("--out", required=True, help="output bag directory (must not exist)")
    p.add_argument(
        "--q0",
        nargs="+",
        type=float,
        default=None,
        metavar="Q",
        help="initial configuration, all joints link by link (eps [-], kx, ky [1/m]), at rest",
    )
    p.add_argument("--f-s", type=float, default=None, help="trapezoid step rate [Hz] (default 200)")
    p.add_argument(
        "--method",
        choices=("trapezoid", "reference"),
        default="trapezoid",
        help="integrator (reference: scipy DOP853 at rtol 1e-10, slow)",
    )
    p.add_argument("--n-s", type=int, default=None, help="spatial steps over the robot (default 60)")
    p.add_argument("--quiet", action="store_true", help="no summary line on standard output")
    return p


def initial_configuration(model: SoftModel, q_meas: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """True q0 (nq,) from a measured row (NaN where not measured): unmeasured joints from statics."""
    y = np.asarray(q_meas, dtype=float)
    missing = ~np.isfinite(y)
    fill = np.zeros(model.nq)
    if missing.any():
        eq = equilibrium(model, u0)
        if np.all(np.isfinite(eq.q)):
            fill = eq.q
    q = output_inverse(model, np.where(missing, 0.0, y))
    return np.where(missing, fill, q)


def run(argv: Sequence[str] | None = None) -> int:
    """Parse, simulate, write; returns the exit status (raises CliError / ValueError on bad input)."""
    args = _parser().parse_args(argv)
    from soft_model.bags import ContractBagWriter, read_experiment

    out = Path(args.out)
    if out.exists():
        raise CliError(f"--out: {out} exists, expected a new bag directory")
    mf = load_model_file(args.model)
    if args.n_s is not None and args.n_s < 1:
        raise CliError(f"--n-s: got {args.n_s}, expected an integer >= 1")
    spatial = SpatialSettings() if args.n_s is None else SpatialSettings(n_s=args.n_s)
    model = mf.build(spatial)
    desc = mf.description
    exp = read_experiment(args.bag, description=desc)
    if exp.pressures.shape[1] != desc.n_bellows:
        raise CliError(
            f"--bag: got {exp.pressures.shape[1]} pressure signals, expected {desc.n_bellows} "
            f"(bellows of the model's robot)"
        )
    if exp.t_q.size == 0:
        raise CliError(f"--bag: {args.bag} has no /joint_states messages, expected at least one")
    if exp.t_p.size == 0:
        raise CliError(f"--bag: {args.bag} has no pressure samples, expected /bellow<k>/pressure messages")
    t_out = np.asarray(exp.t_q, dtype=float)
    u0 = np.array([np.interp(t_out[0], exp.t_p, exp.pressures[:, k]) for k in range(desc.n_bellows)])
    nq = desc.nq
    if args.q0 is not None:
        if len(args.q0) != nq:
            raise CliError(f"--q0: got {len(args.q0)} values, expected {nq} (all joints, link by link)")
        q0 = np.array(args.q0, dtype=float)
        if not np.all(np.isfinite(q0)):
            raise CliError(f"--q0: got {args.q0}, expected finite numbers")
        qd0 = np.zeros(nq)
    else:
        q0 = initial_configuration(model, exp.q[0], u0)
        qd0 = np.zeros(nq)
        if exp.qd is not None and np.all(np.isfinite(exp.qd[0])):
            # measurement effects are affine in q: their linear part maps the rates
            qd0 = output_inverse(model, np.asarray(exp.qd[0], float)) - output_inverse(model, np.zeros(nq))
    f_s = 200.0 if args.f_s is None else float(args.f_s)
    if not (math.isfinite(f_s) and f_s > 0):
        raise CliError(f"--f-s: got {args.f_s}, expected a rate > 0 [Hz]")
    settings = TimeSettings(f_s=f_s, method=args.method)
    x0 = model.initial_state(q0, qd0, u0)
    wall = time.perf_counter()
    res = simulate(model, exp.t_p, exp.pressures, x0, t_out, settings)
    wall = time.perf_counter() - wall
    names = desc.joint_names()

    def ns(t: float) -> int:
        return int(exp.t0_ns + round(float(t) * 1e9))

    with ContractBagWriter(out) as bag:
        bag.write_description(desc, ns(min(t_out[0], exp.t_p[0])))
        for k, t in enumerate(exp.t_p):
            bag.write_pressures(ns(t), exp.pressures[k])
        qd_meas = exp.qd
        for k, t in enumerate(t_out):
            row = exp.q[k]
            if np.any(np.isfinite(row)):
                vel = None
                if qd_meas is not None and np.all(np.isfinite(qd_meas[k][np.isfinite(row)])):
                    vel = qd_meas[k]
                bag.write_joint_state(ns(t), names, row, vel, skip_nan=True)
            bag.write_joint_state(ns(t), names, res.q[k], res.qd[k], topic="/sim/joint_states")
    if not args.quiet:
        span = float(t_out[-1] - t_out[0])
        print(
            f"{PROG}: wrote {out} ({t_out.size} samples of /sim/joint_states, {span:.2f} s simulated in "
            f"{wall:.2f} s, {res.info.get('n_steps', 0)} steps)"
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: 0 on success, 2 with one line on stderr for bad input."""
    try:
        return run(argv)
    except SystemExit as exc:  # argparse: usage already printed
        return int(exc.code) if isinstance(exc.code, int) else 2
    except (CliError, ValueError, FloatingPointError, OSError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        print(f"{PROG}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
