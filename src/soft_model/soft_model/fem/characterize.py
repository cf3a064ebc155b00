"""The seed's load sweeps on the finite-element body, recovery and fit (CONTRACT section 7).

Load paths (each from the unloaded body, pressures ramped through its cases in order):
elongation up (all chambers, positive pressures ascending) and down (negative, descending),
bending up and down (chamber 1 alone), and the heading sweep (bending torque of fixed magnitude
turned through ``headings`` directions, shared by the two chambers next to each heading).
Solves are cached by their inputs: a file per load path named by the SHA-256 of the problem
(geometry, material, mesh) and the path's pressures.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fit import GainFit, HeadingData, LawFit, SweepData, fit_gain, fit_law
from .geometry import Problem
from .mesh import build_mesh
from .recovery import (
    BackboneDeviation,
    PccFit,
    backbone_deviation,
    centreline,
    end_cap_pose,
    pcc_configuration,
)
from .solve import Solver, discretize, load_path


@dataclass(frozen=True)
class LoadCase:
    """One recovered load case.

    Attributes:
        sweep: ``elongation``, ``bending`` or ``heading``.
        pressures: chamber pressures [Pa], (m,).
        pressure: the sweep's pressure level [Pa] (the loaded chamber's, or the heading sweep's).
        pcc: eq. 3.44 result.
        deviation: FEM centreline against the PCC backbone.
    """

    sweep: str
    pressures: tuple[float, ...]
    pressure: float
    pcc: PccFit
    deviation: BackboneDeviation


@dataclass(frozen=True)
class Characterization:
    """Everything ``soft-characterize`` reports."""

    problem: Problem
    cases: tuple[LoadCase, ...]
    elongation: LawFit
    bending: LawFit
    asymmetry: GainFit | None
    a_eps: float
    a_kappa: float
    n_dofs: int


def heading_pressures(m: int, psi: float, level: float) -> np.ndarray:
    """Chamber pressures (m,) [Pa] whose actuation torque (CONTRACT eq. 3.27) points at heading psi
    with the magnitude of ``level`` on one chamber: the two chambers next to psi share it."""
    dirs = np.array([[-math.cos(2 * math.pi * k / m), math.sin(2 * math.pi * k / m)] for k in range(m)])
    target = level * np.array([math.cos(psi), math.sin(psi)])
    ang = np.arctan2(dirs[:, 1], dirs[:, 0])
    diff = np.angle(np.exp(1j * (ang - psi)))
    order = np.argsort(np.abs(diff))
    a, b = order[0], order[1] if m > 1 else order[0]
    if m == 1:
        return np.array([level])
    coef = np.linalg.lstsq(np.stack([dirs[a], dirs[b]], axis=1), target, rcond=None)[0]
    p = np.zeros(m)
    p[a], p[b] = max(coef[0], 0.0), max(coef[1], 0.0)
    return p


def load_paths(problem: Problem) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(sweep name, pressures per case (n, m), level per case (n,)) of every load path."""
    m = problem.geometry.chambers
    ld = problem.loads
    out = []
    for name, values, one in (("elongation", ld.elongation, False), ("bending", ld.bending, True)):
        vals = np.asarray(values, dtype=float)
        for part in (np.sort(vals[vals > 0]), np.sort(vals[vals < 0])[::-1]):
            if part.size:
                cases = np.zeros((part.size, m))
                if one:
                    cases[:, 0] = part
                else:
                    cases[:] = part[:, None]
                out.append((name, cases, part))
    if ld.headings:
        psi = np.arange(ld.headings) * 2 * math.pi / ld.headings
        cases = np.array([heading_pressures(m, s, ld.heading_pressure) for s in psi])
        out.append(("heading", cases, np.full(ld.headings, ld.heading_pressure)))
    return out


