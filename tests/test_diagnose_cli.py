"""soft-diagnose / soft-identify command lines: JSON layout (CONTRACT sec. 6), exit codes, one-line errors."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src" / "soft_model"
sys.path.insert(0, str(SRC))


def _run(mod: str, *args: str) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"}
    return subprocess.run(
        [sys.executable, "-m", mod, *args], capture_output=True, text=True, env=env, timeout=600
    )


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An 8 s simulated bag with a hidden sensor bias, and the true baseline as a model file."""
    from soft_model.tools.make_bags import BASELINE_PARAMS, sim_description, simulate_truth, write_bag

    d = tmp_path_factory.mktemp("cli")
    bag = d / "bias"
    write_bag(bag, simulate_truth("sensor_bias", "train", duration=8.0), "sensor_bias", "train")
    model = d / "base.yaml"
    model.write_text(
        yaml.safe_dump({"robot": sim_description("sensor_bias").to_dict(), "effects": BASELINE_PARAMS})
    )
    return {"dir": d, "bag": bag, "model": model}


@pytest.mark.timeout(900)
def test_json_layout_and_exit_0(small: dict[str, Path]) -> None:
    out = small["dir"] / "out.json"
    rep = small["dir"] / "report"
    r = _run(
        "soft_model.tools.diagnose_cli",
        str(small["bag"]),
        "--model",
        str(small["model"]),
        "--json",
        str(out),
        "--report",
        str(rep),
        "--candidates",
        "sensor_bias,actuator_lag",
        "--quiet",
    )
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    assert sorted(j["model_effects"]) == sorted(
        ["gravity", "linear_elasticity", "rayleigh_damping", "pneumatic_actuation"]
    )
    assert set(j["metrics"]["q_rms"]) == {"link1_elongation", "link1_curvature_x", "link1_curvature_y"}
    assert isinstance(j["metrics"]["tip_rms_mm"], float)
    assert isinstance(j["metrics"]["nrmse"], float)
    for w in j["failures"]:
        assert {"t_start", "t_end", "signals", "note"} <= set(w)
        assert 0.0 <= w["t_start"] <= w["t_end"] <= 8.0
    names = [c["effect"] for c in j["candidates"]]
    assert sorted(names) == ["actuator_lag", "sensor_bias"]
    for c in j["candidates"]:
        assert isinstance(c["error_reduction"], float) and isinstance(c["significant"], bool)
    assert j["candidates"][0]["effect"] == "sensor_bias"  # the hidden one
    assert (rep / "index.html").exists() and "data:image/png;base64" in (rep / "index.html").read_text()
    assert any("offset" in f for f in j["findings"])


@pytest.mark.timeout(900)
def test_two_models_side_by_side(small: dict[str, Path]) -> None:
    b = small["dir"] / "b.yaml"
    data = yaml.safe_load(small["model"].read_text())
    data["effects"]["sensor_bias"] = {
        "offset": {"link1_elongation": 0.003, "link1_curvature_x": 0.8, "link1_curvature_y": -0.5}
    }
    b.write_text(yaml.safe_dump(data))
    out = small["dir"] / "two.json"
    r = _run(
        "soft_model.tools.diagnose_cli",
        str(small["bag"]),
        "--model",
        str(small["model"]),
        "--model",
        str(b),
        "--json",
        str(out),
        "--no-rank",
        "--quiet",
    )
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    assert len(j["models"]) == 2 and j["models"][0]["metrics"] == j["metrics"]
    assert j["models"][1]["metrics"]["nrmse"] < 0.5 * j["models"][0]["metrics"]["nrmse"]


def _one_line_fail(r: subprocess.CompletedProcess, word: str) -> None:
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("soft-diagnose:") and word in lines[0].lower(), lines[0]


