"""The arrays the compiled kernels share: the body (``BodyArrays``) and the scratch (``Buffers``).

Both are NamedTuples, so a kernel reads ``W.base`` rather than a position in a tuple; numba
compiles them as records of arrays. ``make_buffers`` allocates them once per stepper (no
allocation per step): the first nine fields are the model workspace's own arrays (the sweep's
results and the summed forces), so what the kernels evaluate is visible there as on the Python
path.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np


class BodyArrays(NamedTuple):
    """``Body`` as the sweeps read it (see ``body.Body``)."""

    lengths: np.ndarray  # (N,) rest lengths [m]
    nsteps: np.ndarray  # (N,) int64 spatial steps per link
    link_data: np.ndarray  # (N, 7) rho and slice inertia per unit length
    gravity: np.ndarray  # (3,) a_g [m/s^2]
    tip_mass: float  # [kg] folded into the sweep
    scheme: int  # 0 rk2, 1 magnus4


class Buffers(NamedTuple):
    """Scratch of the kernels; shapes with nq joints, nb bellows, nx states."""

    M: np.ndarray  # (nq, nq) inertia of the last sweep (ModelWorkspace.dyn.M)
    C: np.ndarray  # (nq, nq) Coriolis matrix of the last sweep
    fg: np.ndarray  # (nq,) gravity gradient of the last sweep
    g_tip: np.ndarray  # (4, 4) tip pose
    J_tip: np.ndarray  # (6, nq) tip body Jacobian
    Jd_tip: np.ndarray  # (6, nq) its time derivative
    scratch: np.ndarray  # (7, 6, nq) sweep scratch
    Mt: np.ndarray  # (nq, nq) M + added mass (ModelWorkspace.M_total)
    F: np.ndarray  # (nq,) sum of the effect forces (ModelWorkspace.F)
    p: np.ndarray  # (nb,) chamber pressures after the input effect
    tmp: np.ndarray  # (nq,)
    Kt: np.ndarray  # (nq, nq) one effect's stiffness
    K: np.ndarray  # (nq, nq) -d force/dq of all effects (+ gravity stiffness)
    D: np.ndarray  # (nq, nq) C - d force/dqd
    Kg: np.ndarray  # (nq, nq) gravity stiffness d f_g/dq
    q2: np.ndarray  # (nq,) perturbed configuration (finite differences)
    fg2: np.ndarray  # (nq,) second sweep (gravity stiffness): f_g
    M2: np.ndarray  # (nq, nq) second sweep: M
    C2: np.ndarray  # (nq, nq) second sweep: C
    g2: np.ndarray  # (4, 4) second sweep: tip pose
    J2: np.ndarray  # (6, nq) second sweep: J_tip
    Jd2: np.ndarray  # (6, nq) second sweep: Jd_tip
    scratch2: np.ndarray  # (7, 6, nq) second sweep: scratch
    zero: np.ndarray  # (nq,) zeros (qd of the second sweep)
    J: np.ndarray  # (nx, nx) Newton matrix d xdot/dx (TrapezoidStepper.J)
    base: np.ndarray  # (nx,) x + h/2 f(x) of the step
    e: np.ndarray  # (nx,) trapezoid residual
    fw: np.ndarray  # (nx,) f at the iterate
    w: np.ndarray  # (nx,) the iterate
    L: np.ndarray  # (nq, nq) Cholesky factor of M + added mass
    S: np.ndarray  # (nq, nq) Schur complement of the Newton matrix
    piv: np.ndarray  # (nq,) int64 LU pivots
    r: np.ndarray  # (nq,) Schur right-hand side
    d: np.ndarray  # (nx,) Newton correction
    col: np.ndarray  # (nq,) d force / d z_b of one joint state (CompiledKernels.joint_state)


def body_arrays(body: Any) -> BodyArrays:
    """The ``BodyArrays`` of a ``body.Body``."""
    return BodyArrays(body.lengths, body.nsteps, body.link_data, body.gravity, float(body.tip_mass),
                      int(body.scheme_id))  # fmt: skip


def make_buffers(ws: Any, J: np.ndarray) -> Buffers:
    """``Buffers`` around a ``model.ModelWorkspace`` (its dyn, M_total, F) and a Newton matrix J (nx, nx)."""
    dyn = ws.dyn
    nq = dyn.M.shape[0]
    nx = J.shape[0]
    nb = ws.ctx.u.shape[0]
    sq = lambda: np.zeros((nq, nq))  # noqa: E731
    return Buffers(
        M=dyn.M, C=dyn.C, fg=dyn.fg, g_tip=dyn.g_tip, J_tip=dyn.J_tip, Jd_tip=dyn.Jd_tip, scratch=dyn.scratch,
        Mt=ws.M_total, F=ws.F, p=np.zeros(nb), tmp=np.zeros(nq), Kt=sq(), K=sq(), D=sq(), Kg=sq(),
        q2=np.zeros(nq), fg2=np.zeros(nq), M2=sq(), C2=sq(), g2=np.eye(4), J2=np.zeros((6, nq)),
        Jd2=np.zeros((6, nq)), scratch2=np.zeros((7, 6, nq)), zero=np.zeros(nq), J=J, base=np.zeros(nx),
        e=np.zeros(nx), fw=np.zeros(nx), w=np.zeros(nx), L=sq(), S=sq(), piv=np.zeros(nq, dtype=np.int64),
        r=np.zeros(nq), d=np.zeros(nx), col=np.zeros(nq),
    )  # fmt: skip
