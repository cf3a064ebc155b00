"""sysid.ranking: typed candidate jobs (the ranking itself: tests/test_diagnose_hidden.py)."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.sysid.models import ModelSpec
from soft_model.sysid.ranking import CandidateJob, CandidateStart, RankSettings, candidate_names, job_cost


def _job(model, stage: str = "pre", start: CandidateStart | None = None) -> CandidateJob:  # type: ignore[no-untyped-def]
    z = np.zeros(3)
    return CandidateJob("sensor_bias", ModelSpec.of(model), [], [], z, RankSettings(), z, 4, z, stage, start)


def test_jobs_are_validated_and_costed(trunk_model) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="stage='later'"):
        _job(trunk_model, "later")
    with pytest.raises(ValueError, match="needs a start"):
        _job(trunk_model, "full")
    pre = _job(trunk_model)
    full = _job(trunk_model, "full", CandidateStart(ModelSpec.of(trunk_model)))
    assert job_cost(full) == pytest.approx(3.0 * job_cost(pre))


def test_candidates_are_the_effects_the_model_lacks(trunk_model) -> None:  # type: ignore[no-untyped-def]
    from soft_model.core.effects import REGISTRY

    names = candidate_names(trunk_model)
    # residual_force is generic: never a candidate
    assert set(names) == set(REGISTRY) - set(trunk_model.effects) - {"residual_force"}
    assert "hyperelastic_stiffening" in names and "linear_elasticity" not in names
