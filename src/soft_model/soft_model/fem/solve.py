"""Quasi-static hyper-elastic finite elements with follower pressure (seed eq. 3.41-3.43).

Total Lagrangian, displacement-only, assembled by scikit-fem (P1 or P2 tetrahedra). With
F = I + grad d (eq. 3.41), E = (F^T F - I)/2:

- Saint Venant-Kirchhoff (eq. 3.42): Psi = lambda/2 tr(E)^2 + mu tr(E^2), S = lambda tr(E) I + 2 mu E;
- Neo-Hookean (compressible): Psi = mu/2 (tr C - 3) - mu ln J + lambda/2 (ln J)^2,
  P = mu (F - F^-T) + lambda ln J F^-T.

Pressure p_k on the walls of chamber k is a follower load: the traction -p n da on the *current*
wall, pulled back with Nanson's formula n da = J F^-T N dA, so the external virtual work is
-sum_k p_k int cof(F) N . v dA and its linearization d cof(F)[dF] = J (tr(F^-1 dF) F^-T -
F^-T dF^T F^-T) enters the Newton matrix. The base face z = 0 is clamped; gravity is off (seed).
Load stepping: the pressures move linearly between load cases in ``steps`` increments, each solved
by Newton's method (sparse LU, scipy); an increment that does not converge is halved.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .geometry import Material
from .mesh import BodyMesh

NEWTON_TOL = 1e-8  # relative residual (to the load's norm)
NEWTON_MAX = 25
MIN_FRACTION = 1.0 / 256.0
REFRESH_RATIO = 0.25  # modified Newton: refactor the tangent when the residual falls slower


@dataclass(frozen=True, eq=False)
class Discretization:
    """The scikit-fem bases of one mesh.

    Attributes:
        basis: scalar basis on the tetrahedra (P1 or P2; vector fields interleave 3 components).
        chamber_bases: one FacetBasis per chamber (its wall facets).
        top_basis: FacetBasis of the end cap's outer face.
        free: free degrees of freedom (all but the clamped base).
        mesh: the BodyMesh.
        order: element order.
    """

    basis: object
    chamber_bases: tuple[object, ...]
    top_basis: object
    free: np.ndarray
    mesh: BodyMesh
    order: int

    @property
    def n_dofs(self) -> int:
        """Number of degrees of freedom (3 per scalar basis function, interleaved)."""
        return 3 * int(self.basis.N)

    def vertex_displacements(self, u: np.ndarray) -> np.ndarray:
        """Displacement (3, n_vertices) [m] of the mesh vertices."""
        a = self.basis.nodal_dofs[0]
        return np.stack([u[3 * a + c] for c in range(3)])


def discretize(body: BodyMesh, order: int = 2) -> Discretization:
    """P1/P2 vector bases on the mesh, the chamber-wall facet bases and the free dofs."""
    import skfem

    elem = skfem.ElementTetP2() if order == 2 else skfem.ElementTetP1()
    basis = skfem.Basis(body.mesh, elem, intorder=2 * order - 2 if order == 2 else 1)
    fb = tuple(skfem.FacetBasis(body.mesh, elem, facets=f, intorder=2 * order) for f in body.chamber_facets)
    top = skfem.FacetBasis(body.mesh, elem, facets=body.top_facets, intorder=2 * order)
    fixed = basis.get_dofs(body.base_facets).all()
    free = np.setdiff1d(np.arange(3 * basis.N), (3 * fixed[:, None] + np.arange(3)).ravel())
    return Discretization(basis=basis, chamber_bases=fb, top_basis=top, free=free, mesh=body, order=order)


# -- constitutive laws: first Piola-Kirchhoff stress and its directional derivative ---------------
def _eye(F: np.ndarray) -> np.ndarray:
    out = np.zeros_like(F)
    for i in range(3):
        out[i, i] = 1.0
    return out


def _mul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    return np.einsum("ij...,jk...->ik...", A, B)


def _tr(A: np.ndarray) -> np.ndarray:
    return np.einsum("ii...->...", A)


def _T(A: np.ndarray) -> np.ndarray:
    return np.swapaxes(A, 0, 1)


def _inv_det(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F^-1, det F) over the trailing axes."""
    Fm = np.moveaxis(F, (0, 1), (-2, -1))
    return np.moveaxis(np.linalg.inv(Fm), (-2, -1), (0, 1)), np.linalg.det(Fm)