def test_missing_topic(small: dict[str, Path]) -> None:
    from soft_model.bags import ContractBagWriter
    from soft_model.tools.make_bags import sim_description

    bag = small["dir"] / "no_joints"
    with ContractBagWriter(bag) as w:
        w.write_description(sim_description("none"), 1)
        for i in range(20):
            w.write_pressures(10 + i * 10_000_000, [0.0, 0.0, 0.0])
    r = _run("soft_model.tools.diagnose_cli", str(bag), "--model", str(small["model"]), "--no-rank")
    _one_line_fail(r, "joint_states")


@pytest.mark.timeout(900)
def test_unreadable_and_truncated_bag(small: dict[str, Path]) -> None:
    junk = small["dir"] / "junk.mcap"
    junk.write_bytes(b"this is not a bag" * 10)
    r = _run("soft_model.tools.diagnose_cli", str(junk), "--model", str(small["model"]), "--no-rank")
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    # a bag cut short: the reader says where it is cut and how much it read; the analysis runs on
    # what was read (exit 0) or, when nothing before the cut survives, refuses with one line
    cut = small["dir"] / "cut"
    shutil.copytree(small["bag"], cut)
    mcap = next(cut.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 3])
    r = _run("soft_model.tools.diagnose_cli", str(cut), "--model", str(small["model"]), "--no-rank")
    # the reader's one-line warning on where the bag is cut, then (if refused) one error line
    lines = r.stderr.strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("soft-diagnose:")]
    assert all(ln.startswith(("warning:", "soft-diagnose:")) for ln in lines), r.stderr
    cut_at = [m for ln in lines if (m := re.search(r"bag cut at [\d.]+ s of [\d.]+ s: (\d+) % of its", ln))]
    assert len(cut_at) == 1, r.stderr
    if int(cut_at[0].group(1)) == 0:
        assert r.returncode != 0 and len(errors) == 1, r.stderr
    else:
        assert r.returncode == 0 and not errors, r.stderr
    r = _run("soft_model.tools.diagnose_cli", str(small["dir"] / "nothing"), "--model", str(small["model"]))
    _one_line_fail(r, "nothing")


def test_bad_model_file(small: dict[str, Path]) -> None:
    bad = small["dir"] / "bad.yaml"
    data = yaml.safe_load(small["model"].read_text())
    data["effects"]["linear_elasticity"]["k_b"] = [0.05, 1.0]
    bad.write_text(yaml.safe_dump(data))
    r = _run("soft_model.tools.diagnose_cli", str(small["bag"]), "--model", str(bad), "--no-rank")
    _one_line_fail(r, "k_b")
    bad.write_text("robot: [unclosed")
    r = _run("soft_model.tools.diagnose_cli", str(small["bag"]), "--model", str(bad), "--no-rank")
    _one_line_fail(r, "bad.yaml")
    data["effects"] = {"no_such_effect": {}}
    bad.write_text(yaml.safe_dump(data))
    r = _run("soft_model.tools.diagnose_cli", str(small["bag"]), "--model", str(bad), "--no-rank")
    _one_line_fail(r, "no_such_effect")


@pytest.mark.timeout(900)
def test_identify_cli_writes_fit_section(small: dict[str, Path]) -> None:
    out = small["dir"] / "fitted.yaml"
    r = _run(
        "soft_model.tools.identify_cli",
        str(small["bag"]),
        "--add",
        "sensor_bias",
        "--out",
        str(out),
        "--quiet",
        "--max-nfev",
        "3",
        "--workers",
        "1",
    )
    assert r.returncode == 0, r.stderr
    data = yaml.safe_load(out.read_text())
    assert "sensor_bias" in data["effects"]
    fit = data["fit"]
    assert {"parameters", "correlations", "warnings", "nrmse", "per_bag"} <= set(fit)
    off = data["effects"]["sensor_bias"]["offset"]
    assert abs(off["link1_curvature_x"] - 0.8) < 0.2 and abs(off["link1_curvature_y"] + 0.5) < 0.2
    assert all(p["stderr"] is None or p["stderr"] >= 0 for p in fit["parameters"].values())
    r = _run("soft_model.tools.identify_cli", str(small["dir"] / "nothing"), "--out", str(out))
    assert r.returncode != 0 and r.stderr.strip().startswith("soft-identify:")
