"""sysid.fit: recovery of known parameters, partial measurements, moving start, several experiments."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src" / "soft_model"))

from soft_model.sysid.experiment import Experiment  # noqa: E402
from soft_model.sysid.fit import fit  # noqa: E402
from soft_model.sysid.output_error import FitSettings  # noqa: E402


def _truth(
    duration: float,
    kind: str,
    seed: int,
    effects: dict | None = None,
    noise: float = 0.05,
    release: bool = False,
) -> tuple[Experiment, object]:
    """Simulate the make_bags true baseline; optional release from a bent state (moving at t = 0)."""
    from soft_model.core.integrate import TimeSettings, simulate
    from soft_model.core.model import build_model
    from soft_model.tools.make_bags import programme, sim_description, true_effects

    desc = sim_description("none")
    model = build_model(desc, effects or true_effects("none"))
    tf, Uf = programme(kind, 30.0)
    sel = tf <= duration + 0.1
    tf, Uf = tf[sel], Uf[sel]
    if release:
        Uf = np.zeros_like(Uf)
    t = np.arange(0.0, duration, 0.01)
    q0 = np.array([0.0, 6.0, -2.0]) if release else np.zeros(3)
    qd0 = np.array([0.0, -40.0, 10.0]) if release else np.zeros(3)
    res = simulate(model, tf, Uf, model.initial_state(q0, qd0, Uf[0]), t, TimeSettings(f_s=100.0))
    rng = np.random.default_rng(seed)
    q = np.asarray(res.q) + rng.normal(size=res.q.shape) * np.array([0.001, noise, noise])
    U = np.stack([np.interp(t, tf, Uf[:, b]) for b in range(3)], axis=1)
    return Experiment(f"{kind}{seed}", t, U, t, q), model


def _start(desc: object, scale: float = 1.25) -> object:
    from soft_model.core.model import build_model
    from soft_model.tools.make_bags import BASELINE_PARAMS

    eff = {k: dict(v) for k, v in BASELINE_PARAMS.items()}
    eff["linear_elasticity"] = {"k_e": [15.0 * scale], "k_b": [0.05 * scale]}
    eff["rayleigh_damping"] = {"r_eps": [3e-3 / scale], "r_kappa": [3e-7 * scale]}
    eff["pneumatic_actuation"] = {"a_eps": [6.5e-6 / scale], "a_kappa": [8.0e-8 * scale]}
    return build_model(desc, eff)


@pytest.mark.timeout(600)
def test_partial_measurement_and_two_experiments() -> None:
    """Only the curvatures measured (no elongation, no velocity, no tip), a forced run + a release."""
    forced, truth = _truth(10.0, "train", 1)
    forced.q[:, 0] = np.nan
    rel, _ = _truth(1.5, "train", 2, release=True)
    rel.q[:, 0] = np.nan
    start = _start(truth.description)
    res = fit(start, [forced, rel], FitSettings(max_nfev=8))
    p = dict(zip(res.names, res.theta, strict=True))
    ratio = p["linear_elasticity.k_b[0]"] / p["pneumatic_actuation.a_kappa[0]"]
    assert ratio == pytest.approx(0.05 / 8.0e-8, rel=0.05)
    assert p["linear_elasticity.k_b[0]"] == pytest.approx(0.05, rel=0.15)
    assert res.n_x0 > 0  # the release starts moving: its initial state was estimated
    q0, qd0 = res.x0[1].q0, res.x0[1].qd0
    assert q0[1] == pytest.approx(6.0, abs=0.3) and qd0[1] == pytest.approx(-40.0, rel=0.3)
    assert res.nrmse < 0.1
    assert np.all(np.isfinite(res.stderr)) and res.corr.shape == (len(res.names),) * 2


@pytest.mark.timeout(600)
def test_ratio_warning_in_plain_words() -> None:
    """Quasi-static forced data: stiffness and gain are only identifiable as a ratio."""
    forced, truth = _truth(8.0, "train", 3, noise=0.2)
    res = fit(_start(truth.description, 1.0), [forced], FitSettings(max_nfev=4))
    text = " ".join(res.warnings)
    assert "correlated" in text and "ratio" in text
    section = res.fit_section(["x"])
    assert section["correlations"] and section["parameters"]["linear_elasticity.k_b[0]"]["stderr"] > 0


def _hyper_truth() -> tuple[Experiment, object]:
    from soft_model.tools.make_bags import true_effects

    eff = true_effects("none")
    eff.pop("linear_elasticity")
    eff["hyperelastic_stiffening"] = {"alpha": [[22.0, 7.0, 10.0, 0.15, 0.1, 3.0]]}
    return _truth(12.0, "train", 5, effects=eff)


@pytest.mark.timeout(600)
def test_start_grid_finds_the_hyperelastic_rates() -> None:
    """The tanh rates a3, a6 start from the effect's grid (linear a1, a2, a4, a5 by equation error)."""
    from soft_model.sysid.models import with_effect
    from soft_model.sysid.starts import seed_candidate, switched_off

    exp, truth = _hyper_truth()
    base = _start(truth.description, 1.6)  # a linear k_b well above the true small-strain 0.05
    params, typical = switched_off(
        base, "hyperelastic_stiffening", seed_candidate(base, "hyperelastic_stiffening")
    )
    m = with_effect(base, "hyperelastic_stiffening", params)
    kw = dict(
        max_nfev=3,
        equation_error=False,
        free_effects=("hyperelastic_stiffening",),
        typical=tuple(typical.items()),
    )
    off = fit(m, [exp], FitSettings(start_grid=False, **kw))
    res = fit(m, [exp], FitSettings(**kw))
    grid = res.equation_error["start_grid"]
    assert grid["points"] == 16 and grid["accepted"]
    assert grid["cost_best"] < grid["cost_start"]
    assert res.cost < 0.5 * off.cost


