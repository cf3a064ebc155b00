"""``soft-new-effect``: the skeleton of a proper effect module from residual-force terms.

    soft-new-effect NAME --from-term 'JOINT: TERM' [--from-term ...] [--out DIR] [--register]
    soft-new-effect NAME --from-model MODEL.yaml [--out DIR] [--register]

Writes ``DIR/NAME.py``, a frozen-dataclass effect deriving from ``EffectBase`` as docs/effects.md
describes (class variables, one parameter per term, ``from_params`` with one-line errors,
``initial_guess``, ``to_params``, ``bounds``, ``force``, ``force_jacobians``, ``input_jacobian``,
``regressor``), and ``DIR/test_NAME.py`` (force against the regressor, Jacobians against finite
differences, parameter round trip, a bad parameter, a short simulation). ``--from-model`` takes the
terms of the model file's ``residual_force`` effect with their fitted coefficients as the initial
guess. DIR defaults to the library's ``core/effects`` (the test then goes to ``soft_model/test``);
``--register`` inserts the import and the registry line into ``core/effects/__init__.py``, otherwise
the two lines are printed. The forms are written out in the module; rename the parameters and
write the physics in the docstring before using it.

Exit status 0 on success; 2 with one line on standard error (a bad term, an existing file).
"""

from __future__ import annotations

import argparse
import keyword
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

# form -> (phi, d phi/dq, d phi/dqd, d phi/dp) with q = q[j], v = qd[j], p = p[b]
EXPRESSIONS: dict[str, tuple[str, str, str, str]] = {
    "1": ("1.0", "0.0", "0.0", "0.0"),
    "t": ("ctx.t", "0.0", "0.0", "0.0"),
    "q": ("q", "1.0", "0.0", "0.0"),
    "qd": ("v", "0.0", "1.0", "0.0"),
    "q^2": ("q * q", "2.0 * q", "0.0", "0.0"),
    "q^3": ("q**3", "3.0 * q * q", "0.0", "0.0"),
    "abs(q)*q": ("abs(q) * q", "2.0 * abs(q)", "0.0", "0.0"),
    "qd*abs(qd)": ("v * abs(v)", "0.0", "2.0 * abs(v)", "0.0"),
    "qd^3": ("v**3", "0.0", "3.0 * v * v", "0.0"),
    "sign(qd)": (
        "math.tanh(v / {v_eps!r})",
        "0.0",
        "(1.0 - math.tanh(v / {v_eps!r}) ** 2) / {v_eps!r}",
        "0.0",
    ),
    "q*qd": ("q * v", "v", "q", "0.0"),
    "q^2*qd": ("q * q * v", "2.0 * q * v", "q * q", "0.0"),
    "p": ("p", "0.0", "0.0", "1.0"),
    "qp": ("q * p", "p", "0.0", "q"),
}
DISSIPATIVE = ("qd", "qd*abs(qd)", "qd^3", "sign(qd)")
"""Forms whose coefficient is bounded to <= 0 (a force opposing the motion)."""


@dataclass(frozen=True)
class SkeletonTerm:
    """One term of the skeleton: where, which form, its start coefficient."""

    joint: str
    index: int
    form: str
    name: str
    bellow: int
    v_eps: float
    coefficient: float


def _die(msg: str) -> int:
    print(f"soft-new-effect: {msg}".replace("\n", " "), file=sys.stderr)
    return 2


def class_name(name: str) -> str:
    """``paddle_drag`` -> ``PaddleDrag``."""
    return "".join(p[:1].upper() + p[1:] for p in name.split("_"))


def check_name(name: str) -> None:
    """A new effect name: lower-case identifier, not a keyword, not in the registry."""
    from soft_model.core.effects import REGISTRY

    if not re.fullmatch(r"[a-z][a-z0-9_]*", name) or keyword.iskeyword(name):
        raise ValueError(f"NAME {name!r}: expected a lower-case identifier such as paddle_drag")
    if name in REGISTRY:
        raise ValueError(f"NAME {name!r}: already an effect of the registry, expected a new name")


def terms_from_args(desc: object, texts: Sequence[str], model_path: str | None) -> list[SkeletonTerm]:
    """The terms of ``--from-term`` (coefficient 0) and of the ``residual_force`` of ``--from-model``."""
    from soft_model.core.effects.residual_force import make_term, parse_term

    raw: list[tuple[object, float]] = [(parse_term(tx, desc), 0.0) for tx in texts]
    if model_path:
        from soft_model.tools.modelfile import load_model_file

        mf = load_model_file(model_path)
        rf = mf.build().effects.get("residual_force")
        if rf is None:
            raise ValueError(
                f"{model_path}: no residual_force effect, expected one (soft-identify --add-term)"
            )
        raw += [
            (make_term(desc, tm.joint, tm.name, tm.v_eps or None), float(c))
            for tm, c in zip(rf.terms, rf.coefficient, strict=True)
        ]
    if not raw:
        raise ValueError("no term: give --from-term 'JOINT: TERM' or --from-model MODEL.yaml")
    out = []
    for tm, c in raw:
        if tm.form == "dp":
            raise ValueError(
                f"term {tm.label!r}: a pressure rate needs a state; start from core/effects/actuator_lag.py"
            )
        out.append(SkeletonTerm(tm.joint, tm.index, tm.form, tm.name, tm.bellow, tm.v_eps, c))
    return out


