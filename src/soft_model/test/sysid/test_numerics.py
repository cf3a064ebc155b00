"""sysid.numerics: the step-doubling bound against the error measured from a fine reference run."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.sysid.experiment import Experiment
from soft_model.sysid.numerics import _output, choose_rate, discretisation_error


def _step(noise: float) -> Experiment:
    t = np.arange(0.0, 2.0, 0.01)
    U = np.zeros((len(t), 3))
    U[t >= 0.2, 0] = 2.5e4  # a step of bellow 1 rings the bending mode
    q = np.zeros((len(t), 3))
    q += np.random.default_rng(8).normal(0, noise, q.shape) * [1e-3, 1.0, 1.0]
    return Experiment("step", t, U, t, q)


def test_bound_matches_the_true_error_and_the_rate_rises_until_below_the_noise(trunk_model) -> None:  # type: ignore[no-untyped-def]
    e = _step(0.5)
    y100, y200 = _output(trunk_model, e, 100.0), _output(trunk_model, e, 200.0)
    ref = _output(trunk_model, e, 3200.0)
    true = np.sqrt(np.mean((y100 - ref) ** 2, axis=0))
    est = discretisation_error(y100, y200)
    np.testing.assert_allclose(est[1:], true[1:], rtol=0.25)  # Richardson: 2nd order
    rc = choose_rate(trunk_model, [e], 100.0, ratio=0.25)
    assert rc.met and rc.worst <= 0.25
    # a quieter sensor needs a finer rate
    quiet = choose_rate(trunk_model, [_step(0.1)], 100.0, ratio=0.25)
    assert quiet.met and quiet.f_s > rc.f_s
    assert [f for f, _ in rc.tried] == [100.0 * 2**k for k in range(len(rc.tried))]
    assert "integrator" in rc.text() and rc.to_json()["f_s"] == pytest.approx(rc.f_s)
