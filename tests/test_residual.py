"""The residual analysis (sysid/residual.py) and the generic residual-force effect.

Expected values come from the simulator (known noise, known hidden effect), not from the code:
* effects that are in no library (``tests/novel_effects.py``: quadratic drag of a tip paddle, a
  bending stiffness growing with a bellow's pressure), hidden in bags made like soft-make-bags
  makes its own: ``explained`` is false and the term that names the effect ranks first;
* nothing hidden (the control bags with the true baseline): ``explained`` is true;
* a hidden library effect: ``explained`` is false without it and true once it is in the model
  (true parameters, a CI-sized subset; ``benchmarks/bench_residual.py`` runs every pair).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "soft_model"))
sys.path.insert(0, str(REPO / "tests"))
BAGS = REPO / "bags"


def _exps(paths: list[Path]) -> list:
    from soft_model.bags import read_experiment

    return [read_experiment(p) for p in paths]


def _model(desc, effects):  # type: ignore[no-untyped-def]
    from soft_model.core.model import build_model
    from soft_model.sysid.models import coarse_model

    return coarse_model(build_model(desc, effects), 6)


# ----------------------------------------------------------------------------------------------
# the term vocabulary and the effect
# ----------------------------------------------------------------------------------------------


def test_unknown_term_is_one_line_listing_the_valid_forms() -> None:
    from soft_model.core.description import trunk_description
    from soft_model.core.effects.residual_force import parse_term

    desc = trunk_description()
    with pytest.raises(ValueError) as exc:
        parse_term("link1_curvature_x: qd^2", desc)
    msg = str(exc.value)
    assert "\n" not in msg and "qd^2" in msg
    for form in (
        "1",
        "t",
        "q^3",
        "abs(q)*q",
        "qd*abs(qd)",
        "qd^3",
        "sign(qd)",
        "p1..p3",
        "dp1/dt..dp3/dt",
        "q*p1..q*p3",
    ):
        assert form in msg, form
    with pytest.raises(ValueError, match="unknown joint"):
        parse_term("link2_curvature_x: q", desc)
    with pytest.raises(ValueError, match="bellow 4 does not exist"):
        parse_term("link1_elongation: p4", desc)
    assert parse_term(" link1_elongation :  q * abs(q) ", desc).name == "abs(q)*q"


def test_residual_force_jacobians_against_finite_differences() -> None:
    """K, D, d force/dp and d force/dz of every term form against central differences of force."""
    from soft_model.core.description import trunk_description
    from soft_model.core.effects.base import EvalContext
    from soft_model.core.effects.residual_force import ResidualForce, vocabulary

    desc = trunk_description()
    rng = np.random.default_rng(3)
    terms = [
        {"joint": desc.joint_names()[i % 3], "term": f, "coefficient": float(rng.normal())}
        for i, f in enumerate(vocabulary(3))
    ]
    eff = ResidualForce.from_params(desc, {"terms": terms})
    assert eff.n_states() == 3  # dp1/dt, dp2/dt, dp3/dt
    q, qd = rng.normal(size=3), rng.normal(size=3)
    p = rng.normal(size=3) * 1e4
    z = p - rng.normal(size=3) * 50.0

    def f(q_: np.ndarray, qd_: np.ndarray, p_: np.ndarray, z_: np.ndarray) -> np.ndarray:
        return eff.force(EvalContext(None, None, 0.7, q_, qd_, p_, p_, z_))

    ctx = EvalContext(None, None, 0.7, q, qd, p, p, z)
    K, D = eff.force_jacobians(ctx)
    G = eff.input_jacobian(ctx)
    Fz = eff.force_state_jacobian(ctx)
    for j in range(3):
        e = np.eye(3)[j]
        h = 1e-6
        assert np.allclose(
            -(f(q + h * e, qd, p, z) - f(q - h * e, qd, p, z)) / (2 * h), K[:, j], rtol=1e-5, atol=1e-6
        )
        assert np.allclose(
            -(f(q, qd + h * e, p, z) - f(q, qd - h * e, p, z)) / (2 * h), D[:, j], rtol=1e-5, atol=1e-6
        )
        hp = 1e-2
        assert np.allclose(
            (f(q, qd, p + hp * e, z) - f(q, qd, p - hp * e, z)) / (2 * hp), G[:, j], rtol=1e-5, atol=1e-6
        )
        assert np.allclose(
            (f(q, qd, p, z + hp * e) - f(q, qd, p, z - hp * e)) / (2 * hp), Fz[:, j], rtol=1e-5, atol=1e-6
        )
    # the force is linear in the coefficients: doubling them doubles the force
    eff2 = eff.with_theta(2.0 * eff.theta())
    assert np.allclose(eff2.force(ctx), 2.0 * eff.force(ctx))
    # the parameters round-trip through the model file layout
    again = ResidualForce.from_params(desc, eff.to_params())
    assert np.array_equal(again.theta(), eff.theta()) and again.theta_names() == eff.theta_names()
    with pytest.raises(ValueError, match=r"residual_force.terms\[0\]"):
        ResidualForce.from_params(desc, {"terms": [{"joint": "link1_elongation", "term": "q^4"}]})


# ----------------------------------------------------------------------------------------------
# noise and the test statistic
# ----------------------------------------------------------------------------------------------


def test_noise_rms_recovers_the_simulated_noise() -> None:
    """Smooth motion with rests plus white noise of known std: the estimate is within 5 %."""
    from soft_model.sysid.residual import noise_rms

    rng = np.random.default_rng(0)
    t = np.arange(3000) / 100.0
    smooth = np.where(t < 10, 0.0, 3.0 * np.sin(0.8 * t) + np.sin(3.0 * t))
    sig = np.array([0.001, 0.2])
    q = np.stack([0.01 * smooth, smooth], axis=1) + rng.normal(size=(3000, 2)) * sig
    est = noise_rms(t, q)
    assert np.all(np.abs(est / sig - 1.0) < 0.05), est


def test_ljung_box_of_white_and_coloured_residuals() -> None:
    """White noise: Q is a chi-square draw (p not small); an AR(1) residual or an offset: p ~ 0."""
    from scipy import stats

    from soft_model.sysid.residual import ljung_box

    rng = np.random.default_rng(1)
    w = rng.normal(size=5000)
    q, dof = ljung_box(w, 20)
    assert stats.chi2.sf(q, dof) > 0.01
    ar = np.zeros(5000)
    for i in range(1, 5000):
        ar[i] = 0.5 * ar[i - 1] + w[i]
    assert stats.chi2.sf(*ljung_box(ar, 20)) < 1e-10
    assert stats.chi2.sf(*ljung_box(w + 0.5, 20)) < 1e-10  # uncentred: an offset is structure


# ----------------------------------------------------------------------------------------------
# effects that are in no library
# ----------------------------------------------------------------------------------------------


@functools.cache
def _novel_exps(name: str) -> list:
    from novel_effects import simulate_novel
    from soft_model.sysid.experiment import Experiment

    out = []
    for kind in ("train", "val"):
        d = simulate_novel(name, kind)
        out.append(Experiment(f"{name}_{kind}", d["t"], d["U_meas"], d["t"], d["q_meas"]))
    return out


@functools.cache
def _fitted_baseline(name: str):  # type: ignore[no-untyped-def]
    """The baseline fitted on the train bag from the registry's start values, as soft-identify does."""
    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.sysid.fit import fit
    from soft_model.sysid.output_error import FitSettings
    from soft_model.tools.make_bags import sim_description

    desc = sim_description("none")
    start = _model(desc, {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE})
    return fit(start, [_novel_exps(name)[0]], FitSettings(n_workers=1)).model


