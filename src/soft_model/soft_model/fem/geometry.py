"""Descriptions of the finite-element problem: body geometry, material, mesh and load sweeps.

All frozen dataclasses validated in ``__post_init__``; a bad value raises one ``ValueError`` line
naming the key, the value and the limit (CONTRACT section 7 keys, SI units).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

MATERIAL_MODELS = ("saint_venant_kirchhoff", "neo_hookean")
POISSON_MAX = 0.49  # above this the displacement-only elements lock (no mixed formulation here)


def _num(where: str, value: Any) -> float:
    """A finite float or a one-line ValueError (YAML 1.1 reads ``8.0e7`` as a string: accepted)."""
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ValueError(f"{where}: got {value!r}, expected a finite number")
    return float(value)


def _check(where: str, value: float, ok: bool, limit: str) -> None:
    if not ok:
        raise ValueError(f"{where}: got {value!r}, expected {limit}")


@dataclass(frozen=True)
class BodyGeometry:
    """Parametric body: a cylinder between two solid end caps with m pressurised chambers.

    Attributes:
        length: rest length L between the outer faces of the end caps [m].
        outer_radius: outer radius R of the body [m].
        chambers: number m of chambers (bellows); chamber k at azimuth -phi_k, phi_k = (k-1) 2 pi / m
            (CONTRACT section 1), so pressurising it bends the body away from it.
        chamber_radius: radius r_c of a chamber's cross-section (at the fold roots) [m].
        chamber_offset: distance r_b of a chamber's axis from the body axis [m].
        cap_thickness: thickness of each solid end cap [m].
        convolutions: folds of the chamber wall along the length; 0 for straight chambers.
        convolution_depth: radial depth d of a fold [m]: the chamber radius runs between r_c and
            r_c + d (sinusoidal profile).
        wall_thickness: 0 (default): the body is a solid cylinder with the chambers cut out. > 0:
            the body is m separate bellows (shells of this wall thickness around the chambers,
            following the folds) joined only by the end caps (the thesis robot's layout).
    """

    length: float
    outer_radius: float
    chambers: int
    chamber_radius: float
    chamber_offset: float
    cap_thickness: float
    convolutions: int = 0
    convolution_depth: float = 0.0
    wall_thickness: float = 0.0

    def __post_init__(self) -> None:
        g = "geometry"
        for f in ("length", "outer_radius", "chamber_radius", "chamber_offset", "cap_thickness"):
            v = _num(f"{g}.{f}", getattr(self, f))
            object.__setattr__(self, f, v)
            _check(f"{g}.{f}", v, v > 0.0, "> 0")
        for f in ("convolution_depth", "wall_thickness"):
            v = _num(f"{g}.{f}", getattr(self, f))
            object.__setattr__(self, f, v)
            _check(f"{g}.{f}", v, v >= 0.0, ">= 0")
        for f in ("chambers", "convolutions"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{g}.{f}: got {v!r}, expected an integer")
        _check(f"{g}.chambers", self.chambers, 1 <= self.chambers <= 12, "an integer in [1, 12]")
        _check(f"{g}.convolutions", self.convolutions, 0 <= self.convolutions <= 40, "an integer in [0, 40]")
        _check(
            f"{g}.cap_thickness",
            self.cap_thickness,
            2.0 * self.cap_thickness < 0.9 * self.length,
            f"< {0.45 * self.length:.6g} (two caps thicker than the body: 2 cap_thickness < 0.9 length)",
        )
        reach = self.chamber_offset + self.max_chamber_radius + self.wall_thickness
        limit = self.outer_radius - self.chamber_offset - self.wall_thickness
        _check(
            f"{g}.chamber_radius",
            self.chamber_radius,
            reach < self.outer_radius,
            f"chamber_offset + chamber_radius + convolution_depth + wall_thickness < outer_radius "
            f"(chamber_radius + convolution_depth < {limit:.6g}: the chambers cut the outer wall)",
        )
        if self.chambers > 1:
            gap = 2.0 * self.chamber_offset * math.sin(math.pi / self.chambers)
            need = 2.0 * (self.max_chamber_radius + self.wall_thickness)
            _check(
                f"{g}.chamber_offset",
                self.chamber_offset,
                gap > need * 1.02,
                f"> {need * 1.02 / (2.0 * math.sin(math.pi / self.chambers)):.6g} (neighbouring chambers "
                "cut each other)",
            )
        if self.convolutions > 0 and self.convolution_depth <= 0.0:
            d = self.convolution_depth
            raise ValueError(f"{g}.convolution_depth: got {d!r}, expected > 0 with folds")

    @property
    def max_chamber_radius(self) -> float:
        """r_c + d [m] (the fold crests)."""
        return self.chamber_radius + (self.convolution_depth if self.convolutions > 0 else 0.0)

    @property
    def chamber_length(self) -> float:
        """Length of a chamber between the caps [m]."""
        return self.length - 2.0 * self.cap_thickness

    @property
    def chamber_area(self) -> float:
        """Effective pressurised area A_c of one chamber [m^2]: pi r_m^2 with the mean radius of the
        wall profile r_m = r_c + d/2 (r_c for straight chambers)."""
        r = self.chamber_radius + (0.5 * self.convolution_depth if self.convolutions > 0 else 0.0)
        return math.pi * r * r

    def chamber_centre(self, k: int) -> tuple[float, float]:
        """(x, y) [m] of chamber k (0-based) at azimuth -phi_k (CONTRACT section 1)."""
        phi = 2.0 * math.pi * k / self.chambers
        return self.chamber_offset * math.cos(phi), -self.chamber_offset * math.sin(phi)

    def section_area(self) -> float:
        """Solid cross-section A_s of the body between the caps [m^2] (straight chambers)."""
        if self.wall_thickness > 0.0:
            ro = self.chamber_radius + self.wall_thickness
            return self.chambers * math.pi * (ro * ro - self.chamber_radius**2)
        return math.pi * self.outer_radius**2 - self.chambers * math.pi * self.chamber_radius**2

    def section_inertia(self) -> float:
        """Second moment I of the solid cross-section about a diameter [m^4] (straight chambers;
        for m >= 3 equally spaced chambers it is the same about every diameter)."""
        if self.chambers < 3:
            raise ValueError(f"geometry.chambers: got {self.chambers}, expected >= 3 for an isotropic I")
        rc = self.chamber_radius
        hole = self.chambers * (math.pi * rc**4 / 4.0 + math.pi * rc * rc * self.chamber_offset**2 / 2.0)
        if self.wall_thickness > 0.0:
            ro = rc + self.wall_thickness
            shell = self.chambers * (math.pi * ro**4 / 4.0 + math.pi * ro * ro * self.chamber_offset**2 / 2.0)
            return shell - hole
        return math.pi * self.outer_radius**4 / 4.0 - hole


@dataclass(frozen=True)
class Material:
    """Isotropic hyper-elastic material (seed eq. 3.42-3.43).

    Attributes:
        model: ``saint_venant_kirchhoff`` (eq. 3.42) or ``neo_hookean`` (compressible,
            Psi = mu/2 (I1 - 3) - mu ln J + lambda/2 (ln J)^2).
        youngs_modulus: E0 [Pa].
        poisson_ratio: nu0 [-], in [0, 0.49].
        density: [kg/m^3] (gravity is off in the characterization; the mass goes to the model file).
    """

    model: str = "saint_venant_kirchhoff"
    youngs_modulus: float = 8.0e7
    poisson_ratio: float = 0.4
    density: float = 1200.0

    def __post_init__(self) -> None:
        m = "material"
        if self.model not in MATERIAL_MODELS:
            raise ValueError(f"{m}.model: got {self.model!r}, expected one of {list(MATERIAL_MODELS)}")
        object.__setattr__(self, "youngs_modulus", _num(f"{m}.youngs_modulus", self.youngs_modulus))
        object.__setattr__(self, "density", _num(f"{m}.density", self.density))
        object.__setattr__(self, "poisson_ratio", _num(f"{m}.poisson_ratio", self.poisson_ratio))
        e = self.youngs_modulus
        _check(f"{m}.youngs_modulus", e, 1.0e3 <= e <= 1.0e12, "in [1e3, 1e12] Pa")
        nu = _num(f"{m}.poisson_ratio", self.poisson_ratio)
        _check(f"{m}.poisson_ratio", nu, 0.0 <= nu <= POISSON_MAX, f"in [0, {POISSON_MAX}]")
        rho = _num(f"{m}.density", self.density)
        _check(f"{m}.density", rho, 1.0 <= rho <= 3.0e4, "in [1, 3e4] kg/m^3")

    @property
    def lame(self) -> tuple[float, float]:
        """(lambda, mu) [Pa] of eq. 3.43."""
        e, nu = float(self.youngs_modulus), float(self.poisson_ratio)
        return nu * e / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu))


@dataclass(frozen=True)
class MeshSettings:
    """Tetrahedral mesh controls.

    Attributes:
        size: target element edge length [m] (gmsh Mesh.MeshSizeMax).
        order: element order, 1 (linear tetrahedra) or 2 (quadratic; default, needed for bending).
    """

    size: float = 0.003
    order: int = 2

    def __post_init__(self) -> None:
        v = _num("mesh.size", self.size)
        _check("mesh.size", v, 1.0e-5 <= v <= 1.0, "in [1e-5, 1] m")
        _check("mesh.order", self.order, self.order in (1, 2), "1 or 2")


@dataclass(frozen=True)
class LoadSweeps:
    """The seed's quasi-static load sweeps (section 3.6.1) and the circumferential heading sweep.

    Attributes:
        elongation: gauge pressures [Pa] applied to all chambers together (seed: -20 ... 30 kPa).
        bending: gauge pressures [Pa] applied to chamber 1 alone (seed: -30 ... 80 kPa).
        heading_pressure: bending pressure level [Pa] of the heading sweep.
        headings: number of bending headings in [0, 2 pi) of the heading sweep (0 to skip it): the
            two chambers next to each heading share the load so that the actuation torque has the
            magnitude of ``heading_pressure`` on one chamber.
        steps_per_case: Newton load increments between neighbouring load cases.
    """

    elongation: tuple[float, ...] = (-20e3, -15e3, -10e3, -5e3, 5e3, 10e3, 15e3, 20e3, 25e3, 30e3)
    bending: tuple[float, ...] = (
        -30e3, -20e3, -10e3, 5e3, 10e3, 15e3, 20e3, 25e3, 30e3, 35e3, 40e3, 45e3,
        50e3, 55e3, 60e3, 65e3, 70e3, 75e3, 80e3,
    )  # fmt: skip
    heading_pressure: float = 40e3
    headings: int = 12
    steps_per_case: int = 1

    def __post_init__(self) -> None:
        for f in ("elongation", "bending"):
            vals = tuple(getattr(self, f))
            for v in vals:
                p = _num(f"loads.{f}", v)
                _check(f"loads.{f}", p, abs(p) <= 1.0e7 and p != 0.0, "nonzero pressures with |p| <= 1e7 Pa")
            if len(vals) < 2:
                raise ValueError(f"loads.{f}: got {list(vals)!r}, expected at least 2 pressures")
        _num("loads.heading_pressure", self.heading_pressure)
        _check("loads.headings", self.headings, 0 <= self.headings <= 72, "an integer in [0, 72]")
        _check("loads.steps_per_case", self.steps_per_case, 1 <= self.steps_per_case <= 20, "in [1, 20]")

    @property
    def n_cases(self) -> int:
        """Number of load cases."""
        return len(self.elongation) + len(self.bending) + self.headings


def _build(cls: type, where: str, data: Any, extra: Mapping[str, Any] | None = None) -> Any:
    """cls(**data) with unknown keys rejected as one line."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: got {data!r}, expected a mapping")
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}.{unknown[0]}: unknown key, expected one of {sorted(names)}")
    kw = dict(data)
    for k, v in (extra or {}).items():
        if k in kw:
            kw[k] = v(kw[k])
    try:
        return cls(**kw)
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class Problem:
    """One characterization problem: what ``soft-characterize`` reads from GEOMETRY.yaml."""

    geometry: BodyGeometry
    material: Material
    mesh: MeshSettings = MeshSettings()
    loads: LoadSweeps = LoadSweeps()
    name: str = "body"

    @classmethod
    def from_mapping(cls, data: Any) -> Problem:
        """From the parsed YAML {geometry, material, [mesh], [loads], [name]}; ValueError (one line)."""
        if not isinstance(data, Mapping):
            raise ValueError(f"geometry file: got {type(data).__name__}, expected a mapping")
        unknown = sorted(set(data) - {"geometry", "material", "mesh", "loads", "name"})
        if unknown:
            raise ValueError(f"{unknown[0]}: unknown section, expected geometry, material, mesh, loads, name")
        if "geometry" not in data:
            raise ValueError("geometry: missing, expected a mapping (CONTRACT section 7)")
        tup = {"elongation": lambda v: tuple(v), "bending": lambda v: tuple(v)}
        return cls(
            geometry=_build(BodyGeometry, "geometry", data["geometry"]),
            material=_build(Material, "material", data.get("material")),
            mesh=_build(MeshSettings, "mesh", data.get("mesh")),
            loads=_build(LoadSweeps, "loads", data.get("loads"), tup),
            name=str(data.get("name", "body")),
        )

    def to_mapping(self) -> dict[str, Any]:
        """Plain dict (the inverse of ``from_mapping``; also the cache key's source)."""

        def plain(obj: Any) -> dict[str, Any]:
            out = {}
            for f in fields(obj):
                v = getattr(obj, f.name)
                out[f.name] = list(v) if isinstance(v, tuple) else v
            return out

        return {
            "name": self.name,
            "geometry": plain(self.geometry),
            "material": plain(self.material),
            "mesh": plain(self.mesh),
            "loads": plain(self.loads),
        }
