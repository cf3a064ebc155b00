"""``soft-diagnose``: where and how a model fails on bags, and which physical effect it lacks.

    soft-diagnose BAG [BAG ...] --model MODEL.yaml [--model B.yaml ...] [--json OUT.json] [--report DIR]

Each model is simulated open loop on each bag as ``soft-sim`` does (driven by the measured
pressures, from the bag's first measured state) and compared with every measured signal:
q_rms per joint, tip RMS [mm] and [% of length], nrmse; failure windows; the regimes the error
grows with; error signatures in plain words. For the first model, every effect of the library
it lacks is a candidate: refitted on training data (leave-the-last-bag-out with several bags,
else a time split) and scored on the held-out data, with a significance verdict.

Then what is left (``residual``, sysid/residual.py): the measurement noise estimated from the data,
whether the remaining error of the best fitted model is indistinguishable from it (``explained``),
and the generalized-force terms that would lower the held-out error (``--no-residual`` skips it).

JSON (CONTRACT section 6): the first model's result at top level (``model_effects``,
``metrics``, ``failures``, ``candidates``, ``residual``, plus ``findings``, ``split``...); with several
``--model`` a ``models`` list holds every model's result in the same layout (the first one
included), so that ``models[i].metrics.nrmse`` can be compared.

Exit status 0 whenever the analysis ran (whatever it found); 2 with a one-line reason on
standard error when it could not (missing topic, unreadable bag, bad model file).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _die(msg: str, code: int = 2) -> int:
    print(f"soft-diagnose: {msg}".replace("\n", " "), file=sys.stderr)
    return code


def _clean(v: Any) -> Any:
    """JSON-safe: NaN/inf -> None, numpy -> Python."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    return v


def model_json(
    model: Any,
    analysis: dict[str, Any],
    cands: Sequence[Any] | None,
    rank_info: dict[str, Any] | None,
    name: str,
    residual: Any = None,
) -> dict[str, Any]:
    """The CONTRACT section 6 JSON of one model (plus documented extras)."""
    met = analysis["metrics"]
    out: dict[str, Any] = {
        "model": name,
        "model_effects": list(model.effects),
        "metrics": {
            "q_rms": met["q_rms"],
            "tip_rms_mm": met["tip_rms_mm"],
            "nrmse": met["nrmse"],
            "tip_rms_percent": met["tip_rms_percent"],
            "nrmse_per_joint": met["nrmse_per_joint"],
        },
        "failures": [
            {k: w[k] for k in ("t_start", "t_end", "signals", "note", "experiment")}
            for w in analysis["failures"]
        ],
        "candidates": [c.to_json() for c in (cands or [])],
        "findings": analysis["findings"],
        "regimes": [g.to_json() for g in analysis["regimes"]],
    }
    if residual is not None:
        out["residual"] = residual.to_json()
    if rank_info is not None:
        out["split"] = rank_info.get("split")
        if rank_info.get("error"):
            out["ranking_error"] = rank_info["error"]
        out["baseline_refit"] = {
            "nrmse_train": rank_info.get("baseline_nrmse_train"),
            "nrmse_heldout": rank_info.get("baseline_nrmse_heldout"),
        }
        out["ranking_elapsed_s"] = rank_info.get("elapsed_s")
        if rank_info.get("timing_s"):
            out["ranking_timing_s"] = rank_info["timing_s"]
        if rank_info.get("prefit_rate"):
            out["prefit_rate"] = rank_info["prefit_rate"]
    return _clean(out)


def ranking_info(ranking: Any) -> dict[str, Any]:
    """The ranking's figures as the JSON's and report's ``rank_info`` mapping."""
    return {
        "split": ranking.split,
        "baseline_nrmse_train": ranking.baseline_nrmse_train,
        "baseline_nrmse_heldout": ranking.baseline_nrmse_heldout,
        "baseline_params": ranking.baseline_params,
        "baseline_fit_warnings": ranking.baseline_fit_warnings,
        "elapsed_s": ranking.elapsed_s,
        "prefit_rate": ranking.prefit_rate,
        "timing_s": ranking.timing_s,
    }


