"""The seed's Table 3.1 (hyper-elastic and visco-elastic parameters), as printed and as read here.

One reading, used by every model built from the table: the Example 3.7 scenario
(``soft_control.core.scenarios``) and the Table 3.2 arm (``config/models/arm6_table32.yaml``,
``alpha_from: table_3_1`` resolved by ``soft_model.tools.modelfile``).

Printed (seed Table 3.1)::

    alpha   = (2.23e+3, 1.74e+3, -4.55e+2, 1.31e-3, 1.23e-2, -2.29e-1)
    alpha_l = (3.21e+2, 5.22e-1, 26.4e+1, 1.82e-4, 26.4e+1, 1.82e-4)

Read (CONTRACT sec. 5 units: a1, a2 [J], a3 [-], a4, a5 [N m/rad], a6 [1/rad]):

* alpha_1, alpha_2 = 2.23e3, 1.74e3 divided by 1e3 -> 2.23 J, 1.74 J (read as N mm: SOROTOKI, the
  seed's code, works in mm). As joules the printed values make k_e(0) = a1 - a2 = 490 J, so that
  eps = 0.02 (Example 3.7's reference, eq. 3.61) needs an axial force k_e eps / L ~ 690 N, about
  2 MPa on the three bellows, twenty times the regulators' 0.1 MPa (Section 3.8.1); read as N mm
  it needs ~2 kPa... 30 kPa with the stiffening, inside the range. (Example 3.5's fitted Hookean
  k_e = 50.6 N/m fits neither reading exactly; this is the reading the controller's gains fit.)
* alpha_4, alpha_5 = 1.31e-3, 1.23e-2 as printed give k_b(0) = a4 - a5 = -1.1e-2 N m/rad < 0,
  against the seed's own conditions alpha_4 > alpha_5, alpha_4 > 0 (Assumptions 3.4-3.5, below
  eq. 3.47): a negative stiffness at the straight pose. Read swapped: a4 = 1.23e-2, a5 = 1.31e-3
  (k_b from 0.0110 N m/rad straight to 0.0123 bent), the magnitude of the seed's K_p = 5e-5 N m^3
  on the curvatures of Example 3.7 (k_b L^2 = 5.1e-5 N m^3).
* alpha_3 = -455 and alpha_6 = -0.229 are kept as printed (only their square enters tanh^2).

Example 3.6 alters the bending pair only ("alpha_3 = 0.425 N m/rad and alpha_4 = 0.4 N m/rad",
read as the linear and nonlinear bending coefficients a4, a5: k_b(0) = 0.025 N m/rad): see
:func:`table_3_1_alpha` with ``bending=(0.425, 0.4)``.

The alpha_lambda row (creep, eq. 3.48) is kept printed only: its repeated 26.4e1 / 1.82e-4 pairs
(three DOFs need six numbers, eq. 3.48) are not read into a model here.
"""

from __future__ import annotations

TABLE_3_1_ALPHA_PRINTED: tuple[float, ...] = (2.23e3, 1.74e3, -4.55e2, 1.31e-3, 1.23e-2, -2.29e-1)
"""Table 3.1, row alpha, as printed (units of the seed)."""
TABLE_3_1_ALPHA_LAMBDA_PRINTED: tuple[float, ...] = (3.21e2, 5.22e-1, 26.4e1, 1.82e-4, 26.4e1, 1.82e-4)
"""Table 3.1, row alpha_lambda, as printed."""
TABLE_3_1_ALPHA: tuple[float, ...] = (2.23, 1.74, -455.0, 1.23e-2, 1.31e-3, -0.229)
"""Table 3.1, row alpha, as read (module docstring): (a1 [J], a2 [J], a3, a4 [N m/rad], a5 [N m/rad], a6)."""
EXAMPLE_3_6_BENDING: tuple[float, float] = (0.425, 0.4)
"""Example 3.6's altered bending pair (a4, a5) [N m/rad] of the six-link arm."""


def table_3_1_alpha(bending: tuple[float, float] | None = None) -> tuple[float, ...]:
    """The six hyper-elastic parameters of Table 3.1 as read here (module docstring).

    Args:
        bending: replaces (a4, a5) [N m/rad], e.g. :data:`EXAMPLE_3_6_BENDING`; None keeps the table's.
    Returns:
        (a1 [J], a2 [J], a3 [-], a4 [N m/rad], a5 [N m/rad], a6 [1/rad]).
    Raises:
        ValueError: bending not two finite numbers with a4 > a5 and a4 > 0 (k_b(0) > 0).
    """
    a = list(TABLE_3_1_ALPHA)
    if bending is not None:
        try:
            a4, a5 = (float(b) for b in bending)
        except (TypeError, ValueError):
            raise ValueError(f"bending: got {bending!r}, expected two numbers (a4, a5) [N m/rad]") from None
        if not (a4 > 0.0 and a4 > a5):
            raise ValueError(
                f"bending: got (a4, a5) = ({a4}, {a5}), expected a4 > 0 and a4 > a5 (k_b(0) > 0)"
            )
        a[3], a[4] = a4, a5
    return tuple(a)


__all__ = ["TABLE_3_1_ALPHA", "TABLE_3_1_ALPHA_PRINTED", "TABLE_3_1_ALPHA_LAMBDA_PRINTED",
           "EXAMPLE_3_6_BENDING", "table_3_1_alpha"]
