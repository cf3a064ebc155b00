"""``soft-characterize``: stiffness laws of the soft body from a hyper-elastic finite-element model.

    soft-characterize --geometry GEOMETRY.yaml --out MODEL.yaml [--json OUT.json] [--report DIR]
                      [--cache DIR]

CONTRACT section 7 (seed section 3.6.1-3.6.2): meshes the body (gmsh), solves the elongation,
bending and heading load sweeps quasi-statically (scikit-fem, ``soft_model.fem``), recovers the
PCC configuration of each load case by eq. 3.44, fits eq. 3.45-3.47 and writes a model file with
``hyperelastic_stiffening``, ``radial_asymmetry`` and the geometric ``pneumatic_actuation`` that
the stiffness was fitted against. Solves are cached in ``--cache`` (default
``~/.cache/soft_model/fem``) by the SHA-256 of geometry, material, mesh and load path.

Exit status 0 on success; 2 with one line on standard error for a bad geometry or material file.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml


def _die(msg: str, code: int = 2) -> int:
    print(f"soft-characterize: {msg}".replace("\n", " "), file=sys.stderr)
    return code


def model_effects(res: Any) -> dict[str, dict[str, Any]]:
    """Effects of the model file from a ``Characterization``."""
    e, b = res.elongation, res.bending
    gain = 0.0 if res.asymmetry is None else res.asymmetry.gain
    return {
        "gravity": {},
        "hyperelastic_stiffening": {"alpha": [[e.a_lin, e.a_nl, e.a_rate, b.a_lin, b.a_nl, b.a_rate]]},
        "radial_asymmetry": {"gain": [gain]},
        "pneumatic_actuation": {"a_eps": [res.a_eps], "a_kappa": [res.a_kappa]},
    }


def description(res: Any) -> Any:
    """Robot description of the characterized body (mass from density and solid volume)."""
    from soft_model.core.description import LinkDescription, RobotDescription

    g, mat = res.problem.geometry, res.problem.material
    solid = g.section_area() * g.chamber_length + 2.0 * g.cap_thickness * math.pi * g.outer_radius**2
    link = LinkDescription(
        length=g.length,
        mass=mat.density * solid,
        radius=g.outer_radius,
        bellows=g.chambers,
        bellow_area=g.chamber_area,
        bellow_radius=g.chamber_offset,
    )
    return RobotDescription(name=res.problem.name, gravity=(0.0, 0.0, 9.81), links=(link,))


def to_json(res: Any) -> dict[str, Any]:
    """The JSON of CONTRACT section 7 (plus the heading sweep and the backbone deviations)."""

    def row(c: Any) -> dict[str, Any]:
        q = c.pcc.q
        return {
            "pressure": c.pressure,
            "pressures": list(c.pressures),
            "eps": q[0],
            "kappa_x": q[1],
            "kappa_y": q[2],
            "beta": c.pcc.beta,
            "phi": c.pcc.phi,
            "pose_residual": c.pcc.residual,
            "backbone_deviation_mm": c.deviation.max_mm,
        }

    e, b = res.elongation, res.bending
    out = {s: [row(c) for c in res.cases if c.sweep == s] for s in ("elongation", "bending", "heading")}
    out["alpha"] = [[e.a_lin, e.a_nl, e.a_rate, b.a_lin, b.a_nl, b.a_rate]]
    out["asymmetry_gain"] = [0.0 if res.asymmetry is None else res.asymmetry.gain]
    out["fit"] = {"rms_force_elongation": e.rms_force, "rms_force_bending": b.rms_force,
                  "n_dofs": res.n_dofs, "a_eps": res.a_eps, "a_kappa": res.a_kappa}  # fmt: skip
    if res.asymmetry is not None:
        a = res.asymmetry
        out["fit"]["heading"] = {"rms_before": a.rms_before, "rms_after": a.rms_after,
                                 "harmonic_cos": a.harmonic_cos, "harmonic_sin": a.harmonic_sin}  # fmt: skip
    return out


def _law_response(law: Any, force: float, lever: float) -> float:
    """Strain x >= 0 with k(x) x lever = force (the fitted law's static response)."""
    from scipy.optimize import brentq

    if force <= 0.0:
        return 0.0
    return float(brentq(lambda s: law.stiffness(s) * s * lever - force, 0.0, 50.0))


def write_report(res: Any, folder: Path) -> list[Path]:
    """PNG figures: FEM load cases against the fitted laws (seed Fig. 3.7), backbone deviation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    folder.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for k, (sweep, law, key) in enumerate((("elongation", res.elongation, 0), ("bending", res.bending, 1))):
        cs = [c for c in res.cases if c.sweep == sweep]
        p = np.array([c.pressure for c in cs])
        x = np.array([c.pcc.q[0] if key == 0 else c.pcc.beta * np.sign(c.pressure) for c in cs])
        ax[k].plot(p / 1e3, x, "o", label="FEM (eq. 3.44)")
        gain = res.a_eps * res.problem.geometry.chambers if key == 0 else res.a_kappa
        lev = 1.0 if key == 0 else res.problem.geometry.length
        pp = np.linspace(p.min(), p.max(), 80)
        xs = [_law_response(law, abs(q) * gain, lev) * np.sign(q) for q in pp]
        ax[k].plot(pp / 1e3, xs, "-", label="fitted law (eq. 3.45/3.46)")
        ax[k].set_xlabel("pressure [kPa]")
        ax[k].set_ylabel("eps [-]" if key == 0 else "signed beta [rad]")
        ax[k].legend()
        ax[k].grid(True)
    dev = [c.deviation.max_mm for c in res.cases]
    ax[2].plot([c.pcc.beta for c in res.cases], dev, "o")
    ax[2].set_xlabel("beta [rad]")
    ax[2].set_ylabel("max |FEM centreline - PCC backbone| [mm]")
    ax[2].grid(True)
    fig.tight_layout()
    out = folder / "characterize.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return [out]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="soft-characterize", description=__doc__.splitlines()[0])
    ap.add_argument("--geometry", required=True, help="geometry and material YAML (CONTRACT section 7)")
    ap.add_argument("--out", required=True, help="model file to write")
    ap.add_argument("--json", help="load cases and fit as JSON")
    ap.add_argument("--report", help="folder for PNG figures")
    ap.add_argument("--cache", default=str(Path.home() / ".cache" / "soft_model" / "fem"), help="solve cache")
    ap.add_argument(
        "--regularization",
        metavar="K_EPS,K_KX,K_KY",
        help="seed Remark 3.5: add U* = 1/2 q^T K q, K = diag(...) > 0, to the eq. 3.44 recovery",
    )
    args = ap.parse_args(argv)
    from soft_model.fem.characterize import characterize
    from soft_model.fem.geometry import Problem

    try:
        data = yaml.safe_load(Path(args.geometry).read_text(encoding="utf-8"))
        problem = Problem.from_mapping(data)
    except FileNotFoundError:
        return _die(f"{args.geometry}: no such file")
    except (ValueError, yaml.YAMLError) as exc:
        return _die(f"{args.geometry}: {exc}")
    K = None
    if args.regularization:
        import numpy as np

        try:
            K = np.diag([float(v) for v in args.regularization.split(",")])
            from soft_model.fem.recovery import regularization_factor

            regularization_factor(K)
        except ValueError as exc:
            hint = "three numbers > 0, e.g. 1e-6,1e-8,1e-8"
            return _die(f"--regularization {args.regularization}: {exc} ({hint})")
    from tqdm import tqdm

    bar = tqdm(total=problem.loads.n_cases, desc="load cases", unit="case", file=sys.stderr)

    def tick(done: int, total: int) -> None:
        bar.update(done - bar.n)

    try:
        res = characterize(problem, Path(args.cache), tick, K)
    except (ValueError, RuntimeError) as exc:
        bar.close()
        return _die(f"{args.geometry}: {exc}")
    bar.close()
    from soft_model.tools.modelfile import make_model_file, save_model_file

    js = to_json(res)
    mf = make_model_file(description(res), model_effects(res), {"source": "soft-characterize", **js["fit"]})
    save_model_file(args.out, mf)
    if args.json:
        Path(args.json).write_text(json.dumps(js, indent=1), encoding="utf-8")
    if args.report:
        write_report(res, Path(args.report))
    e, b = res.elongation, res.bending
    print(
        f"alpha = [{e.a_lin:.4g}, {e.a_nl:.4g}, {e.a_rate:.4g}, {b.a_lin:.4g}, {b.a_nl:.4g}, {b.a_rate:.4g}]"
    )
    if res.asymmetry is not None:
        a = res.asymmetry
        m = problem.geometry.chambers
        print(f"asymmetry gain = {a.gain:.4g} (compliance harmonics cos {m}phi {a.harmonic_cos:+.3f}, "
              f"sin {m}phi {a.harmonic_sin:+.3f})")  # fmt: skip
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
