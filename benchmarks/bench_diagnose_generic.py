"""Benchmark: does the documented loop name the hidden effect on the generic programme?

For every library effect (CONTRACT effects + coulomb_friction) and nothing hidden, over seeds
(each seed draws the programme's segments and levels, the true baseline and the hidden effect's
parameters, see ``soft-make-bags --programme generic``), it runs exactly what the README tells a
user to type, with the commands' defaults:

    soft-make-bags --out DIR --programme generic --seed N --effect HIDDEN
    soft-identify DIR/HIDDEN_train --out base.yaml
    soft-diagnose DIR/HIDDEN_train DIR/HIDDEN_val --model base.yaml --json diag.json
    soft-identify DIR/HIDDEN_train --model base.yaml --add TOP --out top.yaml      (if one is named)
    soft-diagnose DIR/HIDDEN_val --model base.yaml --model top.yaml --no-rank      (its error fall)

and, as the reference of what the data can show, the hidden effect's own full refit
(``soft-identify --add HIDDEN``) and its held-out error fall. Writes
benchmarks/results/diagnose_generic{,_quick}.{json,md}: the confusion table (hidden x named),
hit rate, false-discovery rate, the error falls and per case whether the own refit lowers the
held-out nrmse by >= 30 %. Goals (issue 11): each effect found in >= 90 % of the seeds where its
own refit lowers the held-out error by >= 30 %; a significant candidate that was not hidden in
<= 5 % of all cases.

    nice python benchmarks/bench_diagnose_generic.py --quick     # 1 seed per effect, 2 with nothing
    nice python benchmarks/bench_diagnose_generic.py             # 5 per effect, 10 with nothing
    nice python benchmarks/bench_diagnose_generic.py --effect tip_payload --seeds 3 4 --resume

Cases run one after the other (each command uses the machine's 2 cores through its own
``--workers`` default); ``--resume`` keeps the cases already in the results file.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src" / "soft_model"))

OWN_FALL_GOAL = 0.30
"""A case counts for the hit-rate goal when the hidden effect's own refit lowers the held-out
nrmse by at least this fraction (the data can show the effect)."""


@dataclass
class Case:
    """Outcome of one (hidden, seed) case; error falls are fractions of the baseline's val nrmse."""

    hidden: str
    seed: int
    truth: dict[str, Any]
    named: str  # the top significant candidate, "ambiguous: a|b", or "nothing"
    significant: list[str]
    verdicts: dict[str, str]
    ranking: list[list[Any]]  # [effect, error_reduction, verdict] best first
    base_val_nrmse: float
    top_val_nrmse: float | None
    own_val_nrmse: float | None
    own_fall: float | None
    top_fall: float | None
    elapsed_s: float
    notes: list[str] = field(default_factory=list)

    @property
    def showable(self) -> bool:
        return self.own_fall is not None and self.own_fall >= OWN_FALL_GOAL


def _quiet(fn: Any, argv: Sequence[str]) -> tuple[int, str]:
    """Run a console script's ``main(argv)``; returns (exit status, standard output)."""
    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        rc = fn(list(argv))
    if rc != 0:
        raise RuntimeError(f"{' '.join(argv)}: exit {rc}: {err.getvalue().strip()[-300:]}")
    return rc, buf.getvalue()


def _val_nrmse(diag: Any, val: Path, models: Sequence[Path]) -> list[float]:
    """soft-diagnose VAL --model A --model B --no-rank: each model's nrmse on the validation bag."""
    with tempfile.NamedTemporaryFile(suffix=".json") as f:
        argv = [str(val)] + [a for m in models for a in ("--model", str(m))]
        _quiet(diag.main, [*argv, "--no-rank", "--quiet", "--json", f.name])
        j = json.loads(Path(f.name).read_text())
    return [float(m["metrics"]["nrmse"]) for m in j.get("models", [j])]


def _named(cands: Sequence[dict[str, Any]]) -> str:
    """What the diagnosis names: the first significant candidate, an ambiguity, or nothing."""
    for c in cands:
        if c.get("significant"):
            return str(c["effect"])
        if c.get("verdict") == "ambiguous":
            return "ambiguous: " + "|".join([c["effect"], *c.get("ambiguous_with", [])])
    return "nothing"


