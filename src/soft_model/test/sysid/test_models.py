"""sysid.models and sysid.parameters: adding, replacing, recipes, the flat parameter vector."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.sysid.models import ModelSpec, coarse_model, model_effect_params, with_effect
from soft_model.sysid.parameters import param_spec


def test_with_effect_adds_and_replaces(trunk_model) -> None:  # type: ignore[no-untyped-def]
    m = with_effect(trunk_model, "sensor_bias")
    assert list(m.effects)[:4] == list(trunk_model.effects) and "sensor_bias" in m.effects
    h = with_effect(trunk_model, "hyperelastic_stiffening")
    assert "linear_elasticity" not in h.effects and "hyperelastic_stiffening" in h.effects


def test_model_spec_round_trip_and_coarse_steps(trunk_model) -> None:  # type: ignore[no-untyped-def]
    spec = ModelSpec.of(trunk_model)
    assert model_effect_params(spec.build()) == model_effect_params(trunk_model)
    c = coarse_model(trunk_model, 2)
    assert c.spatial.n_s == 2 and model_effect_params(c) == model_effect_params(trunk_model)
    assert coarse_model(trunk_model, None) is trunk_model


def test_param_spec_names_bounds_and_fixed(trunk_model) -> None:  # type: ignore[no-untyped-def]
    sp = param_spec(trunk_model, fixed=("linear_elasticity.k_e[0]",))
    assert sp.n_model == len(sp.names) == len(trunk_model.theta_names())
    i = sp.names.index("linear_elasticity.k_e[0]")
    assert not sp.free[i] and sp.free[sp.names.index("linear_elasticity.k_b[0]")]
    assert np.all(sp.lo <= sp.theta0) and np.all(sp.theta0 <= sp.hi) and np.all(sp.scale > 0)
    th = sp.theta0.copy()
    j = sp.names.index("linear_elasticity.k_b[0]")
    th[j] *= 2.0
    m2 = sp.model_with(trunk_model, th)
    assert param_spec(m2).theta0[j] == pytest.approx(2.0 * sp.theta0[j])
