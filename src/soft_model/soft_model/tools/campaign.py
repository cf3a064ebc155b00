"""``soft-diagnose --campaign DIR``: diagnose every bag of a directory (a lab's recordings of one robot).

Each bag is one job of :func:`soft_model.sysid.executor.map_jobs` (local processes, or the Dask
cluster of ``--scheduler``): the job diagnoses that bag alone, as ``soft-diagnose BAG --model ...``
would (candidate ranking serial inside the job), and returns one summary row. The rows make one
table (console, ``--json``, and with ``--report DIR`` an ``index.html`` + ``campaign.csv`` +
``nrmse.png``). A bag that cannot be diagnosed (cut, unreadable, another robot) gets a row with its
one-line error; the others go on. On a cluster every worker must see the bag paths (a shared
file system).
"""

from __future__ import annotations

import csv
import html
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class CampaignJob:
    """One bag to diagnose with the campaign's settings (picklable)."""

    bag: str
    models: tuple[str, ...]
    rank: bool
    candidates: tuple[str, ...] | None
    f_s: float
    residual: bool = True


@dataclass(frozen=True)
class CampaignRow:
    """The summary of one bag: nrmse of the (first) model, tip RMS [mm], the best candidate effect.

    ``error`` is the one-line reason when the bag could not be diagnosed (then the figures are None).
    """

    bag: str
    nrmse: float | None
    tip_rms_mm: float | None
    failures: int | None
    best_effect: str | None
    best_reduction: float | None
    significant: bool | None
    elapsed_s: float
    error: str = ""


def find_bags(directory: str | Path) -> list[str]:
    """Bags of ``directory``: its sub-directories with a ``metadata.yaml`` or an ``.mcap``/``.db3``,
    and its loose ``.mcap``/``.db3`` files, sorted by name. ValueError if there is none."""
    d = Path(directory)
    if not d.is_dir():
        raise ValueError(f"--campaign {d}: not a directory")
    bags = [
        p for p in sorted(d.iterdir())
        if (p.is_dir() and ((p / "metadata.yaml").exists() or any(p.glob("*.mcap")) or any(p.glob("*.db3"))))
        or (p.is_file() and p.suffix in (".mcap", ".db3"))
    ]
    if not bags:
        raise ValueError(f"--campaign {d}: no bags (sub-directories with metadata.yaml or .mcap/.db3 files)")
    return [str(b) for b in bags]


def diagnose_bag(job: CampaignJob) -> CampaignRow:
    """Diagnose one bag (module-level: runs on a worker process or a Dask worker)."""
    from soft_model.bags import BagError
    from soft_model.tools.diagnose_cli import run

    t0 = time.perf_counter()
    try:
        res = run([job.bag], list(job.models), rank=job.rank,
                  candidates=list(job.candidates) if job.candidates else None, workers=1, f_s=job.f_s,
                  residual=job.residual)
    except (BagError, ValueError, OSError, KeyError) as exc:
        return CampaignRow(job.bag, None, None, None, None, None, None, time.perf_counter() - t0,
                           " ".join(str(exc).split())[:300])
    m = res["models"][0]
    met = m["json"]["metrics"]
    cands = m["candidates"] or []  # None without the ranking (--no-rank)
    best = next((c for c in cands if c.significant), None)
    top = best or (cands[0] if cands else None)
    return CampaignRow(
        bag=job.bag,
        nrmse=float(met["nrmse"]),
        tip_rms_mm=None if met["tip_rms_mm"] is None else float(met["tip_rms_mm"]),
        failures=len(m["json"]["failures"]),
        best_effect=None if top is None else str(top.effect),
        best_reduction=None if top is None else float(top.error_reduction),
        significant=None if top is None else bool(top.significant),
        elapsed_s=time.perf_counter() - t0,
    )


def run_campaign(
    directory: str | Path,
    models: Sequence[str],
    rank: bool = True,
    candidates: Sequence[str] | None = None,
    f_s: float = 100.0,
    workers: int = 2,
    progress: Any = None,
    residual: bool = True,
) -> list[CampaignRow]:
    """One row per bag of ``directory``, in name order (bags in parallel through the executor)."""
    from soft_model.sysid.executor import map_jobs

    for p in models:
        if not Path(p).exists():
            raise ValueError(f"{p}: no such model file")
    jobs = [CampaignJob(b, tuple(models), rank, tuple(candidates) if candidates else None, f_s, residual)
            for b in find_bags(directory)]
    kw: dict[str, Any] = {"label": lambda r: f"{Path(r.bag).name}: " + (r.error or f"nrmse {r.nrmse:.4f}")}
    if progress is not None:
        kw["progress"] = progress
    return map_jobs(diagnose_bag, jobs, workers, **kw)


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def table_text(rows: Sequence[CampaignRow]) -> str:
    """The summary as a Markdown table."""
    out = [
        "| bag | nrmse | tip RMS [mm] | failure windows | best candidate | error reduction | significant |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.error:
            out.append(f"| {Path(r.bag).name} | not diagnosed: {r.error} | | | | | |")
            continue
        red = None if r.best_reduction is None else 100.0 * r.best_reduction
        out.append(
            f"| {Path(r.bag).name} | {_fmt(r.nrmse, '.4f')} | {_fmt(r.tip_rms_mm, '.2f')} | "
            f"{_fmt(r.failures, 'd')} | {r.best_effect or '-'} | {_fmt(red, '.1f')} % | "
            f"{'yes' if r.significant else 'no'} |"
        )
    return "\n".join(out)


def write_campaign(rows: Sequence[CampaignRow], report: str | None, json_path: str | None) -> list[str]:
    """Write ``--json`` (rows) and ``--report DIR`` (index.html, campaign.csv, nrmse.png); returns paths."""
    written = []
    data = [asdict(r) for r in rows]
    if json_path:
        Path(json_path).write_text(json.dumps({"campaign": data}, indent=2), encoding="utf-8")
        written.append(json_path)
    if report:
        d = Path(report)
        d.mkdir(parents=True, exist_ok=True)
        with open(d / "campaign.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=list(data[0]) if data else ["bag"])
            w.writeheader()
            w.writerows(data)
        _plot(rows, d / "nrmse.png")
        cell = "<td>{}</td>".format
        body = "".join(
            "<tr>" + "".join(cell(html.escape("-" if v is None else str(v))) for v in r.values()) + "</tr>"
            for r in data
        )
        head = "".join(f"<th>{html.escape(k)}</th>" for k in (data[0] if data else {"bag": 0}))
        (d / "index.html").write_text(
            "<!doctype html><meta charset='utf-8'><title>soft-diagnose campaign</title>"
            f"<h1>Campaign: {len(rows)} bags</h1><img src='nrmse.png' alt='nrmse per bag'>"
            f"<table border='1' cellpadding='4'><tr>{head}</tr>{body}</table>",
            encoding="utf-8",
        )
        written.append(str(d / "index.html"))
    return written


def _plot(rows: Sequence[CampaignRow], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.nrmse is not None]
    fig, ax = plt.subplots(figsize=(max(4.0, 0.6 * len(ok) + 2), 3.2))
    ax.bar([Path(r.bag).name for r in ok], [r.nrmse for r in ok],
           color=["#d62728" if r.significant else "#1f77b4" for r in ok])
    ax.set_ylabel("nrmse of the model [-]")
    ax.set_title("per bag (red: a candidate effect is significant)")
    ax.tick_params(axis="x", rotation=60, labelsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