def _expr(tm: SkeletonTerm) -> tuple[str, str, str, str]:
    return tuple(e.format(v_eps=tm.v_eps) for e in EXPRESSIONS[tm.form])  # type: ignore[return-value]


def module_text(name: str, terms: Sequence[SkeletonTerm]) -> str:
    """Source of the effect module."""
    cls = class_name(name)
    fields = [f"c{k + 1}" for k in range(len(terms))]
    rows_phi, rows_d = [], []
    for k, tm in enumerate(terms):
        phi, dq, dv, dp = _expr(tm)
        pre = f"q, v, p = ctx.q[{tm.index}], ctx.qd[{tm.index}], " + (
            f"ctx.p[{tm.bellow}]" if tm.bellow >= 0 else "0.0"
        )
        rows_phi.append(f"        {pre}\n        out[{k}] = {phi}  # {tm.joint}: {tm.name}")
        rows_d.append(f"        {pre}\n        out[{k}] = ({dq}, {dv}, {dp})")
    table = "\n".join(
        f"    ({tm.index}, {tm.bellow}),  # {f}: {tm.joint}: {tm.name}"
        for f, tm in zip(fields, terms, strict=True)
    )
    doc_terms = "\n".join(
        f"    {f}: coefficient of ``{tm.name}`` on {tm.joint}" for f, tm in zip(fields, terms, strict=True)
    )
    attrs = "\n".join(
        f"        {f}: coefficient of ``{tm.name}`` on {tm.joint} (force unit / term unit), (1,)."
        for f, tm in zip(fields, terms, strict=True)
    )
    decl = "\n".join(f"    {f}: np.ndarray = None  # type: ignore[assignment]" for f in fields)
    checks = "\n".join(f'            {f}=_one(cls.name, "{f}", params["{f}"]),' for f in fields)
    guess = ", ".join(f'"{f}": {tm.coefficient!r}' for f, tm in zip(fields, terms, strict=True))
    to_p = ", ".join(f'"{f}": float(self.{f}[0])' for f in fields)
    dissip = ", ".join(str(k) for k, tm in enumerate(terms) if tm.form in DISSIPATIVE)
    keys = ", ".join(f'"{f}"' for f in fields)
    return f'''"""``{name}``: TODO one line on the physics (soft-new-effect made it from residual terms).

Generalized force, on the right-hand side of the equations of motion (docs/effects.md):

    force_j = sum_k c_k phi_k(q_j, qd_j, p)

with the terms found by soft-diagnose (``residual.terms``):

{doc_terms}

TODO: rename the parameters after their physics, give their units and physical bounds, derive the
start values from the robot description where possible, and cite the law.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from soft_model.core.description import RobotDescription
from soft_model.core.effects.base import EffectBase, EvalContext, check_keys, frozen_array, scalar

TERMS: tuple[tuple[int, int], ...] = (
{table}
)
"""(index in q, 0-based bellow or -1) of each parameter's term."""

DISSIPATIVE: tuple[int, ...] = ({dissip}{"," if dissip and "," not in dissip else ""})
"""Parameters bounded to <= 0: the term opposes the motion (a dissipation)."""

_ = math  # sign(qd) terms use math.tanh


def _one(effect: str, key: str, value: Any) -> np.ndarray:
    return frozen_array([scalar(effect, key, value)])


@dataclass(frozen=True, eq=False)
class {cls}(EffectBase):
    """TODO: the physics in one sentence.

    Attributes:
{attrs}
    """

    name: ClassVar[str] = "{name}"
    kind: ClassVar[str] = "dynamics"
    theta_fields: ClassVar[tuple[str, ...]] = ({keys},)
    linear_fields: ClassVar[tuple[str, ...]] = ({keys},)

{decl}

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> {cls}:
        """Validate the parameters (one finite number each)."""
        check_keys(cls.name, params, cls.theta_fields)
        return cls(
            **cls.dims(desc),
{checks}
        )

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> {cls}:
        """The coefficients fitted by soft-identify --add-term (TODO: from the description)."""
        return cls.from_params(desc, {{{guess}}})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {{{to_p}}}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Dissipative terms <= 0, the others unbounded (TODO: physical bounds)."""
        n = len(TERMS)
        hi = np.full(n, np.inf)
        hi[list(DISSIPATIVE)] = 0.0
        return np.full(n, -np.inf), hi

    def _c(self) -> np.ndarray:
        return np.concatenate([np.asarray(getattr(self, f), float) for f in self.theta_fields])

    def _phi(self, ctx: EvalContext) -> np.ndarray:
        """Term values phi_k, (K,)."""
        out = np.zeros(len(TERMS))
{chr(10).join(rows_phi)}
        return out

    def _dphi(self, ctx: EvalContext) -> np.ndarray:
        """(d phi_k/dq_j, d phi_k/dqd_j, d phi_k/dp_b), (K, 3)."""
        out = np.zeros((len(TERMS), 3))
{chr(10).join(rows_d)}
        return out

    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, K): column k holds phi_k at its joint; force = regressor @ theta."""
        Y = np.zeros((self.nq, len(TERMS)))
        for k, (j, _b) in enumerate(TERMS):
            Y[j, k] = self._phi(ctx)[k]
        return Y

    def force(self, ctx: EvalContext) -> np.ndarray:
        """Generalized force, (nq,)."""
        return self.regressor(ctx) @ self._c()

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) = (-d force/dq, -d force/dqd)."""
        K = np.zeros((self.nq, self.nq))
        D = np.zeros((self.nq, self.nq))
        for (j, _b), c, d in zip(TERMS, self._c(), self._dphi(ctx), strict=True):
            K[j, j] -= c * d[0]
            D[j, j] -= c * d[1]
        return K, D

    def input_jacobian(self, ctx: EvalContext) -> np.ndarray | None:
        """d force / d p, (nq, n_bellows), or None without pressure terms."""
        G = np.zeros((self.nq, self.n_bellows))
        for (j, b), c, d in zip(TERMS, self._c(), self._dphi(ctx), strict=True):
            if b >= 0:
                G[j, b] += c * d[2]
        return G if G.any() else None
'''


