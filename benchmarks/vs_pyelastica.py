"""Side-by-side run of this stack's PCC model and PyElastica (Cosserat rod) on one link.

Same geometry and material in both: the one-link robot of ``config/models/trunk_baseline.yaml``
(L = 64.4 mm, m = 17.3 g, solid disc of radius r = 13 mm), an isotropic material with Young's
modulus chosen so that the rod's bending stiffness equals the model's, ``E I = k_b L``
(I = pi r^4 / 4), incompressible (nu = 0.5, G = E / 3). On the PCC side the rod's own energy
``U = 1/2 k_e eps^2 + 1/2 k_b (kappa L)^2`` with ``k_e = E A L`` (benchmark effect
``rod_elasticity``); the contract's ``linear_elasticity`` (whose ``beta = kappa L (1 + eps)``
couples bending to stretch) is run as well and reported next to it. Base clamped, body hanging
along +z. Both models get the same mass-proportional damping (PyElastica:
``AnalyticalLinearDamper`` with a uniform rate gamma; PCC: Rayleigh ``r = gamma * diag(M(0))``),
gamma = 20 1/s (with gamma = 4 1/s the 40-element PyElastica rod of this stubby link blew up
after about 2 s).

Cases, in the same run:

* ``end_moment``: no gravity, a dead end moment about y ramped smoothly to ``k_b * 1 rad`` over
  0.5 s, held to T = 3 s; the exact Cosserat answer is a circular arc of 1 rad (reported too).
* ``gravity_release``: released at rest from a bent arc (kx = 0.8 rad / L) under gravity, T = 1.5 s
  (here the models differ physically: PCC keeps the curvature constant along the link).

Reported: tip difference in % of L (final, RMS and max over the run), CPU (process) time of each
simulator after a warm-up run that compiles both, and their ratio. PCC side: the trapezoid of
``soft_model.core.integrate.simulate`` on the compiled path (the benchmark effects return the fast
path's generic ``compiled_linear`` / ``compiled_tip_wrench`` forms), with the coarsest settings
of ``PCC_SETTINGS`` (magnus4; end moment N_s = 2, f_s = 25 Hz; gravity release N_s = 1,
f_s = 100 Hz) and their own discretization error against the PCC at N_s = 64, f_s = 2 kHz
reported next to it; CPU time = median of 5 runs (each ~1 ms). PyElastica side:
``PositionVerlet`` with 40 elements at its largest stable step, dt = 0.99 dx / sqrt(E / rho)
(dt = dx / c diverged in both cases; ``--dt-scan``), one run. The end-moment load profile is the
same table on both sides.

PyElastica is a benchmark-only dependency (``requirements-bench.txt``).

Usage: ``python benchmarks/vs_pyelastica.py [--json benchmarks/results/vs_pyelastica.json]``;
``--scan`` prints the PCC settings scan, ``--dt-scan`` PyElastica's step scan (no files written).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "soft_model"))

from soft_model.core.description import LinkDescription, RobotDescription  # noqa: E402
from soft_model.core.dynamics import Body, SpatialSettings, Workspace, mass_matrix  # noqa: E402
from soft_model.core.effects import REGISTRY  # noqa: E402
from soft_model.core.effects.base import (  # noqa: E402
    CompiledKernels,
    EffectBase,
    EvalContext,
    check_keys,
    compiled_linear,
    compiled_tip_wrench,
    tip_wrench_force,
)
from soft_model.core.integrate import TimeSettings, simulate  # noqa: E402
from soft_model.core.kinematics import backbone, pose, tip_position  # noqa: E402
from soft_model.core.model import build_model  # noqa: E402

L = 0.0644
MASS = 0.0173
R = 0.013
K_B = 0.009  # N m / rad, trunk_baseline.yaml
GAMMA = 20.0  # 1/s, mass-proportional damping rate of both models (PyElastica is unstable below ~10)
T_RAMP = 0.5
# PCC settings per case (scheme, N_s, f_s [Hz]): the coarsest of the scan (``--scan``: magnus4/rk2,
# N_s 1..8, f_s 20..200 Hz) whose own discretization error, against the PCC at N_s = 64 and
# f_s = 2 kHz, stays within about 0.1 % of L rms / 0.25 % max (end moment) and 0.3 % rms / 1 % max
# (gravity release, a fast swing); both are well below the PCC-PyElastica difference.
PCC_SETTINGS = {"end_moment": ("magnus4", 2, 25.0), "gravity_release": ("magnus4", 1, 100.0)}
PCC_FINE = ("magnus4", 64, 2000.0)
PCC_FORMER = ("magnus4", 8, 200.0)  # the settings of the first version of this benchmark, for reference
PCC_REPEAT = 5  # PCC runs take ~1 ms: its CPU time is the median of this many runs
# PyElastica dt = DT_FACTOR dx / sqrt(E / rho): its largest stable step (dt = dx / c, the CFL
# limit of the axial wave, blew up in both cases; 0.99 ran stable and within 0.16 % of L of 0.5)
DT_FACTOR = 0.99


# the load profile of the end moment, shared by both simulators: the half cosine 0 -> 1 over
# [0, T_RAMP] sampled every 1 ms and interpolated linearly (a table, so that the PCC effect runs
# compiled, fast.TIP_WRENCH; it differs from the cosine by < 3e-6)
RAMP_T = np.linspace(0.0, T_RAMP, 501)
RAMP_S = 0.5 - 0.5 * np.cos(np.pi * RAMP_T / T_RAMP)


def ramp(t: float) -> float:
    """Smooth 0 -> 1 over [0, T_RAMP] (the half-cosine table RAMP_T, RAMP_S), 1 after."""
    return float(np.interp(t, RAMP_T, RAMP_S))


@dataclass(frozen=True, eq=False)
class EndMoment(EffectBase):
    """Benchmark-only effect: a dead moment at the tip, ``F = J_tip[:3]^T R_tip^T m(t)``.

    Attributes:
        moment: tip moment in ``soft_base`` [N m], (3,), scaled by ``ramp(t)``.
    """

    name: ClassVar[str] = "end_moment"
    moment: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> EndMoment:
        check_keys(cls.name, params, ("moment",))
        return cls(**cls.dims(desc), moment=np.asarray(params["moment"], dtype=float).reshape(3))

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> EndMoment:
        return cls.from_params(desc, {"moment": [0.0, 0.0, 0.0]})

    def to_params(self) -> dict[str, Any]:
        return {"moment": [float(v) for v in self.moment]}

    def force(self, ctx: EvalContext) -> np.ndarray:
        # = J_tip[:3]^T R_tip^T (moment ramp(t))
        return tip_wrench_force(ctx, self.moment, np.zeros(3), RAMP_T, RAMP_S)

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((self.nq, self.nq)), np.zeros((self.nq, self.nq))

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """The same force in the fast path's generic tip-wrench form (runs compiled)."""
        return compiled_tip_wrench(self.moment, np.zeros(3), RAMP_T, RAMP_S)


