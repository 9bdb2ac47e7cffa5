"""Model identity: a content hash of a model's equations, recorded in the compiled extension.

The hash covers what the compiled kernels depend on: the state names, the
parameters (names and sign assumptions, in order; not the defaults, which the
driver always passes explicitly, so a model with other default values shares the
kernels), the delays, the right-hand side
(which carries the friction law of the friction oscillator) and a closed-form
equilibrium when one is given.  :func:`model_hash` returns it as one string with
a short digest per part, so that a mismatch can say *what* differs
(:func:`hash_difference`).  ``emit`` writes the string into the model's
``dde_model`` table (``csrc/dde_kernel.h``); ``build.extension`` compares it
with the model asked for before any kernel runs.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache

import sympy as sp

from ..model import DDEModel

__all__ = ["HASH_PARTS", "hash_difference", "model_hash"]

#: The parts of a model that the hash covers, in the order they appear in it.
HASH_PARTS = ("states", "params", "delays", "rhs", "equilibrium")
_VERSION = "v1"


def _digest(text: str, size: int) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:size]


@lru_cache(maxsize=256)
def _hash_of(states: tuple, params: tuple, delays: tuple, rhs: tuple, equilibrium: tuple) -> str:
    parts = {
        "states": ",".join(states),
        "params": ";".join(f"{p.name}:{int(bool(p.positive))}" for p in params),
        "delays": ",".join(delays),
        "rhs": "\n".join(sp.srepr(e) for e in rhs),
        "equilibrium": "\n".join(f"{k}={sp.srepr(sp.sympify(v))}" for k, v in equilibrium),
    }
    total = _digest("\0".join(f"{k}\0{parts[k]}" for k in HASH_PARTS), 16)
    return ":".join([_VERSION, total] + [f"{k}={_digest(parts[k], 8)}" for k in HASH_PARTS])


def model_hash(model: DDEModel) -> str:
    """The content hash of ``model``'s equations.

    Parameters
    ----------
    model : DDEModel

    Returns
    -------
    str
        ``"v1:<16 hex>:states=<8 hex>:params=<8 hex>:delays=<8 hex>:rhs=<8 hex>:equilibrium=<8 hex>"``;
        the model's name is not part of it (two models with the same equations share it).
    """
    eq = tuple(sorted((str(k), v) for k, v in (model.equilibrium or {}).items()))
    return _hash_of(tuple(model.states), tuple(model.params), tuple(model.delays), tuple(model.rhs), eq)


def hash_difference(expected: str, found: str) -> list[str]:
    """The parts (of :data:`HASH_PARTS`) in which two hashes differ; all of them if unreadable."""
    def split(h: str) -> dict[str, str]:
        return dict(p.split("=", 1) for p in h.split(":")[2:] if "=" in p)
    a, b = split(expected), split(found)
    if not a or not b:
        return list(HASH_PARTS)
    return [k for k in HASH_PARTS if a.get(k) != b.get(k)]
