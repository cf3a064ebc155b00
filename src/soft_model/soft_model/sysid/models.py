"""Editing models: their effects, adding or replacing one, coarser spatial steps, picklable recipes."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any


def model_effects(model: Any) -> dict[str, Any]:
    """name -> Effect of a SoftModel, in model order."""
    eff = model.effects
    if isinstance(eff, Mapping):
        return dict(eff)
    return {e.name: e for e in eff}


def model_effect_params(model: Any) -> dict[str, dict[str, Any]]:
    """name -> YAML parameters of each effect (round-trips through build_model)."""
    return {n: e.to_params() for n, e in model_effects(model).items()}


def rebuild(model: Any, effects: Mapping[str, Any]) -> Any:
    """A model with the same description and spatial settings and the given Effect objects."""
    from soft_model.core.model import build_model

    params = {n: (e.to_params() if hasattr(e, "to_params") else dict(e)) for n, e in effects.items()}
    return build_model(model.description, params, model.spatial)


def rebuild_params(model: Any, params: Mapping[str, Mapping[str, Any]]) -> Any:
    """A model with the same description and spatial settings and the given effect parameters."""
    from soft_model.core.model import build_model

    return build_model(model.description, {k: dict(v) for k, v in params.items()}, model.spatial)


def with_effect(model: Any, name: str, params: Mapping[str, Any] | None = None) -> Any:
    """The model plus effect ``name`` (registry initial guess unless ``params``); removes what it replaces."""
    from soft_model.core.effects import REGISTRY

    cls = REGISTRY[name]
    eff = model_effect_params(model)
    for r in cls.replaces:
        eff.pop(r, None)
    eff[name] = dict(params) if params is not None else cls.initial_guess(model.description).to_params()
    from soft_model.core.model import build_model

    return build_model(model.description, eff, model.spatial)


def coarse_model(model: Any, n_s_per_link: int | None) -> Any:
    """The model with ``n_s_per_link`` spatial steps per link (same effects); itself if None or coarser."""
    if n_s_per_link is None:
        return model
    from soft_model.core.dynamics import SpatialSettings

    n_s = int(n_s_per_link) * model.description.n_links
    sp = model.spatial
    if getattr(sp, "n_s", 0) <= n_s:
        return model
    from soft_model.core.model import build_model

    return build_model(
        model.description,
        model_effect_params(model),
        replace(sp, n_s=n_s) if hasattr(sp, "__dataclass_fields__") else SpatialSettings(n_s=n_s),
    )


def same_effects(original: Any, fitted_space: Any) -> Any:
    """``original`` with the effects (and parameters) of ``fitted_space``, its own spatial settings kept."""
    if set(model_effects(original)) == set(model_effects(fitted_space)):
        return original
    from soft_model.core.model import build_model

    return build_model(original.description, model_effect_params(fitted_space), original.spatial)


@dataclass(frozen=True)
class ModelSpec:
    """Picklable recipe of a model: description, effect parameters and spatial settings.

    Sent to worker processes instead of the model (whose compiled kernels do not pickle).
    """

    description: Any
    effects: dict[str, dict[str, Any]]
    spatial: Any

    @classmethod
    def of(cls, model: Any) -> ModelSpec:
        """The recipe of ``model``."""
        return cls(model.description, model_effect_params(model), model.spatial)

    def build(self) -> Any:
        """The model again."""
        from soft_model.core.model import build_model

        return build_model(self.description, self.effects, self.spatial)