def run_case(hidden: str, seed: int, tmp: Path) -> Case:
    """The documented loop on the generic bags of (``hidden``, ``seed``)."""
    from soft_model.tools import diagnose_cli as diag
    from soft_model.tools import identify_cli as ident
    from soft_model.tools import make_bags as mb

    t0 = time.perf_counter()
    d = tmp / f"{hidden}_{seed}"
    _quiet(mb.main, ["--out", str(d), "--programme", "generic", "--seed", str(seed), "--effect", hidden])
    train, val = d / f"{hidden}_train", d / f"{hidden}_val"
    base, top, own, dj = d / "base.yaml", d / "top.yaml", d / "own.yaml", d / "diag.json"
    _quiet(ident.main, [str(train), "--out", str(base), "--quiet"])
    _quiet(diag.main, [str(train), str(val), "--model", str(base), "--json", str(dj), "--quiet"])
    cands = json.loads(dj.read_text()).get("candidates", [])
    named = _named(cands)
    sig = [c["effect"] for c in cands if c.get("significant")]
    notes: list[str] = []
    base_nr = _val_nrmse(diag, val, [base])[0]
    top_nr = own_nr = None
    if sig:
        _quiet(ident.main, [str(train), "--model", str(base), "--add", sig[0], "--out", str(top), "--quiet"])
        top_nr = _val_nrmse(diag, val, [base, top])[1]
    if hidden != "none":
        if sig and sig[0] == hidden:
            own_nr = top_nr
        else:
            _quiet(
                ident.main, [str(train), "--model", str(base), "--add", hidden, "--out", str(own), "--quiet"]
            )
            own_nr = _val_nrmse(diag, val, [base, own])[1]
    truth = mb.draw_truth(hidden, seed).get(hidden, {})
    return Case(
        hidden,
        seed,
        truth,
        named,
        sig,
        {c["effect"]: str(c.get("verdict", "significant" if c.get("significant") else "-")) for c in cands},
        [[c["effect"], round(float(c["error_reduction"]), 4), c.get("verdict")] for c in cands],
        base_nr,
        top_nr,
        own_nr,
        None if own_nr is None else 1.0 - own_nr / base_nr,
        None if top_nr is None else 1.0 - top_nr / base_nr,
        time.perf_counter() - t0,
        notes,
    )


def summarize(cases: Sequence[Case]) -> dict[str, Any]:
    """Confusion table, hit rates (all and where the own refit shows the effect), false discoveries."""
    hidden = sorted({c.hidden for c in cases}, key=lambda h: (h != "none", h))
    named = sorted({c.named for c in cases}, key=lambda n: (n == "nothing", n))
    conf = {h: {n: sum(1 for c in cases if c.hidden == h and c.named == n) for n in named} for h in hidden}
    per: dict[str, Any] = {}
    for h in hidden:
        cs = [c for c in cases if c.hidden == h]
        show = [c for c in cs if c.showable]
        per[h] = {
            "cases": len(cs),
            "named_right": sum(c.named == h for c in cs),
            "showable": len(show),
            "found_where_showable": sum(c.named == h for c in show),
            "hit_rate_showable": (sum(c.named == h for c in show) / len(show)) if show else None,
            "false_discoveries": sum(any(s != h for s in c.significant) for c in cs),
        }
    n_fd = sum(any(s != c.hidden for s in c.significant) for c in cases)
    effects = [h for h in hidden if h != "none"]
    rates = [per[h]["hit_rate_showable"] for h in effects if per[h]["hit_rate_showable"] is not None]
    return {
        "confusion": conf,
        "per_effect": per,
        "cases": len(cases),
        "false_discovery_cases": n_fd,
        "false_discovery_rate": n_fd / len(cases) if cases else None,
        "min_hit_rate_showable": min(rates) if rates else None,
        "goal_hit_rate_met": bool(rates) and min(rates) >= 0.9,
        "goal_false_discovery_met": bool(cases) and n_fd / len(cases) <= 0.05,
    }


def _fmt(x: float | None, pct: bool = True) -> str:
    return "-" if x is None else (f"{100 * x:+.0f} %" if pct else f"{x:.4f}")


