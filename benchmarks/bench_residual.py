"""Benchmark: the residual analysis of soft-diagnose (sysid/residual.py).

1. Speed: the analysis on a 60 s bag at 100 Hz (simulated, creep hidden, the model without it, the
   time split soft-diagnose uses for one bag); the goal is at most 15 s added.
2. Every hidden-effect pair of bags/: ``explained`` with the true baseline (the effect missing:
   expected false) and with the true model (the effect added: expected true); the none pair too.
3. Effects in no library (tests/novel_effects.py): the baseline fitted on the train bag (as
   soft-identify does), then the terms: expected not explained and the law's term on top.
4. The report of soft-diagnose (creep pair, the model without and with creep) screenshotted by
   headless Chromium into benchmarks/results/report_screenshot.png (when chromium is installed).

Writes benchmarks/results/residual.json and .md.

    nice python benchmarks/bench_residual.py [--skip-novel] [--skip-library]
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "src" / "soft_model"))
sys.path.insert(0, str(REPO / "tests"))
RESULTS = HERE / "results"


def _model(desc, effects):  # type: ignore[no-untyped-def]
    from soft_model.core.model import build_model
    from soft_model.sysid.models import coarse_model

    return coarse_model(build_model(desc, effects), 6)


def speed(duration: float) -> dict:
    from soft_model.sysid.experiment import Experiment, split_train_test
    from soft_model.sysid.residual import analyze_residual
    from soft_model.tools.make_bags import BASELINE_PARAMS, sim_description, simulate_truth

    d = simulate_truth("viscoelastic_creep", "train", duration=duration)
    exp = Experiment("creep60", d["t"], d["U_meas"], d["t"], d["q_meas"])
    split = split_train_test([exp])
    model = _model(sim_description("viscoelastic_creep"), BASELINE_PARAMS)
    analyze_residual(model, split.train[:1], split.test[:1])  # warm-up (numba caches)
    t0 = time.perf_counter()
    res = analyze_residual(model, split.train, split.test)
    wall = time.perf_counter() - t0
    print(f"speed: {duration:.0f} s bag at 100 Hz: {wall:.1f} s ({res.timing_s}), explained {res.explained}")
    return {"duration_s": duration, "elapsed_s": wall, "timing_s": res.timing_s, "explained": res.explained}


def library() -> list[dict]:
    from soft_model.bags import read_experiment
    from soft_model.sysid.residual import analyze_residual
    from soft_model.tools.make_bags import BASELINE_PARAMS, HIDDEN, sim_description, true_effects

    rows = []
    for eff in ["none", *HIDDEN]:
        paths = [REPO / "bags" / f"{eff}_{k}" for k in ("train", "val")]
        if not all(p.exists() for p in paths):
            continue
        train, test = (read_experiment(p) for p in paths)
        desc = sim_description(eff)
        row = {"effect": eff}
        for label, effects in (("without", BASELINE_PARAMS), ("with", true_effects(eff))):
            if eff == "none" and label == "with":
                continue
            r = analyze_residual(_model(desc, effects), [train], [test])
            row[label] = r.explained
            row[f"{label}_max_ratio"] = max(j.residual_rms / j.noise_rms for j in r.tests)
            row[f"{label}_top"] = r.terms[0].label if r.terms else None
        ok = (row.get("without") is (eff == "none")) and row.get("with", True) is True
        row["as_expected"] = ok
        print(f"library {eff:24s} {row}")
        rows.append(row)
    return rows


def novel() -> list[dict]:
    from novel_effects import NOVEL, simulate_novel
    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.sysid.experiment import Experiment
    from soft_model.sysid.fit import fit
    from soft_model.sysid.output_error import FitSettings
    from soft_model.sysid.residual import analyze_residual
    from soft_model.tools.make_bags import sim_description

    rows = []
    desc = sim_description("none")
    for name in NOVEL:
        ex = []
        for kind in ("train", "val"):
            d = simulate_novel(name, kind, duration=30.0)
            ex.append(Experiment(f"{name}_{kind}", d["t"], d["U_meas"], d["t"], d["q_meas"]))
        start = _model(desc, {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE})
        base = fit(start, [ex[0]], FitSettings(n_workers=2)).model
        r = analyze_residual(base, [ex[0]], [ex[1]])
        terms = [(t.label, round(t.error_reduction, 4), t.coefficient) for t in r.terms]
        row = {"effect": name, "explained": r.explained, "terms": terms, "elapsed_s": r.elapsed_s}
        print(f"novel {name}: {row}")
        rows.append(row)
    return rows


def screenshot() -> str | None:
    import yaml

    from soft_model.tools.make_bags import BASELINE_PARAMS, sim_description, true_effects

    exe = shutil.which("chromium")
    if exe is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        robot = sim_description("viscoelastic_creep").to_dict()
        (d / "base.yaml").write_text(yaml.safe_dump({"robot": robot, "effects": BASELINE_PARAMS}))
        eff = true_effects("viscoelastic_creep")
        (d / "creep.yaml").write_text(yaml.safe_dump({"robot": robot, "effects": eff}))
        bags = [str(REPO / "bags" / f"viscoelastic_creep_{k}") for k in ("train", "val")]
        args = ["--model", str(d / "base.yaml"), "--model", str(d / "creep.yaml"), "--no-rank", "--quiet"]
        subprocess.run(
            [sys.executable, "-m", "soft_model.tools.diagnose_cli", *bags, *args, "--report", str(d / "rep")],
            check=True,
            capture_output=True,
        )
        out = RESULTS / "report_screenshot.png"
        flags = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
        ]
        subprocess.run(
            [
                exe,
                *flags,
                f"--user-data-dir={d / 'profile'}",
                "--window-size=1400,5200",
                "--virtual-time-budget=20000",
                f"--screenshot={out}",
                (d / "rep" / "index.html").as_uri(),
            ],
            check=True,
            capture_output=True,
            timeout=300,
        )
    print(f"wrote {out}")
    return str(out.relative_to(REPO))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--skip-novel", action="store_true")
    ap.add_argument("--skip-library", action="store_true")
    a = ap.parse_args()
    RESULTS.mkdir(exist_ok=True)
    out = {"machine": platform.platform(), "python": platform.python_version(), "speed": speed(a.duration)}
    if not a.skip_library:
        out["library"] = library()
    if not a.skip_novel:
        out["novel"] = novel()
    out["screenshot"] = screenshot()
    (RESULTS / "residual.json").write_text(json.dumps(out, indent=2, default=str))
    lines = [
        "# Residual analysis benchmark (benchmarks/bench_residual.py)",
        "",
        f"Speed: {out['speed']['duration_s']:.0f} s bag at 100 Hz: {out['speed']['elapsed_s']:.1f} s "
        f"(goal <= 15 s); phases {out['speed']['timing_s']}.",
        "",
    ]
    if "library" in out:
        lines += [
            "| bags | explained without the effect | with it | max residual/noise without, with |",
            "|---|---|---|---|",
        ]
        for r in out["library"]:
            lines.append(
                f"| {r['effect']} | {r['without']} | {r.get('with', '-')} | "
                f"{r['without_max_ratio']:.2f}, {r.get('with_max_ratio', float('nan')):.2f} |"
            )
    if "novel" in out:
        lines += ["", "| effect in no library | explained | terms (held-out reduction) |", "|---|---|---|"]
        for r in out["novel"]:
            terms = "; ".join(f"{t[0]} {100 * t[1]:.0f}%" for t in r["terms"][:3])
            lines.append(f"| {r['effect']} | {r['explained']} | {terms} |")
    (RESULTS / "residual.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