def test_equation_error_holds_the_parameters_that_are_not_free() -> None:
    from soft_model.sysid.equation_error import equation_error
    from soft_model.sysid.models import model_effect_params

    exp, truth = _truth(8.0, "train", 4)
    start = _start(truth.description, 1.3)
    m, info = equation_error(start, [exp], free={"linear_elasticity.k_b[0]"})
    before, after = model_effect_params(start), model_effect_params(m)
    assert info["rows"] > 0
    assert after["linear_elasticity"]["k_b"] != before["linear_elasticity"]["k_b"]
    for eff in ("rayleigh_damping", "pneumatic_actuation"):
        assert after[eff] == before[eff]
    assert after["linear_elasticity"]["k_e"] == before["linear_elasticity"]["k_e"]


@pytest.mark.timeout(600)
def test_broyden_updates_fit_with_fewer_simulations() -> None:
    forced, truth = _truth(8.0, "train", 6)
    start = _start(truth.description)
    fd = fit(start, [forced], FitSettings(max_nfev=6, equation_error=False))
    br = fit(start, [forced], FitSettings(max_nfev=4, equation_error=False, broyden=2))
    assert br.n_sims < fd.n_sims
    assert br.cost <= 1.05 * fd.cost
    assert np.all(np.isfinite(br.stderr))


def test_fit_residuals_match_the_fit_and_change_with_the_rate() -> None:
    from soft_model.sysid.output_error import fit_residuals

    forced, truth = _truth(6.0, "train", 7)
    st = FitSettings(f_s=50.0, max_nfev=2, equation_error=False)
    res = fit(_start(truth.description), [forced], st)
    r50 = fit_residuals(res.model, [forced], st, res.x0)
    np.testing.assert_allclose(r50, res.residuals, rtol=0, atol=1e-12)
    r100 = fit_residuals(res.model, [forced], FitSettings(f_s=100.0), res.x0)
    assert r100.shape == r50.shape and not np.allclose(r100, r50)