def test_text(name: str, module: str) -> str:
    """Source of the module's test (run with pytest)."""
    cls = class_name(name)
    sep = "\n" if module.startswith("soft_model.") else ""  # isort: first-party block
    return f'''"""Tests of ``{name}`` (made by soft-new-effect; extend them with the physics of the law)."""

from __future__ import annotations

import numpy as np
import pytest
{sep}from {module} import {cls}


def _desc():  # type: ignore[no-untyped-def]
    from soft_model.core.description import trunk_description

    return trunk_description()


def _effect():  # type: ignore[no-untyped-def]
    """The effect with distinct non-zero coefficients (-1e-6, -2e-6, ...)."""
    n = len({cls}.theta_fields)
    return {cls}.initial_guess(_desc()).with_theta(-1e-6 * np.arange(1.0, n + 1.0))


def _ctx(rng):  # type: ignore[no-untyped-def]
    from soft_model.core.effects.base import EvalContext

    q = np.array([0.01, 4.0, -3.0]) + 0.1 * rng.normal(size=3)
    qd = np.array([0.02, 5.0, -7.0]) + rng.normal(size=3)
    p = np.array([2.0e4, 1.0e4, 5.0e3])
    return EvalContext(None, None, 0.5, q, qd, p, p, np.zeros(0))


def test_regressor_force_and_round_trip() -> None:
    eff = _effect()
    ctx = _ctx(np.random.default_rng(0))
    np.testing.assert_allclose(eff.regressor(ctx) @ eff.theta()[eff.linear_mask()], eff.force(ctx))
    again = {cls}.from_params(_desc(), eff.to_params())
    np.testing.assert_array_equal(again.theta(), eff.theta())
    with pytest.raises(ValueError, match="{name}"):
        {cls}.from_params(_desc(), {{}})


def test_jacobians_against_finite_differences() -> None:
    from soft_model.core.effects.base import EvalContext

    eff = _effect()
    ctx = _ctx(np.random.default_rng(1))
    K, D = eff.force_jacobians(ctx)
    G = eff.input_jacobian(ctx)
    for j in range(3):
        e = 1e-6 * np.eye(3)[j]

        def f(dq, dqd, dp):  # type: ignore[no-untyped-def]
            p = ctx.p + dp
            return eff.force(EvalContext(None, None, 0.5, ctx.q + dq, ctx.qd + dqd, p, p, ctx.z))

        z = np.zeros(3)
        np.testing.assert_allclose(-(f(e, z, z) - f(-e, z, z)) / 2e-6, K[:, j], rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(-(f(z, e, z) - f(z, -e, z)) / 2e-6, D[:, j], rtol=1e-5, atol=1e-9)
        if G is not None:
            dG = (f(z, z, 1e3 * e) - f(z, z, -1e3 * e)) / 2e-3
            np.testing.assert_allclose(dG, G[:, j], rtol=1e-5, atol=1e-9)


def test_runs_in_a_model(monkeypatch: pytest.MonkeyPatch) -> None:
    from soft_model.core.effects import BASELINE, REGISTRY
    from soft_model.core.integrate import TimeSettings, simulate
    from soft_model.core.model import build_model

    monkeypatch.setitem(REGISTRY, "{name}", {cls})
    desc = _desc()
    effects = {{n: REGISTRY[n].initial_guess(desc).to_params() for n in BASELINE}}
    effects["{name}"] = {cls}.initial_guess(desc).to_params()
    model = build_model(desc, effects)
    t = np.linspace(0.0, 1.0, 101)
    U = np.zeros((101, desc.n_bellows))
    U[20:, 0] = 2.0e4
    res = simulate(model, t, U, model.initial_state(np.zeros(desc.nq)), t, TimeSettings(f_s=200.0))
    assert np.all(np.isfinite(res.x)) and np.abs(res.q[-1]).max() > 0
'''