def _best_fitted(desc: Any, model: Any, cands: Any, ranking: Any) -> Any:
    """The model whose residual is analysed: the best significant candidate as fitted on the training
    part, else the refitted baseline, else (no ranking) the model as given."""
    from soft_model.core.model import build_model
    from soft_model.sysid.models import coarse_model

    best = next((c for c in (cands or []) if c.significant and c.params), None)
    if best is not None:
        return coarse_model(build_model(desc, best.params), 6)
    if ranking is not None and getattr(ranking, "baseline_model", None) is not None:
        return ranking.baseline_model
    return model


def residual_block(model: Any, exps: Sequence[Any], f_s: float, progress: Any = None) -> Any:
    """``residual`` of CONTRACT section 6 for ``model`` on the bags (same split as the ranking);
    None with a warning on standard error when it cannot be computed."""
    from soft_model.sysid.experiment import split_train_test
    from soft_model.sysid.residual import ResidualSettings, analyze_residual

    split = split_train_test(exps)
    try:
        return analyze_residual(
            model, split.train, split.test, ResidualSettings(f_s=f_s), progress or (lambda m, f: None)
        )
    except (ValueError, np.linalg.LinAlgError, FloatingPointError, RuntimeError) as exc:
        print(f"soft-diagnose: warning: residual analysis failed: {exc}".replace("\n", " "), file=sys.stderr)
        return None


def run(
    bags: Sequence[str],
    model_paths: Sequence[str],
    rank: bool = True,
    candidates: Sequence[str] | None = None,
    workers: int = 2,
    f_s: float = 100.0,
    description: Any = None,
    progress: Any = None,
    after: bool = True,
    residual: bool = True,
) -> dict[str, Any]:
    """Run the whole diagnosis; returns {"json": ..., "models": [...], "bags": [...]} for the report.

    Raises ValueError (one line) when a bag or model file cannot be used.
    """
    from soft_model.core.model import build_model
    from soft_model.sysid.analysis import analyze
    from soft_model.sysid.models import coarse_model
    from soft_model.sysid.numerics import choose_rate
    from soft_model.sysid.ranking import RankSettings, rank_candidates
    from soft_model.sysid.simulation import signal_sets
    from soft_model.tools.identify_cli import load_experiments
    from soft_model.tools.modelfile import load_model_file

    mfs = []
    for p in model_paths:
        if not Path(p).exists():
            raise ValueError(f"{p}: no such model file")
        mfs.append(load_model_file(p))
    desc = description or mfs[0].description
    exps, desc = load_experiments(bags, desc)
    nq = desc.nq
    for e in exps:
        if e.q.shape[1] != nq:
            raise ValueError(f"{e.name}: /joint_states has {e.q.shape[1]} joints, the model {nq}")
    models_out = []
    for k, (p, mf) in enumerate(zip(model_paths, mfs, strict=True)):
        model = coarse_model(mf.build(), 6)
        # numerics below the noise before physics is blamed: the rate at which the model's own
        # discretisation error is a fraction of every signal's measurement noise
        rate = choose_rate(model, exps, f_s)
        sets = signal_sets(model, exps, f_s=rate.f_s)
        analysis = analyze(sets)
        cands, info, ranking = None, None, None
        after_sets: dict[str, Any] = {}
        if k == 0 and rank:
            try:
                ranking = rank_candidates(
                    model,
                    exps,
                    candidates,
                    RankSettings(n_workers=workers, f_s=rate.f_s),
                    progress=progress or (lambda m, f: None),
                )
                cands, info = ranking.candidates, ranking_info(ranking)
            except (ValueError, np.linalg.LinAlgError, RuntimeError, FloatingPointError) as exc:
                # the analysis ran; the ranking could not: say so in the JSON, keep exit 0
                cands, info = [], {"split": None, "error": f"candidate ranking failed: {exc}"}
            best = next((c for c in cands if c.significant), None)
            if after and best is not None and best.params:
                m_after = coarse_model(build_model(desc, best.params), 6)
                after_sets[f"+ {best.effect} (fitted on the training part)"] = signal_sets(
                    m_after, exps, f_s=rate.f_s
                )
        fitted = _best_fitted(desc, model, cands, ranking)
        res_block = None
        if residual:
            res_block = residual_block(fitted, exps, rate.f_s, progress)
        models_out.append(
            {
                "name": Path(p).name,
                "path": p,
                "sets": sets,
                "analysis": analysis,
                "candidates": cands,
                "rank_info": info,
                "after": after_sets,
                "residual": res_block,
                "rate": rate,
                "json": {
                    **model_json(model, analysis, cands, info, Path(p).name, res_block),
                    "integrator": rate.to_json(),
                },
            }
        )
    top = dict(models_out[0]["json"])
    if len(models_out) > 1:
        top["models"] = [m["json"] for m in models_out]
    top["bags"] = [str(b) for b in bags]
    return {"json": top, "models": models_out, "bags": list(bags)}


