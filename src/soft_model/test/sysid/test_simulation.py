"""sysid.simulation: an open-loop run from the static equilibrium stays there (statics vs dynamics)."""

from __future__ import annotations

import numpy as np

from soft_model.sysid.experiment import Experiment
from soft_model.sysid.simulation import signal_sets, simulate_experiment, static_q


def test_hold_at_the_equilibrium(trunk_model) -> None:  # type: ignore[no-untyped-def]
    u = np.array([2e4, 0.0, 0.0])
    q_eq = static_q(trunk_model, u)
    assert abs(q_eq[1]) + abs(q_eq[2]) > 1.0  # the bellow bends the trunk by more than 1 1/m
    t = np.arange(0.0, 2.0, 0.01)
    e = Experiment("hold", t, np.tile(u, (len(t), 1)), t, np.tile(q_eq, (len(t), 1)))
    sim = simulate_experiment(trunk_model, e, f_s=100.0)
    np.testing.assert_allclose(sim.y, e.q, atol=1e-6 + 1e-4 * np.abs(q_eq).max())
    assert sim.tip is None and sim.x.shape[0] == len(t)
    s = signal_sets(trunk_model, [e])[0]
    assert s.names == trunk_model.description.joint_names() and np.nanmax(np.abs(s.error())) < 1e-3