# what names each effect: the law itself; for the drag also the cubic damping, which the held-out
# data of these bags do not tell from the square law (both dissipative, growing faster than linearly)
NAMES = {
    "paddle_drag": (
        "link1_curvature_x: qd*abs(qd)",
        "link1_curvature_y: qd*abs(qd)",
        "link1_curvature_x: qd^3",
        "link1_curvature_y: qd^3",
    ),
    "pressure_stiffening": ("link1_curvature_x: q*p1", "link1_curvature_y: q*p1"),
}


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["paddle_drag", "pressure_stiffening"])
def test_effect_in_no_library_is_unexplained_and_its_term_ranks_first(name: str) -> None:
    """The baseline refitted on the train bag absorbs what it can (a larger damping, a stiffer k_b);
    what is left is not noise, and the first term names the law with the right sign."""
    from soft_model.sysid.residual import analyze_residual

    train, test = _novel_exps(name)
    res = analyze_residual(_fitted_baseline(name), [train], [test])
    table = "; ".join(f"{t.label} {100 * t.error_reduction:.0f}% c={t.coefficient:.3g}" for t in res.terms)
    print(f"{name}: explained {res.explained}; {table}")
    assert not res.explained, res.tests
    assert res.terms and res.terms[0].label in NAMES[name], table
    assert res.terms[0].coefficient < 0, table  # dissipative drag / stiffening with pressure
    assert res.terms[0].error_reduction > 0.03, table


