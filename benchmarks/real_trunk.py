"""The documented identify -> diagnose -> add loop on the thesis's real one-link trunk recordings.

Data (never copied into the repo): ``<repo>/../shared/data/caasenbrood_trunk/``
``openloop_p123_first25s`` (forced run, 250 Hz, kappa_x, kappa_y from the IMU) and ``oscill_b17``
(free oscillation released from ~17 deg, 1 kHz, kappa_x only: the bending direction was not
recorded).

Exactly the commands of docs/tutorial.md ("Real data"), with their defaults, run through their
entry points (``main(argv)``, what the console scripts call):

  0. ``soft-identify FORCED OSC --hold-out 0.4 --out step0.yaml``: the baseline, fitted on the
     first 60 % of each recording, its error on the last 40 % of the forced run printed;
  k. ``soft-diagnose FORCED --model stepK.yaml --json diagK.json``: the candidates, fitted on the
     first 60 % of the forced run and scored on the rest; if one is significant,
     ``soft-identify FORCED OSC --hold-out 0.4 --model stepK.yaml --add TOP --out stepK+1.yaml``.

Writes benchmarks/results/real_trunk.json and real_trunk.md (or ``--out``).

    python benchmarks/real_trunk.py [--steps 4] [--quick]

``--quick`` (CI): two candidates (``--candidates sensor_bias,sensor_misalignment``), one step.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import time
from pathlib import Path
from typing import Any

import yaml

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "src" / "soft_model"))
DATA = (REPO / ".." / "shared" / "data" / "caasenbrood_trunk").resolve()
FORCED, OSC = DATA / "openloop_p123_first25s", DATA / "oscill_b17"

THESIS = {"hookean_curvature_rms": 1.79, "hyperelastic_curvature_rms": 0.21, "note": "full 40 s forced run"}


def _run(main: Any, argv: list[str], log: list[str]) -> str:
    """Run a command's entry point, keep and return its standard output; raise on a non-zero exit."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(argv)
    out = buf.getvalue()
    log.append("$ " + " ".join(a.replace(str(DATA), "$DATA") for a in argv) + "\n" + out)
    print(log[-1], flush=True)
    if code != 0:
        raise RuntimeError(f"exit {code}: {' '.join(argv)}")
    return out


REUSE = False
"""``--reuse``: a step whose model file (or diagnosis JSON) is already in ``--out`` is read, not rerun."""


def identify(out: Path, step: int, model: Path | None, add: str | None, log: list[str]) -> dict[str, Any]:
    """``soft-identify FORCED OSC --hold-out 0.4 [--model M --add E] --out stepN.yaml``; its figures."""
    from soft_model.tools.identify_cli import main

    path = out / f"real_trunk_step{step}.yaml"
    argv = [str(FORCED), str(OSC), "--hold-out", "0.4", "--quiet", "--out", str(path)]
    if model is not None:
        argv += ["--model", str(model), "--add", str(add)]
    t0 = time.perf_counter()
    if not (REUSE and path.exists()):
        _run(main, argv, log)
    fit = yaml.safe_load(path.read_text())["fit"]
    held = fit["heldout"][f"{FORCED.name}[test]"]
    return {
        "step": step,
        "command": "soft-identify " + " ".join(a.replace(str(DATA), "$DATA") for a in argv),
        "model": str(path),
        "effects": list(yaml.safe_load(path.read_text())["effects"]),
        "heldout_curvature_rms": held["curvature_rms"],
        "heldout_q_rms": held["q_rms"],
        "heldout_nrmse": held["nrmse"],
        "training_cost": fit["cost"],
        "parent_cost": fit.get("parent_cost"),
        "start": fit.get("start"),
        "starts_tried": fit.get("starts_tried"),
        "integrator": fit.get("integrator"),
        "warnings": fit["warnings"],
        "identify_s": round(time.perf_counter() - t0, 1) if not REUSE else fit.get("elapsed_s"),
    }


