"""Data with a hidden effect: the hidden effect ranks first and is significant, adding it halves the
validation error, and with nothing hidden no candidate is significant.

Uses the example bags of ``bags/`` (made by ``soft-make-bags``): for each effect a train and a
validation bag (different inputs). The diagnosis starts from the baseline at the registry's start
values, refits it on the train bag, adds each candidate, fits it on the train bag and scores it on
the validation bag (leave-one-bag-out), exactly as ``soft-diagnose TRAIN VAL --model BASE`` does.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "soft_model"))
BAGS = REPO / "bags"

HIDDEN = [
    "hyperelastic_stiffening",
    "radial_asymmetry",
    "viscoelastic_creep",
    "tip_payload",
    "actuator_lag",
    "sensor_bias",
    "sensor_misalignment",
    "coulomb_friction",
]


@functools.cache
def _rank(effect: str) -> tuple[list, object]:
    from soft_model.bags import read_experiment
    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.core.model import build_model
    from soft_model.sysid.models import coarse_model
    from soft_model.sysid.ranking import RankSettings, rank_candidates

    exps = []
    for kind in ("train", "val"):
        path = BAGS / f"{effect}_{kind}"
        if not path.exists():
            pytest.skip(f"{path} missing: run soft-make-bags --out bags/")
        exps.append(read_experiment(path))
    desc = read_experiment(BAGS / f"{effect}_train").description
    start = coarse_model(
        build_model(desc, {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE}), 6
    )
    ranking = rank_candidates(start, exps, None, RankSettings(n_workers=2))
    return ranking.candidates, ranking


# Known limitations, kept visible as xfail with their measured reason (none at present). Not found
# at all (the fitted baseline absorbs the hidden effect, the bag hardly shows it, or the candidate
# fit does not converge within its budget) ...
NOT_FOUND: dict[str, str] = {}
# ... and found first and significant, but adding it lowers the validation nrmse by less than half
# (none at present: the experiments of bags/README.md expose every other effect)
HALVING_NOT_REACHED = {
    **NOT_FOUND,
}


def _params(known: dict[str, str]) -> list:
    return [
        pytest.param(e, marks=pytest.mark.xfail(reason=known[e], strict=False)) if e in known else e
        for e in HIDDEN
    ]


@pytest.mark.timeout(900)
@pytest.mark.parametrize("effect", _params(NOT_FOUND))
def test_hidden_effect_ranks_first_and_significant(effect: str) -> None:
    cands, info = _rank(effect)
    table = "; ".join(
        f"{c.effect} {100 * c.error_reduction:.0f}% {'sig' if c.significant else '-'}" for c in cands
    )
    assert cands[0].effect == effect, table
    assert cands[0].significant, cands[0].evidence


@pytest.mark.timeout(900)
@pytest.mark.parametrize("effect", _params(HALVING_NOT_REACHED))
def test_adding_hidden_effect_halves_validation_error(effect: str) -> None:
    """Added and refitted on the train bag, the validation nrmse falls at least by half."""
    cands, info = _rank(effect)
    mine = next(c for c in cands if c.effect == effect)
    print(f"{effect}: rank {cands.index(mine) + 1}, error_reduction {mine.error_reduction:+.3f}, "
          f"significant {mine.significant}, held-out {info.baseline_nrmse_heldout:.4f} -> "
          f"{mine.nrmse_test:.4f}")
    assert mine.error_reduction >= 0.5, (mine.error_reduction, info.baseline_nrmse_heldout)


@pytest.mark.timeout(900)
def test_nothing_hidden_nothing_significant() -> None:
    cands, info = _rank("none")
    sig = [c.effect for c in cands if c.significant]
    assert not sig, "; ".join(f"{c.effect}: {c.evidence.get('verdict')}" for c in cands)
