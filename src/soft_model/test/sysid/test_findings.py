"""sysid.findings: rotated axes and rotated static gains against their known angles."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from soft_model.sysid.findings import actuation_rotation, signature_findings
from soft_model.sysid.signals import SignalSet, signal_scales

NAMES = ["link1_elongation", "link1_curvature_x", "link1_curvature_y"]


def test_rotated_measurement_is_reported_with_its_angle() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    w = 2 * math.pi / 20.0  # whole periods: mean-free signals, so the offset estimate is exactly 0
    qs = np.stack([0 * t, 5 * np.sin(3 * w * t), 3 * np.sin(5 * w * t)], axis=1)
    a = math.radians(30.0)
    qm = qs.copy()
    qm[:, 1] = math.cos(a) * qs[:, 1] - math.sin(a) * qs[:, 2]
    qm[:, 2] = math.sin(a) * qs[:, 1] + math.cos(a) * qs[:, 2]
    s = SignalSet("e", t, qm, qs, NAMES, t, np.zeros((len(t), 3)), lengths=np.array([0.064]))
    text = " ".join(f for _, f in signature_findings([s], signal_scales(qm), {}))
    assert "rotated by 30.0 deg" in text


def test_actuation_rotation_recovers_a_rotated_gain(trunk_model) -> None:  # type: ignore[no-untyped-def]
    """Curvature = g R(40 deg) (pushed direction of CONTRACT section 1) exactly: angle 40 deg, gain g."""
    desc = trunk_model.description
    lk = desc.links[0]
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 30.0, 0.02)
    U = np.abs(rng.normal(1e4, 5e3, (len(t), 3)))
    tx = -(U * np.cos(lk.bellow_angles)).sum(axis=1)
    ty = (U * np.sin(lk.bellow_angles)).sum(axis=1)
    a, g = math.radians(40.0), 2e-4
    q = np.stack(
        [0 * t, g * (math.cos(a) * tx - math.sin(a) * ty), g * (math.sin(a) * tx + math.cos(a) * ty)], 1
    )
    rot = actuation_rotation([SimpleNamespace(t_q=t, q=q, t_p=t, pressures=U)], desc, 0)
    assert math.degrees(rot.angle) == pytest.approx(40.0, abs=1e-6)
    assert rot.gain == pytest.approx(g, rel=1e-6) and rot.explained == pytest.approx(1.0, abs=1e-9)