def write_markdown(path: Path, cases: Sequence[Case], summ: dict[str, Any], cmd: str) -> None:
    """The results as a markdown page (confusion table, goals, per case)."""
    conf = summ["confusion"]
    named = list(next(iter(conf.values())).keys()) if conf else []
    lines = [
        "# Diagnosis on the generic programme (simulated, hidden effects drawn from seeds)",
        "",
        f"`{cmd}` ({len(cases)} cases; machine load {os.getloadavg()[0]:.1f} at the end)",
        "",
        "Rows: hidden effect; columns: what the documented loop names (first significant candidate,",
        "an ambiguity, or nothing).",
        "",
        "| hidden \\ named | " + " | ".join(named) + " |",
        "|---|" + "---|" * len(named),
    ]
    for h, row in conf.items():
        lines.append(f"| {h} | " + " | ".join(str(row[n]) if row[n] else "." for n in named) + " |")
    lines += [
        "",
        "| hidden | cases | named right | own refit -30 % or better | found there | false discoveries |",
        "|---|---|---|---|---|---|",
    ]
    for h, p in summ["per_effect"].items():
        lines.append(
            f"| {h} | {p['cases']} | {p['named_right']} | {p['showable']} | {p['found_where_showable']} "
            f"| {p['false_discoveries']} |"
        )
    fdr = summ["false_discovery_rate"]
    lines += [
        "",
        f"- false discoveries (a significant candidate that was not hidden): {summ['false_discovery_cases']} "
        f"of {summ['cases']} cases ({_fmt(fdr).lstrip('+')}); goal <= 5 %: "
        f"{'met' if summ['goal_false_discovery_met'] else 'NOT met'}",
        f"- lowest hit rate where the own refit shows the effect: {_fmt(summ['min_hit_rate_showable'])}"
        f"; goal >= 90 %: {'met' if summ['goal_hit_rate_met'] else 'NOT met'}",
        "",
        "| hidden | seed | named | val nrmse base | + named | + own (fall) | ranking (fall, verdict) |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        rk = "; ".join(f"{e} {100 * r:+.0f}% {v or ''}".strip() for e, r, v in c.ranking[:4])
        lines.append(
            f"| {c.hidden} | {c.seed} | {c.named} | {c.base_val_nrmse:.4f} | {_fmt(c.top_val_nrmse, False)} "
            f"| {_fmt(c.own_val_nrmse, False)} ({_fmt(None if c.own_fall is None else -c.own_fall)}) | {rk} |"
        )
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> int:
    from soft_model.tools.make_bags import HIDDEN

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="1 seed per effect and 2 with nothing hidden")
    ap.add_argument("--effect", action="append", default=None, help="only these hidden effects (repeatable)")
    ap.add_argument("--seeds", type=int, nargs="*", default=None, help="these seeds (default 0-4, none 0-9)")
    ap.add_argument(
        "--resume",
        action="append",
        nargs="?",
        const="",
        default=None,
        metavar="JSON",
        help="keep the cases already in the results file (or in these results files: merge runs)",
    )
    ap.add_argument("--out", default=None, help="results stem (default benchmarks/results/diagnose_generic)")
    args = ap.parse_args(argv)
    effects = args.effect or ["none", *HIDDEN]
    n_eff, n_none = (1, 2) if args.quick else (5, 10)
    todo = [
        (h, s)
        for h in effects
        for s in (args.seeds if args.seeds is not None else range(n_none if h == "none" else n_eff))
    ]
    stem = (
        Path(args.out)
        if args.out
        else HERE / "results" / ("diagnose_generic" + ("_quick" if args.quick else ""))
    )
    stem.parent.mkdir(parents=True, exist_ok=True)
    done: list[Case] = []
    for src in args.resume or []:
        path = Path(src) if src else stem.with_suffix(".json")
        if path.exists():
            done += [Case(**d) for d in json.loads(path.read_text())["cases"]]
    have = {(c.hidden, c.seed) for c in done}
    todo = [x for x in todo if x not in have]
    cmd = "nice python benchmarks/bench_diagnose_generic.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in requirements.txt
        tqdm = None
    bar = tqdm(total=len(todo), desc="cases", file=sys.stderr) if tqdm else None
    with tempfile.TemporaryDirectory() as tmp:
        for h, s in todo:
            try:
                c = run_case(h, s, Path(tmp))
            except Exception as exc:  # noqa: BLE001 - a failed case is recorded, the others run
                c = Case(
                    h, s, {}, "failed", [], {}, [], float("nan"), None, None, None, None, 0.0, [str(exc)]
                )
            done.append(c)
            summ = summarize(done)
            stem.with_suffix(".json").write_text(
                json.dumps({"command": cmd, "summary": summ, "cases": [asdict(x) for x in done]}, indent=1)
            )
            write_markdown(stem.with_suffix(".md"), done, summ, cmd)
            if bar:
                bar.update(1)
                bar.set_postfix_str(f"{h} {s}: {c.named} ({c.elapsed_s:.0f} s)")
            else:
                print(f"{h} seed {s}: named {c.named} ({c.elapsed_s:.0f} s)", flush=True)
    if bar:
        bar.close()
    summ = summarize(done)
    stem.with_suffix(".json").write_text(
        json.dumps({"command": cmd, "summary": summ, "cases": [asdict(x) for x in done]}, indent=1)
    )
    write_markdown(stem.with_suffix(".md"), done, summ, cmd)
    print(json.dumps({k: v for k, v in summ.items() if k != "per_effect"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
