"""Verification of the finite-element characterization (soft_model.fem, CONTRACT section 7).

Expected values come from beam theory (straight chambers, Poisson 0, small strain), from the work
of the pressure (energy balance), from exact PCC poses (eq. 3.44 inverse) and from laws with known
parameters (fit). Coarse meshes keep this module's CI time small.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_model.fem.geometry import BodyGeometry, LoadSweeps, Material, MeshSettings, Problem
from soft_model.fem.mesh import build_mesh
from soft_model.fem.recovery import end_cap_pose, pcc_configuration, pcc_pose
from soft_model.fem.solve import Solver, chamber_volumes, discretize, load_path, strain_energy

BEAM = BodyGeometry(
    length=0.08,
    outer_radius=0.015,
    chambers=3,
    chamber_radius=0.004,
    chamber_offset=0.008,
    cap_thickness=0.004,
)
BEAM_P = 100.0  # Pa: strains of 1e-5, the small-strain limit


def _tet_volume(points: np.ndarray, tets: np.ndarray) -> float:
    X = points[:, tets]
    a, b, c = X[:, 1] - X[:, 0], X[:, 2] - X[:, 0], X[:, 3] - X[:, 0]
    return float(np.abs(np.einsum("ij,ij->j", a, np.cross(b, c, axis=0))).sum() / 6.0)


@pytest.fixture(scope="module")
def beam_solver() -> Solver:
    body = build_mesh(BEAM, MeshSettings(size=0.006, order=2))
    return Solver(discretize(body, 2), Material(youngs_modulus=1.0e6, poisson_ratio=0.0))


@pytest.fixture(scope="module")
def beam_solutions(beam_solver: Solver) -> list[np.ndarray]:
    """All chambers at BEAM_P, then chamber 1 alone (the CLI's load path code)."""
    return load_path(beam_solver, [[BEAM_P] * 3, [BEAM_P, 0.0, 0.0]])


def test_straight_chambers_match_beam_theory(beam_solver: Solver, beam_solutions: list[np.ndarray]) -> None:
    """Poisson 0, 100 Pa: axial strain n p A_c/(E A_s) and bending angle p A_c r_b L_c/(E I), 10 %.

    Beam theory on the meshed cross-section: A_c from the meshed chamber volume, A_s and I from the
    meshed solid (the polygonal holes and outer wall of a coarse mesh have less area than circles).
    The caps neither stretch nor bend (the chamber pressure is self-equilibrated there), so the
    strained length is the chamber length L_c.
    """
    g, disc = BEAM, beam_solver.disc
    body = disc.mesh
    E, p, n = 1.0e6, BEAM_P, 3
    Lc = g.chamber_length
    Ac = float(chamber_volumes(beam_solver, np.zeros(disc.n_dofs)).mean()) / Lc
    A_out = (_tet_volume(body.points, body.tets) + n * Ac * Lc) / g.length
    As = A_out - n * Ac
    R2, r2 = A_out / math.pi, Ac / math.pi
    inertia = math.pi * R2 * R2 / 4.0 - n * (math.pi * r2 * r2 / 4.0 + Ac * g.chamber_offset**2 / 2.0)
    u_all, u_one = beam_solutions
    top = np.unique(body.mesh.facets[:, body.top_facets])
    ref = body.points[:, top]
    strain = float(disc.vertex_displacements(u_all)[2, top].mean()) / Lc
    expected_strain = n * p * Ac / (E * As)
    assert strain == pytest.approx(expected_strain, rel=0.10)
    gl = end_cap_pose(ref, disc.vertex_displacements(u_one)[:, top], g.length)
    angle = float(np.arccos(np.clip((np.trace(gl[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)))
    expected_angle = p * Ac * g.chamber_offset * Lc / (E * inertia)
    assert angle == pytest.approx(expected_angle, rel=0.10)
    # chamber 1 sits at +x: it bends the tip towards -x (CONTRACT section 1)
    assert gl[0, 3] < 0.0


def test_energy_equals_work_of_pressure(beam_solver: Solver, beam_solutions: list[np.ndarray]) -> None:
    """Small strain (Clapeyron): stored energy = 1/2 p dV of the loaded chamber, to 1 %.

    The strain energy is integrated from the stress field, the volume change from the deformed
    chamber walls: two different functionals of the discrete solution.
    """
    u_one = beam_solutions[1]
    dv = chamber_volumes(beam_solver, u_one) - chamber_volumes(beam_solver, np.zeros_like(u_one))
    work = 0.5 * BEAM_P * dv[0]
    assert dv[0] > 0.0 and abs(dv[1]) < 0.2 * dv[0]
    assert strain_energy(beam_solver, u_one) == pytest.approx(work, rel=0.01)


def test_eq_3_44_recovers_exact_pcc_poses() -> None:
    """The inverse kinematics of eq. 3.44 returns q for the exact PCC pose g(L, q)."""
    L = 0.0644
    for q in ([0.0, 0.0, 0.0], [0.02, 5.0, 0.0], [-0.01, -3.0, 8.0], [0.05, 20.0, -15.0]):
        fit = pcc_configuration(pcc_pose(np.array(q), L), L)
        assert np.allclose(fit.q, q, atol=1e-7), (q, fit.q)
        assert fit.residual < 1e-9
        assert fit.beta == pytest.approx(math.hypot(q[1], q[2]) * L * (1 + q[0]), abs=1e-8)


def test_remark_3_5_regularization_is_the_stationary_point_of_pose_error_plus_u_star() -> None:
    """With K > 0 the recovery minimizes 1/2 ||log(g^-1 g_FEM)||^2 + 1/2 q^T K q (seed Remark 3.5).

    Checked on the objective as the remark writes it, by central differences (not through the
    solver's stacked residual): its gradient vanishes at the result; a stiffer K pulls q towards 0;
    K -> 0 gives back the exact configuration; a K that is not positive definite is refused.
    """
    from soft_model.core.lie import inv_se3, log_se3

    L = 0.0644
    q_true = np.array([0.03, 12.0, -6.0])
    g_fem = pcc_pose(q_true, L)
    scale = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])

    def objective(q: np.ndarray, K: np.ndarray) -> float:
        r = scale * log_se3(inv_se3(pcc_pose(q, L)) @ g_fem)
        return 0.5 * float(r @ r) + 0.5 * float(q @ K @ q)

    norms = []
    for k in (1e-6, 1e-5, 1e-4):
        K = np.diag([1.0, k, k])
        q = np.array(pcc_configuration(g_fem, L, K).q)
        h = np.array([1e-7, 1e-5, 1e-5])
        steps = [h[i] * e for i, e in enumerate(np.eye(3))]
        grad = np.array([(objective(q + d, K) - objective(q - d, K)) / (2 * d.max()) for d in steps])
        # gradient relative to the size of the terms it balances (K q)
        assert np.all(np.abs(grad) < 1e-6 * np.maximum(np.abs(K @ q), 1e-9) + 1e-12), (k, grad, K @ q)
        norms.append(float(np.hypot(q[1], q[2])))
    assert norms[0] > norms[1] > norms[2] and norms[0] < float(np.hypot(q_true[1], q_true[2]))
    assert np.allclose(pcc_configuration(g_fem, L, np.diag([1e-14] * 3)).q, q_true, atol=1e-6)
    with pytest.raises(ValueError, match="positive definite"):
        pcc_configuration(g_fem, L, np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="symmetric"):
        pcc_configuration(g_fem, L, np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))


@pytest.mark.parametrize(
    ("section", "key", "value", "needle"),
    [
        ("geometry", "chamber_radius", 0.009, "cut the outer wall"),
        ("geometry", "cap_thickness", 0.04, "caps thicker than the body"),
        ("geometry", "chamber_offset", 0.004, "cut each other"),
        ("material", "poisson_ratio", 0.5, "in [0, 0.49]"),
        ("material", "youngs_modulus", -1.0, "in [1e3, 1e12] Pa"),
        ("material", "model", "mooney", "expected one of"),
    ],
)
def test_bad_input_is_one_line(section: str, key: str, value: object, needle: str) -> None:
    """One line naming the key, the value and the limit."""
    data = {
        "geometry": {
            "length": 0.0644, "outer_radius": 0.02, "chambers": 3, "chamber_radius": 0.005,
            "chamber_offset": 0.012, "cap_thickness": 0.004,
        },
        "material": {"model": "saint_venant_kirchhoff", "youngs_modulus": 8.0e7, "poisson_ratio": 0.4},
    }  # fmt: skip
    data[section][key] = value
    with pytest.raises(ValueError) as err:
        Problem.from_mapping(data)
    msg = str(err.value)
    assert "\n" not in msg and f"{section}.{key}" in msg and repr(value) in msg and needle in msg, msg


def test_load_sweeps_count() -> None:
    assert LoadSweeps().n_cases >= 40


def test_fit_recovers_a_known_stiffening_law() -> None:
    """Load cases made from k(x) = 30 + 20 (tanh(4 x)^2 - 1) (solved by root finding) give it back."""
    from scipy.optimize import brentq

    from soft_model.fem.fit import SweepData, fit_law

    a1, a2, a3, lever, gain = 30.0, 20.0, 4.0, 1.0, 1.0e-4
    p = np.linspace(-2.0e4, 3.0e4, 11)
    p = p[p != 0.0]

    def k(x: float) -> float:
        return a1 + a2 * (math.tanh(a3 * x) ** 2 - 1.0)

    def response(force: float) -> float:
        return brentq(lambda s: k(s) * s * lever - force, 0.0, 10.0)

    x = np.array([math.copysign(response(abs(q) * gain), q) for q in p])
    law = fit_law(SweepData(pressure=p, strain=x, force=gain * p, lever=np.full(p.size, lever)))
    assert (law.a_lin, law.a_nl, abs(law.a_rate)) == pytest.approx((a1, a2, a3), rel=1e-3)


def test_cli_bad_geometry_one_line_exit_2(tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    from pathlib import Path

    from soft_model.tools.characterize_cli import main

    geo = Path(str(tmp_path)) / "g.yaml"
    geo.write_text(
        "geometry: {length: 0.06, outer_radius: 0.015, chambers: 3, chamber_radius: 0.004,"
        " chamber_offset: 0.008, cap_thickness: 0.035}\nmaterial: {youngs_modulus: 8.0e7}\n"
    )
    assert main(["--geometry", str(geo), "--out", str(Path(str(tmp_path)) / "m.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "geometry.cap_thickness: got 0.035" in err and "thicker" in err
    assert not (Path(str(tmp_path)) / "m.yaml").exists()
