"""Shared small fixtures of the sysid unit tests: the simulated thesis trunk and its true baseline."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def trunk_model():  # type: ignore[no-untyped-def]
    """The make_bags true baseline (gravity, linear elasticity, Rayleigh damping, pneumatics)."""
    from soft_model.core.model import build_model
    from soft_model.tools.make_bags import sim_description, true_effects

    return build_model(sim_description("none"), true_effects("none"))
