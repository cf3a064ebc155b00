"""Benchmark: soft-diagnose on a 60 s bag at 100 Hz with every candidate of the library.

Generates a 60 s simulated bag (hidden effect: viscoelastic creep, the train programme
stretched to 60 s) in a temporary directory, fits the baseline to it (soft-identify), then times
the full diagnosis (simulation, analysis, ranking of all candidates on a time split) on 2 worker
processes. Writes benchmarks/results/diagnose.json and .md.

    python benchmarks/bench_diagnose.py [--effect viscoelastic_creep] [--duration 60]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src" / "soft_model"))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--effect", default="viscoelastic_creep")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()

    from soft_model.core.effects import REGISTRY
    from soft_model.tools import diagnose_cli, identify_cli
    from soft_model.tools.make_bags import simulate_truth, write_bag

    out = HERE / "results"
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / f"{args.effect}_60s"
        t0 = time.perf_counter()
        write_bag(bag, simulate_truth(args.effect, "train", args.duration, 100.0), args.effect, "train")
        t_gen = time.perf_counter() - t0
        model = Path(tmp) / "base.yaml"
        t0 = time.perf_counter()
        identify_cli.main([str(bag), "--out", str(model), "--quiet", "--workers", str(args.workers)])
        t_id = time.perf_counter() - t0
        load0 = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
        t0 = time.perf_counter()
        cpu0 = os.times()
        res = diagnose_cli.run([str(bag)], [str(model)], workers=args.workers)
        cpu1 = os.times()
        t_diag = time.perf_counter() - t0
        j = res["json"]
    n_cand = len(j["candidates"])
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    cpu_main = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
    cpu_children = (cpu1.children_user - cpu0.children_user) + (cpu1.children_system - cpu0.children_system)
    timing = j.get("ranking_timing_s") or {}
    cands = [
        {
            "effect": c["effect"],
            "error_reduction": c["error_reduction"],
            "significant": c["significant"],
            "stage": c.get("evidence", {}).get("stage"),
            "simulations": c.get("evidence", {}).get("simulations"),
            "elapsed_s": c.get("elapsed_s"),
        }
        for c in j["candidates"]
    ]
    result = {
        "bag": f"{args.duration:.0f} s at 100 Hz, hidden {args.effect}, simulated",
        "candidates": n_cand,
        "candidate_names": [c["effect"] for c in j["candidates"]],
        "generate_s": round(t_gen, 1),
        "identify_s": round(t_id, 1),
        "diagnose_s": round(t_diag, 1),
        "diagnose_cpu_s_main_process": round(cpu_main, 1),
        "diagnose_cpu_s_children": round(cpu_children, 1),
        "diagnose_cpu_s_total": round(cpu_main + cpu_children, 1),
        "ranking_timing_s": {k: round(float(v), 1) for k, v in timing.items()},
        "prefit_rate": j.get("prefit_rate"),
        "candidate_table": cands,
        "goal_s": 90.0,
        "met": t_diag <= 90.0,
        "integrator": j.get("integrator"),
        "top_candidate": j["candidates"][0]["effect"] if j["candidates"] else None,
        "top_significant": j["candidates"][0]["significant"] if j["candidates"] else None,
        "nrmse": j["metrics"]["nrmse"],
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, load average {load0[0]:.1f} at the start "
        f"of the diagnosis, {load[0]:.1f} at its end (1-min)",
        "load_average_start": [round(v, 2) for v in load0],
        "load_average_end": [round(v, 2) for v in load],
        "workers": args.workers,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    (out / "diagnose.json").write_text(json.dumps(result, indent=2))
    md = [
        "# soft-diagnose benchmark",
        "",
        f"Bag: {result['bag']}; {n_cand} candidates "
        f"({', '.join(result['candidate_names'])}); {args.workers} worker processes; {result['machine']}.",
        "",
        "| step | wall time [s] |",
        "|---|---|",
        f"| generate bag | {result['generate_s']} |",
        f"| soft-identify (baseline) | {result['identify_s']} |",
        f"| soft-diagnose (all candidates) | {result['diagnose_s']} |",
        *(f"| - {k.replace('_', ' ')} | {v} |" for k, v in result["ranking_timing_s"].items()),
        "",
        f"CPU of the diagnosis: {result['diagnose_cpu_s_total']} s "
        f"({result['diagnose_cpu_s_main_process']} s main process, "
        f"{result['diagnose_cpu_s_children']} s worker processes); on an idle machine the wall time "
        f"is about CPU / {args.workers} plus the serial parts, under load it grows with the load average.",
        "",
        "| candidate | error reduction | significant | fit | simulations | elapsed [s] |",
        "|---|---|---|---|---|---|",
        *(
            f"| {c['effect']} | {c['error_reduction']:.3f} | {c['significant']} | {c['stage']} | "
            f"{c['simulations']} | {c['elapsed_s']} |"
            for c in cands
        ),
        "",
        f"Goal: diagnose <= 90 s: {'met' if result['met'] else 'NOT met'}. Top candidate: "
        f"{result['top_candidate']} (significant: {result['top_significant']}).",
        f"Registry effects considered: {len(REGISTRY)}.",
        "",
        f"Candidate pre-fits integrated at: {result['prefit_rate']}.",
        f"Integrator (discretisation error below the noise): {(result['integrator'] or {}).get('f_s')} Hz, "
        f"error bound {(result['integrator'] or {}).get('error_bound')}.",
        "",
        "How the ranking saves time (soft_model/sysid/ranking.py, fit.py): the candidate-only pre-fits "
        "run the integrator at 50 Hz where that changes the baseline's training cost by at most 2 % "
        "(RankSettings.pre_f_s, pre_tol; training residuals and held-out scores at the full rate), "
        "the leader's two refinements use Broyden updates between finite-difference Jacobians "
        "(RankSettings.broyden = 2), and the pre-fits are scheduled longest first (a candidate without "
        "a compiled fast path, e.g. a user's effect, simulates many times slower).",
        "",
        "",
    ]
    (out / "diagnose.md").write_text("\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
