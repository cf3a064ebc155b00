"""sysid.experiment: the Experiment type, windows and splits."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.sysid.experiment import Experiment, split_in_time, split_train_test


def _exp(name: str = "a", T: float = 10.0) -> Experiment:
    t = np.arange(0.0, T, 0.01)
    p = np.stack([t, 2 * t, 3 * t], axis=1)
    q = np.stack([0 * t, np.sin(t), np.cos(t)], axis=1)
    return Experiment(name, t, p, t, q)


def test_shapes_are_checked_with_the_name() -> None:
    t = np.arange(5.0)
    with pytest.raises(ValueError, match="'bad'.*pressures"):
        Experiment("bad", t, np.zeros((4, 3)), t, np.zeros((5, 3)))
    with pytest.raises(ValueError, match="'bad'.*q"):
        Experiment("bad", t, np.zeros((5, 3)), t, np.zeros((4, 3)))
    with pytest.raises(ValueError, match="tip and t_tip"):
        Experiment("bad", t, np.zeros((5, 3)), t, np.zeros((5, 3)), tip=np.zeros((5, 3)))


def test_window_keeps_times_and_pads_the_pressures() -> None:
    e = _exp()
    w = e.window(2.0, 4.0, "w")
    assert w.name == "w" and w.t_q[0] == pytest.approx(2.0) and w.t_q[-1] == pytest.approx(4.0)
    # pressures 50 ms beyond both ends, so that the simulation is driven up to the last sample
    assert w.t_p[0] == pytest.approx(1.95) and w.t_p[-1] == pytest.approx(4.05)
    np.testing.assert_allclose(w.q[:, 1], np.sin(w.t_q))
    assert w.duration == pytest.approx(2.0)
    assert e.n_bellows == 3 and e.nq == 3 and e.measured.all()


def test_time_split_and_leave_last_bag_out() -> None:
    e = _exp()
    s = split_in_time([e], 0.6)
    tc = 0.6 * e.duration  # 5.994 s
    assert s.train[0].t_q[-1] <= tc < s.test[0].t_q[0] <= tc + 0.01
    assert s.test[0].t_q[-1] == e.t_q[-1] and s.train[0].t_q[0] == e.t_q[0]
    assert "60%" in s.text
    s2 = split_train_test([_exp("x"), _exp("y"), _exp("z")])
    assert [x.name for x in s2.train] == ["x", "y"] and [x.name for x in s2.test] == ["z"]
    with pytest.raises(ValueError, match="train_frac"):
        split_in_time([e], 1.5)
