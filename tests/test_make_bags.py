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
