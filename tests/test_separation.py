"""Separating experiments and the verdicts of the ranking (sysid/separation.py, sysid/verdicts.py)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "soft_model"))

from soft_model.sysid import separation as sep  # noqa: E402
from soft_model.sysid import verdicts as vd  # noqa: E402


def _desc():
    from soft_model.core.description import LinkDescription, RobotDescription

    return RobotDescription(
        name="trunk1_SIMULATED",
        gravity=(0.0, 0.0, 9.81),
        links=(LinkDescription(length=0.0644, mass=0.0173, radius=0.02),),
    )


BASE = {
    "gravity": {},
    "linear_elasticity": {"k_e": [15.0], "k_b": [0.05]},
    "rayleigh_damping": {"r_eps": [3.0e-3], "r_kappa": [3.0e-7]},
    "pneumatic_actuation": {"a_eps": [6.5e-6], "a_kappa": [8.0e-8]},
}


def test_regulator_response_is_the_discrete_first_order_step_response() -> None:
    cmd = np.zeros((300, 1))
    cmd[100:] = 1.0
    y = sep.regulator_response(cmd, 0.05, rate=1000.0)
    a = 1.0 - math.exp(-1.0 / 50.0)
    n = np.arange(1, 201)
    assert np.allclose(y[100:, 0], 1.0 - (1.0 - a) ** n)
    assert y[50 - 1 + 1, 0] == 0.0  # settled at the first command before the step
    # one time constant after the step: 1 - 1/e within the discretisation
    assert y[149, 0] == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)


def test_probe_inputs_stay_within_the_limits_and_chirps_sweep_their_band() -> None:
    lim = sep.ProgrammeLimits(p_min=-15e3, p_max=40e3, f_max=7.0)
    inputs = sep.probe_inputs(3, lim)
    assert {i.kind for i in inputs} == {"chirp", "step", "elongation", "vacuum"}
    for inp in inputs:
        t, u = inp.command(3)
        assert u.min() >= lim.p_min and u.max() <= lim.p_max, inp
        if inp.kind == "chirp":
            assert inp.f1 <= lim.f_max
            x = u[500:, inp.bellows[0]] - u[500:, inp.bellows[0]].mean()
            crossings = np.count_nonzero(np.diff(np.sign(x)) != 0)
            # mean frequency (f0 + f1) / 2 over 3.5 s: two zero crossings per period
            f_mean = crossings / 2 / 3.5
            assert f_mean == pytest.approx(0.5 * (inp.f0 + inp.f1), rel=0.15), inp
    assert "bellow 2" in sep.ProbeInput("chirp", (1,), 20e3, 4.5, 7.5).describe()
    assert "6 Hz chirp" in sep.ProbeInput("chirp", (1,), 20e3, 4.5, 7.5).describe()


def test_a_constant_sensor_offset_separates_by_offset_over_noise_on_every_input() -> None:
    """Two models that differ by an offset c on one of three signals: the RMS difference in noise
    units is c / sigma / sqrt(3) on any input (the dynamics are the same)."""
    from soft_model.core.model import build_model

    c, sigma = 0.6, 0.2
    biased = dict(BASE, sensor_bias={"offset": {"link1_curvature_x": c}})
    models = {"plain": build_model(_desc(), BASE), "biased": build_model(_desc(), biased)}
    inputs = [sep.ProbeInput("step", (0,), 40e3), sep.ProbeInput("vacuum", (0, 1, 2), -15e3)]
    res = sep.separating_experiment(models, np.array([0.001, sigma, sigma]), inputs=inputs)
    assert res.separation == pytest.approx(c / sigma / math.sqrt(3.0), rel=1e-6)
    assert res.input in inputs and "tells them apart" in res.text


def test_lag_and_damping_are_told_apart_by_a_dynamic_input_not_by_a_static_one() -> None:
    """A lag of 80 ms and a 3x larger damping: at rest under constant pressure both settle to the
    same static pose, so a long hold separates them less than a release into free oscillation."""
    from soft_model.core.model import build_model

    damped = dict(BASE, rayleigh_damping={"r_eps": [9.0e-3], "r_kappa": [9.0e-7]})
    lagged = dict(BASE, actuator_lag={"time_constant": 0.08})
    models = {"damped": build_model(_desc(), damped), "lag": build_model(_desc(), lagged)}
    noise = np.array([0.001, 0.2, 0.2])
    step = sep.ProbeInput("step", (1,), 45e3, duration=4.0)
    static = sep.ProbeInput("step", (1,), 45e3, duration=2.0)
    s_step = sep.separating_experiment(models, noise, inputs=[step]).separation
    # the same step observed only in its last 0.5 s of hold (settled): no difference left
    pa, pb = (sep.predict(m, static) for m in models.values())
    settled = slice(int(0.9 * sep.OUTPUT_RATE), int(1.5 * sep.OUTPUT_RATE))
    assert sep.separation(pa[settled], pb[settled], noise) < 0.2 * s_step
    text = sep.parameter_contrast("actuator_lag", lagged, damped)
    assert "rayleigh_damping" in text and "3.0x larger" in text and "0.08" in text


def _e(level: float, n: int = 400, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return level * (1.0 + 0.3 * rng.standard_normal(n)) ** 2


def test_two_significant_refits_within_noise_are_ambiguous_a_clearly_better_one_is_significant() -> None:
    base_e = _e(1.0, seed=1)
    a = vd.Refit("tip_payload", _e(0.3, seed=2), BASE, True, 0.45)
    b = vd.Refit("sensor_bias", _e(0.3, seed=3), BASE, True, 0.44)
    v = vd.decide(a, [a, b], base_e, BASE, BASE, block=20)
    assert v.verdict == "ambiguous" and v.ambiguous_with == ("sensor_bias",)
    c = vd.Refit("sensor_bias", _e(0.8, seed=3), BASE, True, 0.1)
    assert vd.decide(a, [a, c], base_e, BASE, BASE, block=20).verdict == "significant"


def test_a_refit_that_brings_a_collapsed_stiffness_back_is_absorbed() -> None:
    physical = BASE
    base = dict(BASE, linear_elasticity={"k_e": [15.0], "k_b": [0.05 / 6]})  # fell 6x
    cand = vd.Refit("tip_payload", _e(1.0, seed=5), BASE, False, 0.01)
    v = vd.decide(cand, [cand], _e(1.0, seed=6), base, physical, block=20)
    assert v.verdict == "absorbed" and v.absorbed_in == ("linear_elasticity",)
    assert "0.17x" in v.reason


def test_a_candidate_that_trades_the_damping_within_noise_is_ambiguous_with_it() -> None:
    base = dict(BASE, rayleigh_damping={"r_eps": [9.0e-3], "r_kappa": [9.0e-7]})
    with_lag = dict(BASE, actuator_lag={"time_constant": 0.08})
    cand = vd.Refit("actuator_lag", _e(1.0, seed=7), with_lag, False, 0.0)
    v = vd.decide(cand, [cand], _e(1.0, seed=8), base, BASE, block=20)
    assert v.verdict == "ambiguous" and v.ambiguous_with == ("rayleigh_damping",)
    # the same candidate without trading anything: nothing to say
    plain = vd.Refit(
        "actuator_lag", _e(1.0, seed=7), dict(BASE, actuator_lag={"time_constant": 1e-4}), False, 0.0
    )
    assert vd.decide(plain, [plain], _e(1.0, seed=8), BASE, BASE, block=20).verdict == "not significant"
    # worse than the model without it beyond noise: not significant whatever it trades
    worse = vd.Refit("actuator_lag", _e(2.0, seed=7), with_lag, False, -0.4)
    assert vd.decide(worse, [worse], _e(1.0, seed=8), base, BASE, block=20).verdict == "not significant"


def test_candidates_within_reach_of_the_leader_are_refitted_too() -> None:
    """Baseline training cost 100; the leader's pre-fit lowers it by 50: a fall of 20 is within a
    quarter of that (12.5), a fall of 5 is not; a failed fit never is; the cap counts the taken."""
    from soft_model.sysid.ranking import (
        CandidateFit,
        CandidateJob,
        CandidateResult,
        RankSettings,
        within_reach,
    )

    res = np.full(200, 1.0)  # 0.5 * sum = 100
    job0 = CandidateJob("", None, [], [], np.ones(3), RankSettings(), res, 4, np.ones(3), "pre")  # type: ignore[arg-type]

    def fit(name: str, cost: float) -> CandidateFit:
        return CandidateFit(CandidateResult(name, 0.0, False, 0.0, 0.0, 1, {}), cost, None)

    ranked = [fit("lead", 50.0), fit("near", 80.0), fit("far", 95.0), fit("failed", float("inf"))]
    got = within_reach(ranked, job0, RankSettings(reach=0.25, n_reach=3), {id(ranked[0])})
    assert [f.result.effect for f in got] == ["near"]
    assert within_reach(ranked, job0, RankSettings(reach=0.25, n_reach=1), {id(ranked[0])}) == []
    assert [
        f.result.effect for f in within_reach(ranked, job0, RankSettings(reach=0.05, n_reach=4), set())
    ] == [
        "lead",
        "near",
        "far",
    ]
