"""The pbac node's pure helpers (no DDS): model loading through tools.modelfile, the law built."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("rclpy")

from soft_control.ros.pbac_node import PbacParams, build_controller, load_controller_model  # noqa: E402
from soft_model.ros.params import load_node_model  # noqa: E402

ROBOT = {"name": "trunk1", "gravity": [0.0, 0.0, 9.81],
         "links": [{"length": 0.0644, "mass": 0.0173, "radius": 0.02}], "payload_mass": 0.0}


def _good_effects() -> dict:
    from soft_control.core.scenarios import ALPHA_SI, example_effects
    from soft_model.core.description import RobotDescription

    return example_effects(RobotDescription.from_dict(ROBOT), list(ALPHA_SI), 0.1)


def test_controller_refuses_what_the_plant_refuses(tmp_path: Path) -> None:
    """One loader, one validation: a file the plant refuses is refused by the controller with the same
    line (before the merge, pbac parsed the YAML itself and skipped the plant's checks)."""
    effects = _good_effects()
    effects["rayleigh_damping"] = {**effects["rayleigh_damping"], "no_such_key": 1.0}
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"robot": ROBOT, "effects": effects}))
    with pytest.raises(ValueError) as plant_err:
        load_node_model(str(bad), 1)
    with pytest.raises(ValueError) as ctrl_err:
        load_controller_model(str(bad))
    assert str(ctrl_err.value) == str(plant_err.value) and "\n" not in str(ctrl_err.value)
    no_effects = tmp_path / "robot_only.yaml"
    no_effects.write_text(yaml.safe_dump({"robot": ROBOT}))
    with pytest.raises(ValueError, match="effects: missing"):
        load_controller_model(str(no_effects))


def test_baselines_estimate_nothing_and_match_the_adaptive_split(tmp_path: Path) -> None:
    """``adapt`` applies to pbac only (the bug: ``adapt if law == "pbac" else adapt``). A baseline
    built with no estimated parameters gives the same command as one whose model is split into
    estimated groups held at their nominal values: the split is a regrouping, not new physics."""
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump({"robot": ROBOT, "effects": _good_effects()}))
    model = load_controller_model(str(good))
    from soft_control.core.baselines import PDGains, PDGravity
    from soft_control.core.core_model import CoreControlModel
    from soft_control.core.pbac import PressureLimits, RefSample

    law = build_controller(model, PbacParams(law="pd_gravity"))
    assert law.param_names() == []
    assert build_controller(model, PbacParams(law="pbac")).param_names()  # pbac estimates its groups
    split = CoreControlModel(model, ("stiffness", "payload"))
    ref = PDGravity(split, PDGains(np.array([0.5, 5e-5, 5e-5]), np.zeros(3)),
                    PressureLimits.uniform(3, -60e3, 100e3))
    q, qd = np.array([0.005, 8.0, -2.0]), np.zeros(3)
    r = RefSample(np.array([0.01, 15.0, -5.0]), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(law.step(0.0, q, qd, r, 0.004).u, ref.step(0.0, q, qd, r, 0.004).u,
                               rtol=1e-9, atol=1e-6)
