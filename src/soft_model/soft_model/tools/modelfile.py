"""Robot description YAML (CONTRACT sec. 3) and model file (sec. 5) <-> core dataclasses.

A model file is the robot description plus ``effects`` (name -> parameters) and ``fit`` (figures
written by soft-identify). Every problem with a file is one ``ValueError`` line naming the file,
the key, the bad value and what was expected, e.g.

    model.yaml: effects.linear_elasticity.k_e: got [13.0, 2.0], expected a list of 1 numbers (one per link)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import yaml

from ..core.description import RobotDescription
from ..core.effects import REGISTRY

PathLike = str | Path


@dataclass(frozen=True, eq=False)
class ModelFile:
    """Contents of a model file.

    Attributes:
        description: the robot.
        effects: effect name -> parameters (validated; read-only mappings, YAML-ready values).
        fit: figures of the fit (read-only; {} when not fitted).
    """

    description: RobotDescription
    effects: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    fit: Mapping[str, Any] = field(default_factory=dict)

    def build(self, spatial: Any = None) -> Any:
        """The ``SoftModel`` (``core.model.build_model``) of this file."""
        from ..core.model import build_model

        return build_model(self.description, {k: dict(v) for k, v in self.effects.items()}, spatial)

    def to_dict(self) -> dict[str, Any]:
        """YAML layout: {robot, effects, fit} with plain Python values."""
        return {
            "robot": self.description.to_dict(),
            "effects": {k: _plain(dict(v)) for k, v in self.effects.items()},
            "fit": _plain(dict(self.fit)),
        }

    @classmethod
    def from_model(cls, model: Any, fit: Mapping[str, Any] | None = None) -> ModelFile:
        """From a SoftModel (its effects' current parameters, replaced ones included)."""
        return make_model_file(model.description, model.effect_params(), fit or {})


def _plain(v: Any) -> Any:
    """numpy scalars/arrays, tuples, mappings -> plain YAML-safe Python values."""
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def _freeze(v: Any) -> Any:
    if isinstance(v, Mapping):
        return MappingProxyType({k: _freeze(x) for k, x in v.items()})
    if isinstance(v, list):
        return tuple(_freeze(x) for x in v)
    return v


def _thaw(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _thaw(x) for k, x in v.items()}
    if isinstance(v, tuple):
        return [_thaw(x) for x in v]
    return v


def _read_yaml(path: PathLike) -> Any:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{p}: cannot read the file ({exc.strerror or exc})") from None
    return _parse_yaml(text, str(p))


def _parse_yaml(text: str, where: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "syntax error"
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        raise ValueError(f"{where}: not valid YAML{at}: {first}") from None


def description_from_dict(data: Any, where: str = "description") -> RobotDescription:
    """RobotDescription from a parsed YAML document {robot: {...}}; one-line ValueError."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: got {type(data).__name__}, expected a mapping with key 'robot'")
    if "robot" not in data:
        raise ValueError(f"{where}: robot: missing, expected the robot description under 'robot'")
    try:
        return RobotDescription.from_dict(data["robot"])
    except ValueError as exc:
        msg = str(exc)
        if not msg.startswith("robot"):
            msg = f"robot.{msg}"
        raise ValueError(f"{where}: {msg}") from None


def description_from_yaml(text: str, where: str = "robot_description") -> RobotDescription:
    """RobotDescription from YAML text (e.g. the /robot_description topic)."""
    return description_from_dict(_parse_yaml(text, where), where)


def description_to_yaml(desc: RobotDescription) -> str:
    """YAML text {robot: ...} of CONTRACT section 3."""
    return yaml.safe_dump({"robot": desc.to_dict()}, sort_keys=False)


def load_description(path: PathLike) -> RobotDescription:
    """Robot description from a YAML file (a model file works too: its ``robot`` key is read)."""
    return description_from_dict(_read_yaml(path), str(path))


def save_description(path: PathLike, desc: RobotDescription) -> None:
    """Write {robot: ...} to ``path``."""
    Path(path).write_text(description_to_yaml(desc), encoding="utf-8")


def _alpha_from_table(desc: RobotDescription, name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """``alpha_from: {table: table_3_1, bending: [a4, a5]}`` -> ``alpha`` (one row per link) from the one
    reading of the seed's Table 3.1 (``soft_model.core.seed_tables``)."""
    from ..core.seed_tables import table_3_1_alpha

    src = params["alpha_from"]
    if name != "hyperelastic_stiffening" or not isinstance(src, Mapping) or src.get("table") != "table_3_1":
        raise ValueError(f"effects.{name}.alpha_from: got {src!r}, expected "
                         "{table: table_3_1, bending: [a4, a5]} under hyperelastic_stiffening")
    if "alpha" in params:
        raise ValueError(f"effects.{name}: got both alpha and alpha_from, expected one of them")
    try:
        row = table_3_1_alpha(src.get("bending"))
    except ValueError as exc:
        raise ValueError(f"effects.{name}.alpha_from.{exc}") from None
    out = {k: v for k, v in params.items() if k != "alpha_from"}
    out["alpha"] = [list(row) for _ in range(desc.n_links)]
    return out


def validate_effects(desc: RobotDescription, effects: Any) -> dict[str, dict[str, Any]]:
    """Check names and parameters of an effects mapping; returns the normalized parameters.

    Raises:
        ValueError ``effects.<name>.<key>: got ..., expected ...`` (one line).
    """
    if effects is None:
        return {}
    if not isinstance(effects, Mapping):
        raise ValueError(f"effects: got {effects!r}, expected a mapping effect name -> parameters")
    out: dict[str, dict[str, Any]] = {}
    for name, params in effects.items():
        if name not in REGISTRY:
            raise ValueError(
                f"effects.{name}: got unknown effect {name!r}, expected one of {sorted(REGISTRY)}"
            )
        if params is not None and not isinstance(params, Mapping):
            raise ValueError(f"effects.{name}: got {params!r}, expected a mapping of parameters")
        if params is not None and "alpha_from" in params:
            params = _alpha_from_table(desc, name, params)
        try:
            eff = REGISTRY[name].from_params(desc, {} if params is None else params)
        except ValueError as exc:
            raise ValueError(f"effects.{exc}") from None
        out[str(name)] = _plain(eff.to_params())
    return out


def make_model_file(
    desc: RobotDescription, effects: Mapping[str, Any], fit: Mapping[str, Any] | None = None
) -> ModelFile:
    """A validated ModelFile from parts."""
    eff = validate_effects(desc, effects)
    fit = {} if fit is None else fit
    if not isinstance(fit, Mapping):
        raise ValueError(f"fit: got {fit!r}, expected a mapping")
    return ModelFile(description=desc, effects=_freeze(eff), fit=_freeze(_plain(dict(fit))))


def model_file_from_dict(data: Any, where: str = "model") -> ModelFile:
    """ModelFile from a parsed YAML document {robot, effects, fit}."""
    desc = description_from_dict(data, where)
    if "effects" not in data:
        raise ValueError(f"{where}: effects: missing, expected a mapping effect name -> parameters")
    try:
        return make_model_file(desc, data["effects"], data.get("fit") or {})
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_model_file(path: PathLike) -> ModelFile:
    """Read and validate a model file (CONTRACT section 5)."""
    return model_file_from_dict(_read_yaml(path), str(path))


def save_model_file(path: PathLike, mf: ModelFile) -> None:
    """Write a model file (robot, effects, fit)."""
    data = mf.to_dict()
    data["effects"] = _thaw(data["effects"])
    data["fit"] = _thaw(data["fit"])
    Path(path).write_text(
        yaml.safe_dump(_plain(data), sort_keys=False, default_flow_style=None), encoding="utf-8"
    )


def load_model(path: PathLike, spatial: Any = None) -> Any:
    """Shortcut: ``load_model_file(path).build(spatial)``."""
    return load_model_file(path).build(spatial)


__all__ = [
    "ModelFile",
    "load_description",
    "save_description",
    "description_from_yaml",
    "description_to_yaml",
    "description_from_dict",
    "validate_effects",
    "make_model_file",
    "model_file_from_dict",
    "load_model_file",
    "save_model_file",
    "load_model",
]