def stress(material: Material, F: np.ndarray) -> np.ndarray:
    """First Piola-Kirchhoff stress P(F) [Pa], F of shape (3, 3, ...)."""
    lam, mu = material.lame
    eye = _eye(F)
    if material.model == "saint_venant_kirchhoff":
        E = 0.5 * (_mul(_T(F), F) - eye)
        return _mul(F, lam * _tr(E) * eye + 2.0 * mu * E)
    Fi, J = _inv_det(F)
    FiT = _T(Fi)
    return mu * (F - FiT) + lam * np.log(J) * FiT


def stress_increment(material: Material, F: np.ndarray, dF: np.ndarray) -> np.ndarray:
    """dP = dP/dF [dF] [Pa]."""
    lam, mu = material.lame
    eye = _eye(F)
    if material.model == "saint_venant_kirchhoff":
        E = 0.5 * (_mul(_T(F), F) - eye)
        S = lam * _tr(E) * eye + 2.0 * mu * E
        dE = 0.5 * (_mul(_T(dF), F) + _mul(_T(F), dF))
        return _mul(dF, S) + _mul(F, lam * _tr(dE) * eye + 2.0 * mu * dE)
    Fi, J = _inv_det(F)
    FiT = _T(Fi)
    return mu * dF + (mu - lam * np.log(J)) * _mul(_mul(FiT, _T(dF)), FiT) + lam * _tr(_mul(Fi, dF)) * FiT


def energy_density(material: Material, F: np.ndarray) -> np.ndarray:
    """Strain energy density Psi(F) [J/m^3]."""
    lam, mu = material.lame
    if material.model == "saint_venant_kirchhoff":
        E = 0.5 * (_mul(_T(F), F) - _eye(F))
        return 0.5 * lam * _tr(E) ** 2 + mu * _tr(_mul(E, E))
    _, J = _inv_det(F)
    return 0.5 * mu * (_tr(_mul(_T(F), F)) - 3.0) - mu * np.log(J) + 0.5 * lam * np.log(J) ** 2