def cache_key(problem: Problem, cases: np.ndarray) -> str:
    """SHA-256 of the problem (without its loads) and one path's pressures."""
    data = problem.to_mapping()
    data.pop("loads")
    data.pop("name")
    data["path"] = np.round(np.asarray(cases, dtype=float), 6).tolist()
    data["steps"] = problem.loads.steps_per_case
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:24]


def characterize(
    problem: Problem,
    cache_dir: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    regularization: np.ndarray | None = None,
) -> Characterization:
    """Mesh, solve every load path (or read it from the cache), recover and fit.

    ``regularization``: Remark 3.5's K (3, 3) for the eq. 3.44 recovery (``pcc_configuration``).
    """
    g = problem.geometry
    body = build_mesh(g, problem.mesh)
    solver = Solver(discretize(body, problem.mesh.order), problem.material)
    disc = solver.disc
    top = np.unique(body.mesh.facets[:, body.top_facets])
    rest = centreline(body.points, body.tets, np.zeros_like(body.points), g.length)
    axis = rest * np.array([0.0, 0.0, 1.0])  # the ideal rest axis at the slices' heights
    paths = load_paths(problem)
    total = sum(len(c) for _, c, _ in paths)
    done = 0
    a_eps = g.length * g.chamber_area
    a_kappa = a_eps * g.chamber_offset
    cases: list[LoadCase] = []
    for name, pcases, levels in paths:
        us = _cached_path(solver, problem, pcases, cache_dir)
        for u, p, lev in zip(us, pcases, levels, strict=True):
            d = disc.vertex_displacements(u)
            g_fem = end_cap_pose(body.points[:, top], d[:, top], g.length)
            fit = pcc_configuration(g_fem, g.length, regularization)
            # centreline displacement on the ideal axis: a coarse mesh's slice centroids sit off it
            line = axis + centreline(body.points, body.tets, d, g.length) - rest
            cases.append(LoadCase(name, tuple(float(v) for v in p), float(lev), fit,
                                  backbone_deviation(line, fit.q, g.length)))  # fmt: skip
            done += 1
            if progress is not None:
                progress(done, total)
    el = [c for c in cases if c.sweep == "elongation"]
    bd = [c for c in cases if c.sweep == "bending"]
    elong = fit_law(SweepData(
        pressure=np.array([c.pressure for c in el]), strain=np.array([c.pcc.q[0] for c in el]),
        force=np.array([a_eps * g.chambers * c.pressure for c in el]), lever=np.ones(len(el))))  # fmt: skip
    bend = fit_law(SweepData(
        pressure=np.array([c.pressure for c in bd]), strain=np.array([c.pcc.beta for c in bd]),
        force=np.array([a_kappa * abs(c.pressure) for c in bd]),
        lever=np.array([g.length * (1.0 + c.pcc.q[0]) for c in bd])))  # fmt: skip
    hd = [c for c in cases if c.sweep == "heading"]
    gain = None
    if len(hd) >= 3:
        m = g.chambers
        phis = 2 * math.pi * np.arange(m) / m
        pr = np.array([c.pressures for c in hd])
        tau = a_kappa * np.stack([-(pr @ np.cos(phis)), pr @ np.sin(phis)], axis=1)
        gain = fit_gain(HeadingData(q=np.array([c.pcc.q for c in hd]), tau=tau, length=g.length, m=m), bend)
    return Characterization(problem, tuple(cases), elong, bend, gain, a_eps, a_kappa, disc.n_dofs)


def _cached_path(
    solver: Solver, problem: Problem, cases: np.ndarray, cache_dir: Path | None
) -> list[np.ndarray]:
    """Displacements of one load path, from ``cache_dir`` when solved before with the same inputs."""
    path = None if cache_dir is None else Path(cache_dir) / f"{cache_key(problem, cases)}.npz"
    if path is not None and path.is_file():
        with np.load(path) as z:
            u = z["u"]
        if u.shape == (len(cases), solver.disc.n_dofs):
            return list(u)
    us = load_path(solver, [list(c) for c in cases], steps=problem.loads.steps_per_case)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, u=np.array(us))
    return us
