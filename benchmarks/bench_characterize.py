"""Benchmark: full characterization of the thesis robot (>= 40 load cases) through soft-characterize.

    nice python benchmarks/bench_characterize.py [--geometry config/geometry/trunk_thesis.yaml]

Runs the command-line path (``characterize_cli.main``) with a fresh cache, times it, records the
load average before and after, and writes benchmarks/results/characterize.{json,md}. Target: at
most 10 min on the 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--geometry", default=str(ROOT / "config" / "geometry" / "trunk_thesis.yaml"))
    args = ap.parse_args()
    from soft_model.tools.characterize_cli import main as cli

    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rc = cli(["--geometry", args.geometry, "--out", f"{tmp}/model.yaml", "--json", f"{tmp}/out.json",
                  "--report", str(out / "characterize_report"), "--cache", f"{tmp}/cache"])  # fmt: skip
        wall = time.perf_counter() - t0
        res = json.loads(Path(f"{tmp}/out.json").read_text()) if rc == 0 else {}
    load1 = os.getloadavg()
    n = sum(len(res.get(k, [])) for k in ("elongation", "bending", "heading"))
    summary = {
        "status": rc,
        "wall_s": wall,
        "load_cases": n,
        "loadavg_before": load0,
        "loadavg_after": load1,
        "alpha": res.get("alpha"),
        "asymmetry_gain": res.get("asymmetry_gain"),
        "fit": res.get("fit"),
    }
    (out / "characterize.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    (out / "characterize.md").write_text(
        f"# bench_characterize\n\n`nice python benchmarks/bench_characterize.py`\n\n"
        f"- status {rc}, {n} load cases, wall {wall:.0f} s (target <= 600 s)\n"
        f"- load average before {load0[0]:.1f}, after {load1[0]:.1f} (2 cores)\n"
        f"- alpha {res.get('alpha')}, asymmetry gain {res.get('asymmetry_gain')}\n",
        encoding="utf-8",
    )
    print(json.dumps(summary, indent=1))
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
