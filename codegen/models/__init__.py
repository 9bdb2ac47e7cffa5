"""The models room: the library of models (friction laws, the flagship, check models), lookup by name.

May import: ``model`` only (the bottom of the house, with ``codegen/model.py``).

``get_model(name)`` returns a model by its registry name::

    friction_lugre, friction_lugre_vdamp, friction_stribeck, wright, delayed_duffing

Users register their own with :func:`register_model`, or pass a
:class:`~codegen.model.DDEModel`, the path of a file defining one (``MODEL`` or
``model()``), or the name of a model built with ``python -m codegen build --model``
wherever a model is accepted (:func:`as_model`).  Each model has a content hash
(:func:`~codegen.models.identity.model_hash`); a user model may not take a
built-in's name with other equations (:func:`check_builtin_name`).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from functools import lru_cache

from ..model import DDEModel
from .checks import delayed_duffing, linear_dde, wright
from .friction import FRICTION_LAWS, FrictionLaw, friction_law, register_friction_law, stribeck_curve
from .identity import hash_difference, model_hash
from .multidelay import mackey_glass, two_delay_oscillator
from .oscillator import DIMENSIONAL_NAMES, dimensionalize, friction_oscillator, nondimensionalize
from .user import is_model_path, load_user_model, recorded_user_model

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
    "builtin_hash",
    "check_builtin_name",
    "get_model",
    "linear_dde",
    "load_user_model",
    "mackey_glass",
    "model_hash",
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
_BUILTIN_FACTORIES = dict(_REGISTRY)


def register_model(name: str, factory: Callable[[], DDEModel]) -> None:
    """Register ``factory`` (returning a DDEModel named ``name``) for :func:`get_model`.

    Raises
    ------
    ValueError
        When ``name`` is not an identifier or is the name of a built-in model.
    """
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"model name must be an identifier, got {name!r}")
    if name in _BUILTIN_FACTORIES:
        raise ValueError(f"model name {name!r} is taken by a built-in model; choose another name")
    _REGISTRY[name] = factory
    _cached_model.cache_clear()


@lru_cache(maxsize=None)
def builtin_hash(name: str) -> str:
    """The content hash of built-in model ``name`` as the package defines it now."""
    return model_hash(_BUILTIN_FACTORIES[name]())


def check_builtin_name(model: DDEModel) -> None:
    """ValueError when ``model`` has a built-in model's name but other equations.

    A user model that takes a built-in's name would otherwise be confused with it
    (its kernels, its generated files); the message names the parts that differ.
    """
    if model.name in _BUILTIN_FACTORIES:
        mine, theirs = model_hash(model), builtin_hash(model.name)
        if mine != theirs:
            parts = ", ".join(hash_difference(theirs, mine))
            raise ValueError(f"model {model.name!r} has the name of a built-in model but different "
                             f"equations ({parts} differ); give it another name")


def get_model(model: str | DDEModel) -> DDEModel:
    """A model by registry name, built-user-model name or file path (a DDEModel is passed through).

    Raises
    ------
    ValueError
        For an unknown name (the known ones are listed) or a file that does not define a model.
    """
    if isinstance(model, DDEModel):
        return model
    if not isinstance(model, str):
        raise ValueError(f"model must be a DDEModel, a model name or a file path, got {type(model).__name__}")
    if model in _REGISTRY:
        return _REGISTRY[model]()
    if is_model_path(model):
        m = load_user_model(model)
        check_builtin_name(m)
        return m
    user = recorded_user_model(model) if model.isidentifier() else None
    if user is not None:
        return user
    raise ValueError(f"unknown model {model!r}; known: {', '.join(sorted(_REGISTRY))}, a model built "
                     "with `python -m codegen build --model FILE`, or a path FILE.py") from None


_lookup_lock = threading.Lock()


@lru_cache(maxsize=64)
def _cached_model(name: str) -> DDEModel:
    return get_model(name)


def as_model(model: str | DDEModel) -> DDEModel:
    """``model`` as a DDEModel: passed through, or looked up once per name (thread-safe, cached).

    Parameters
    ----------
    model : DDEModel, str or path-like
        A model; a built-in or registered name; the name of a model built with
        ``python -m codegen build --model FILE``; or the path of a Python file
        defining ``MODEL`` or ``model()`` (loaded again when the file changes).
    """
    if isinstance(model, DDEModel):
        return model
    if isinstance(model, os.PathLike):
        model = os.fspath(model)
    if not isinstance(model, str):
        raise ValueError(f"model must be a DDEModel, a model name or a file path, got {type(model).__name__}")
    if model not in _REGISTRY:
        return get_model(model)  # files and built user models: cached per file content
    with _lookup_lock:
        return _cached_model(model)
