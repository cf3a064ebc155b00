"""sysid.uncertainty: standard errors against ordinary least squares, warnings in words."""

from __future__ import annotations

import numpy as np
import pytest

from soft_model.sysid.uncertainty import parameter_uncertainty


def test_stderr_of_a_straight_line_matches_ols() -> None:
    rng = np.random.default_rng(1)
    x = np.linspace(0, 1, 4000)
    X = np.stack([x, np.ones_like(x)], axis=1)
    r = rng.normal(0, 0.1, len(x))  # residuals at the solution (white)
    scale = np.array([2.0, 0.5])  # parameters fitted in scaled coordinates z = theta / scale
    J = X * scale[None, :]
    u = parameter_uncertainty(
        J, scale, r, np.arange(2), ["a", "b"], np.array([1.0, 0.2]), np.full(2, -np.inf), np.full(2, np.inf)
    )
    s2 = float(r @ r) / (len(x) - 2)
    ols = np.sqrt(np.diag(s2 * np.linalg.inv(X.T @ X)))
    np.testing.assert_allclose(u.stderr, ols, rtol=0.06)  # (1 + rho)/(1 - rho) ~ 1 for white residuals
    assert u.corr[0, 1] == pytest.approx(-np.sqrt(3) / 2, abs=0.02)  # corr of slope and offset on [0, 1]
    assert not u.warnings


def test_proportional_columns_and_a_bound_are_reported() -> None:
    rng = np.random.default_rng(2)
    x = rng.normal(size=500)
    J = np.stack([x, 2 * x + 1e-6 * rng.normal(size=500)], axis=1)
    u = parameter_uncertainty(
        J,
        np.ones(2),
        rng.normal(0, 0.01, 500),
        np.arange(2),
        ["k", "a"],
        np.array([1.0, 0.0]),
        np.array([0.0, 0.0]),
        np.array([10.0, 1.0]),
    )
    text = " ".join(u.warnings)
    assert "k and a are 1.00 correlated: only a combination of them is identifiable" in text
    assert "a ended at its bound" in text
