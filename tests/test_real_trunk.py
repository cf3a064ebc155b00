"""Reduced run of benchmarks/real_trunk.py on the thesis recordings (../shared/data/caasenbrood_trunk/)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = (REPO / ".." / "shared" / "data" / "caasenbrood_trunk").resolve()


@pytest.mark.timeout(1500)
@pytest.mark.skipif(
    not (DATA / "openloop_p123_first25s").exists(), reason="shared trunk recordings not present"
)
def test_real_trunk_quick(tmp_path: Path) -> None:
    r = subprocess.run(
        [
            sys.executable,
            str(REPO / "benchmarks" / "real_trunk.py"),
            "--quick",
            "--steps",
            "1",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=1500,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads((tmp_path / "real_trunk_quick.json").read_text())
    steps = res["steps"]
    assert sorted(steps[0]["effects"]) == sorted(
        ["gravity", "linear_elasticity", "rayleigh_damping", "pneumatic_actuation"]
    )
    names = {c["effect"] for c in steps[0]["diagnosis"]["candidates"]}
    assert names == {"sensor_bias", "sensor_misalignment"}
    # the recordings' IMU axes are rotated from where the bellows push (the data's README): the
    # documented loop must find it and add it, and the held-out error must fall a lot
    assert len(steps) == 2, "nothing was added: " + json.dumps(steps[0]["diagnosis"]["candidates"])
    assert "sensor_misalignment" in steps[1]["effects"]
    first, last = steps[0]["heldout_curvature_rms"], steps[1]["heldout_curvature_rms"]
    assert last <= 0.5 * first, (first, last)
    assert steps[1]["training_cost"] <= steps[1]["parent_cost"] * (1 + 1e-6)
