"""The models room: the library of models (friction laws, the flagship, check models), lookup by name.

May import: ``model`` only (the bottom of the house, with ``codegen/model.py``).

``get_model(name)`` returns a model by its registry name::

    friction_lugre, friction_lugre_vdamp, friction_stribeck, wright, delayed_duffing

Users register their own with :func:`register_model` (or pass a
:class:`~codegen.model.DDEModel` directly wherever a model is accepted).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from functools import lru_cache

from ..model import DDEModel
from .checks import delayed_duffing, linear_dde, wright
from .friction import FRICTION_LAWS, FrictionLaw, friction_law, register_friction_law, stribeck_curve
from .multidelay import mackey_glass, two_delay_oscillator
from .oscillator import DIMENSIONAL_NAMES, dimensionalize, friction_oscillator, nondimensionalize

__all__ = [
    "BUILTIN_MODELS",
    "DIMENSIONAL_NAMES",
    "FRICTION_LAWS",
    "FrictionLaw",
    "delayed_duffing",
    "dimensionalize",
    "friction_law",
    "friction_oscillator",
    "as_model",
    "get_model",
    "linear_dde",
    "mackey_glass",
    "nondimensionalize",
    "register_friction_law",
    "register_model",
    "stribeck_curve",
    "two_delay_oscillator",
    "wright",
]

_REGISTRY: dict[str, Callable[[], DDEModel]] = {
    "friction_lugre": lambda: friction_oscillator("lugre"),
    "friction_lugre_vdamp": lambda: friction_oscillator("lugre_vdamp"),
    "friction_stribeck": lambda: friction_oscillator("stribeck"),
    "wright": wright,
    "delayed_duffing": delayed_duffing,
    "linear_dde": linear_dde,
    "two_delay_oscillator": two_delay_oscillator,
    "mackey_glass": mackey_glass,
}

#: Models built into the package (derived, emitted and compiled by ``codegen build``).
BUILTIN_MODELS: tuple[str, ...] = tuple(_REGISTRY)


def register_model(name: str, factory: Callable[[], DDEModel]) -> None:
    """Register ``factory`` (returning a DDEModel named ``name``) for :func:`get_model`."""
    if not name.isidentifier():
        raise ValueError(f"model name must be an identifier, got {name!r}")
    _REGISTRY[name] = factory


def get_model(model: str | DDEModel) -> DDEModel:
    """A model by registry name (a DDEModel is passed through)."""
    if isinstance(model, DDEModel):
        return model
    try:
        return _REGISTRY[model]()
    except KeyError:
        raise ValueError(f"unknown model {model!r}; known: {', '.join(sorted(_REGISTRY))}") from None


_lookup_lock = threading.Lock()


@lru_cache(maxsize=64)
def _cached_model(name: str) -> DDEModel:
    return get_model(name)


def as_model(model: str | DDEModel) -> DDEModel:
    """``model`` as a DDEModel: passed through, or built once per name (thread-safe, cached)."""
    if isinstance(model, DDEModel):
        return model
    if not isinstance(model, str):
        raise ValueError(f"model must be a DDEModel or a model name, got {type(model).__name__}")
    with _lookup_lock:
        return _cached_model(model)