def _register(init: Path, name: str, cls: str) -> None:
    """Insert ``from .NAME import CLS`` after the last relative import and ``"NAME": CLS,`` as the last
    entry of ``REGISTRY`` in core/effects/__init__.py (nothing if the entry is there)."""
    lines = init.read_text(encoding="utf-8").splitlines(keepends=True)
    entry = f'    "{name}": {cls},\n'
    if entry in lines:
        return
    imports = [i for i, ln in enumerate(lines) if ln.startswith("from .")]
    start = next((i for i, ln in enumerate(lines) if ln.startswith("REGISTRY")), None)
    if not imports or start is None:
        raise ValueError(f"{init}: no REGISTRY dict found, add the lines by hand")
    end = next(i for i in range(start, len(lines)) if lines[i].startswith("}"))
    lines.insert(end, entry)
    lines.insert(imports[-1] + 1, f"from .{name} import {cls}\n")
    init.write_text("".join(lines), encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``soft-new-effect``."""
    ap = argparse.ArgumentParser(
        prog="soft-new-effect", description="Skeleton of an effect module from terms."
    )
    ap.add_argument("name", help="effect name (lower-case identifier, e.g. paddle_drag)")
    ap.add_argument(
        "--from-term", action="append", default=[], metavar="'JOINT: TERM'", help="term (repeatable)"
    )
    ap.add_argument("--from-model", help="model file whose residual_force terms (and coefficients) to take")
    ap.add_argument("--description", help="robot description YAML (default: the model's, else the trunk)")
    ap.add_argument("--out", help="directory of the module (default: the library's core/effects)")
    ap.add_argument(
        "--register", action="store_true", help="add the registry line to core/effects/__init__.py"
    )
    ap.add_argument("--force", action="store_true", help="overwrite existing files")
    args = ap.parse_args(argv)

    import soft_model.core.effects as effects_pkg
    from soft_model.core.description import trunk_description
    from soft_model.tools.modelfile import load_description, load_model_file

    try:
        check_name(args.name)
        if args.description:
            desc = load_description(args.description)
        elif args.from_model:
            desc = load_model_file(args.from_model).description
        else:
            desc = trunk_description()
        terms = terms_from_args(desc, args.from_term, args.from_model)
        lib = Path(effects_pkg.__file__).parent
        out = Path(args.out) if args.out else lib
        test_dir = out if args.out else lib.parents[1] / "test"
        mod_path, test_path = out / f"{args.name}.py", test_dir / f"test_effect_{args.name}.py"
        for p in (mod_path, test_path):
            if p.exists() and not args.force:
                raise ValueError(f"{p}: exists, expected a new file (--force overwrites)")
        out.mkdir(parents=True, exist_ok=True)
        test_dir.mkdir(parents=True, exist_ok=True)
        module = f"soft_model.core.effects.{args.name}" if not args.out else args.name
        mod_path.write_text(module_text(args.name, terms), encoding="utf-8")
        test_path.write_text(test_text(args.name, module), encoding="utf-8")
        cls = class_name(args.name)
        lines = (f"from .{args.name} import {cls}", f'    "{args.name}": {cls},')
        if args.register:
            if args.out:
                raise ValueError("--register: only for a module in the library's core/effects (no --out)")
            _register(lib / "__init__.py", args.name, cls)
    except (ValueError, OSError) as exc:
        return _die(str(exc))
    print(f"wrote {mod_path} ({len(terms)} term(s): {', '.join(f'{t.joint}: {t.name}' for t in terms)})")
    print(f"wrote {test_path}")
    if args.register:
        print(f"registered {args.name} in {lib / '__init__.py'}")
    else:
        print("registry lines for core/effects/__init__.py (docs/effects.md):")
        print("  " + lines[0])
        print("  " + lines[1].strip() + "  (in REGISTRY)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