def _cof(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cof F = J F^-T, F^-1, J)."""
    Fi, J = _inv_det(F)
    return J * _T(Fi), Fi, J


# -- assembly -------------------------------------------------------------------------------------
# Degrees of freedom are interleaved: dof 3 a + c is component c of scalar basis function a. The
# forms are scalar scikit-fem forms; the material tangent A_clDm = dP_cl/dF_dm is evaluated once
# per quadrature point and each (c, d) block of the Newton matrix is one scalar BilinearForm.
def _tangent_tensor(material: Material, F: np.ndarray) -> np.ndarray:
    """A[c, l, d, m, ...] = dP_cl / dF_dm (3, 3, 3, 3, ...)."""
    A = np.empty((3, 3) + F.shape)
    for d in range(3):
        for m in range(3):
            dF = np.zeros_like(F)
            dF[d, m] = 1.0
            A[:, :, d, m] = stress_increment(material, F, dF)
    return A


def _scalar_forms() -> tuple[object, object, object, object]:
    """Scalar forms: vector-load row, gradient-load row, matrix block, facet matrix block."""
    from skfem import BilinearForm, LinearForm

    @LinearForm
    def grad_row(v: object, w: object) -> np.ndarray:  # int P_c. grad v
        return w.P[0] * v.grad[0] + w.P[1] * v.grad[1] + w.P[2] * v.grad[2]

    @LinearForm
    def value_row(v: object, w: object) -> np.ndarray:  # int t_c v
        return w.t * v

    @BilinearForm
    def block(du: object, v: object, w: object) -> np.ndarray:  # int D_lm d_m du d_l v
        D, gu, gv = w.D, du.grad, v.grad
        return sum(D[i, j] * gu[j] * gv[i] for i in range(3) for j in range(3))

    @BilinearForm
    def facet_block(du: object, v: object, w: object) -> np.ndarray:  # int B_m d_m du v
        B, gu = w.B, du.grad
        return (B[0] * gu[0] + B[1] * gu[1] + B[2] * gu[2]) * v

    return grad_row, value_row, block, facet_block


def _gradient(basis: object, u: np.ndarray) -> np.ndarray:
    """grad u (3, 3, n_elements, n_qp) of the interleaved vector field u at the quadrature points."""
    return np.stack([basis.interpolate(u[c::3]).grad for c in range(3)])


@dataclass(frozen=True)
class NewtonReport:
    """How one load increment converged.

    Attributes:
        iterations: Newton iterations.
        residual: final relative residual.
    """

    iterations: int
    residual: float


class Solver:
    """Residual, tangent and Newton iterations of one discretized body and material."""

    def __init__(self, disc: Discretization, material: Material) -> None:
        self.disc = disc
        self.material = material
        self.forms = _scalar_forms()

    def _scatter(self, blocks: dict[tuple[int, int], sp.coo_matrix], n: int) -> sp.csr_matrix:
        rows, cols, vals = [], [], []
        for (c, d), B in blocks.items():
            B = B.tocoo()
            rows.append(3 * B.row + c)
            cols.append(3 * B.col + d)
            vals.append(B.data)
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
        )

    def residual_and_tangent(
        self, u: np.ndarray, pressures: Sequence[float], tangent: bool = True
    ) -> tuple[np.ndarray, sp.csr_matrix | None, float]:
        """(r, K, |f_ext|) at displacement u (n_dofs,) and chamber pressures [Pa]."""
        from skfem import asm

        grad_row, value_row, block, facet_block = self.forms
        b = self.disc.basis
        n = self.disc.n_dofs
        G = _gradient(b, u)
        F = G + _eye(G)
        P = stress(self.material, F)
        r = np.zeros(n)
        for c in range(3):
            r[c::3] = asm(grad_row, b, P=P[c])
        blocks: dict[tuple[int, int], sp.coo_matrix] = {}
        if tangent:
            A = _tangent_tensor(self.material, F)
            for c in range(3):
                for d in range(3):
                    blocks[(c, d)] = asm(block, b, D=A[c, :, d, :])
        fnorm = 0.0
        for fb, p in zip(self.disc.chamber_bases, pressures, strict=True):
            if p == 0.0:
                continue
            Ff = _gradient(fb, u)
            Ff = Ff + _eye(Ff)
            cof, Fi, J = _cof(Ff)
            N = fb.normals
            cN = np.einsum("ij...,j...->i...", cof, N)
            fp = np.zeros(n)
            for c in range(3):
                fp[c::3] = p * asm(value_row, fb, t=cN[c])
            r += fp
            fnorm += float(np.linalg.norm(fp))
            if tangent:
                FiT = _T(Fi)
                for d in range(3):
                    for m in range(3):
                        dF = np.zeros_like(Ff)
                        dF[d, m] = 1.0
                        dcof = J * (_tr(_mul(Fi, dF)) * FiT - _mul(_mul(FiT, _T(dF)), FiT))
                        Bm = np.einsum("ij...,j...->i...", dcof, N)  # (c, ...) for this (d, m)
                        if m == 0:
                            Bdm = np.empty((3, 3) + Bm.shape[1:])
                        Bdm[:, m] = Bm
                    for c in range(3):
                        blk = p * asm(facet_block, fb, B=Bdm[c])
                        blocks[(c, d)] = blocks[(c, d)] + blk
        K = self._scatter(blocks, n) if tangent else None
        return r, K, fnorm

    def newton(self, u0: np.ndarray, pressures: Sequence[float]) -> tuple[np.ndarray, NewtonReport] | None:
        """Equilibrium from the start u0 at the given pressures, or None if Newton fails.

        Modified Newton: the LU factors of the tangent are kept while the residual contracts by
        at least ``REFRESH_RATIO`` per iteration and refreshed otherwise.
        """
        u = u0.copy()
        free = self.disc.free
        ref, lu, last = None, None, None
        for it in range(1, NEWTON_MAX + 1):
            need_k = lu is None
            r, K, fnorm = self.residual_and_tangent(u, pressures, tangent=need_k)
            if ref is None:
                ref = max(fnorm, 1e-30)
            res = float(np.linalg.norm(r[free])) / ref
            if not np.isfinite(res):
                return None
            if res < NEWTON_TOL and it > 1:
                return u, NewtonReport(it - 1, res)
            if not need_k and last is not None and res > REFRESH_RATIO * last:
                r, K, _ = self.residual_and_tangent(u, pressures, tangent=True)
                need_k = True
            if need_k:
                try:
                    lu = spla.splu(K[free][:, free].tocsc(), permc_spec="COLAMD")
                except RuntimeError:
                    return None
            last = res
            u[free] += lu.solve(-r[free])
            if not np.all(np.isfinite(u)):
                return None
        return None


def load_path(
    solver: Solver,
    cases: Sequence[Sequence[float]],
    steps: int = 1,
    progress: Callable[[int], None] | None = None,
) -> list[np.ndarray]:
    """Displacements (n_dofs,) at each load case, following the cases in order from the unloaded body.

    Args:
        cases: chamber pressures [Pa] per load case, each (m,); the path is piecewise linear
            from zero through the cases.
        steps: increments between neighbouring cases (halved further where Newton fails).
        progress: called with the index of each case when it is solved.

    Raises RuntimeError naming the pressure when an increment cannot be solved.
    """
    u = np.zeros(solver.disc.n_dofs)
    prev = np.zeros(len(cases[0]))
    out = []
    for i, target in enumerate(cases):
        target = np.asarray(target, dtype=float)
        done, frac = 0.0, 1.0 / steps
        while done < 1.0 - 1e-12:
            frac = min(frac, 1.0 - done)
            p = prev + (done + frac) * (target - prev)
            got = solver.newton(u, list(p))
            if got is None:
                frac *= 0.5
                if frac < MIN_FRACTION:
                    raise RuntimeError(f"Newton failed at pressures {np.round(p).tolist()} Pa (case {i})")
                continue
            u = got[0]
            done += frac
            frac = min(2.0 * frac, 1.0 / steps)
        out.append(u.copy())
        prev = target
        if progress is not None:
            progress(i)
    return out


def strain_energy(solver: Solver, u: np.ndarray) -> float:
    """Stored energy int Psi dV [J] of displacement u."""
    from skfem import Functional, asm

    mat = solver.material

    @Functional
    def psi(w: object) -> np.ndarray:
        return w.psi

    b = solver.disc.basis
    G = _gradient(b, u)
    return float(asm(psi, b, psi=energy_density(mat, G + _eye(G))))


def chamber_volumes(solver: Solver, u: np.ndarray) -> np.ndarray:
    """Current volume [m^3] of each chamber: -1/3 int x . cof(F) N dA over its walls."""
    from skfem import Functional, asm

    @Functional
    def vol(w: object) -> np.ndarray:
        return w.f

    out = []
    for fb in solver.disc.chamber_bases:
        G = _gradient(fb, u)
        cof, _, _ = _cof(G + _eye(G))
        x = fb.global_coordinates().value + np.stack([fb.interpolate(u[c::3]).value for c in range(3)])
        f = -np.einsum("i...,i...->...", x, np.einsum("ij...,j...->i...", cof, fb.normals)) / 3.0
        out.append(float(asm(vol, fb, f=f)))
    return np.array(out)
