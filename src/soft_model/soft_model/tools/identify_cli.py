"""``soft-identify``: fit the parameters of every effect of a model to one or more bags.

    soft-identify BAG [BAG ...] [--model START.yaml] [--add EFFECT ...] [--add-term 'JOINT: TERM' ...]
                  --out MODEL.yaml

Without ``--model`` the start is the baseline (gravity, linear_elasticity, rayleigh_damping,
pneumatic_actuation) at the registry's start values for the bag's robot description (geometric
actuation gains). Each ``--add`` effect is added (seeded from the data where it can be: sensor
offsets from the mean error, misalignment from the best rotation). Each ``--add-term`` adds a
generalized-force term of the contract's vocabulary to the generic ``residual_force`` effect, its
coefficient started at the equation-error estimate, so that the error can be watched falling
before the physics is written (``soft-new-effect`` then makes a proper effect module of it). The
fit (equation error, then
output error, see ``soft_model.sysid.fit``) is written to MODEL.yaml with a ``fit:`` section:
figures of the fit per bag, parameter standard errors, strong correlations and warnings.

Exit status 0 on success; 2 with one line on standard error when a bag or model file cannot be used.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _die(msg: str, code: int = 2) -> int:
    print(f"soft-identify: {msg}".replace("\n", " "), file=sys.stderr)
    return code


def load_experiments(paths: Sequence[str], description: Any = None) -> tuple[list[Any], Any]:
    """Read bags into a list of ``sysid.Experiment`` and the robot description (first bag's or given).

    Raises ValueError (one line) for unreadable bags or missing topics.
    """
    from dataclasses import replace

    from soft_model.bags import BagError, read_experiment

    exps = []
    desc = description
    for p in paths:
        if not Path(p).exists():
            raise ValueError(f"{p}: no such bag")
        try:
            # the bag's own description first: a given one replaces it only where they differ
            data = read_experiment(p)
        except BagError as exc:
            if desc is None or "no robot description" not in str(exc):
                raise
            data = read_experiment(p, desc)
        if desc is None:
            desc = data.description
        elif data.description != desc:
            print(f"soft-identify: {p}: its /robot_description differs; using {desc.name!r}", file=sys.stderr)
            data = replace(data, description=desc)
        if desc is None:
            raise ValueError(f"{p}: no /robot_description in the bag; give --description")
        if data.q is None or not np.isfinite(np.asarray(data.q)).any():
            raise ValueError(f"{p}: /joint_states has no measured joint")
        exps.append(data)
    return exps, desc


def start_model(desc: Any, model_path: str | None) -> tuple[Any, Any]:
    """(SoftModel, ModelFile or None): the given model file, or the baseline at start values."""
    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.core.model import build_model
    from soft_model.tools.modelfile import load_model_file

    if model_path:
        mf = load_model_file(model_path)
        return mf.build(), mf
    return build_model(desc, {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE}), None


def effects_to_add(model: Any, names: Sequence[str]) -> list[str]:
    """The effects of ``names`` the model lacks (ValueError naming an unknown one)."""
    from soft_model.core.effects import REGISTRY
    from soft_model.sysid.models import model_effects

    out = []
    for n in names:
        if n not in REGISTRY:
            raise ValueError(f"--add {n}: unknown effect, expected one of {sorted(REGISTRY)}")
        if n not in model_effects(model) and n not in out:
            out.append(n)
    return out


def fixed_parameters(model: Any, fix: Sequence[str]) -> tuple[str, ...]:
    """Full names of the parameters held fixed: ``--fix`` entries (parameters or effects) plus
    ``viscoelastic_creep.a2`` (only K * a2 is identifiable, see docs/tutorial.md)."""
    fixed = list(fix)
    if "viscoelastic_creep" in model.effects:
        fixed.append("viscoelastic_creep.a2")
    names = tuple(
        n
        for n in model.theta_names()
        if any(n == f or n.startswith(f + ".") or n.startswith(f + "[") for f in fixed)
    )
    return names + tuple(f for f in fix if f in model.effects)


class _Bar:
    """tqdm progress bar over [0, 1], created at the first update (so that an input error is the
    only line on standard error); silent when quiet or tqdm is missing."""

    def __init__(self, desc: str, quiet: bool) -> None:
        self.desc = desc
        self.quiet = quiet
        self.bar: Any = None
        self.last = 0

    def __call__(self, msg: str, frac: float) -> None:
        if self.quiet:
            return
        if self.bar is None:
            try:
                from tqdm import tqdm
            except ImportError:
                self.quiet = True
                return
            self.bar = tqdm(
                total=1000,
                desc=self.desc,
                leave=True,
                file=sys.stderr,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed} {postfix}",
            )
        n = int(1000 * max(0.0, min(1.0, frac)))
        if n > self.last:
            self.bar.update(n - self.last)
            self.last = n
        self.bar.set_postfix_str(msg[:50], refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.update(1000 - self.last)
            self.bar.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``soft-identify``."""
    ap = argparse.ArgumentParser(prog="soft-identify", description="Fit a soft-robot model to bags.")
    ap.add_argument("bags", nargs="+", help="contract bags (directories or .mcap/.db3 files)")
    ap.add_argument("--model", help="start model file (default: the baseline at start values)")
    ap.add_argument("--add", action="append", default=[], metavar="EFFECT", help="effect to add (repeatable)")
    ap.add_argument(
        "--add-term",
        action="append",
        default=[],
        metavar="'JOINT: TERM'",
        help="generalized-force term of the residual_force effect, e.g. 'link1_curvature_x: qd*abs(qd)' "
        "(repeatable; the terms soft-diagnose lists under residual)",
    )
    ap.add_argument("--out", required=True, help="model file to write")
    ap.add_argument("--description", help="robot description YAML when the bags have none")
    ap.add_argument("--workers", type=int, default=None, help="processes for the Jacobian (default: 2)")
    ap.add_argument("--max-nfev", type=int, default=10, help="output-error iterations budget per parameter")
    ap.add_argument(
        "--f-s",
        type=float,
        default=100.0,
        help="lowest integrator rate [Hz] (default 100; raised until its error is below the noise)",
    )
    ap.add_argument("--fix", action="append", default=[], help="parameter or effect to hold fixed")
    ap.add_argument(
        "--hold-out",
        type=float,
        default=0.0,
        metavar="FRACTION",
        help="fit on the first 1 - FRACTION of each bag and report the error on the rest (default 0)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument(
        "--scheduler", metavar="ADDRESS", help="run the fits on this Dask scheduler (tcp://host:8786)"
    )
    args = ap.parse_args(argv)

    from soft_model.bags import BagError
    from soft_model.sysid.executor import default_workers, use_scheduler
    from soft_model.sysid.models import with_effect
    from soft_model.sysid.multistart import identify_below_noise
    from soft_model.sysid.output_error import FitSettings
    from soft_model.tools.modelfile import ModelFile, load_description, save_model_file

    t0 = time.perf_counter()
    try:
        use_scheduler(args.scheduler)
        desc = load_description(args.description) if args.description else None
        if args.model and desc is None:
            from soft_model.tools.modelfile import load_model_file

            desc = load_model_file(args.model).description
        exps, desc = load_experiments(args.bags, desc)
        if not 0.0 <= args.hold_out < 1.0:
            raise ValueError(f"--hold-out {args.hold_out}: expected a fraction in [0, 1)")
        held: list[Any] = []
        if args.hold_out > 0:
            from soft_model.sysid.experiment import split_in_time

            split = split_in_time(exps, 1.0 - args.hold_out)
            exps, held = split.train, split.test
        parent, _ = start_model(desc, args.model)
        added = effects_to_add(parent, args.add)
        typical: dict[str, float] = {}
        if args.add_term:
            from soft_model.sysid.residual import add_terms

            # the terms, seeded by equation error, are part of every start
            seeded = add_terms(parent, args.add_term, exps, args.f_s)
            parent, typical = seeded.model, seeded.typical
    except (BagError, ValueError, OSError) as exc:
        return _die(str(exc))
    model = parent
    for n in added:
        model = with_effect(model, n)
    workers = args.workers if args.workers is not None else default_workers()
    settings = FitSettings(
        f_s=args.f_s,
        max_nfev=args.max_nfev,
        fixed=fixed_parameters(model, args.fix),
        typical=tuple(typical.items()),
    )
    bar = _Bar("soft-identify", args.quiet)
    try:
        # several starts, at the rate whose discretisation error is below the noise
        rated = identify_below_noise(model, exps, settings, added, parent if added else None, workers, bar)
        ms, rate_fit = rated.fit, rated.rate
    except (ValueError, np.linalg.LinAlgError) as exc:
        bar.close()
        return _die(f"fit failed: {exc}")
    bar.close()
    res = ms.result
    fixed_names = settings.fixed
    section = res.fit_section([str(b) for b in args.bags])
    section.update(ms.fit_section())
    section["integrator"] = rate_fit.to_json()
    section["per_bag"] = _per_bag_figures(res.model, exps, rate_fit.f_s)
    if held:
        section["hold_out"] = args.hold_out
        section["heldout"] = _per_bag_figures(res.model, held, rate_fit.f_s)
    section["fixed"] = list(fixed_names)
    section["start_model"] = args.model or "baseline at start values"
    section["added"] = list(args.add) + [f"residual_force: {t}" for t in args.add_term]
    try:
        save_model_file(args.out, ModelFile.from_model(res.model, section))
    except (ValueError, OSError) as exc:
        return _die(f"{args.out}: {exc}")
    print(
        f"fitted {res.n_params} parameters of {', '.join(res.model.effects)} to {len(exps)} bag(s) "
        f"in {time.perf_counter() - t0:.1f} s ({res.n_sims} simulations)"
    )
    print(f"training nrmse {res.nrmse:.4f} (cost {res.cost_start:.4g} -> {res.cost:.4g})")
    print(f"  {rate_fit.text()}")
    if len(ms.tried) > 1 or ms.parent_cost is not None:
        for t in ms.tried:
            mark = "*" if t.label == ms.start else " "
            budget = ", stopped at its evaluation budget" if t.at_budget else ""
            print(f"  {mark} start '{t.label}': cost {t.cost:.4g}{budget}")
        if ms.parent_cost is not None:
            print(f"  parent's training cost {ms.parent_cost:.4g}")
    for n, v, s in zip(res.names, res.theta, res.stderr, strict=True):
        rel = f"+-{100 * s / abs(v):.1f}%" if v != 0 and np.isfinite(s) else ""
        print(f"  {n:42s} {v: .5g}  {rel}")
    for w in res.warnings:
        print(f"  warning: {w}")
    for what, figs in (("fitted", section["per_bag"]), ("held out", section.get("heldout", {}))):
        for b, f in figs.items():
            kappa = "" if f["curvature_rms"] is None else f", curvature RMS {f['curvature_rms']:.3f} 1/m"
            print(
                f"  {what} {b}: nrmse {f['nrmse']:.4f}{kappa}, "
                + ", ".join(f"{k} {v:.3g}" for k, v in f["q_rms"].items())
            )
    print(f"wrote {args.out}")
    return 0


def _per_bag_figures(model: Any, exps: Sequence[Any], f_s: float) -> dict[str, Any]:
    """q_rms / tip / nrmse of the fitted model on each bag (open loop, as soft-sim)."""
    from soft_model.sysid.metrics import compute_metrics
    from soft_model.sysid.simulation import signal_sets

    out = {}
    for e, s in zip(exps, signal_sets(model, exps, f_s=f_s), strict=True):
        m = compute_metrics([s])
        e_k = s.error()[:, [j for j, n in enumerate(s.names) if "curvature" in n]]
        kappa = float(np.sqrt(np.nanmean(e_k**2))) if np.isfinite(e_k).any() else None
        out[e.name] = {
            "nrmse": m["nrmse"],
            "q_rms": m["q_rms"],
            "curvature_rms": kappa,
            "tip_rms_mm": m["tip_rms_mm"],
        }
    return out


if __name__ == "__main__":
    sys.exit(main())