def diagnose(out: Path, step: int, model: Path, candidates: str | None, log: list[str]) -> dict[str, Any]:
    """``soft-diagnose FORCED --model stepN.yaml --json diagN.json``; its candidates."""
    from soft_model.tools.diagnose_cli import main

    js = out / f"real_trunk_diag{step}.json"
    argv = [str(FORCED), "--model", str(model), "--json", str(js), "--quiet"]
    if candidates:
        argv += ["--candidates", candidates]
    t0 = time.perf_counter()
    if not (REUSE and js.exists()):
        _run(main, argv, log)
    j = json.loads(js.read_text())
    return {
        "command": "soft-diagnose " + " ".join(a.replace(str(DATA), "$DATA") for a in argv),
        "findings": j.get("findings", [])[:6],
        "candidates": [
            {k: c.get(k) for k in ("effect", "error_reduction", "significant")}
            | {"verdict": (c.get("evidence") or {}).get("verdict")}
            for c in j["candidates"]
        ],
        "integrator": j.get("integrator"),
        "diagnose_s": round(time.perf_counter() - t0, 1),
    }


def write_results(out: Path, name: str, steps: list[dict[str, Any]], t_all: float) -> None:
    result = {
        "data": str(DATA),
        "thesis": THESIS,
        "steps": steps,
        "elapsed_s": round(time.perf_counter() - t_all, 1),
    }
    (out / f"{name}.json").write_text(json.dumps(result, indent=2, default=float))
    md = [
        "# Real trunk recordings: the documented identify -> diagnose -> add loop",
        "",
        "Data: `../shared/data/caasenbrood_trunk/` (forced run, first 25 s of 40; free oscillation 0.6 s). "
        "Every model is fitted on the first 60 % of both recordings (`--hold-out 0.4`); the error is the "
        "held-out last 40 % of the forced run, both curvature axes. Commands (`$DATA` = the data directory):",
        "",
        "| step | command | effects | held-out curvature RMS [1/m] | training cost | integrator [Hz] "
        "| top candidate |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in steps:
        top = next((c for c in s.get("diagnosis", {}).get("candidates", []) if c["significant"]), None)
        fs = (s.get("integrator") or {}).get("f_s")
        md.append(
            f"| {s['step']} | `{s['command']}` | {', '.join(s['effects'])} | "
            f"{s['heldout_curvature_rms']:.3f} | "
            f"{s['training_cost']:.4g} | {fs} | "
            + (
                f"{top['effect']} (-{100 * top['error_reduction']:.0f}%) |"
                if top
                else ("none significant |" if "diagnosis" in s else "not diagnosed |")
            )
        )
    md += [
        "",
        f"Thesis (full 40 s run): Hookean {THESIS['hookean_curvature_rms']} 1/m, hyper-elastic "
        f"{THESIS['hyperelastic_curvature_rms']} 1/m.",
        f"Total time {result['elapsed_s']} s (`python benchmarks/real_trunk.py`)"
        + (
            " reading steps already computed (`--reuse`); each fit's own time is its `fit.elapsed_s`."
            if REUSE
            else "."
        ),
        "",
    ]
    (out / f"{name}.md").write_text("\n".join(md))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=4, help="effects to add at most")
    ap.add_argument("--quick", action="store_true", help="CI: two candidates, one step")
    ap.add_argument("--out", default=str(HERE / "results"))
    ap.add_argument("--reuse", action="store_true", help="read the steps in --out instead of rerunning")
    args = ap.parse_args()
    global REUSE
    REUSE = args.reuse
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = "real_trunk_quick" if args.quick else "real_trunk"
    candidates = "sensor_bias,sensor_misalignment" if args.quick else None
    n_steps = 1 if args.quick else args.steps
    t_all = time.perf_counter()
    log: list[str] = []
    steps = [identify(out, 0, None, None, log)]
    for k in range(n_steps):
        steps[-1]["diagnosis"] = diagnose(out, k, Path(steps[-1]["model"]), candidates, log)
        write_results(out, name, steps, t_all)
        top = next((c for c in steps[-1]["diagnosis"]["candidates"] if c["significant"]), None)
        if top is None:
            break
        steps.append(identify(out, k + 1, Path(steps[-1]["model"]), top["effect"], log))
    write_results(out, name, steps, t_all)
    (out / f"{name}_log.txt").write_text("\n".join(log))
    print((out / f"{name}.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
