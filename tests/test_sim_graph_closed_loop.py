"""End to end over real DDS: the simulated graph plant -> estimator -> pbac -> plant tracks a set-point.

Three processes as ``config/graph_sim.yaml`` starts them (plant with the simulated RealSense and IMU,
the estimator on its images and IMU, the controller on the estimate), via
``benchmarks/bench_sim_graph.py``; the error is measured against the plant's ground truth
``/sim/joint_states``. The full eq. 3.61 figures come from the benchmark (docs/control.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


@pytest.mark.timeout(600)
def test_sim_graph_tracks_a_setpoint_through_the_estimator() -> None:
    if not (Path(sys.executable).parent / "estimator").exists():
        pytest.skip("console scripts not installed (make setup)")
    from bench_sim_graph import run

    # the controller starts from the true parameters: adaptation from the seed's estimates takes longer
    # than a CI test (eq. 3.61 from those estimates: benchmarks/bench_sim_graph.py);
    # state_timeout 1 s: the loop's safety is tested on its own (src/soft_control/test); here a
    # scheduler hiccup of the CI machine (a 0.34 s gap of /joint_states was seen once in a fresh
    # clone) must not end the tracking run
    res = run(duration=16.0, rate=250.0, state_timeout=1.0, kappa_amp=15.0, use_pressure=False,
              setpoint=[0.035, 12.0, -6.0], plot=False, exact_model=True)
    assert "error" not in res, res
    assert not res["faults"], res["faults"]
    # second half of the run: the robot holds the set-point (ground truth), the estimate agrees
    e_eps, e_kx, e_ky = res["q_rms_steady_truth"]
    assert e_eps < 0.005 and e_kx < 1.0 and e_ky < 1.0, res["q_rms_steady_truth"]
    assert res["tip_rms_mm_steady_truth"] < 1.5, res
    assert res["estimator_tip_rms_mm"] < 1.0, res
    assert res["joint_states_rate_hz"] > 50.0 and res["timer_rate_hz"] > 150.0, res
