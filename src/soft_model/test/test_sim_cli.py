"""soft-sim (soft_model.tools.sim_cli) on a tiny bag written in a tmp dir, on bad input, on the lab bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from soft_model.bags import ContractBagWriter, read_experiment
from soft_model.core.description import trunk_description
from soft_model.core.integrate import TimeSettings, simulate
from soft_model.core.statics import equilibrium
from soft_model.tools.modelfile import load_model_file, make_model_file, save_model_file
from soft_model.tools.sim_cli import main

pytestmark = pytest.mark.no_rclpy

T0 = 1_700_000_000_000_000_000
ROOT = Path(__file__).resolve().parents[3]
LAB = ROOT.parent / "shared" / "data" / "caasenbrood_trunk" / "openloop_p123_first25s"
EFFECTS = {
    "gravity": {},
    "linear_elasticity": {"k_e": [13.0], "k_b": [0.01]},
    "rayleigh_damping": {"r_eps": [2.0e-3], "r_kappa": [3.5e-7]},
    "pneumatic_actuation": {"a_eps": [6.2e-6], "a_kappa": [2e-8]},
}


def _ns(t: float) -> int:
    return T0 + int(round(t * 1e9))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A model file and a 1 s bag: pressures at 200 Hz, only curvatures measured at 50 Hz (truth = model)."""
    d = tmp_path_factory.mktemp("tiny")
    desc = trunk_description()
    mf = make_model_file(desc, EFFECTS)
    model_path = d / "model.yaml"
    save_model_file(model_path, mf)
    model = mf.build()
    t_p = np.arange(0.0, 1.0 + 1e-9, 0.005)
    U = np.column_stack([1.5e4 * (1 + np.sin(6 * t_p + 2 * np.pi * k / 3)) for k in range(3)])
    t_q = np.arange(0.0, 1.0 + 1e-9, 0.02)
    q0 = np.array([0.001, 2.0, -1.0])
    truth = simulate(model, t_p, U, model.initial_state(q0), t_q, TimeSettings(f_s=4000.0))
    bag = d / "in_bag"
    with ContractBagWriter(bag) as w:
        w.write_description(desc, _ns(0.0))
        for k, t in enumerate(t_p):
            w.write_pressures(_ns(t), U[k])
        for k, t in enumerate(t_q):
            meas = truth.q[k].copy()
            meas[0] = np.nan  # elongation not measured
            w.write_joint_state(_ns(t), desc.joint_names(), meas, None, skip_nan=True)
    return {"dir": d, "model": model_path, "bag": bag, "truth": truth, "q0": q0, "t_q": t_q}


def test_soft_sim_on_a_tiny_bag(tiny, capsys):
    out = tiny["dir"] / "out_q0"
    q0 = [str(v) for v in tiny["q0"]]
    assert (
        main(
            [
                "--model",
                str(tiny["model"]),
                "--bag",
                str(tiny["bag"]),
                "--out",
                str(out),
                "--q0",
                *q0,
                "--f-s",
                "1000",
            ]
        )
        == 0
    )
    assert "wrote" in capsys.readouterr().out
    res = read_experiment(out)
    assert "/sim/joint_states" in res.topics
    np.testing.assert_allclose(res.t_sim, tiny["t_q"], atol=1e-9)
    assert res.sim_q.shape == (tiny["t_q"].size, 3) and res.sim_qd is not None
    np.testing.assert_allclose(res.sim_q, tiny["truth"].q, atol=0.02)
    qd_true = tiny["truth"].qd[:, 1:]
    np.testing.assert_allclose(res.sim_qd[:, 1:], qd_true, atol=0.05 * np.abs(qd_true).max())


def test_soft_sim_starts_from_the_first_measured_state(tiny):
    out = tiny["dir"] / "out_meas"
    assert main(["--model", str(tiny["model"]), "--bag", str(tiny["bag"]), "--out", str(out), "--quiet"]) == 0
    res = read_experiment(out)
    np.testing.assert_allclose(res.sim_q[0, 1:], tiny["q0"][1:], atol=1e-12)  # measured curvatures
    model = load_model_file(tiny["model"]).build()
    u0 = 1.5e4 * (1 + np.sin(2 * np.pi * np.arange(3) / 3))
    eps_static = equilibrium(model, u0).q[0]  # elongation (not measured) from statics under u(0)
    assert eps_static > 0.01
    assert res.sim_q[0, 0] == pytest.approx(eps_static, rel=1e-6)


def test_soft_sim_bad_input(tiny, tmp_path, capsys):
    def run(*args: str) -> tuple[int, str]:
        rc = main(list(args))
        return rc, capsys.readouterr().err

    m, b = str(tiny["model"]), str(tiny["bag"])
    rc, err = run("--model", m, "--bag", b, "--out", str(tmp_path / "o1"), "--q0", "0", "1")
    assert rc == 2 and err.count("\n") == 1 and "--q0: got 2 values, expected 3" in err
    rc, err = run("--model", m, "--bag", str(tmp_path / "nothing"), "--out", str(tmp_path / "o2"))
    assert rc == 2 and err.count("\n") == 1 and err.startswith("soft-sim: error:")
    (tmp_path / "exists").mkdir()
    rc, err = run("--model", m, "--bag", b, "--out", str(tmp_path / "exists"))
    assert rc == 2 and "exists" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text(Path(m).read_text().replace("k_b: [0.01]", "k_b: [0.01, 2.0]"))
    rc, err = run("--model", str(bad), "--bag", b, "--out", str(tmp_path / "o3"))
    assert rc == 2 and err.count("\n") == 1 and "effects.linear_elasticity.k_b" in err
    # a bag without /joint_states
    nojs = tmp_path / "nojs"
    with ContractBagWriter(nojs) as w:
        for k in range(5):
            w.write_pressures(_ns(0.01 * k), [0.0, 0.0, 0.0])
    rc, err = run("--model", m, "--bag", str(nojs), "--out", str(tmp_path / "o4"))
    assert rc == 2 and err.count("\n") == 1 and "joint_states" in err
    assert not (tmp_path / "o4").exists()


@pytest.mark.skipif(not LAB.exists(), reason="lab bags not present")
def test_soft_sim_on_the_lab_bag(tmp_path):
    out = tmp_path / "lab_sim"
    model = ROOT / "config" / "models" / "trunk_baseline.yaml"
    assert main(["--model", str(model), "--bag", str(LAB), "--out", str(out), "--f-s", "100", "--quiet"]) == 0
    res = read_experiment(out)
    meas = read_experiment(LAB, description=load_model_file(model).description)
    np.testing.assert_allclose(res.t_sim, meas.t_q, atol=1e-9)
    assert np.all(np.isfinite(res.sim_q))
    # the open-loop baseline follows the sweep: same order of magnitude as the measured curvature
    s_sim = np.std(res.sim_q[:, 1:], axis=0)
    s_meas = np.nanstd(meas.q[:, 1:], axis=0)
    assert np.all(s_sim > 0.3 * s_meas) and np.all(s_sim < 3.0 * s_meas)