@dataclass(frozen=True, eq=False)
class RodElasticity(EffectBase):
    """Benchmark-only effect: the Cosserat rod's linear elasticity in PCC coordinates.

    ``U = 1/2 k_e eps^2 + 1/2 k_b L^2 (kx^2 + ky^2)`` with curvature per unit rest length, i.e.
    without the ``(1 + eps)`` of the contract's ``beta`` (seed eq. 3.24): the energy of
    PyElastica's rod (``E I / 2 int kappa^2 ds_0``, ``E A / 2 int eps^2 ds_0``) for a PCC shape.
    Attributes:
        k_e: [J], k_b: [N m/rad], length: rest length [m].
    """

    name: ClassVar[str] = "rod_elasticity"
    k_e: float = 0.0
    k_b: float = 0.0
    length: float = 1.0

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> RodElasticity:
        check_keys(cls.name, params, ("k_e", "k_b"))
        return cls(
            **cls.dims(desc), k_e=float(params["k_e"]), k_b=float(params["k_b"]), length=desc.total_length
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> RodElasticity:
        return cls.from_params(desc, {"k_e": 1.0, "k_b": 0.01})

    def to_params(self) -> dict[str, Any]:
        return {"k_e": self.k_e, "k_b": self.k_b}

    def _K(self) -> np.ndarray:
        return np.diag([self.k_e, self.k_b * self.length**2, self.k_b * self.length**2])

    def force(self, ctx: EvalContext) -> np.ndarray:
        return -self._K() @ ctx.q

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        return self._K(), np.zeros((3, 3))

    def compiled_params(self) -> tuple[CompiledKernels, np.ndarray]:
        """The same force as a constant-coefficient linear term of the fast path (runs compiled)."""
        return compiled_linear(self._K())


REGISTRY.setdefault("end_moment", EndMoment)
REGISTRY.setdefault("rod_elasticity", RodElasticity)


def material() -> dict[str, float]:
    area = math.pi * R**2
    inertia = math.pi * R**4 / 4.0
    E = K_B * L / inertia
    return {
        "E": E,
        "G": E / 3.0,
        "density": MASS / (area * L),
        "k_b": K_B,
        "k_e": E * area * L,
        "area": area,
        "I": inertia,
    }


# ------------------------------------------------------------------------------------------ PCC


def pcc_model(
    gravity: float, moment: float, elasticity: str = "rod_elasticity", scheme: str = "magnus4", n_s: int = 8
):
    mat = material()
    desc = RobotDescription(
        name="link1",
        gravity=(0.0, 0.0, gravity),
        links=(LinkDescription(length=L, mass=MASS, radius=R),),
    )
    body = Body.from_description(desc, SpatialSettings(n_s, scheme))
    M0 = mass_matrix(body, Workspace(body), np.zeros(3))
    effects: dict[str, Any] = {
        "rod_elasticity": {"k_e": mat["k_e"], "k_b": mat["k_b"]},
        "rayleigh_damping": {"r_eps": [GAMMA * M0[0, 0]], "r_kappa": [GAMMA * M0[1, 1]]},
    }
    if elasticity == "linear_elasticity":
        del effects["rod_elasticity"]
        effects["linear_elasticity"] = {"k_e": [mat["k_e"]], "k_b": [mat["k_b"]]}
    if gravity:
        effects["gravity"] = {}
    if moment:
        effects["end_moment"] = {"moment": [0.0, moment, 0.0]}
    return build_model(desc, effects, SpatialSettings(n_s, scheme))


def run_pcc(
    gravity: float,
    moment: float,
    kx0: float,
    T: float,
    t_out: np.ndarray,
    elasticity: str = "rod_elasticity",
    settings: tuple[str, int, float] = ("magnus4", 8, 200.0),
    repeat: int = 1,
) -> tuple[np.ndarray, float, dict]:
    """PCC tip positions at t_out, median CPU time of ``repeat`` runs of ``simulate``, its info."""
    scheme, n_s, f_s = settings
    model = pcc_model(gravity, moment, elasticity, scheme, n_s)
    t_u = np.array([0.0, T])
    U = np.zeros((2, model.n_bellows))
    x0 = model.initial_state(np.array([0.0, kx0, 0.0]), None, U[0])
    cpu = []
    for _ in range(max(1, repeat)):
        t0 = time.process_time()
        res = simulate(model, t_u, U, x0, t_out, TimeSettings(f_s=f_s))
        cpu.append(time.process_time() - t0)
    tips = np.array([tip_position(model.body, q) for q in res.q])
    return tips, float(np.median(cpu)), res.info


# ----------------------------------------------------------------------------------- PyElastica


def run_elastica(
    gravity: float,
    moment: float,
    kx0: float,
    T: float,
    t_out: np.ndarray,
    n_elem: int = 40,
    dt_factor: float = DT_FACTOR,
    follower: bool = False,
) -> tuple[np.ndarray, float, float]:
    import elastica as ea

    class Sim(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping, ea.CallBacks):
        pass

    class TipMoment(ea.NoForces):
        def __init__(self, moment_lab: np.ndarray) -> None:
            super().__init__()
            self.moment_lab = moment_lab

        def apply_torques(self, system: Any, time: float = 0.0) -> None:
            # external torques are in the material frame of each element
            if follower:
                system.external_torques[..., -1] += self.moment_lab * ramp(float(time))
            else:
                Q = system.director_collection[..., -1]
                system.external_torques[..., -1] += Q @ (self.moment_lab * ramp(float(time)))

    mat = material()
    sim = Sim()
    rod = ea.CosseratRod.straight_rod(
        n_elem,
        np.zeros(3),
        np.array([0.0, 0.0, 1.0]),
        np.array([1.0, 0.0, 0.0]),
        L,
        R,
        mat["density"],
        youngs_modulus=mat["E"],
        shear_modulus=mat["G"],
    )
    if kx0:
        # bent initial arc: node positions and element directors of the PCC arc (unstretched)
        desc = RobotDescription(
            name="l", gravity=(0, 0, 0), links=(LinkDescription(length=L, mass=MASS, radius=R),)
        )
        body = Body.from_description(desc)
        q0 = np.array([0.0, kx0, 0.0])
        rod.position_collection[:] = backbone(body, q0, n_elem + 1).T
        for e in range(n_elem):
            Rm = pose(body, q0, (e + 0.5) * L / n_elem)[:3, :3]
            rod.director_collection[..., e] = Rm.T
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
    if gravity:
        sim.add_forcing_to(rod).using(ea.GravityForces, acc_gravity=np.array([0.0, 0.0, gravity]))
    if moment:
        sim.add_forcing_to(rod).using(TipMoment, moment_lab=np.array([0.0, moment, 0.0]))
    # stable explicit step: a fraction of the element length over the fastest (axial) wave speed
    dx = L / n_elem
    c = math.sqrt(mat["E"] / mat["density"])
    dt = dt_factor * dx / c
    n_steps = int(math.ceil(T / dt))
    dt = T / n_steps
    sim.dampen(rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=GAMMA, time_step=dt)
    sim.finalize()
    stepper = ea.PositionVerlet()
    tips = np.empty((t_out.size, 3))
    k_out = np.rint(t_out / dt).astype(int)
    t = 0.0
    j = 0
    t0 = time.process_time()
    for k in range(n_steps + 1):
        while j < k_out.size and k_out[j] == k:
            tips[j] = rod.position_collection[:, -1]
            j += 1
        if k == n_steps:
            break
        t = stepper.step(sim, t, dt)
    wall = time.process_time() - t0
    return tips, wall, dt


def compare(case: str, gravity: float, moment: float, kx0: float, T: float) -> dict[str, Any]:
    t_out = np.linspace(0.0, T, int(round(T * 200)) + 1)
    settings = PCC_SETTINGS[case]
    tip_p, wall_p, info_p = run_pcc(gravity, moment, kx0, T, t_out, settings=settings, repeat=PCC_REPEAT)
    tip_f, _, _ = run_pcc(gravity, moment, kx0, T, t_out, settings=PCC_FINE)
    _, wall_former, _ = run_pcc(gravity, moment, kx0, T, t_out, settings=PCC_FORMER, repeat=PCC_REPEAT)
    tip_c, _, _ = run_pcc(gravity, moment, kx0, T, t_out, "linear_elasticity", settings=settings)
    tip_e, wall_e, dt_e = run_elastica(gravity, moment, kx0, T, t_out)
    d = np.linalg.norm(tip_p - tip_e, axis=1) / L * 100.0
    ds = np.linalg.norm(tip_p - tip_f, axis=1) / L * 100.0
    df = np.linalg.norm(tip_f - tip_e, axis=1) / L * 100.0
    dc = np.linalg.norm(tip_c - tip_e, axis=1) / L * 100.0
    late = t_out >= T - 0.5
    out = {
        "case": case,
        "T_s": T,
        "tip_diff_final_percent_L": float(d[-1]),
        "tip_diff_rms_percent_L": float(np.sqrt(np.mean(d**2))),
        "tip_diff_max_percent_L": float(d.max()),
        "tip_diff_last_0.5s_mean_percent_L": float(d[late].mean()),
        "contract_linear_elasticity": {
            "tip_diff_final_percent_L": float(dc[-1]),
            "tip_diff_rms_percent_L": float(np.sqrt(np.mean(dc**2))),
            "tip_diff_max_percent_L": float(dc.max()),
            "pcc_tip_final_mm": (tip_c[-1] * 1e3).tolist(),
        },
        "pcc_settings": {"scheme": settings[0], "Ns": settings[1], "fs_hz": settings[2]},
        "pcc_path": info_p.get("path"),
        "pcc_newton_iterations": info_p.get("newton_iterations"),
        "pcc_self_error_vs_fine": {
            "fine": {"scheme": PCC_FINE[0], "Ns": PCC_FINE[1], "fs_hz": PCC_FINE[2]},
            "final_percent_L": float(ds[-1]),
            "rms_percent_L": float(np.sqrt(np.mean(ds**2))),
            "max_percent_L": float(ds.max()),
        },
        "pcc_fine_vs_pyelastica": {
            "final_percent_L": float(df[-1]),
            "rms_percent_L": float(np.sqrt(np.mean(df**2))),
            "max_percent_L": float(df.max()),
        },
        "pcc_cpu_s": wall_p,
        "pcc_cpu_repeats": PCC_REPEAT,
        "pcc_cpu_s_former_settings": {
            "scheme": PCC_FORMER[0],
            "Ns": PCC_FORMER[1],
            "fs_hz": PCC_FORMER[2],
            "cpu_s": wall_former,
            "speedup": wall_e / wall_former,
        },  # fmt: skip
        "pyelastica_cpu_s": wall_e,
        "speedup": wall_e / wall_p,
        "pyelastica_dt_s": dt_e,
        "pcc_tip_final_mm": (tip_p[-1] * 1e3).tolist(),
        "pyelastica_tip_final_mm": (tip_e[-1] * 1e3).tolist(),
        "t": t_out.tolist(),
        "pcc_tip_mm": (tip_p * 1e3).tolist(),
        "pyelastica_tip_mm": (tip_e * 1e3).tolist(),
    }
    print(
        f"{case:16s}: tip diff final {d[-1]:.3f} % of L, rms {out['tip_diff_rms_percent_L']:.3f} %, "
        f"max {d.max():.3f} %; CPU PCC {wall_p * 1e3:.2f} ms ({settings[0]}, N_s {settings[1]}, "
        f"{settings[2]:g} Hz, {info_p.get('path')} path; self error rms {np.sqrt(np.mean(ds**2)):.3f} %, "
        f"max {ds.max():.3f} %), PyElastica {wall_e:.3f} s (dt {dt_e:.3g} s) -> {out['speedup']:.0f}x"
        f" | contract linear_elasticity: final {dc[-1]:.3f} %, rms {np.sqrt(np.mean(dc**2)):.3f} %",
        flush=True,
    )
    return out


CASES = {"end_moment": (0.0, K_B * 1.0, 0.0, 3.0), "gravity_release": (9.81, 0.0, 0.8 / L, 1.5)}


def scan(pcc: bool, dt: bool) -> int:
    """Print the PCC settings scan (self error vs PCC_FINE, CPU) and/or PyElastica's dt scan."""
    for case, (g, m, kx0, T) in CASES.items():
        t_out = np.linspace(0.0, T, int(round(T * 200)) + 1)
        if pcc:
            fine, _, _ = run_pcc(g, m, kx0, T, t_out, settings=PCC_FINE)
            for scheme in ("magnus4", "rk2"):
                for n_s in (1, 2, 4, 8):
                    for f_s in (20.0, 25.0, 50.0, 100.0, 200.0):
                        tip, cpu, info = run_pcc(g, m, kx0, T, t_out, settings=(scheme, n_s, f_s), repeat=3)
                        d = np.linalg.norm(tip - fine, axis=1) / L * 100.0
                        print(
                            f"{case} PCC {scheme} N_s {n_s} f_s {f_s:g} Hz: self error final {d[-1]:.4f} "
                            f"rms {np.sqrt(np.mean(d**2)):.3f} max {d.max():.3f} % of L, "
                            f"CPU {cpu * 1e3:.2f} ms "
                            f"({info['path']})",
                            flush=True,
                        )
        if dt:
            ref = None
            for f in (0.5, 0.9, 0.95, 0.99, 1.0):
                with np.errstate(all="ignore"):
                    tip, cpu, dt_e = run_elastica(g, m, kx0, T, t_out, dt_factor=f)
                ref = tip if ref is None else ref
                dd = np.linalg.norm(tip - ref, axis=1).max() / L * 100.0
                verdict = "stable" if np.all(np.isfinite(tip)) and dd < 5.0 else "UNSTABLE"
                print(
                    f"{case} PyElastica dt factor {f}: dt {dt_e:.3g} s, CPU {cpu:.3f} s, {verdict} "
                    f"(max tip difference to factor 0.5: {dd:.3g} % of L)",
                    flush=True,
                )
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "vs_pyelastica.json")
    ap.add_argument("--scan", action="store_true", help="only scan the PCC settings (self error, CPU)")
    ap.add_argument("--dt-scan", action="store_true", help="only scan PyElastica's dt factor (stability)")
    args = ap.parse_args(argv)
    mat = material()
    load0 = [round(x, 2) for x in os.getloadavg()]
    # warm-up (numba compilation of both codes)
    for scheme in ("magnus4", "rk2") if args.scan else ("magnus4",):
        run_pcc(0.0, K_B * 1.0, 0.0, 0.05, np.linspace(0, 0.05, 3), settings=(scheme, 2, 100.0))
        run_pcc(9.81, 0.0, 0.5 / L, 0.05, np.linspace(0, 0.05, 3), settings=(scheme, 2, 100.0))
    run_elastica(9.81, K_B * 1.0, 0.5, 0.002, np.array([0.0, 0.002]))
    if args.scan or args.dt_scan:
        return scan(args.scan, args.dt_scan)
    cases = [compare(case, *CASES[case]) for case in CASES]
    em = cases[0]
    # exact Cosserat answer to the end moment (inextensible, unsheared circle of angle M L / (E I) = 1 rad)
    circle = np.array([L * (1.0 - math.cos(1.0)), 0.0, L * math.sin(1.0)])
    for key in ("pcc", "pyelastica"):
        em[f"{key}_vs_exact_circle_percent_L"] = float(
            np.linalg.norm(np.asarray(em[f"{key}_tip_final_mm"]) * 1e-3 - circle) / L * 100.0
        )
    em["contract_linear_elasticity"]["pcc_vs_exact_circle_percent_L"] = float(
        np.linalg.norm(np.asarray(em["contract_linear_elasticity"]["pcc_tip_final_mm"]) * 1e-3 - circle)
        / L
        * 100
    )
    em["exact_circle_tip_mm"] = (circle * 1e3).tolist()
    print(
        f"end moment vs the exact circle: PCC {em['pcc_vs_exact_circle_percent_L']:.2f} % of L "
        f"(contract linear_elasticity "
        f"{em['contract_linear_elasticity']['pcc_vs_exact_circle_percent_L']:.2f} %), "
        f"PyElastica {em['pyelastica_vs_exact_circle_percent_L']:.2f} % of L"
    )
    fast = min(c["speedup"] for c in cases) >= 100
    speeds = ", ".join(f"{c['case']}: {c['speedup']:.0f}x" for c in cases)
    close = em["tip_diff_final_percent_L"] <= 2.0
    goals = {
        "at least 100x faster than PyElastica": f"{'yes' if fast else 'no'} ({speeds})",
        "end-moment tip difference <= 2 % of L": f"{'yes' if close else 'no'} "
        f"(final {em['tip_diff_final_percent_L']:.2f} %)",
    }
    import elastica

    res = {
        "command": "python benchmarks/vs_pyelastica.py",
        "material": mat,
        "damping_rate_1_per_s": GAMMA,
        "pyelastica_version": getattr(elastica, "__version__", "1.0.0"),
        "loadavg": [load0, [round(x, 2) for x in os.getloadavg()]],
        "cases": cases,
        "goals": goals,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=1))
    lines = [
        "# PCC model vs PyElastica, one link (trunk geometry)",
        "",
        f"Command: `{res['command']}`. E = {mat['E']:.4g} Pa, G = E/3, rho = {mat['density']:.4g} kg/m^3, "
        f"k_b = {mat['k_b']} N m/rad, k_e = E A L = {mat['k_e']:.4g} J, damping rate {GAMMA} 1/s. "
        f"Load average {load0}.",
        "",
        "| case | tip diff final [% L] | rms [% L] | max [% L] | PCC settings | PCC CPU [ms] "
        "| PyElastica CPU [s] (dt) | speed-up |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        ps = c["pcc_settings"]
        lines.append(
            f"| {c['case']} | {c['tip_diff_final_percent_L']:.3f} | {c['tip_diff_rms_percent_L']:.3f} "
            f"| {c['tip_diff_max_percent_L']:.3f} | {ps['scheme']}, N_s {ps['Ns']}, {ps['fs_hz']:g} Hz "
            f"| {c['pcc_cpu_s'] * 1e3:.2f} | {c['pyelastica_cpu_s']:.3f} ({c['pyelastica_dt_s']:.3g} s) "
            f"| {c['speedup']:.0f}x |"
        )
    lines += [
        "",
        "PCC settings: the coarsest of `--scan` whose own error stays small; PCC own discretization "
        "error against N_s = 64, f_s = 2 kHz, and the fine PCC against PyElastica:",
        "",
        "| case | PCC self error final / rms / max [% L] | fine PCC vs PyElastica final / rms / max [% L] |",
        "|---|---|---|",
    ]
    for c in cases:
        se, fe = c["pcc_self_error_vs_fine"], c["pcc_fine_vs_pyelastica"]
        lines.append(
            f"| {c['case']} | {se['final_percent_L']:.4f} / {se['rms_percent_L']:.3f} "
            f"/ {se['max_percent_L']:.3f} "
            f"| {fe['final_percent_L']:.3f} / {fe['rms_percent_L']:.3f} / {fe['max_percent_L']:.3f} |"
        )
    lines += [
        "",
        f"PyElastica: 40 elements, PositionVerlet at its largest stable step dt = {DT_FACTOR} dx / "
        "sqrt(E / rho) (dt = dx / c diverged in both cases, `--dt-scan`), one run each. PCC: the "
        "compiled path (the benchmark's `rod_elasticity` and `end_moment` return the fast path's "
        f"generic linear and tip-wrench forms), CPU time the median of {PCC_REPEAT} runs. At the "
        f"benchmark's former PCC settings ({PCC_FORMER[0]}, N_s {PCC_FORMER[1]}, {PCC_FORMER[2]:g} Hz) "
        "the compiled PCC takes "
        + ", ".join(
            f"{c['case']} {c['pcc_cpu_s_former_settings']['cpu_s'] * 1e3:.2f} ms "
            f"({c['pcc_cpu_s_former_settings']['speedup']:.0f}x)"
            for c in cases
        )
        + ".",
        "",
        f"End moment, static tip vs the exact circle {np.round(em['exact_circle_tip_mm'], 2).tolist()} mm: "
        f"PCC {em['pcc_vs_exact_circle_percent_L']:.2f} % of L with the rod's energy, "
        f"{em['contract_linear_elasticity']['pcc_vs_exact_circle_percent_L']:.2f} % with the contract's "
        "linear_elasticity (its beta = kappa L (1 + eps) shortens the bent link by ~1 %); "
        f"PyElastica {em['pyelastica_vs_exact_circle_percent_L']:.2f} % of L (clamp of the first element, "
        "40 elements).",
        "Contract linear_elasticity instead of the rod's energy on the PCC side: tip difference "
        + ", ".join(
            f"{c['case']} final {c['contract_linear_elasticity']['tip_diff_final_percent_L']:.2f} % / "
            f"rms {c['contract_linear_elasticity']['tip_diff_rms_percent_L']:.2f} %"
            for c in cases
        )
        + ".",
        "Times are process CPU times (time.process_time) after a warm-up run that compiles both codes.",
    ]
    lines += ["", "Goals (issue 2, section 8):", ""] + [f"- {k}: {v}" for k, v in goals.items()] + [""]
    args.json.with_suffix(".md").write_text("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for a, c in zip(ax, cases, strict=True):
        t = np.asarray(c["t"])
        p = np.asarray(c["pcc_tip_mm"])
        e = np.asarray(c["pyelastica_tip_mm"])
        a.plot(t, p[:, 0], "b-", label="PCC x")
        a.plot(t, e[:, 0], "b--", label="PyElastica x")
        a.plot(t, p[:, 2], "r-", label="PCC z")
        a.plot(t, e[:, 2], "r--", label="PyElastica z")
        a.set(xlabel="t [s]", ylabel="tip [mm]", title=c["case"])
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.json.with_suffix(".png"), dpi=120)
    for k, v in goals.items():
        print(f"goal: {k}: {v}")
    print(f"wrote {args.json} (+ .md, .png)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
