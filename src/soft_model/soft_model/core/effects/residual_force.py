"""``residual_force``: generic generalized-force terms with fitted coefficients (CONTRACT section 6).

A force that no physical effect of the library explains, written as a sum of terms from the
contract's vocabulary, each on one named joint j with its own coefficient c:

    force_j = sum_k c_k phi_k(q_j, qd_j, p, t)

Term names use the joint's own ``q`` and ``qd`` (``p1`` ... ``pN`` are the bellow pressures [Pa],
``t`` the time [s] from the start of the simulation): ``1``, ``t``, ``q``, ``qd``, ``q^2``,
``q^3``, ``abs(q)*q``, ``qd*abs(qd)``, ``qd^3``, ``sign(qd)``, ``p<k>``, ``dp<k>/dt``, ``q*p<k>``;
also ``q*qd`` and ``q^2*qd``. ``sign(qd)`` is smoothed as ``tanh(qd / v_eps)`` (v_eps default
1e-3 1/s on an elongation, 0.2 1/(m s) on a curvature, or the term's own ``v_eps``).
``dp<k>/dt`` is the rate of a first-order filter of the pressure, one extra state per bellow used,
``dz/dt = (p_k - z) / tau`` and ``dp_k/dt ~ (p_k - z) / tau`` with ``tau = 0.02 s`` (z = p_k at rest).

The force is linear in the coefficients (``regressor`` / ``linear_mask``), so identification
fits them by equation error (terms without a pressure-rate) and output error. It is the tool's way
to watch the error fall before the physics is written (``soft-identify --add-term``); a proper
effect module is then made with ``soft-new-effect NAME --from-term ...``.

Model file::

    residual_force:
      terms:
        - {joint: link1_curvature_x, term: "qd*abs(qd)", coefficient: -2.0e-9}

Coefficients are in the unit of the joint's generalized force (J per unit strain, N m^2 per unit
curvature) divided by the unit of the term.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..description import RobotDescription
from .base import EffectBase, EvalContext, check_keys, frozen_array, scalar

TAU_RATE = 0.02
"""Time constant [s] of the filter that gives ``dp<k>/dt``."""

V_EPS = {"elongation": 1e-3, "curvature_x": 0.2, "curvature_y": 0.2}
"""Default smoothing velocity of ``sign(qd)`` per joint kind [1/s, 1/(m s)]."""

FORMS: tuple[str, ...] = (
    "1",
    "t",
    "q",
    "qd",
    "q^2",
    "q^3",
    "abs(q)*q",
    "qd*abs(qd)",
    "qd^3",
    "sign(qd)",
    "q*qd",
    "q^2*qd",
)
"""The term forms that involve no pressure; ``p<k>``, ``dp<k>/dt``, ``q*p<k>`` come per bellow."""

_PRESSURE_FORMS = (
    ("p", re.compile(r"^p(\d+)$")),
    ("dp", re.compile(r"^dp(\d+)/dt$")),
    ("qp", re.compile(r"^q\*p(\d+)$")),
)


def vocabulary(n_bellows: int) -> list[str]:
    """Every valid term form for a robot with ``n_bellows`` bellows (in the contract's order)."""
    return (
        list(FORMS)
        + [f"p{k}" for k in range(1, n_bellows + 1)]
        + [f"dp{k}/dt" for k in range(1, n_bellows + 1)]
        + [f"q*p{k}" for k in range(1, n_bellows + 1)]
    )


def _valid_forms_text(n_bellows: int) -> str:
    n = max(1, n_bellows)
    tail = f"p1..p{n}, dp1/dt..dp{n}/dt, q*p1..q*p{n}"
    return ", ".join(FORMS) + ", " + tail


@dataclass(frozen=True)
class Term:
    """One residual-force term on one joint.

    Attributes:
        joint: contract joint name (``link<i>_elongation|curvature_x|curvature_y``).
        index: its index in q.
        form: the term's kind: one of ``FORMS`` or ``"p"``, ``"dp"``, ``"qp"``.
        bellow: 0-based bellow index for the pressure forms, else -1.
        v_eps: smoothing velocity of ``sign(qd)`` (unit of qd), 0 for the other forms.
    """

    joint: str
    index: int
    form: str
    bellow: int = -1
    v_eps: float = 0.0

    @property
    def name(self) -> str:
        """The contract term name (``qd*abs(qd)``, ``p2``, ``dp1/dt``, ``q*p3``)."""
        k = self.bellow + 1
        return {"p": f"p{k}", "dp": f"dp{k}/dt", "qp": f"q*p{k}"}.get(self.form, self.form)

    @property
    def label(self) -> str:
        """``joint: term`` as the command lines write it."""
        return f"{self.joint}: {self.name}"


def parse_form(text: str, n_bellows: int) -> tuple[str, int]:
    """(form, 0-based bellow or -1) of a term name such as ``qd*abs(qd)`` or ``dp2/dt``.

    Raises ValueError (one line listing the valid forms) for a name outside the vocabulary.
    """
    s = re.sub(r"\s+", "", str(text)).replace("**", "^")
    s = {"q*abs(q)": "abs(q)*q", "abs(qd)*qd": "qd*abs(qd)", "qd*q": "q*qd", "qd*q^2": "q^2*qd"}.get(s, s)
    if s in FORMS:
        return s, -1
    for form, rx in _PRESSURE_FORMS:
        m = rx.match(s)
        if m:
            k = int(m.group(1))
            if 1 <= k <= n_bellows:
                return form, k - 1
            raise ValueError(f"term {text!r}: bellow {k} does not exist, expected 1..{n_bellows}")
    raise ValueError(f"term {text!r}: unknown form, expected one of: {_valid_forms_text(n_bellows)}")


def parse_term(text: str, desc: RobotDescription) -> Term:
    """A term from ``"JOINT: FORM"`` (e.g. ``"link1_curvature_x: qd*abs(qd)"``); one-line ValueError."""
    if not isinstance(text, str) or ":" not in text:
        raise ValueError(f"term {text!r}: expected 'JOINT: FORM', e.g. 'link1_curvature_x: qd*abs(qd)'")
    joint, form = (x.strip() for x in text.split(":", 1))
    return make_term(desc, joint, form)


def make_term(desc: RobotDescription, joint: str, form: str, v_eps: float | None = None) -> Term:
    """A term on ``joint`` with the term name ``form``; one-line ValueError for unknown names."""
    joints = desc.joint_names()
    if joint not in joints:
        raise ValueError(f"term joint {joint!r}: unknown joint, expected one of {', '.join(joints)}")
    f, b = parse_form(form, desc.n_bellows)
    v = 0.0
    if f == "sign(qd)":
        v = V_EPS[joint.split("_", 1)[1]] if v_eps is None else float(v_eps)
        if not v > 0:
            raise ValueError(f"term {joint}: sign(qd): v_eps got {v_eps!r}, expected a number > 0")
    return Term(joint, joints.index(joint), f, b, v)


# ----------------------------------------------------------------------------------------------
# the terms as functions (arrays of any shape, elementwise)
# ----------------------------------------------------------------------------------------------


def term_value(term: Term, q: Any, qd: Any, p: Any, t: Any, dpdt: Any = 0.0) -> np.ndarray:
    """phi of ``term`` at the joint's q, qd (same shapes), pressures p (..., n_bellows) [Pa], time
    t [s] and pressure rates dpdt (..., n_bellows) [Pa/s]; elementwise, shape of q."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    f = term.form
    if f in ("p", "qp", "dp"):
        src = dpdt if f == "dp" else p
        pk = np.asarray(src, dtype=float)[..., term.bellow]
        return q * pk if f == "qp" else pk + 0.0 * q
    table = {
        "1": lambda: np.ones_like(q),
        "t": lambda: np.asarray(t, dtype=float) + 0.0 * q,
        "q": lambda: q,
        "qd": lambda: qd,
        "q^2": lambda: q * q,
        "q^3": lambda: q**3,
        "abs(q)*q": lambda: np.abs(q) * q,
        "qd*abs(qd)": lambda: qd * np.abs(qd),
        "qd^3": lambda: qd**3,
        "sign(qd)": lambda: np.tanh(qd / term.v_eps),
        "q*qd": lambda: q * qd,
        "q^2*qd": lambda: q * q * qd,
    }
    return table[f]()


def term_partials(term: Term, q: float, qd: float, p: np.ndarray) -> tuple[float, float, float]:
    """(d phi/dq, d phi/dqd, d phi/dp_bellow) of ``term`` at a point (dp terms: see the effect)."""
    f = term.form
    if f == "q":
        return 1.0, 0.0, 0.0
    if f == "qd":
        return 0.0, 1.0, 0.0
    if f == "q^2":
        return 2.0 * q, 0.0, 0.0
    if f == "q^3":
        return 3.0 * q * q, 0.0, 0.0
    if f == "abs(q)*q":
        return 2.0 * abs(q), 0.0, 0.0
    if f == "qd*abs(qd)":
        return 0.0, 2.0 * abs(qd), 0.0
    if f == "qd^3":
        return 0.0, 3.0 * qd * qd, 0.0
    if f == "sign(qd)":
        th = np.tanh(qd / term.v_eps)
        return 0.0, float((1.0 - th * th) / term.v_eps), 0.0
    if f == "q*qd":
        return qd, q, 0.0
    if f == "q^2*qd":
        return 2.0 * q * qd, q * q, 0.0
    if f == "p":
        return 0.0, 0.0, 1.0
    if f == "qp":
        return float(p[term.bellow]), 0.0, q
    return 0.0, 0.0, 0.0  # "1", "t"; "dp" is handled through the filter state


# ----------------------------------------------------------------------------------------------
# the effect
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ResidualForce(EffectBase):
    """Generic generalized-force terms on named joints, linear in their coefficients.

    Attributes:
        terms: the terms, in order.
        coefficient: fitted coefficients, (len(terms),).
        rate_bellows: 0-based bellows whose pressure rate a term uses (one filter state each).
    """

    name: ClassVar[str] = "residual_force"
    theta_fields: ClassVar[tuple[str, ...]] = ("coefficient",)
    linear_fields: ClassVar[tuple[str, ...]] = ("coefficient",)
    candidate: ClassVar[bool] = False  # generic: never a candidate of the ranking

    terms: tuple[Term, ...] = ()
    coefficient: np.ndarray = None  # type: ignore[assignment]
    rate_bellows: tuple[int, ...] = field(default=(), init=False)

    def __post_init__(self) -> None:
        if self.coefficient is None:
            object.__setattr__(self, "coefficient", frozen_array(np.zeros(len(self.terms))))
        rb = tuple(sorted({tm.bellow for tm in self.terms if tm.form == "dp"}))
        object.__setattr__(self, "rate_bellows", rb)

    # -- parameters ----------------------------------------------------------------------------
    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> ResidualForce:
        """Validate ``{terms: [{joint: NAME, term: FORM, coefficient: c, v_eps: v (optional)}, ...]}``."""
        check_keys(cls.name, params, ("terms",))
        raw = params["terms"]
        if not isinstance(raw, Sequence) or isinstance(raw, (str, bytes)):
            raise ValueError(
                f"{cls.name}.terms: got {raw!r}, expected a list of {{joint, term, coefficient}}"
            )
        terms, coef = [], []
        for i, item in enumerate(raw):
            key = f"terms[{i}]"
            if not isinstance(item, Mapping):
                raise ValueError(
                    f"{cls.name}.{key}: got {item!r}, expected a mapping {{joint, term, coefficient}}"
                )
            check_keys(f"{cls.name}.{key}", item, ("joint", "term"), ("coefficient", "v_eps"))
            try:
                tm = make_term(desc, str(item["joint"]), str(item["term"]), item.get("v_eps"))
            except ValueError as exc:
                raise ValueError(f"{cls.name}.{key}: {exc}") from None
            if any(t.index == tm.index and t.name == tm.name for t in terms):
                raise ValueError(f"{cls.name}.{key}: got {tm.label!r} twice, expected each term once")
            terms.append(tm)
            coef.append(scalar(cls.name, f"{key}.coefficient", item.get("coefficient", 0.0)))
        return cls(**cls.dims(desc), terms=tuple(terms), coefficient=frozen_array(coef))

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> ResidualForce:
        """No terms (zero force): the terms come from ``--add-term`` or the model file."""
        return cls(**cls.dims(desc), terms=())

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters (round-trip through ``from_params``)."""
        out = []
        for tm, c in zip(self.terms, self.coefficient, strict=True):
            d: dict[str, Any] = {"joint": tm.joint, "term": tm.name, "coefficient": float(c)}
            if tm.form == "sign(qd)":
                d["v_eps"] = float(tm.v_eps)
            out.append(d)
        return {"terms": out}

    def theta_names(self) -> list[str]:
        """``coefficient[link1_curvature_x: qd*abs(qd)]`` per term."""
        return [f"coefficient[{tm.label}]" for tm in self.terms]

    # -- states (pressure-rate filters) ----------------------------------------------------------
    def n_states(self) -> int:
        """One filter state per bellow whose pressure rate a term uses."""
        return len(self.rate_bellows)

    def initial_states(self, ctx: EvalContext) -> np.ndarray:
        """z = p at rest (zero rate)."""
        return np.array([ctx.u[b] for b in self.rate_bellows], dtype=float)

    def state_rate(self, ctx: EvalContext) -> np.ndarray:
        """dz/dt = (p - z) / tau, (n_states,)."""
        return (np.asarray([ctx.p[b] for b in self.rate_bellows]) - ctx.z) / TAU_RATE

    def state_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(0, 0, -I / tau) (the dependence on p is left out of the Newton matrix)."""
        ns = self.n_states()
        if ns == 0:
            return None
        return np.zeros((ns, self.nq)), np.zeros((ns, self.nq)), -np.eye(ns) / TAU_RATE

    def _rates(self, ctx: EvalContext) -> np.ndarray:
        rate = np.zeros(self.n_bellows)
        for s, b in enumerate(self.rate_bellows):
            rate[b] = (ctx.p[b] - ctx.z[s]) / TAU_RATE
        return rate

    # -- forces --------------------------------------------------------------------------------
    def regressor(self, ctx: EvalContext) -> np.ndarray:
        """(nq, n_terms): column k holds phi_k at the row of its joint."""
        Y = np.zeros((self.nq, len(self.terms)))
        rate = self._rates(ctx) if self.rate_bellows else 0.0
        for k, tm in enumerate(self.terms):
            j = tm.index
            Y[j, k] = float(term_value(tm, ctx.q[j], ctx.qd[j], ctx.p, ctx.t, rate))
        return Y

    def force(self, ctx: EvalContext) -> np.ndarray:
        """sum_k c_k phi_k on each term's joint, (nq,)."""
        return self.regressor(ctx) @ np.asarray(self.coefficient, dtype=float)

    def force_jacobians(self, ctx: EvalContext) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) = (-d force/dq, -d force/dqd), diagonal in the terms' joints."""
        K = np.zeros((self.nq, self.nq))
        D = np.zeros((self.nq, self.nq))
        for tm, c in zip(self.terms, self.coefficient, strict=True):
            j = tm.index
            dq, dqd, _ = term_partials(tm, float(ctx.q[j]), float(ctx.qd[j]), ctx.p)
            K[j, j] -= c * dq
            D[j, j] -= c * dqd
        return K, D

    def input_jacobian(self, ctx: EvalContext) -> np.ndarray | None:
        """d force / d p, (nq, n_bellows) (a pressure-rate term: c / tau)."""
        G = np.zeros((self.nq, self.n_bellows))
        for tm, c in zip(self.terms, self.coefficient, strict=True):
            if tm.form == "dp":
                G[tm.index, tm.bellow] += c / TAU_RATE
            elif tm.form in ("p", "qp"):
                G[tm.index, tm.bellow] += c * term_partials(tm, float(ctx.q[tm.index]), 0.0, ctx.p)[2]
        return G if G.any() else None

    def force_state_jacobian(self, ctx: EvalContext) -> np.ndarray | None:
        """d force / d z, (nq, n_states): -c / tau for each pressure-rate term."""
        if not self.rate_bellows:
            return None
        F = np.zeros((self.nq, len(self.rate_bellows)))
        for tm, c in zip(self.terms, self.coefficient, strict=True):
            if tm.form == "dp":
                F[tm.index, self.rate_bellows.index(tm.bellow)] -= c / TAU_RATE
        return F