@pytest.mark.timeout(300)
def test_nothing_hidden_is_explained() -> None:
    from soft_model.sysid.residual import analyze_residual
    from soft_model.tools.make_bags import BASELINE_PARAMS, sim_description

    train, test = _exps([BAGS / "none_train", BAGS / "none_val"])
    res = analyze_residual(_model(sim_description("none"), BASELINE_PARAMS), [train], [test])
    assert res.explained, res.tests
    for j in res.tests:  # the bags' noise: 0.001 elongation, 0.2 1/m curvature (make_bags.NOISE)
        assert abs(j.noise_rms / (0.001 if "elongation" in j.joint else 0.2) - 1.0) < 0.12, j


@pytest.mark.timeout(300)
@pytest.mark.parametrize("effect", ["viscoelastic_creep"])
def test_library_effect_unexplained_without_it_explained_with_it(effect: str) -> None:
    from soft_model.sysid.residual import analyze_residual
    from soft_model.tools.make_bags import BASELINE_PARAMS, sim_description, true_effects

    train, test = _exps([BAGS / f"{effect}_train", BAGS / f"{effect}_val"])
    desc = sim_description(effect)
    without = analyze_residual(_model(desc, BASELINE_PARAMS), [train], [test])
    with_it = analyze_residual(_model(desc, true_effects(effect)), [train], [test])
    assert not without.explained, without.tests
    assert with_it.explained, with_it.tests


# ----------------------------------------------------------------------------------------------
# the command lines
# ----------------------------------------------------------------------------------------------


def _cli(mod: str, *args: str):  # type: ignore[no-untyped-def]
    import subprocess

    env = {"PYTHONPATH": str(REPO / "src" / "soft_model"), "PATH": "/usr/bin:/bin"}
    return subprocess.run(
        [sys.executable, "-m", mod, *args], capture_output=True, text=True, env=env, timeout=600
    )


def test_add_term_outside_the_vocabulary_is_one_line(tmp_path: Path) -> None:
    r = _cli(
        "soft_model.tools.identify_cli",
        str(BAGS / "none_train"),
        "--add-term",
        "link1_curvature_x: qd^2",
        "--out",
        str(tmp_path / "m.yaml"),
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert (
        len(lines) == 1 and "qd^2" in lines[0] and "qd*abs(qd)" in lines[0] and "dp1/dt..dp3/dt" in lines[0]
    )


@pytest.fixture(scope="module")
def diagnosed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """soft-diagnose on the creep pair with two models: the true baseline (creep hidden) and the true
    model (baseline + creep), without the ranking: JSON and report."""
    import yaml

    from soft_model.tools.make_bags import BASELINE_PARAMS, sim_description, true_effects

    d = tmp_path_factory.mktemp("diag")
    robot = sim_description("viscoelastic_creep").to_dict()
    (d / "base.yaml").write_text(yaml.safe_dump({"robot": robot, "effects": BASELINE_PARAMS}))
    (d / "creep.yaml").write_text(
        yaml.safe_dump({"robot": robot, "effects": true_effects("viscoelastic_creep")})
    )
    bags = [str(BAGS / "viscoelastic_creep_train"), str(BAGS / "viscoelastic_creep_val")]
    args = ["--model", str(d / "base.yaml"), "--model", str(d / "creep.yaml"), "--no-rank", "--quiet"]
    r = _cli(
        "soft_model.tools.diagnose_cli", *bags, *args, "--json", str(d / "d.json"), "--report", str(d / "rep")
    )
    assert r.returncode == 0, r.stderr
    (d / "stdout.txt").write_text(r.stdout)
    return {"dir": d, "json": d / "d.json", "html": d / "rep" / "index.html"}


def test_diagnose_json_has_the_residual_block(diagnosed: dict[str, Path]) -> None:
    """The block of CONTRACT section 6: creep hidden -> not explained, the true model -> explained."""
    import json

    j = json.loads(diagnosed["json"].read_text())
    res = j["residual"]
    assert set(res["noise_rms"]) == {"link1_elongation", "link1_curvature_x", "link1_curvature_y"}
    assert res["explained"] is False and res["terms"]
    for t in res["terms"]:
        assert {"joint", "term", "error_reduction"} <= set(t) and isinstance(t["error_reduction"], float)
    # the true model leaves far less: soft-diagnose simulates at the rate numerics.choose_rate picks,
    # finer than the 100 Hz trapezoid that made these bags, so it need not reach the noise exactly
    ratios = [max(t["residual_rms"] / t["noise_rms"] for t in m["residual"]["joints"]) for m in j["models"]]
    assert j["models"][0]["residual"]["explained"] is False and ratios[1] < 0.5 * ratios[0], ratios
    out = (diagnosed["dir"] / "stdout.txt").read_text()
    assert "STRUCTURE LEFT" in out and "--add-term" in out


CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)


