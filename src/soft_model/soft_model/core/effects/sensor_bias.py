"""``sensor_bias``: measurement = true value + offset, per named joint (output map only).

Parameter ``offset``: mapping joint name (``link<i>_elongation|curvature_x|curvature_y``) -> value
(units of the joint). Joints not named have no offset. theta = the offsets in the given order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..description import RobotDescription
from .base import EffectBase, check_keys, frozen_array, scalar


@dataclass(frozen=True, eq=False)
class SensorBias(EffectBase):
    """Constant offsets on measured joints.

    Attributes:
        names: joint names with an offset, in order.
        index: their indices in q.
        offset: values, (len(names),).
    """

    name: ClassVar[str] = "sensor_bias"
    kind: ClassVar[str] = "measurement"
    output_order: ClassVar[int] = 1  # after sensor_misalignment (output_order 0): y = R q + offset
    theta_fields: ClassVar[tuple[str, ...]] = ("offset",)

    names: tuple[str, ...] = ()
    index: tuple[int, ...] = ()
    offset: np.ndarray = None  # type: ignore[assignment]

    @classmethod
    def from_params(cls, desc: RobotDescription, params: Mapping[str, Any]) -> SensorBias:
        """Validate ``{offset: {joint_name: value, ...}}``."""
        check_keys(cls.name, params, ("offset",))
        raw = params["offset"]
        if not isinstance(raw, Mapping):
            raise ValueError(f"{cls.name}.offset: got {raw!r}, expected a mapping joint name -> value")
        joints = desc.joint_names()
        names, index, vals = [], [], []
        for k, v in raw.items():
            if k not in joints:
                raise ValueError(f"{cls.name}.offset.{k}: got unknown joint {k!r}, expected one of {joints}")
            names.append(k)
            index.append(joints.index(k))
            vals.append(scalar(cls.name, f"offset.{k}", v))
        return cls(**cls.dims(desc), names=tuple(names), index=tuple(index), offset=frozen_array(vals))

    @classmethod
    def initial_guess(cls, desc: RobotDescription) -> SensorBias:
        """Zero offset on every joint."""
        return cls.from_params(desc, {"offset": {n: 0.0 for n in desc.joint_names()}})

    def to_params(self) -> dict[str, Any]:
        """YAML-ready parameters."""
        return {"offset": {n: float(v) for n, v in zip(self.names, self.offset, strict=False)}}

    def full_offset(self) -> np.ndarray:
        """Offsets of all joints, (nq,)."""
        out = np.zeros(self.nq)
        out[list(self.index)] = self.offset
        return out

    def measure(self, q: np.ndarray) -> np.ndarray:
        """q + offset; q is (nq,) or (T, nq)."""
        return np.asarray(q, dtype=float) + self.full_offset()

    def unmeasure(self, y: np.ndarray) -> np.ndarray:
        """Inverse of ``measure``: y - offset."""
        return np.asarray(y, dtype=float) - self.full_offset()