@pytest.mark.timeout(600)
def test_equation_error_fits_friction_along_the_measured_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """coulomb_friction's state is a hysteresis of the motion (``path_states``): the equation error
    integrates it along the filtered measurements and fits mu with the baseline's linear
    parameters. From a start 40x too small: within 60 % of the truth on clean data, and at least
    5x up on data with the bags' noise (0.2 1/m; errors in the regressors bias every equation-error
    estimate low, the output error refines them). Without path states mu stays where it was."""
    from soft_model.core.effects.coulomb_friction import CoulombFriction
    from soft_model.core.integrate import TimeSettings, simulate
    from soft_model.core.model import build_model
    from soft_model.sysid.equation_error import equation_error
    from soft_model.sysid.models import model_effects, rebuild, with_effect
    from soft_model.tools.make_bags import programme, sim_description, true_effects

    true_fr = {"mu": [[0.04, 2.5e-4, 2.5e-4]], "slip": [[1.5e-3, 0.2, 0.2]]}
    desc = sim_description("coulomb_friction")
    truth = build_model(desc, {**true_effects("none"), "coulomb_friction": true_fr})
    tf, Uf = programme("train", 30.0, "slow")
    t = np.arange(0.0, 30.0, 0.01)
    x0 = truth.initial_state(np.zeros(3), None, Uf[0])
    res = simulate(truth, tf, Uf, x0, t, TimeSettings(f_s=100.0))
    U = np.stack([np.interp(t, tf, Uf[:, b]) for b in range(3)], axis=1)
    mu0 = [1e-3, 6e-6, 6e-6]
    start = with_effect(_start(desc, 1.0), "coulomb_friction", {"mu": [mu0], "slip": true_fr["slip"]})
    clean = Experiment("slow", t, U, t, np.asarray(res.q))
    fitted, info = equation_error(start, [clean], ridge=0.0)
    assert info["rows"] > 0
    mu = model_effects(fitted)["coulomb_friction"].mu.ravel()
    np.testing.assert_allclose(mu, [0.04, 2.5e-4, 2.5e-4], rtol=0.6)
    rng = np.random.default_rng(7)
    noisy = Experiment("slow", t, U, t, np.asarray(res.q) + rng.normal(size=res.q.shape) * [0.001, 0.2, 0.2])
    fitted, _ = equation_error(start, [noisy], ridge=0.0)
    assert np.all(model_effects(fitted)["coulomb_friction"].mu.ravel()[1:] > 5 * np.array(mu0[1:]))

    monkeypatch.setattr(CoulombFriction, "has_path_states", False)  # as a user's effect without them
    blind = rebuild(start, model_effects(start))
    fitted, _ = equation_error(blind, [clean], ridge=0.0)
    np.testing.assert_allclose(model_effects(fitted)["coulomb_friction"].mu.ravel(), mu0)


@pytest.mark.timeout(900)
def test_add_never_fits_its_training_data_worse_than_its_parent(tmp_path: Path) -> None:
    """``soft-identify --model base.yaml --add tip_payload`` on a recording with a hidden payload
    (issue 11: it once ended at training nrmse 0.150 against the baseline's 0.025): one of its
    starts is the parent's optimum with the payload at zero, from which the optimizer only accepts
    steps that lower the cost, so the winner's training cost is at most the parent's."""
    import yaml

    from soft_model.tools.identify_cli import main
    from soft_model.tools.make_bags import simulate_truth, write_bag

    bag = tmp_path / "payload"
    write_bag(bag, simulate_truth("tip_payload", "train", duration=8.0), "tip_payload", "train")
    base, add = tmp_path / "base.yaml", tmp_path / "add.yaml"
    assert main([str(bag), "--out", str(base), "--quiet", "--max-nfev", "4"]) == 0
    argv = [str(bag), "--model", str(base), "--add", "tip_payload", "--out", str(add), "--quiet"]
    assert main([*argv, "--max-nfev", "4"]) == 0
    fb = yaml.safe_load(base.read_text())["fit"]
    fa = yaml.safe_load(add.read_text())["fit"]
    assert len(fa["starts_tried"]) >= 3
    assert fa["starts_tried"][0]["start"].startswith("parent optimum")
    assert fa["cost"] <= fa["parent_cost"] * (1 + 1e-6)
    # the parent evaluated on the same data is the baseline's own fit (up to its fitted x0)
    assert fa["parent_cost"] <= 1.05 * fb["cost"]
    assert fa["nrmse"] <= 1.02 * fb["nrmse"]
    assert fa["parameters"]["tip_payload.mass"]["value"] >= 0.0
