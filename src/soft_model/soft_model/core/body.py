"""The robot's spatial settings and compiled arrays: ``SpatialSettings``, ``Body``, ``Workspace``.

``Body`` holds the immutable arrays the numba sweeps read (lengths, steps per link, line density
and slice inertia, gravity); ``Workspace`` the scratch memory and the results of the last sweep
(M, C, f_g, tip pose and Jacobians). Both are used by :mod:`.kinematics` (pose, Jacobian at any
sigma) and :mod:`.dynamics` (the Lagrangian), which therefore import this module and not each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .description import RobotDescription

SCHEMES = ("rk2", "magnus4")


@dataclass(frozen=True)
class SpatialSettings:
    """Spatial discretization of the MDE sweep.

    Attributes:
        n_s: spatial steps over the whole robot (the seed's N_s = L / dsigma), split over the links
            by length with at least one step per link.
        scheme: ``"rk2"`` (the seed's explicit 2nd-order scheme) or ``"magnus4"`` (4th order on SE(3)).
    """

    n_s: int = 60
    scheme: str = "magnus4"

    def __post_init__(self) -> None:
        if isinstance(self.n_s, bool) or not isinstance(self.n_s, (int, np.integer)) or self.n_s < 1:
            raise ValueError(f"spatial.n_s: got {self.n_s!r}, expected an integer >= 1")
        if self.scheme not in SCHEMES:
            raise ValueError(f"spatial.scheme: got {self.scheme!r}, expected one of {', '.join(SCHEMES)}")


def split_steps(lengths: np.ndarray, n_s: int) -> np.ndarray:
    """Steps per link (n,) int64: ``n_s`` split by length, each >= 1."""
    lengths = np.asarray(lengths, dtype=float)
    raw = n_s * lengths / lengths.sum()
    steps = np.maximum(1, np.floor(raw + 0.5)).astype(np.int64)
    return steps


class Body:
    """Immutable compiled arrays of a robot for the numba kernels.

    Attributes:
        nq: configuration dimension 3N.
        n_links: N.
        lengths: rest lengths (N,) [m].
        nsteps: spatial steps per link (N,).
        link_data: per link ``[rho, Ms_0..Ms_5]`` (N, 7): line density [kg/m] and slice inertia
            diagonal per unit rest length [kg m, kg m, kg m, kg/m, kg/m, kg/m].
        gravity: a_g (3,) [m/s^2] in ``soft_base``.
        tip_mass: point mass at the tip [kg] included in M, C, f_g (0 by default).
        settings: the :class:`SpatialSettings` used.
        scheme_id: 0 for ``rk2``, 1 for ``magnus4``.
        total_length: sum of the rest lengths [m].
        masses: link masses (N,) [kg]; radii: link radii (N,) [m].
        description: the :class:`RobotDescription` it was built from (None if built directly).

    Picklable (rebuilt from its constructor arguments); attributes cannot be reassigned.
    """

    __slots__ = (
        "nq",
        "n_links",
        "lengths",
        "nsteps",
        "link_data",
        "gravity",
        "tip_mass",
        "settings",
        "scheme_id",
        "total_length",
        "description",
        "masses",
        "radii",
    )

    def __init__(
        self,
        lengths: np.ndarray,
        masses: np.ndarray,
        radii: np.ndarray,
        gravity: np.ndarray,
        settings: SpatialSettings = SpatialSettings(),
        tip_mass: float = 0.0,
        description: RobotDescription | None = None,
    ) -> None:
        lengths = np.ascontiguousarray(lengths, dtype=float)
        masses = np.ascontiguousarray(masses, dtype=float)
        radii = np.ascontiguousarray(radii, dtype=float)
        n = lengths.size
        if masses.shape != (n,) or radii.shape != (n,) or n < 1:
            raise ValueError("Body: lengths, masses and radii must have the same length >= 1")
        rho = masses / lengths
        data = np.empty((n, 7))
        data[:, 0] = rho
        data[:, 1] = rho * radii**2 / 4.0
        data[:, 2] = rho * radii**2 / 4.0
        data[:, 3] = rho * radii**2 / 2.0
        data[:, 4:7] = rho[:, None]
        for name, value in (
            ("nq", 3 * n),
            ("n_links", n),
            ("lengths", lengths),
            ("nsteps", split_steps(lengths, settings.n_s)),
            ("link_data", data),
            ("gravity", np.ascontiguousarray(gravity, dtype=float).reshape(3)),
            ("tip_mass", float(tip_mass)),
            ("settings", settings),
            ("scheme_id", SCHEMES.index(settings.scheme)),
            ("total_length", float(lengths.sum())),
            ("description", description),
            ("masses", masses.copy()),
            ("radii", radii.copy()),
        ):
            object.__setattr__(self, name, value)
        for arr in (self.lengths, self.nsteps, self.link_data, self.gravity, self.masses, self.radii):
            arr.flags.writeable = False

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("Body is immutable")

    def __reduce__(self) -> tuple:
        """Pickle support (process pools): rebuild from the constructor arguments."""
        return (
            Body,
            (
                self.lengths,
                self.masses,
                self.radii,
                self.gravity,
                self.settings,
                self.tip_mass,
                self.description,
            ),
        )

    @classmethod
    def from_description(
        cls,
        desc: RobotDescription,
        settings: SpatialSettings = SpatialSettings(),
        payload_mass: float = 0.0,
    ) -> Body:
        """Compile a :class:`RobotDescription`; ``payload_mass`` [kg] is a tip point mass put into M, C, f_g.

        The description's own ``payload_mass`` is *not* added here (it is the ``tip_payload``
        effect's job); pass it explicitly to fold it into the Lagrangian.
        """
        return cls(
            lengths=np.array([lk.length for lk in desc.links]),
            masses=np.array([lk.mass for lk in desc.links]),
            radii=np.array([lk.radius for lk in desc.links]),
            gravity=desc.gravity_vector,
            settings=settings,
            tip_mass=payload_mass,
            description=desc,
        )

    def with_settings(self, settings: SpatialSettings) -> Body:
        """Same robot, other spatial settings."""
        return Body(
            self.lengths, self.masses, self.radii, self.gravity, settings, self.tip_mass, self.description
        )


class Workspace:
    """Scratch memory and the results of the last :func:`lagrangian` call.

    Attributes:
        M: generalized inertia (nq, nq) [kg m^2 per unit of q^2].
        C: Coriolis/centrifugal matrix (nq, nq), ``C + C^T = dM/dt``.
        fg: gravity force (nq,) = dU_g/dq (seed sign: M qdd + C qd + fe + fg = tau).
        g_tip: tip pose (4, 4) in ``soft_base`` [m].
        J_tip: tip body Jacobian (6, nq).
        Jd_tip: its time derivative (6, nq).
    """

    def __init__(self, body: Body) -> None:
        nq = body.nq
        self.nq = nq
        self.M = np.zeros((nq, nq))
        self.C = np.zeros((nq, nq))
        self.fg = np.zeros(nq)
        self.g_tip = np.eye(4)
        self.J_tip = np.zeros((6, nq))
        self.Jd_tip = np.zeros((6, nq))
        self.scratch = np.zeros((7, 6, nq))
        self._zero = np.zeros(nq)