def print_summary(result: dict[str, Any]) -> None:
    """Human-readable summary on standard output."""
    for m in result["models"]:
        j = m["json"]
        met = j["metrics"]
        print(f"== {m['name']}: {', '.join(j['model_effects'])}")
        if m.get("rate") is not None:
            print(f"   {m['rate'].text()}")
        tip = (
            ""
            if met["tip_rms_mm"] is None
            else f", tip RMS {met['tip_rms_mm']:.2f} mm ({met['tip_rms_percent']:.2f}% of length)"
        )
        print(f"   nrmse {met['nrmse']:.4f}{tip}")
        print("   " + ", ".join(f"{k} RMS {v:.4g}" for k, v in met["q_rms"].items()))
        if j["failures"]:
            print("   where it fails:")
            for w in j["failures"]:
                print(
                    f"     {w['experiment']} {w['t_start']:.1f}-{w['t_end']:.1f} s "
                    f"[{', '.join(w['signals'])}]: {w['note']}"
                )
        else:
            print("   no failure window stands out")
        if j["findings"]:
            print("   how it fails:")
            for f in j["findings"][:8]:
                print(f"     - {f}")
        if m["candidates"]:
            print(f"   which effect is missing ({j.get('split')}):")
            for c in m["candidates"]:
                word = (
                    "SIGNIFICANT"
                    if c.significant
                    else c.verdict.upper()
                    if c.verdict in ("ambiguous", "absorbed")
                    else "not significant"
                )
                why = c.verdict_reason or c.evidence.get("verdict", "")
                print(f"     {c.effect:26s} {100 * c.error_reduction:6.1f}%  {word}   {why}")
                if c.verdict == "ambiguous":
                    print(
                        f"       ambiguous with {', '.join(c.ambiguous_with)}: the data cannot tell which; "
                        f"{c.separating_experiment or 'no separating experiment searched'}"
                    )
            best = next((c for c in m["candidates"] if c.significant), None)
            if best:
                print(
                    f"   -> add {best.effect}: soft-identify BAGS --model {m['path']} "
                    f"--add {best.effect} --out NEW.yaml"
                )
            else:
                print("   -> no candidate of the library lowers the held-out error significantly")
        if m.get("residual") is not None:
            print_residual(m["residual"], m["path"])
    if len(result["models"]) > 1:
        print(
            "== side by side (nrmse): "
            + ", ".join(f"{m['name']} {m['json']['metrics']['nrmse']:.4f}" for m in result["models"])
        )


def print_residual(res: Any, model_path: str) -> None:
    """The residual block in words: is what is left noise, and which term would lower it."""
    noise = ", ".join(f"{k} {v:.3g}" for k, v in res.noise_rms.items())
    print(f"   what is left (noise estimated from the data: {noise}):")
    for j in res.tests:
        flag = "STRUCTURE LEFT" if j.structured else "noise"
        print(
            f"     {j.joint:22s} residual RMS {j.residual_rms:.3g} = "
            f"{j.residual_rms / j.noise_rms:.2f}x the noise, Ljung-Box p={j.p_value:.2g}: {flag}"
        )
    if res.explained:
        print("   -> explained: the remaining error is indistinguishable from the measurement noise")
        return
    print("   -> not explained: structure is left; generalized-force terms that lower the held-out error:")
    for t in res.terms:
        print(f"     {100 * t.error_reduction:5.1f}%  {t.reading} (coefficient {t.coefficient:.3g})")
    if res.terms:
        print(
            f"   -> try: soft-identify BAGS --model {model_path} "
            f'--add-term "{res.terms[0].label}" --out NEW.yaml'
        )
    else:
        print("   -> no term of the vocabulary lowers the held-out error")


