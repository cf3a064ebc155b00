"""Physical effects of CONTRACT section 5 behind one Protocol (see docs/effects.md).

``REGISTRY`` maps each contract name to its class: one line per effect. Adding an effect is one
module in this package plus one line here; if the module has compiled kernels (``compiled``),
``python -m soft_model.tools.generate_dispatch`` then regenerates the compiled path's switch
(``core/compiled/dispatch.py``; ``test/test_fast.py`` says when it is stale).
"""

from __future__ import annotations

from .actuator_lag import ActuatorLag
from .base import CompiledKernels, Effect, EffectBase, EvalContext
from .coulomb_friction import CoulombFriction
from .gravity import Gravity
from .hyperelastic_stiffening import HyperelasticStiffening
from .linear_elasticity import LinearElasticity
from .pneumatic_actuation import PneumaticActuation
from .radial_asymmetry import RadialAsymmetry
from .rayleigh_damping import RayleighDamping
from .residual_force import ResidualForce
from .sensor_bias import SensorBias
from .sensor_misalignment import SensorMisalignment
from .tip_payload import DeclaredPayload, TipPayload
from .viscoelastic_creep import ViscoelasticCreep

REGISTRY: dict[str, type[EffectBase]] = {
    "gravity": Gravity,
    "linear_elasticity": LinearElasticity,
    "rayleigh_damping": RayleighDamping,
    "pneumatic_actuation": PneumaticActuation,
    "hyperelastic_stiffening": HyperelasticStiffening,
    "radial_asymmetry": RadialAsymmetry,
    "viscoelastic_creep": ViscoelasticCreep,
    "tip_payload": TipPayload,
    "actuator_lag": ActuatorLag,
    "sensor_bias": SensorBias,
    "sensor_misalignment": SensorMisalignment,
    "coulomb_friction": CoulombFriction,
    "residual_force": ResidualForce,
}



def internal_effects() -> tuple[type[EffectBase], ...]:
    """Effects ``build_model`` adds by itself (not in a model file): the declared payload."""
    return (DeclaredPayload,)


BASELINE: tuple[str, ...] = ("gravity", "linear_elasticity", "rayleigh_damping", "pneumatic_actuation")

__all__ = [
    "REGISTRY", "BASELINE", "Effect", "EffectBase", "EvalContext", "DeclaredPayload", "CompiledKernels",
    "internal_effects",
]  # fmt: skip
