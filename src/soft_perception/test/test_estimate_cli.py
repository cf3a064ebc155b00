"""soft-estimate over a rendered bag (make_camera_bag) with ground truth; clear errors for bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from soft_model.bags import read_experiment
from soft_perception.tools.estimate_cli import main
from soft_perception.tools.make_camera_bag import make_camera_bag

pytestmark = pytest.mark.no_rclpy

CONFIG = Path(__file__).resolve().parents[3] / "config" / "estimator.yaml"


@pytest.fixture(scope="module")
def camera_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_camera_bag(tmp_path_factory.mktemp("bags") / "cam", duration=2.0, seed=4)


def test_soft_estimate_writes_joint_states_and_tip(
    camera_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "est"
    rc = main([str(camera_bag), "--out", str(out), "--params", str(CONFIG)])
    assert rc == 0, capsys.readouterr().err
    assert "60 frames" in capsys.readouterr().out
    d = read_experiment(out)
    assert d.q is not None and d.sim_q is not None and d.tip is not None
    truth = np.stack([np.interp(d.t_q, d.t_sim, d.sim_q[:, j]) for j in range(3)], axis=1)
    m = d.t_q > 0.5
    err = np.sqrt(np.mean((d.q[m] - truth[m]) ** 2, axis=0))
    assert err[0] < 0.01 and np.all(err[1:] < 0.5), err
    assert len(d.t_tip) == 60 and d.qd is not None


def test_soft_estimate_camera_off_still_estimates(camera_bag: Path, tmp_path: Path) -> None:
    assert main([str(camera_bag), "--out", str(tmp_path / "e"), "--no-camera"]) == 0
    d = read_experiment(tmp_path / "e")
    assert d.tip is None and d.q is not None and len(d.t_q) > 150  # 100 Hz from IMU + pressures alone


def test_soft_estimate_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("soft-estimate:") and "\n" not in err
    bad = tmp_path / "bad.yaml"
    bad.write_text("estimator:\n  ros__parameters:\n    no_such_param: 1\n")
    assert main([str(tmp_path / "missing"), "--out", str(tmp_path / "o2"), "--params", str(bad)]) == 1
    assert "no_such_param" in capsys.readouterr().err