def _campaign(args: argparse.Namespace) -> int:
    """``--campaign DIR``: every bag of DIR diagnosed alone (soft_model.tools.campaign)."""
    from soft_model.sysid.executor import use_scheduler
    from soft_model.tools.campaign import run_campaign, table_text, write_campaign
    from soft_model.tools.identify_cli import _Bar

    bar = _Bar("soft-diagnose --campaign", args.quiet)
    try:
        use_scheduler(args.scheduler)
        cands = [c.strip() for c in args.candidates.split(",")] if args.candidates else None
        rows = run_campaign(args.campaign, args.model, rank=not args.no_rank, candidates=cands,
                            f_s=args.f_s, workers=args.workers, progress=bar, residual=not args.no_residual)
    except (ValueError, OSError) as exc:
        bar.close()
        return _die(str(exc))
    bar.close()
    print(table_text(rows))
    for path in write_campaign(rows, args.report, args.json):
        print(f"wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``soft-diagnose``."""
    ap = argparse.ArgumentParser(prog="soft-diagnose", description="Where and how a model fails on bags.")
    ap.add_argument("bags", nargs="*", help="contract bags")
    ap.add_argument("--campaign", metavar="DIR", help="diagnose every bag of DIR alone: one summary table")
    ap.add_argument("--model", action="append", required=True, help="model file (repeat to compare models)")
    ap.add_argument("--json", help="write the CONTRACT section 6 JSON here")
    ap.add_argument("--report", help="write an HTML report (index.html + PNGs) into this directory")
    ap.add_argument("--no-rank", action="store_true", help="skip the candidate ranking")
    ap.add_argument("--no-residual", action="store_true", help="skip the residual analysis")
    ap.add_argument("--candidates", help="comma-separated candidate effects (default: all the model lacks)")
    ap.add_argument("--workers", type=int, default=2, help="processes for the candidate fits (default 2)")
    ap.add_argument(
        "--f-s",
        type=float,
        default=100.0,
        help="lowest integrator rate [Hz] (default 100; raised until its error is below the noise)",
    )
    ap.add_argument("--description", help="robot description YAML when the bags have none")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="run the candidate fits on this Dask scheduler")
    args = ap.parse_args(argv)
    if args.campaign:
        return _campaign(args)
    if not args.bags:
        ap.error("give BAG ... or --campaign DIR")

    from soft_model.bags import BagError
    from soft_model.tools.identify_cli import _Bar
    from soft_model.tools.modelfile import load_description

    t0 = time.perf_counter()
    bar = _Bar("soft-diagnose", args.quiet or args.no_rank)
    try:
        from soft_model.sysid.executor import use_scheduler

        use_scheduler(args.scheduler)
        desc = load_description(args.description) if args.description else None
        cands = [c.strip() for c in args.candidates.split(",")] if args.candidates else None
        if cands:
            from soft_model.core.effects import REGISTRY

            for c in cands:
                if c not in REGISTRY:
                    raise ValueError(
                        f"--candidates: unknown effect {c!r}, expected some of {sorted(REGISTRY)}"
                    )
        result = run(
            args.bags,
            args.model,
            rank=not args.no_rank,
            candidates=cands,
            workers=args.workers,
            f_s=args.f_s,
            description=desc,
            progress=bar,
            residual=not args.no_residual,
        )
    except (BagError, ValueError, OSError, KeyError) as exc:
        bar.close()
        return _die(str(exc))
    bar.close()
    result["json"]["elapsed_s"] = round(time.perf_counter() - t0, 2)
    print_summary(result)
    if args.json:
        Path(args.json).write_text(json.dumps(result["json"], indent=2), encoding="utf-8")
        print(f"wrote {args.json}")
    if args.report:
        from soft_model.tools.report import write_report

        path = write_report(args.report, result)
        print(f"report: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
