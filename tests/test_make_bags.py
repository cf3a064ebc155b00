"""soft-make-bags: experiment designs per hidden effect (programmes, mounting, declared mass)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "soft_model"))

from soft_model.tools import make_bags as mb  # noqa: E402


@pytest.mark.parametrize("design", mb.DESIGNS)
def test_every_design_is_30_s_of_bounded_pressures_and_train_differs_from_val(design: str) -> None:
    out = {}
    for kind in ("train", "val"):
        t, U = mb.programme(kind, 30.0, design)
        assert U.shape == (len(t), 3)
        assert len(t) == 30000, (design, kind, len(t) / 1000.0)
        assert np.all(np.isfinite(U))
        assert U.min() >= -20e3 and U.max() <= 50e3
        out[kind] = U
    assert not np.allclose(out["train"], out["val"])


def test_standard_programme_is_unchanged() -> None:
    """The bags of the effects without their own design depend on it byte for byte."""
    k = 1000.0
    pr = mb._Programme()
    pr.hold(1.0, [0, 0, 0]).hold(3.0, [30 * k, 0, 0]).hold(2.0, [0, 0, 0])
    pr.hold(3.0, [0, 25 * k, 0]).hold(1.5, [0, 0, 0])
    pr.sweep(8.0, 5 * k, 30 * k, 0.4, 1.0, 0.15).hold(1.5, [0, 0, 0])
    pr.chirp(5.0, 2, 25 * k, 0.3, 3.0)
    pr.hold(3.0, [20 * k] * 3).hold(2.0, [0, 0, 0])
    t_ref, U_ref = pr.signal()
    t, U = mb.programme("train")
    assert np.array_equal(t, t_ref) and np.array_equal(U, U_ref)
    for e in ("none", "viscoelastic_creep", "sensor_bias", "sensor_misalignment"):
        assert mb.DESIGN.get(e, "standard") == "standard"


def test_descriptions_mounting_and_declared_mass() -> None:
    for e in ["none", *mb.HIDDEN]:
        d = mb.sim_description(e)
        assert d.name.endswith("_SIMULATED")
        want_g = (9.81, 0.0, 0.0) if e == "tip_payload" else (0.0, 0.0, 9.81)
        assert tuple(d.gravity) == want_g
        assert d.payload_mass == (0.05 if e == "actuator_lag" else 0.0)
        assert e == "none" or e in mb.WHAT


def test_unknown_design_or_kind_is_refused() -> None:
    with pytest.raises(ValueError):
        mb.programme("train", 30.0, "nope")
    with pytest.raises(ValueError):
        mb.programme("test")


# ----------------------------------------------------------------------------------------------
# the generic programme (one experiment for every effect, drawn from a seed)
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 7, 123])
def test_generic_programme_covers_every_segment_kind_within_the_limits(seed: int) -> None:
    for kind, dur in (("train", 60.0), ("val", 40.0)):
        g = mb.generic_programme(kind, seed)
        assert len(g.t) == int(dur * 1000) and g.pressures.shape == (len(g.t), 3)
        assert {s.kind for s in g.segments} == set(mb.SEGMENT_KINDS), (kind, seed)
        assert g.command.min() >= mb.LIMITS.p_min and g.command.max() <= mb.LIMITS.p_max
        # the regulator's first-order response of a bounded command stays within its bounds
        assert g.pressures.min() >= mb.LIMITS.p_min - 1e-6 and g.pressures.max() <= mb.LIMITS.p_max + 1e-6
        ends = [s.start + s.duration for s in g.segments]
        assert all(a.start >= 0 for a in g.segments) and max(ends) <= dur
        assert all(b.start >= e - 1e-9 for b, e in zip(g.segments[1:], ends[:-1], strict=False))


@pytest.mark.parametrize("seed", [2, 5])
def test_generic_segments_command_what_their_kind_says(seed: int) -> None:
    """Each segment's command, read back from the signal: which bellows move, sign, equality."""
    g = mb.generic_programme("train", seed)
    for s in g.segments:
        a, b = int(round(s.start * 1000)), int(round((s.start + s.duration) * 1000))
        c = g.command[a:b]
        active = np.flatnonzero(np.abs(c).max(axis=0) > 0)
        if s.kind in ("step_one", "hold", "release", "sweep_one", "chirp"):
            assert list(active) == list(s.bellows) and len(s.bellows) == 1, s
        if s.kind in ("elongation", "vacuum"):
            assert np.allclose(c[:, 0], c[:, 1]) and np.allclose(c[:, 1], c[:, 2]), s
            assert (c.min() < -5e3) if s.kind == "vacuum" else (c.min() >= 0 and c.max() > 10e3), s
        if s.kind in ("release", "hold"):
            # a large bend, then the bellow vented at once (free oscillation / recovery)
            drop = np.flatnonzero(np.diff(c[:, s.bellows[0]]) < -0.5 * s.level)
            assert len(drop) == 1, s
        if s.kind == "sweep_all":
            # a heading sweep: the bellows peak at different times (phases 0, 120, 240 deg)
            assert len(set(np.argmax(c, axis=0))) == 3, s
        if s.kind == "chirp":
            # zero crossings of the mean-free command get denser: the frequency rises
            x = c[:, s.bellows[0]] - c[:, s.bellows[0]].mean()
            zc = np.flatnonzero(np.diff(np.sign(x)) != 0)
            half = len(x) // 2
            assert np.sum(zc >= half) > 1.5 * np.sum(zc < half), s


