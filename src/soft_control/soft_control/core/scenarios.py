"""The seed's Example 3.7 as a closed-loop scenario in our units (SI, CONTRACT conventions).

Robot: ``trunk_description()`` (one link, L = 64.4 mm, 17.3 g, hanging down), tip payload
0.1 kg. True model: ``gravity``, ``hyperelastic_stiffening``, ``rayleigh_damping`` (seed
Example 3.4: R = diag(0.01, 1.05e-5, 1.05e-5)), ``pneumatic_actuation`` (geometric gains of
CONTRACT sec. 3), ``tip_payload`` (0.1 kg), optionally ``radial_asymmetry`` (gain 1, eq. 3.47).

Stiffness parameters: the seed's Table 3.1 in the repository's one reading,
:data:`soft_model.core.seed_tables.TABLE_3_1_ALPHA` (alpha_1, alpha_2 read as N mm -> 2.23 J,
1.74 J; alpha_4 and alpha_5 swapped because the printed values give k_b(0) = a4 - a5 < 0; the
module's docstring has the printed values and the reasons). The Table 3.2 arm uses the same reading.

Reference eq. 3.61 with kappa in 1/m: |kappa| = 30 1/m gives beta = 1.93 rad (111 deg) for
L = 64.4 mm, reachable with about +-30 kPa (checked in the run, see ``u`` in the results).

Gains: the seed's K_p, Lambda and the curvature K_d are used as they are (SI); the elongation
K_d = 1 J s of the seed puts the derivative pole at K_d / M_eps ~ 2300 1/s (M_eps ~ 4.3e-4 kg
incl. the payload), which a 500 Hz sampled controller cannot realise (K_d dt / M = 4.6 > 2 is
unstable); we use K_d = 0.05 J s (K_d dt / M = 0.23). The seed's K_pi is 3 x 3 for five
parameters and in other units; we use per-parameter rates (see :data:`DEFAULT_KPI`).

Adaptation: along eq. 3.61 |kappa| is constant, so beta is (nearly) constant and the regressor
columns of alpha_4 and alpha_5 are collinear on the steady circle (only k_b(beta*) is excited);
alpha_2 acts only where |eps| < 0.005. The seed's gradient law (3.55) therefore leaves alpha_2 and
alpha_5 off. The scenario uses by default the composite / concurrent-learning term of
:class:`soft_control.core.pbac.CompositeSettings` (:data:`DEFAULT_COMPOSITE`), whose history stack
keeps the transient's information (beta from 0 to 1.93 rad) and the eps-near-0 passages;
``adaptation="gradient"`` gives the seed's law.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soft_control.core.core_model import CoreControlModel
from soft_control.core.pbac import CompositeSettings, PBACGains, PressureLimits
from soft_control.core.reference import Circle361
from soft_model.core.description import RobotDescription, trunk_description
from soft_model.core.model import SoftModel, build_model
from soft_model.core.seed_tables import TABLE_3_1_ALPHA, TABLE_3_1_ALPHA_PRINTED

ALPHA_TABLE_3_1 = TABLE_3_1_ALPHA_PRINTED
"""Table 3.1 as printed (units of the seed)."""
ALPHA_SI = TABLE_3_1_ALPHA
"""Table 3.1 as read (``soft_model.core.seed_tables``): (a1, a2 [J], a3, a4, a5 [N m/rad], a6 [1/rad])."""
PAYLOAD_KG = 0.1
INITIAL_RATIO = (0.75, 0.75, 0.45, 0.45, 0.65)
"""Initial estimates / truth for (alpha1, alpha2, alpha4, alpha5, m_delta) (eq. 3.60)."""
ESTIMATE_KEYS = ("alpha1", "alpha2", "alpha4", "alpha5", "m_delta")
SEED_KP = (5.0, 5e-5, 5e-5)
SEED_KD = (1.0, 1e-5, 1e-5)
DEFAULT_KD = (0.05, 1e-5, 1e-5)
DEFAULT_LAMBDA = (1.0, 1.0, 1.0)
DEFAULT_KPI = (1.0e3, 1.0e5, 1.0e-2, 1.0e-4, 1.0)
"""Adaptation rates for (a1 [J^2/W], a2 [J^2/W], a4, a5 [(N m)^2/W], m [kg^2/W])."""
DEFAULT_LIMITS = (-60.0e3, 120.0e3)
DEFAULT_COMPOSITE_GAIN = 1.0e-6
"""k_c [J / (Pa^2 s^2)] of the composite term: the weakest stack direction (sigma_min ~ 140 Pa per
relative parameter) then converges in about a second; the implicit update keeps the stiff ones stable."""
DEFAULT_COMPOSITE = CompositeSettings(gain=DEFAULT_COMPOSITE_GAIN)
ADAPTATIONS = ("composite", "gradient")


def example_effects(desc: RobotDescription, alpha: tuple[float, ...] | np.ndarray, payload: float,
                    asymmetry: bool = False) -> dict[str, dict]:
    """Effects mapping of the model file for Example 3.7 with the given stiffness and payload."""
    lk = desc.links[0]
    eff: dict[str, dict] = {
        "gravity": {},
        "hyperelastic_stiffening": {"alpha": [[float(a) for a in alpha]]},
        "rayleigh_damping": {"r_eps": [0.01], "r_kappa": [1.05e-5]},
        "pneumatic_actuation": {"a_eps": [lk.a_eps_geometric], "a_kappa": [lk.a_kappa_geometric]},
        "tip_payload": {"mass": float(payload)},
    }
    if asymmetry:
        eff["radial_asymmetry"] = {"gain": [1.0]}
    return eff


@dataclass
class Scenario:
    """Everything a closed-loop run needs.

    Attributes:
        plant: true model. control_model: the controller's model built with the initial estimates.
        theta_true, theta0: (5,) truth and initial estimates (order of ``control_model.param_names()``).
        gains, limits: PBAC gains and pressure box. reference: eq. 3.61. x0: plant initial state.
        description: the robot.
    """

    plant: SoftModel
    control_model: CoreControlModel
    theta_true: np.ndarray
    theta0: np.ndarray
    gains: PBACGains
    limits: PressureLimits
    reference: Circle361
    x0: np.ndarray
    description: RobotDescription
    composite: CompositeSettings | None = None


def example_3_7(asymmetry: bool = False, kappa_amp: float = 30.0, kpi: tuple[float, ...] = DEFAULT_KPI,
                kd: tuple[float, ...] = DEFAULT_KD, kp: tuple[float, ...] = SEED_KP,
                lam: tuple[float, ...] = DEFAULT_LAMBDA, limits: tuple[float, float] = DEFAULT_LIMITS,
                adaptation: str = "composite", composite_gain: float = DEFAULT_COMPOSITE_GAIN
                ) -> Scenario:
    """Build Example 3.7 (see module docstring); the robot starts straight at rest (q = 0).

    Args:
        adaptation: ``"composite"`` (gradient + concurrent-learning term, gain ``composite_gain``)
            or ``"gradient"`` (the seed's eq. 3.55 alone).
    """
    if adaptation not in ADAPTATIONS:
        raise ValueError(f"adaptation: got {adaptation!r}, expected one of {', '.join(ADAPTATIONS)}")
    composite = (CompositeSettings(gain=composite_gain).checked() if adaptation == "composite" else None)
    desc = trunk_description()
    alpha = np.array(ALPHA_SI)
    plant = build_model(desc, example_effects(desc, alpha, PAYLOAD_KG, asymmetry))
    r = np.array(INITIAL_RATIO)
    alpha0 = alpha * np.array([r[0], r[1], 1.0, r[2], r[3], 1.0])
    cmodel = build_model(desc, example_effects(desc, alpha0, PAYLOAD_KG * r[4], asymmetry))
    cm = CoreControlModel(cmodel, ("stiffness", "payload"))
    truth = np.array([alpha[0], alpha[1], alpha[3], alpha[4], PAYLOAD_KG])
    return Scenario(
        plant=plant, control_model=cm, theta_true=truth, theta0=cm.theta_nominal(),
        gains=PBACGains(Lambda=np.array(lam), Kp=np.array(kp), Kd=np.array(kd), Kpi=np.array(kpi)),
        limits=PressureLimits.uniform(desc.n_bellows, *limits),
        reference=Circle361(1, 0.01, 0.01, kappa_amp, 1.0), x0=np.zeros(2 * desc.nq), description=desc,
        composite=composite,
    )


def stiffness_functions(alpha: np.ndarray, eps: np.ndarray, beta: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """k_e(eps) [J] and k_b(beta) [N m/rad] of eq. 3.45-3.46 (without alpha_phi) for alpha (6,)."""
    a = np.asarray(alpha, dtype=float)
    ke = a[0] + a[1] * (np.tanh(a[2] * eps) ** 2 - 1.0)
    kb = a[3] + a[4] * (np.tanh(a[5] * beta) ** 2 - 1.0)
    return ke, kb