def test_report_in_a_real_browser(diagnosed: dict[str, Path], tmp_path: Path) -> None:
    """Headless Debian Chromium loads the one-file report offline: no console error, every plotly
    figure rendered (its SVG in the DOM after the scripts ran), the sections present; a screenshot
    is written (benchmarks/results/report_screenshot.png is the one to look at)."""
    import re
    import shutil
    import subprocess

    exe = shutil.which("chromium")
    if exe is None:
        pytest.skip("chromium not installed: `make setup` installs it as root (apt-get install chromium)")
    page = diagnosed["html"]
    text = page.read_text()
    # self-contained: outside the inlined plotly.js (the page's first script) no external source
    head, rest = text.split("<script type='text/javascript'>", 1)
    ours = head + rest.split("</script>", 1)[1]
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", ours)
    n_divs = len(re.findall(r'<div id="m\d_[a-z0-9]+" class="plotly-graph-div"', text))
    assert n_divs >= 6
    # offline: every host name fails to resolve, so a fetch would show as a console error
    offline = "--host-resolver-rules=MAP * ~NOTFOUND"
    common = [
        exe,
        *CHROMIUM_FLAGS,
        offline,
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=20000",
    ]
    dom = subprocess.run(
        [*common, f"--user-data-dir={tmp_path / 'p1'}", "--dump-dom", page.as_uri()],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert dom.returncode == 0, dom.stderr[-2000:]
    console = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert not [ln for ln in console if re.search(r"error|uncaught", ln, re.I)], console
    assert dom.stdout.count('class="main-svg"') >= n_divs  # plotly drew every figure
    for section in (
        "Summary",
        "Measured vs simulated",
        "Where it fails",
        "Error against each regime",
        "What is left: the residual and its form",
        "zoomTo(",
    ):
        assert section in dom.stdout, section
    shot = tmp_path / "shot.png"
    r = subprocess.run(
        [
            *common,
            f"--user-data-dir={tmp_path / 'p2'}",
            "--window-size=1400,4200",
            f"--screenshot={shot}",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0 and shot.exists(), r.stderr[-2000:]
    from PIL import Image

    px = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert px.shape[0] >= 4000 and px.std() > 10.0  # not a blank page


def test_new_effect_skeleton_imports_registers_and_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """soft-new-effect writes a module and its test; the module registers, builds into a model that
    simulates, and its own tests pass (run here in-process)."""
    import importlib

    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.core.model import build_model
    from soft_model.tools.new_effect_cli import main

    terms = ["link1_curvature_x: qd*abs(qd)", "link1_curvature_y: q*p1", "link1_elongation: sign(qd)"]
    argv = ["fin_drag", "--out", str(tmp_path)] + [a for t in terms for a in ("--from-term", t)]
    assert main(argv) == 0
    assert main(argv) == 2  # the files exist: one line, nothing overwritten
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("fin_drag")
    test = importlib.import_module("test_effect_fin_drag")
    cls = mod.FinDrag
    assert cls.name == "fin_drag" and cls.theta_fields == ("c1", "c2", "c3")
    test.test_regressor_force_and_round_trip()
    test.test_jacobians_against_finite_differences()
    test.test_runs_in_a_model(monkeypatch)
    monkeypatch.setitem(REGISTRY, "fin_drag", cls)
    from soft_model.core.description import trunk_description

    desc = trunk_description()
    effects = {n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE}
    effects["fin_drag"] = {"c1": -1e-8, "c2": -1e-9, "c3": -1e-4}
    model = build_model(desc, effects)
    assert "fin_drag" in model.effects and model.effects["fin_drag"].bounds()[1][0] == 0.0
