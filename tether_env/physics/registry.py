"""The tether-model registry: ``model.kind`` -> model class.

The one list of kinds: the scenario's ``model.kind`` choices (:mod:`tether_env.scenario`), the
environment's ``model`` argument and the agents' ``--model`` options all read :data:`KINDS`. This
module imports no model: the built-in models are named by ``"module:Class"`` strings and imported
on first use, so the scenario loader can import it without pulling in the kernels. A new model
registers itself with :func:`register` (docs/adding-a-model.md).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence

#: kind -> model class, or "module:Class" until first imported
_MODELS: dict[str, object] = {
    "rigid": "tether_env.physics.dumbbell:DumbbellModel",
    "dumbbell": "tether_env.physics.dumbbell:DumbbellModel",
    "lumped": "tether_env.physics.lumped:LumpedModel",
}
#: kinds the Gymnasium environment flies (a model whose state the environment can step: every
#: built-in one; :func:`register` ``env=False`` keeps a model to ``simulate``)
_ENV_KINDS: list[str] = ["lumped", "dumbbell", "rigid"]
#: scenario keys (file units) that a model does not use, with the one value it accepts (the
#: default): the scenario loader rejects any other value, naming the key, so a setting never
#: silently does nothing
_DUMBBELL_IGNORES = {"tether.damping_ratio": 0.0, "tether.out_of_plane_deg": 0.0, "model.end_body_tether_drag": False,
                     "integrator.thermal_dt_s": 0.25}  # the lumped RK4's thermal multirate step
_IGNORES: dict[str, dict] = {"rigid": _DUMBBELL_IGNORES, "dumbbell": _DUMBBELL_IGNORES, "lumped": {}}


class _Kinds(Sequence):
    """A live, read-only view of the registered kinds (registration order)."""

    def __init__(self, source):
        self._source = source

    def __getitem__(self, i):
        return tuple(self._source())[i]

    def __len__(self):
        return len(tuple(self._source()))

    def __repr__(self):
        return repr(tuple(self._source()))


#: every registered ``model.kind`` (a live view: a model registered later appears here)
KINDS = _Kinds(lambda: _MODELS.keys())
#: the kinds the environment accepts, in its documented order (live)
ENV_KINDS = _Kinds(lambda: _ENV_KINDS)


def register(kind: str, model_class, env: bool = True, ignores: dict | None = None) -> None:
    """Register ``model_class`` (a :class:`~tether_env.physics.model.TetherModel` subclass, or a
    ``"module:Class"`` string) under ``kind``. ``env``: the environment may fly it too;
    ``ignores``: ``{"section.key": default}`` of the scenario keys the model does not use."""
    if not isinstance(kind, str) or not kind:
        raise ValueError(f"register: kind {kind!r} is not a non-empty string")
    _MODELS[kind] = model_class
    _IGNORES[kind] = dict(ignores or {})
    if env and kind not in _ENV_KINDS:
        _ENV_KINDS.append(kind)


def unregister(kind: str) -> None:
    """Remove a registered kind (for tests that register a toy model)."""
    _MODELS.pop(kind, None)
    _IGNORES.pop(kind, None)
    if kind in _ENV_KINDS:
        _ENV_KINDS.remove(kind)


def ignored_keys(kind: str) -> dict:
    """``{"section.key": default}``: the scenario keys (file units) model ``kind`` does not use; a
    scenario may only leave them at the default."""
    return dict(_IGNORES.get(kind, {}))


def model_class(kind: str):
    """The model class registered for ``kind`` (imported on first use); ValueError if unknown."""
    try:
        cls = _MODELS[kind]
    except (KeyError, TypeError):
        raise ValueError(f"model.kind: {kind!r} is not one of {', '.join(map(repr, KINDS))}") from None
    if isinstance(cls, str):
        path = cls
        module, _, name = path.partition(":")
        cls = getattr(importlib.import_module(module), name)
        for k, v in list(_MODELS.items()):  # every kind with that path gets the class
            if v == path:
                _MODELS[k] = cls
    return cls


def make_model(scenario):
    """The tether model named by ``scenario.model.kind``, built from ``scenario``."""
    return model_class(scenario.model.kind)(scenario)