def test_generic_programme_is_deterministic_given_the_seed_and_train_differs_from_val() -> None:
    a, b = mb.generic_programme("train", 4), mb.generic_programme("train", 4)
    assert np.array_equal(a.pressures, b.pressures) and a.segments == b.segments
    assert not np.allclose(a.pressures[:40000], mb.generic_programme("val", 4).pressures)
    assert not np.allclose(a.pressures, mb.generic_programme("train", 5).pressures)
    assert mb.draw_truth("actuator_lag", 4) == mb.draw_truth("actuator_lag", 4)
    assert mb.draw_truth("actuator_lag", 4) != mb.draw_truth("actuator_lag", 5)


@pytest.mark.parametrize("hidden", ["none", *mb.HIDDEN])
def test_drawn_truth_is_a_valid_model_near_the_library_values(hidden: str) -> None:
    from soft_model.core.model import build_model

    for seed in range(5):
        eff = mb.draw_truth(hidden, seed)
        build_model(mb.generic_description(hidden), eff)  # validated by the effects' constructors
        for name, params in mb.BASELINE_PARAMS.items():
            for p, v in params.items():
                ratio = np.asarray(eff[name][p], float) / np.asarray(v, float)
                assert np.all(np.abs(np.log(ratio)) <= mb.DRAW_SPREAD + 1e-12), (name, p, ratio)
        if hidden == "hyperelastic_stiffening":
            a1, a2, _, a4, a5, _ = eff[hidden]["alpha"][0]
            # at rest (tanh 0 = 0) the stiffness is the drawn baseline's, and it grows with strain
            assert a1 - a2 == pytest.approx(eff["linear_elasticity"]["k_e"][0])
            assert a4 - a5 == pytest.approx(eff["linear_elasticity"]["k_b"][0])
            assert a2 > 0 and a5 > 0
        if hidden == "actuator_lag":
            assert 0.05 <= eff[hidden]["time_constant"] <= 0.25


def test_generic_cli_refuses_a_too_short_duration(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert mb.main(["--out", str(tmp_path), "--programme", "generic", "--duration", "30"]) == 2
    assert "60 s" in capsys.readouterr().err


def test_a_pair_of_hidden_effects_is_drawn_from_the_seed_and_bad_labels_are_refused(tmp_path: Path) -> None:
    eff = mb.draw_truth("actuator_lag+viscoelastic_creep", 3)
    assert {"actuator_lag", "viscoelastic_creep"} <= set(eff) and len(eff) == len(mb.BASELINE_PARAMS) + 2
    assert eff != mb.draw_truth("actuator_lag+viscoelastic_creep", 4)
    for bad in ("nope", "actuator_lag+actuator_lag", "a+b+c"):
        with pytest.raises(ValueError):
            mb.draw_truth(bad, 0)
    assert mb.main(["--out", str(tmp_path), "--effect", "actuator_lag+viscoelastic_creep"]) == 2
