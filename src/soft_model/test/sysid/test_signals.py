"""sysid.signals: derivatives against calculus, noise against a known white noise, steps, angles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_model.sysid.signals import (
    bending_angles,
    headings,
    noise_std,
    pressure_steps,
    signal_scales,
    smooth_derivative,
    time_since_step,
)


def test_smooth_derivative_of_a_sine_is_the_cosine() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    y = np.sin(2 * t)
    d1 = smooth_derivative(t, y, window_s=0.15, deriv=1)
    d2 = smooth_derivative(t, y, window_s=0.15, deriv=2)
    np.testing.assert_allclose(d1[10:-10], 2 * np.cos(2 * t[10:-10]), atol=2e-3)
    np.testing.assert_allclose(d2[10:-10], -4 * np.sin(2 * t[10:-10]), atol=2e-2)


def test_noise_std_recovers_white_noise_on_a_slow_signal() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 20.0, 0.01)
    y = np.stack([np.sin(t) + rng.normal(0, 0.05, len(t)), np.full(len(t), np.nan)], axis=1)
    s = noise_std(t, y)
    assert s[0] == pytest.approx(0.05, rel=0.1) and np.isnan(s[1])
    sc = signal_scales(y)
    assert sc[0] == pytest.approx(np.std(y[:, 0])) and sc[1] == 1.0


def test_pressure_steps_and_time_since() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    U = np.zeros((len(t), 3))
    U[t >= 2.0, 0] = 2e4
    U[t >= 6.0, 1] = 1e4
    steps = pressure_steps(t, U)
    assert len(steps) == 2
    assert steps[0] == pytest.approx(1.9, abs=0.11) and steps[1] == pytest.approx(5.9, abs=0.11)
    ts = time_since_step(np.array([1.0, 3.0, 7.0]), [2.0, 6.0])
    assert ts[0] == math.inf and ts[1] == pytest.approx(1.0) and ts[2] == pytest.approx(1.0)


def test_bending_angle_and_heading_follow_the_contract() -> None:
    q = np.array([[0.1, 3.0, 4.0], [0.0, 0.0, -2.0]])
    beta = bending_angles(q, np.full_like(q, np.nan), np.array([0.05]))
    np.testing.assert_allclose(beta[:, 0], [5.0 * 0.05 * 1.1, 2.0 * 0.05])
    np.testing.assert_allclose(headings(q, q)[:, 0], [math.atan2(4, 3), -math.pi / 2])
