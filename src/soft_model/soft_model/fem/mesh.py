"""Tetrahedral mesh of the parametric body with gmsh (OCC kernel) and its boundary sets.

The body (``geometry.BodyGeometry``) is built with OpenCASCADE booleans: a cylinder of the outer
radius (or, with ``wall_thickness > 0``, two end-cap discs joined by m bellow shells) minus m
chamber voids. A chamber void is a cylinder, or with convolutions the solid of revolution of the
sinusoidal wall profile r(z) = r_c + d/2 (1 - cos(2 pi n s)), s = (z - z0)/(z1 - z0), about the
chamber's axis. gmsh meshes it with linear tetrahedra of ``MeshSettings.size``; scikit-fem takes
the nodes and tetrahedra (higher-order elements are built on them by scikit-fem). Boundary facets
are classified geometrically: base (z = 0, clamped), top (z = L, the end cap's outer face), and the
walls of each chamber.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import BodyGeometry, MeshSettings


@dataclass(frozen=True, eq=False)
class BodyMesh:
    """Mesh and boundary sets.

    Attributes:
        points: (3, n_nodes) reference node coordinates [m].
        tets: (4, n_tets) node indices of the linear tetrahedra.
        base_facets: skfem facet indices of the clamped face z = 0.
        top_facets: skfem facet indices of the end cap's outer face z = L.
        chamber_facets: per chamber, skfem facet indices of its walls (normals point into it).
        mesh: the ``skfem.MeshTet``.
    """

    points: np.ndarray
    tets: np.ndarray
    base_facets: np.ndarray
    top_facets: np.ndarray
    chamber_facets: tuple[np.ndarray, ...]
    mesh: object

    @property
    def n_nodes(self) -> int:
        """Number of mesh vertices."""
        return int(self.points.shape[1])


def wall_radius(geom: BodyGeometry, z: np.ndarray) -> np.ndarray:
    """Chamber wall radius r(z) [m] at heights z [m] (r_c outside the chamber's length)."""
    z = np.asarray(z, dtype=float)
    if geom.convolutions == 0:
        return np.full_like(z, geom.chamber_radius)
    z0, z1 = geom.cap_thickness, geom.length - geom.cap_thickness
    s = np.clip((z - z0) / (z1 - z0), 0.0, 1.0)
    fold = 1.0 - np.cos(2.0 * math.pi * geom.convolutions * s)
    return geom.chamber_radius + 0.5 * geom.convolution_depth * fold


def _revolved(occ: object, geom: BodyGeometry, k: int, z0: float, z1: float, offset: float) -> int:
    """OCC volume tag: solid of revolution of r(z) + offset over [z0, z1] about chamber k's axis."""
    cx, cy = geom.chamber_centre(k)
    phi = 2.0 * math.pi * k / geom.chambers
    ux, uy = math.cos(phi), -math.sin(phi)
    if geom.convolutions == 0:
        return occ.addCylinder(cx, cy, z0, 0.0, 0.0, z1 - z0, geom.chamber_radius + offset)
    n = max(16, 10 * geom.convolutions + 1)
    zs = np.linspace(z0, z1, n)
    rs = wall_radius(geom, zs) + offset
    pts = [occ.addPoint(cx + r * ux, cy + r * uy, z) for r, z in zip(rs, zs, strict=True)]
    a0 = occ.addPoint(cx, cy, z0)
    a1 = occ.addPoint(cx, cy, z1)
    lines = [occ.addLine(a0, pts[0]), occ.addSpline(pts), occ.addLine(pts[-1], a1), occ.addLine(a1, a0)]
    face = occ.addPlaneSurface([occ.addCurveLoop(lines)])
    out = occ.revolve([(2, face)], cx, cy, 0.0, 0.0, 0.0, 1.0, 2.0 * math.pi)
    return next(tag for dim, tag in out if dim == 3)


def _build_body(occ: object, geom: BodyGeometry) -> None:
    """Create the body volume in the current gmsh model (one volume after the booleans)."""
    L, t = geom.length, geom.cap_thickness
    voids = [(3, _revolved(occ, geom, k, t, L - t, 0.0)) for k in range(geom.chambers)]
    if geom.wall_thickness > 0.0:
        w = geom.wall_thickness
        caps = [(3, occ.addCylinder(0, 0, 0, 0, 0, t, geom.outer_radius)),
                (3, occ.addCylinder(0, 0, L - t, 0, 0, t, geom.outer_radius))]  # fmt: skip
        shells = [(3, _revolved(occ, geom, k, 0.5 * t, L - 0.5 * t, w)) for k in range(geom.chambers)]
        body, _ = occ.fuse(caps[:1], caps[1:] + shells)
    else:
        body = [(3, occ.addCylinder(0, 0, 0, 0, 0, L, geom.outer_radius))]
    occ.cut(body, voids)
    occ.synchronize()


def build_mesh(geom: BodyGeometry, settings: MeshSettings) -> BodyMesh:
    """Mesh the body with gmsh and classify its boundary facets.

    Raises ValueError (one line) when gmsh cannot mesh the geometry.
    """
    import gmsh  # layering: gmsh is a dependency of the fem layer only
    import skfem

    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("body")
        _build_body(gmsh.model.occ, geom)
        gmsh.option.setNumber("Mesh.MeshSizeMax", settings.size)
        gmsh.option.setNumber("Mesh.MeshSizeMin", settings.size / 3.0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 6)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, etags = gmsh.model.mesh.getElementsByType(4)
    except Exception as exc:  # gmsh raises plain Exception with its log line
        raise ValueError(f"geometry: gmsh could not mesh the body ({str(exc).splitlines()[0]})") from None
    finally:
        gmsh.finalize()
    if len(etags) == 0:
        raise ValueError("geometry: gmsh produced no tetrahedra (the body is empty or not closed)")
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    tets = index[np.asarray(etags, dtype=np.int64).reshape(-1, 4)]
    used = np.unique(tets)
    remap = np.full(tags.size, -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    pts = np.asarray(coords, dtype=float).reshape(-1, 3)[used].T.copy()
    t = remap[tets].T.copy()
    mesh = skfem.MeshTet(pts, t)
    return _classify(geom, mesh, settings.size)


def _classify(geom: BodyGeometry, mesh: object, size: float) -> BodyMesh:
    """Boundary facets of the base, the top and each chamber's walls."""
    bf = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, bf]].mean(axis=1)
    L = geom.length
    tol = 1e-6 * L
    base = bf[np.abs(mid[2]) < tol]
    top = bf[np.abs(mid[2] - L) < tol]
    z0, z1 = geom.cap_thickness, L - geom.cap_thickness
    if geom.wall_thickness > 0.0:
        tol_r = 0.45 * geom.wall_thickness
    else:
        tol_r = 0.45 * (geom.outer_radius - geom.chamber_offset - geom.max_chamber_radius)
    tol_r = min(tol_r, 0.45 * size)
    inside_z = (mid[2] > z0 - tol) & (mid[2] < z1 + tol)
    rz = wall_radius(geom, mid[2])
    chambers = []
    for k in range(geom.chambers):
        cx, cy = geom.chamber_centre(k)
        d = np.hypot(mid[0] - cx, mid[1] - cy)
        sel = bf[inside_z & (d < rz + tol_r)]
        if sel.size == 0:
            raise ValueError(f"geometry: chamber {k + 1} has no wall facets (mesh.size {size} too coarse?)")
        chambers.append(sel)
    if base.size == 0 or top.size == 0:
        raise ValueError("geometry: no base or top face found in the mesh")
    return BodyMesh(
        points=mesh.p,
        tets=mesh.t,
        base_facets=base,
        top_facets=top,
        chamber_facets=tuple(chambers),
        mesh=mesh,
    )
