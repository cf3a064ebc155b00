"""The identify -> diagnose -> add an effect loop on the thesis's real one-link trunk recordings.

Data (never copied into the repo): ``<repo>/../shared/data/caasenbrood_trunk/``
``openloop_p123_first25s`` (forced run, 250 Hz, kappa_x, kappa_y from the IMU) and ``oscill_b17``
(free oscillation released from ~17 deg, 1 kHz, kappa_x only; its kappa_y column is a
placeholder 0 and is not used).

Steps:
  0. baseline (gravity, linear_elasticity, rayleigh_damping, pneumatic_actuation) identified on
     the forced run + the free oscillation (initial state of the oscillation estimated);
  1. diagnosis of the baseline: metrics, failures, findings, candidate ranking (candidates fitted
     on the first 60 % of the forced run + the oscillation, scored on the last 40 % of the run);
  2. greedily add the best significant candidate, refit on both recordings, diagnose again;
     repeat until no candidate is significant or ``--steps`` is reached.

Writes benchmarks/results/real_trunk.json, real_trunk.md and a report in
benchmarks/results/real_trunk_report/.

    python benchmarks/real_trunk.py [--steps 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "src" / "soft_model"))
DATA = (REPO / ".." / "shared" / "data" / "caasenbrood_trunk").resolve()

THESIS = {"hookean_curvature_rms": 1.79, "hyperelastic_curvature_rms": 0.21, "note": "full 40 s forced run"}


def load(quick: bool = False) -> tuple[list[Any], Any]:
    """(experiments [forced, oscillation], description). ``quick``: first 8 s of the forced run, 100 Hz."""
    from dataclasses import replace

    from soft_model.bags import read_experiment

    forced = read_experiment(DATA / "openloop_p123_first25s")
    osc = read_experiment(DATA / "oscill_b17")
    desc = forced.description
    ef = forced
    if quick:
        ef = ef.window(0.0, 8.0)
    # 250 Hz -> 125 Hz keeps the 7-8 Hz bending mode and halves the work
    step = 4 if quick else 2
    ef = ef.subsampled(step)
    q = osc.q.copy()
    q[:, 2] = np.nan  # kappa_y of the oscillation is not measured
    eo = replace(osc, q=q)
    return [ef, eo], desc


def curvature_rms(model: Any, exp: Any, f_s: float) -> dict[str, float]:
    """Curvature RMS errors [1/m] of an open-loop simulation of a forced run (thesis metric: both axes)."""
    from soft_model.sysid.metrics import compute_metrics
    from soft_model.sysid.simulation import signal_sets

    s = signal_sets(model, [exp], f_s=f_s)[0]
    m = compute_metrics([s])
    e = s.error()[:, 1:3]
    both = float(np.sqrt(np.nanmean(e**2)))
    return {
        "kappa_x": m["q_rms"].get("link1_curvature_x"),
        "kappa_y": m["q_rms"].get("link1_curvature_y"),
        "both": both,
        "nrmse": m["nrmse"],
    }


def oscillation_rms_deg(
    model: Any, exp: Any, x0: Any, length: float
) -> float:
    """RMS error of the bending angle [deg] on the free oscillation (from the fitted initial state)."""
    from soft_model.sysid.simulation import simulate_experiment

    q0, qd0 = (None, None) if x0 is None else (x0.q0, x0.qd0)
    y = simulate_experiment(model, exp, f_s=1000.0, q0=q0, qd0=qd0).y
    e = (exp.q[:, 1] - y[:, 1]) * length
    return float(math.degrees(np.sqrt(np.nanmean(e**2))))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=3, help="effects to add greedily")
    ap.add_argument(
        "--quick", action="store_true", help="reduced run (CI): 8 s of the forced run, 2 candidates"
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results"))
    args = ap.parse_args()

    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.core.model import build_model
    from soft_model.sysid.analysis import analyze
    from soft_model.sysid.experiment import Split, split_in_time
    from soft_model.sysid.fit import fit
    from soft_model.sysid.models import coarse_model, with_effect
    from soft_model.sysid.output_error import FitSettings
    from soft_model.sysid.ranking import RankSettings, rank_candidates
    from soft_model.sysid.simulation import signal_sets
    from soft_model.tools.diagnose_cli import ranking_info
    from soft_model.tools.modelfile import ModelFile, save_model_file

    t_all = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    exps, desc = load(args.quick)
    forced, osc = exps
    f_s = 125.0
    cands_all = ["sensor_bias", "sensor_misalignment"] if args.quick else None
    model = coarse_model(
        build_model(desc, {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE}), 6
    )
    settings = FitSettings(f_s=f_s, max_nfev=6 if args.quick else 10, n_workers=args.workers)
    steps: list[dict[str, Any]] = []
    ts = split_in_time([forced], 0.6)
    split = Split([ts.train[0], osc], [ts.test[0]], "first 60 % of the forced run + the oscillation")
    report_models = []
    def write_results() -> None:
        final = steps[-1]
        result = {
            "data": str(DATA),
            "quick": args.quick,
            "thesis": THESIS,
            "steps": steps,
            "elapsed_s": round(time.perf_counter() - t_all, 1),
        }
        name = "real_trunk_quick" if args.quick else "real_trunk"
        (out / f"{name}.json").write_text(json.dumps(result, indent=2, default=float))
        md = [
            "# Real trunk recordings: identify, diagnose, add effects",
            "",
            f"Data: `../shared/data/caasenbrood_trunk/` (forced run first {forced.duration:.0f} s, "
            "free oscillation "
            "0.6 s). Baseline identified on both; candidates fitted on the first 60 % of the forced run "
            "+ the "
            "oscillation and scored on the last 40 % of the forced run.",
            "",
            "| step | effects | curvature RMS both axes [1/m] | kappa_x | kappa_y | oscillation RMS [deg] "
            "| best candidate |",
            "|---|---|---|---|---|---|---|",
        ]
        for s in steps:
            best = next((c for c in s.get("candidates", []) if c["significant"]), None)
            md.append(
                f"| {s['step']} | {', '.join(s['effects'])} | {s['curvature_rms']['both']:.3f} | "
                f"{s['curvature_rms']['kappa_x']:.3f} | {s['curvature_rms']['kappa_y']:.3f} | "
                f"{s['oscillation_rms_deg']:.2f} | "
                + (f"{best['effect']} (-{100 * best['error_reduction']:.0f}%) |" if best else "- |")
            )
        md += [
            "",
            f"Thesis (full 40 s run): Hookean {THESIS['hookean_curvature_rms']} 1/m, hyper-elastic "
            f"{THESIS['hyperelastic_curvature_rms']} 1/m; free oscillation 0.19 deg (17 deg release).",
            f"Final model: {', '.join(final['effects'])}; "
            f"curvature RMS {final['curvature_rms']['both']:.3f} 1/m.",
            f"Total time {result['elapsed_s']} s.",
            "",
        ]
        (out / f"{name}.md").write_text("\n".join(md))
        print("\n".join(md))

    starts = [model]
    for step in range(args.steps + 1):
        t0 = time.perf_counter()
        # every start (after step 0: the candidate's fitted model, and the previous model with the
        # candidate's effect added at its fitted values), keep the lower training cost: the model
        # with the added effect nests the previous one, so its refit must not end above it
        fits = [fit(m, exps, settings) for m in starts]
        res = min(fits, key=lambda r: r.cost)
        model = res.model
        cr = curvature_rms(model, forced, f_s)
        osc_deg = oscillation_rms_deg(model, osc, res.x0[1], desc.links[0].length)
        sets = signal_sets(model, [forced], f_s=f_s)
        ana = analyze(sets)
        entry: dict[str, Any] = {
            "step": step,
            "effects": list(model.effects),
            "fit_s": round(time.perf_counter() - t0, 1),
            "curvature_rms": cr,
            "oscillation_rms_deg": osc_deg,
            "fit_warnings": res.warnings,
            "training_cost": float(res.cost),
            "training_cost_per_start": [float(r.cost) for r in fits],
            "params": {n: float(v) for n, v in zip(res.names, res.theta, strict=True)},
            "findings": ana["findings"][:6],
        }
        save_model_file(
            out / f"real_trunk_step{step}.yaml",
            ModelFile.from_model(model, res.fit_section(["openloop_p123_first25s", "oscill_b17"])),
        )
        if step == args.steps:
            steps.append(entry)
            report_models.append((f"step {step}", model, sets, ana, None, None))
            break
        t1 = time.perf_counter()
        ranking = rank_candidates(
            model,
            exps,
            cands_all,
            RankSettings(n_workers=args.workers, f_s=f_s, cand_nfev=4 if args.quick else 6),
            split=split,
        )
        cands, info = ranking.candidates, ranking_info(ranking)
        entry["ranking_s"] = round(time.perf_counter() - t1, 1)
        entry["candidates"] = [c.to_json(full=False) | {"verdict": c.evidence.get("verdict")} for c in cands]
        entry["heldout_nrmse_refit"] = info["baseline_nrmse_heldout"]
        steps.append(entry)
        report_models.append((f"step {step}", model, sets, ana, cands, info))
        write_results()
        best = next((c for c in cands if c.significant), None)
        print(
            f"step {step}: {', '.join(model.effects)}: curvature RMS {cr['both']:.3f} 1/m "
            f"(x {cr['kappa_x']:.3f}, y {cr['kappa_y']:.3f}), oscillation {osc_deg:.2f} deg; "
            f"best candidate {best.effect if best else None}",
            flush=True,
        )
        if best is None:
            break
        # continue from the candidate's fitted model (all its parameters, re-seeded ones included)
        # and from this step's model with the candidate added at its fitted values
        starts = [
            coarse_model(build_model(desc, best.params), 6),
            with_effect(model, best.effect, best.params[best.effect]),
        ]
    write_results()
    if not args.quick:
        from soft_model.tools.report import write_report

        models = []
        for label, m, sets, ana, cands, info in report_models:
            from soft_model.tools.diagnose_cli import model_json

            models.append(
                {
                    "name": label,
                    "path": label,
                    "sets": sets,
                    "analysis": ana,
                    "candidates": cands,
                    "rank_info": info,
                    "after": {},
                    "json": model_json(m, ana, cands, info, label),
                }
            )
        write_report(
            out / "real_trunk_report", {"models": models, "bags": [str(DATA / "openloop_p123_first25s")]}
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
