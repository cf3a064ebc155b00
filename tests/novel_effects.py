"""Effects that are in no library, for the residual tests, the benchmark and the tutorial (section 5).

Two physical effects the registry does not know, simulated like ``soft-make-bags`` simulates the
library's (the same pressure programmes, the same measurement noise), so that the residual
analysis meets something it cannot name:

* ``paddle_drag``: quadratic drag of a cruciform paddle at the tip (two crossed flat plates,
  normal to the tip frame's x and y axes) moving through water: each plate feels
  ``-c |v_n| v_n`` along its normal, v_n the tip velocity's component along it, mapped to the joints
  by ``J_tip^T`` (c = 0.5 rho C_d A [N s^2/m^2]).
* ``pressure_stiffening``: bellow 1 feeds a stiffening chamber, the bending stiffness grows with
  its pressure: ``f_kappa = -k_p p_1 kappa`` on both curvatures of link 1 [N m^2 per Pa].

Run as a script to write a train/val bag pair with one of them hidden::

    python tests/novel_effects.py --effect paddle_drag --out /tmp/novel
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "soft_model"))

from soft_model.core.description import RobotDescription  # noqa: E402
from soft_model.core.effects.base import EffectBase, EvalContext, check_keys, scalar  # noqa: E402


@dataclass(frozen=True, eq=False)
class PaddleDrag(EffectBase):
    """Quadratic fluid drag of a cruciform tip paddle: sum over n = tip x, y of J_n^T (-c |v_n| v_n).

    Attributes:
        c: drag constant 0.5 rho C_d A [N s^2 / m^2].
    """

    name: ClassVar[str] = "paddle_drag"
    theta_fields: ClassVar[tuple[str, ...]] = ("c",)
    linear_fields: ClassVar[tuple[str, ...]] = ("c",)
    c: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> PaddleDrag:
        check_keys(cls.name, params, ("c",))
        return cls(**cls.dims(desc), c=np.array([scalar(cls.name, "c", params["c"], lo=0.0)]))

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> PaddleDrag:
        return cls.from_params(desc, {"c": 1.0})

    def to_params(self) -> dict[str, Any]:
        return {"c": float(self.c[0])}

    def _v(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        Jn = np.asarray(ctx.ws.J_tip)[3:5]  # tip-frame x, y components of the tip velocity per qd
        return Jn, Jn @ ctx.qd

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        Jn, v = self._v(ctx)
        return (Jn.T @ (-np.abs(v) * v)).reshape(-1, 1)

    def force(self, ctx: EvalContext) -> np.ndarray:
        return self.regressor(ctx)[:, 0] * float(self.c[0])

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        Jn, v = self._v(ctx)
        return np.zeros((self.nq, self.nq)), float(self.c[0]) * 2.0 * Jn.T @ np.diag(np.abs(v)) @ Jn


@dataclass(frozen=True, eq=False)
class PressureStiffening(EffectBase):
    """Bending stiffness of link 1 growing with bellow 1's pressure: f_kappa = -k_p p_1 kappa.

    Attributes:
        k_p: stiffening per pressure [N m^2 per Pa].
    """

    name: ClassVar[str] = "pressure_stiffening"
    theta_fields: ClassVar[tuple[str, ...]] = ("k_p",)
    linear_fields: ClassVar[tuple[str, ...]] = ("k_p",)
    k_p: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> PressureStiffening:
        check_keys(cls.name, params, ("k_p",))
        return cls(**cls.dims(desc), k_p=np.array([scalar(cls.name, "k_p", params["k_p"], lo=0.0)]))

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> PressureStiffening:
        return cls.from_params(desc, {"k_p": 1e-9})

    def to_params(self) -> dict[str, Any]:
        return {"k_p": float(self.k_p[0])}

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        Y = np.zeros((self.nq, 1))
        Y[1, 0] = -ctx.p[0] * ctx.q[1]
        Y[2, 0] = -ctx.p[0] * ctx.q[2]
        return Y

    def force(self, ctx: EvalContext) -> np.ndarray:
        return self.regressor(ctx)[:, 0] * float(self.k_p[0])

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        K = np.zeros((self.nq, self.nq))
        K[1, 1] = K[2, 2] = float(self.k_p[0]) * max(float(ctx.p[0]), 0.0)
        return K, np.zeros((self.nq, self.nq))


NOVEL: dict[str, tuple[type[EffectBase], dict[str, Any], str, tuple[str, ...]]] = {
    # name: (class, true parameters, what it does, the terms that name it)
    "paddle_drag": (
        PaddleDrag,
        {"c": 10.0},
        "quadratic drag of a cruciform tip paddle in water (c = 0.5 rho C_d A = 10 N s^2/m^2 per plate)",
        ("link1_curvature_x: qd*abs(qd)", "link1_curvature_y: qd*abs(qd)"),
    ),
    "pressure_stiffening": (
        PressureStiffening,
        {"k_p": 6e-9},
        "bending stiffness of link 1 grows with bellow 1's pressure (k_p = 6e-9 N m^2/Pa: +90 % at 30 kPa)",
        ("link1_curvature_x: q*p1", "link1_curvature_y: q*p1"),
    ),
}


def registered(name: str) -> Any:
    """Context manager: the novel effect ``name`` in the registry (for building its true model)."""
    import contextlib

    from soft_model.core.effects import REGISTRY

    @contextlib.contextmanager
    def _ctx():  # type: ignore[no-untyped-def]
        REGISTRY[name] = NOVEL[name][0]
        try:
            yield
        finally:
            REGISTRY.pop(name, None)

    return _ctx()


def simulate_novel(name: str, kind: str, duration: float = 20.0, seed: int = 0) -> dict[str, Any]:
    """Like ``make_bags.simulate_truth``: baseline + the novel effect on programme ``kind``
    ("train" or "val", the standard design), with the bags' measurement noise."""
    from soft_model.core.integrate import TimeSettings, simulate
    from soft_model.core.model import build_model
    from soft_model.sysid.simulation import static_q, tip_positions
    from soft_model.tools.make_bags import BASELINE_PARAMS, NOISE, programme, sim_description

    desc = sim_description("none")
    desc = RobotDescription(name=f"trunk1_{name}_SIMULATED", gravity=desc.gravity, links=desc.links)
    effects = {**BASELINE_PARAMS, name: NOVEL[name][1]}
    with registered(name):
        model = build_model(desc, effects)
        t_fine, U_fine = programme(kind, duration)
        t = np.arange(int(round(duration * 100))) / 100.0
        U_true = np.stack([np.interp(t, t_fine, U_fine[:, b]) for b in range(3)], axis=1)
        x0 = model.initial_state(static_q(model, U_true[0]), np.zeros(desc.nq), U_true[0])
        res = simulate(model, t_fine, U_fine, x0, t, TimeSettings(f_s=100.0))
    rng = np.random.default_rng(seed + (0 if kind == "train" else 1000) + len(name))
    q_true, qd_true = np.asarray(res.q), np.asarray(res.qd)
    sd = np.array([NOISE["elongation"], NOISE["curvature"], NOISE["curvature"]])
    t_tip = np.arange(0.0, duration, 1.0 / 30.0)
    q_tip = np.stack([np.interp(t_tip, t, q_true[:, j]) for j in range(3)], axis=1)
    return {
        "t": t,
        "U_true": U_true,
        "U_meas": U_true + rng.normal(size=U_true.shape) * NOISE["pressure"],
        "q_true": q_true,
        "qd_true": qd_true,
        "q_meas": q_true + rng.normal(size=q_true.shape) * sd,
        "t_tip": t_tip,
        "tip_meas": tip_positions(model, q_tip) + rng.normal(size=(len(t_tip), 3)) * NOISE["tip"],
        "description": desc,
        "effects": effects,
    }


def write_pair(name: str, out: Path, duration: float = 20.0) -> list[Path]:
    """Write ``<out>/<name>_train`` and ``<out>/<name>_val`` contract bags; returns their paths."""
    from soft_model.tools import make_bags

    paths = []
    make_bags.WHAT.setdefault(name, NOVEL[name][2])
    for kind in ("train", "val"):
        p = out / f"{name}_{kind}"
        make_bags.write_bag(p, simulate_novel(name, kind, duration), name, kind)
        paths.append(p)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="write a bag pair with an effect that is in no library")
    ap.add_argument("--effect", choices=sorted(NOVEL), required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=20.0)
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for p in write_pair(a.effect, out, a.duration):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
