"""sysid.starts: candidate seeds consistent with the fitted model."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.sysid.models import model_effect_params
from soft_model.sysid.starts import seed_candidate, switched_off


def test_hyperelastic_seed_starts_at_the_linear_stiffness(trunk_model) -> None:  # type: ignore[no-untyped-def]
    """k(0) = a1 - a2 (eps) and a4 - a5 (bending) of the tanh law equal the fitted k_e, k_b."""
    le = model_effect_params(trunk_model)["linear_elasticity"]
    a = np.asarray(seed_candidate(trunk_model, "hyperelastic_stiffening")["alpha"], float)[0]
    assert a[0] - a[1] == pytest.approx(le["k_e"][0]) and a[3] - a[4] == pytest.approx(le["k_b"][0])
    params, typical = switched_off(trunk_model, "hyperelastic_stiffening", {"alpha": [list(a)]})
    b = np.asarray(params["alpha"], float)[0]
    assert b[0] - b[1] == pytest.approx(le["k_e"][0]) and b[1] < 0.1 * a[1]
    assert typical  # the typical magnitudes scale the switched-off parameters


def test_switched_off_payload_is_small(trunk_model) -> None:  # type: ignore[no-untyped-def]
    mass = sum(lk.mass for lk in trunk_model.description.links)
    params, typical = switched_off(trunk_model, "tip_payload", seed_candidate(trunk_model, "tip_payload"))
    assert params["mass"] == pytest.approx(0.002 * mass)
    assert next(iter(typical.values())) == pytest.approx(0.3 * mass)
