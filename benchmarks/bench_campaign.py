"""Benchmark: ``soft-diagnose --campaign`` scaling with the number of workers on this machine.

The campaign is the first ``--bags`` example bags of ``bags/`` (simulated, 30 s each) diagnosed with
``config/models/trunk_baseline.yaml`` (with the candidate ranking), as ``soft-diagnose --campaign DIR
--model ... --workers N`` runs it: local processes for N = 1, 2, and the same on a Dask
``LocalCluster`` of N worker processes through ``--scheduler`` (the cluster path). Wall time,
speed-up against one local worker, and whether every run gives the same table.

Usage: nice python benchmarks/bench_campaign.py [--bags 4] [--workers 1 2] [--out benchmarks/results]
Writes campaign.json and campaign.md.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MODEL = str(REPO / "config" / "models" / "trunk_baseline.yaml")


def campaign_dir(n: int) -> Path:
    """A directory linking the first n example bags."""
    d = Path(tempfile.mkdtemp(prefix="campaign_"))
    bags = sorted(p for p in (REPO / "bags").iterdir() if (p / "metadata.yaml").exists())[:n]
    for b in bags:
        os.symlink(b, d / b.name)
    return d


def timed(directory: Path, workers: int, scheduler: str | None, rank: bool = True) -> tuple[float, list]:
    from soft_model.sysid.executor import use_scheduler
    from soft_model.tools.campaign import run_campaign

    use_scheduler(scheduler)
    t0 = time.perf_counter()
    rows = run_campaign(directory, [MODEL], workers=workers, rank=rank, residual=rank)
    wall = time.perf_counter() - t0
    use_scheduler(None)
    return wall, [asdict(r) for r in rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", type=int, default=4)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results"))
    ap.add_argument("--no-rank", action="store_true", help="no candidate ranking / residual (the quick tier)")
    args = ap.parse_args()
    d = campaign_dir(args.bags)
    runs = []
    for n in args.workers:
        wall, rows = timed(d, n, None, not args.no_rank)
        runs.append({"backend": "local processes", "workers": n, "wall_s": wall, "rows": rows})
        print(f"local {n}: {wall:.1f} s", flush=True)
    from distributed import LocalCluster

    for n in args.workers:
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None) as c:
            wall, rows = timed(d, n, c.scheduler_address, not args.no_rank)
        runs.append({"backend": "dask LocalCluster", "workers": n, "wall_s": wall, "rows": rows})
        print(f"dask {n}: {wall:.1f} s", flush=True)
    base = runs[0]["wall_s"]

    def key(rows: list[dict]) -> list:
        return [(r["bag"], r["nrmse"], r["best_effect"], r["significant"], r["error"]) for r in rows]

    same = all(key(r["rows"]) == key(runs[0]["rows"]) for r in runs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "campaign.json").write_text(json.dumps({"bags": args.bags, "runs": runs, "same": same}, indent=1))
    lines = [
        "# soft-diagnose --campaign: scaling with workers",
        "",
        f"`nice python benchmarks/bench_campaign.py --bags {args.bags} --workers "
        f"{' '.join(map(str, args.workers))}{' --no-rank' if args.no_rank else ''}` "
        f"({args.bags} example bags, "
        f"{'no ranking' if args.no_rank else 'with the candidate ranking'}, "
        f"trunk baseline model; shared 2-core VM under other load). Same table in every run: {same}.",
        "",
        "| backend | workers | wall [s] | speed-up vs 1 local |",
        "|---|---|---|---|",
    ]
    for r in runs:
        lines.append(f"| {r['backend']} | {r['workers']} | {r['wall_s']:.1f} | {base / r['wall_s']:.2f} |")
    (out / "campaign.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'campaign.md'}")


if __name__ == "__main__":
    main()
