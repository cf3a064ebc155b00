"""The documented loop on the generic programme: nothing hidden, nothing named; two hidden effects,
both found in turn.

The bags come from ``soft-make-bags --programme generic --seed N`` (one experiment for every
effect, the true parameters drawn from the seed), and each step is exactly what the README tells a
user to type, with the commands' defaults (their ``main`` is called with the same arguments):

    soft-identify TRAIN --out base.yaml
    soft-diagnose TRAIN VAL --model base.yaml --json diag.json
    soft-identify TRAIN --model base.yaml --add TOP --out next.yaml
    soft-diagnose TRAIN VAL --model next.yaml --json diag2.json

The whole benchmark (every effect, many seeds, the confusion table) is
``benchmarks/bench_diagnose_generic.py``. The first case is its CI subset; the pair case is marked
``heavy`` (tens of minutes on 2 cores, and it fails today: see its xfail reason), so ``make test``
deselects it; run it with ``pytest -m heavy tests/test_diagnose_hidden.py``.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "soft_model"))


def _run(fn, argv: list[str]) -> str:  # type: ignore[no-untyped-def]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = fn(argv)
    assert rc == 0, (argv, out.getvalue()[-2000:])
    return out.getvalue()


def _diagnose(train: Path, val: Path, model: Path, js: Path) -> tuple[list[dict], str]:
    from soft_model.tools import diagnose_cli

    text = _run(
        diagnose_cli.main, [str(train), str(val), "--model", str(model), "--json", str(js), "--quiet"]
    )
    return json.loads(js.read_text())["candidates"], text


def _bags(tmp: Path, hidden: str, seed: int) -> tuple[Path, Path]:
    from soft_model.tools import make_bags

    _run(
        make_bags.main, ["--out", str(tmp), "--programme", "generic", "--seed", str(seed), "--effect", hidden]
    )
    return tmp / f"{hidden}_train", tmp / f"{hidden}_val"


def _baseline(tmp: Path, train: Path) -> Path:
    from soft_model.tools import identify_cli

    base = tmp / "base.yaml"
    _run(identify_cli.main, [str(train), "--out", str(base), "--quiet"])
    return base


@pytest.mark.timeout(3600)
def test_nothing_hidden_nothing_significant(tmp_path: Path) -> None:
    train, val = _bags(tmp_path, "none", 0)
    cands, text = _diagnose(train, val, _baseline(tmp_path, train), tmp_path / "diag.json")
    assert cands, text
    named = [c["effect"] for c in cands if c["significant"] or c["verdict"] == "significant"]
    assert not named, text
    assert all(c["verdict"] in ("significant", "ambiguous", "absorbed", "not significant") for c in cands)


PAIR = ("radial_asymmetry", "viscoelastic_creep")


@pytest.mark.heavy
@pytest.mark.timeout(5400)
@pytest.mark.xfail(
    reason="measured at d3b4808 (seed 0): the first diagnosis names an effect of the pair first, but "
    "sensor_misalignment is significant too (not hidden); the pair's refits need the cross-checks of "
    "issue 11 item 6",
    strict=False,
)
def test_two_hidden_effects_are_found_in_turn(tmp_path: Path) -> None:
    """Diagnose, add the top, refit, diagnose: one of the pair first, the other next, and nothing
    that was not hidden is ever named significant."""
    from soft_model.tools import identify_cli

    hidden = "+".join(PAIR)
    train, val = _bags(tmp_path, hidden, 0)
    model = _baseline(tmp_path, train)
    found: list[str] = []
    for step in range(2):
        cands, text = _diagnose(train, val, model, tmp_path / f"diag{step}.json")
        sig = [c["effect"] for c in cands if c["significant"]]
        assert sig and sig[0] in PAIR and sig[0] not in found, (step, found, text)
        assert set(sig) <= set(PAIR), (step, text)
        found.append(sig[0])
        nxt = tmp_path / f"step{step + 1}.yaml"
        _run(
            identify_cli.main,
            [str(train), "--model", str(model), "--add", sig[0], "--out", str(nxt), "--quiet"],
        )
        model = nxt
    assert sorted(found) == sorted(PAIR)
