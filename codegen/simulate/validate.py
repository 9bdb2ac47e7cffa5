"""Argument checks shared by the run-time rooms: each error names the argument.

This is the lowest run-time room, so every public function (simulate, analysis,
sweep, cli) checks its sizes, counts and steps here, before any work:

* numbers: :func:`positive`, :func:`check_real` (finite, in a range);
* integers: :func:`check_int` (a real integer, not a bool or a float, in a range;
  an upper bound keeps a C ``long``/``int`` conversion from overflowing);
* memory: :func:`check_memory` refuses a size whose estimated allocation exceeds
  :func:`memory_budget` (4 GiB, or ``CODEGEN_MEMORY_BUDGET`` in bytes, with an
  optional ``K``/``M``/``G`` suffix), with the estimate in the message;
* options: :func:`check_options` refuses unknown keyword arguments by name.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping

import numpy as np

__all__ = ["C_INT_MAX", "C_LONG_MAX", "check_int", "check_mapping", "check_memory", "check_options",
           "check_pair", "check_real", "check_sequence", "check_span", "finite_array", "memory_budget",
           "positive"]

C_INT_MAX = 2**31 - 1    # the largest count a C ``int`` argument takes
C_LONG_MAX = 2**63 - 1   # ... and a C ``long`` (LP64)
_DEFAULT_BUDGET = 4 * 2**30
_SUFFIX = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


def finite_array(x, name: str, shape: tuple | None = None) -> np.ndarray:
    """``x`` as a contiguous float array of finite values (optionally of ``shape``)."""
    try:
        a = np.ascontiguousarray(np.asarray(x, dtype=float))
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be an array of real numbers") from None
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _number(x, name: str) -> float:
    if isinstance(x, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be a number, got {x!r}")
    try:
        return float(x)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a number, got {x!r}") from None


def positive(x, name: str, allow_inf: bool = False) -> float:
    """``x`` as a float ``> 0`` (finite unless ``allow_inf``)."""
    v = _number(x, name)
    if math.isnan(v) or v <= 0 or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} must be > 0{'' if allow_inf else ' and finite'}, got {x!r}")
    return v


def check_real(x, name: str, lo: float | None = None, hi: float | None = None, *,
               lo_open: bool = False, hi_open: bool = False, why: str = "") -> float:
    """``x`` as a finite float in ``[lo, hi]`` (an end excluded with ``lo_open``/``hi_open``).

    ``why``, when given, is added to the message (the reason for the bound).
    """
    v = _number(x, name)
    ok = math.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        if lo is not None and hi is not None:
            rng = f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        elif lo is not None:
            rng = f" {'>' if lo_open else '>='} {lo:g}"
        else:
            rng = "" if hi is None else f" {'<' if hi_open else '<='} {hi:g}"
        raise ValueError(f"{name} must be a finite number{rng}"
                         f"{f' ({why})' if why else ''}, got {x!r}")
    return v


def check_int(v, name: str, lo: int, hi: int | None = None, why: str = "") -> int:
    """``v`` as an int in ``[lo, hi]``: a real integer (not a bool, not a float).

    ``hi`` defaults to the largest C ``long``, so a count never overflows the
    conversion of the compiled core; give a tighter ``hi`` for sizes that allocate
    (and say ``why``).
    """
    hi = C_LONG_MAX if hi is None else hi
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
        rng = f">= {lo}" if hi == C_LONG_MAX else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}{f' ({why})' if why else ''}, got {v!r}")
    return int(v)


def memory_budget() -> int:
    """Bytes one call may allocate: ``CODEGEN_MEMORY_BUDGET`` (e.g. ``2G``, ``500M``), else 4 GiB."""
    raw = os.environ.get("CODEGEN_MEMORY_BUDGET", "").strip()
    if not raw:
        return _DEFAULT_BUDGET
    num, suf = (raw[:-1], raw[-1].upper()) if raw[-1].upper() in _SUFFIX and raw[-1].isalpha() else (raw, "")
    try:
        b = float(num) * _SUFFIX[suf]
    except ValueError:
        raise ValueError(f"CODEGEN_MEMORY_BUDGET must be a number of bytes (suffix K, M, G, T allowed), "
                         f"got {raw!r}") from None
    if not (math.isfinite(b) and b > 0):
        raise ValueError(f"CODEGEN_MEMORY_BUDGET must be > 0, got {raw!r}")
    return int(b)


def _human(nbytes: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes:.0f} B"


def check_memory(nbytes: float, name: str, what: str = "") -> None:
    """Refuse a size whose estimated allocation ``nbytes`` exceeds :func:`memory_budget`.

    ``name`` is the argument that sets the size; ``what`` says what is allocated.
    """
    budget = memory_budget()
    if not nbytes <= budget:   # also refuses nan
        raise ValueError(f"{name}: {what + ' ' if what else 'this size '}would need about {_human(nbytes)}, "
                         f"over the memory budget of {_human(budget)} (CODEGEN_MEMORY_BUDGET sets it)")


def check_grid(length: float, step: float, name: str, rows: int = 1, what: str = "samples") -> None:
    """Refuse a grid of ``length / step`` points of ``rows`` doubles each over :func:`memory_budget`.

    ``name`` is the step's argument (``dt_eval``, ``dt_hist``): a step far below
    the length it samples asks for more memory than the machine has.
    """
    check_memory((length / step + 1) * rows * 8.0, name, f"{what} every {step:g} over {length:g}")


def check_options(options: Mapping[str, object], allowed: Iterable[str], where: str) -> None:
    """Refuse keyword arguments of ``options`` not in ``allowed``, naming them and the known ones."""
    known = set(allowed)
    bad = sorted(k for k in options if k not in known)
    if bad:
        raise ValueError(f"{where}: unknown option{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))}; "
                         f"known: {', '.join(sorted(known)) or 'none'}")


def check_mapping(x, name: str, allow_none: bool = True) -> dict:
    """``x`` as a dict of a mapping (``{}`` for None when ``allow_none``); ValueError naming ``name``."""
    if x is None and allow_none:
        return {}
    if not isinstance(x, Mapping):
        raise ValueError(f"{name} must be a mapping (a dict of names to values), got {type(x).__name__}")
    return dict(x)


def check_sequence(x, name: str) -> list:
    """``x`` as a list of its items: a sequence (not a string, mapping or scalar), or a ValueError."""
    if isinstance(x, (str, bytes, Mapping)) or not isinstance(x, Iterable):
        raise ValueError(f"{name} must be a sequence, got {type(x).__name__}")
    return list(x)


def check_pair(x, name: str) -> tuple:
    """``x`` as a 2-tuple (a range ``(lo, hi)``); its values are checked by the caller."""
    if isinstance(x, (str, bytes, Mapping)) or not isinstance(x, Iterable):
        raise ValueError(f"{name} must be a pair (lo, hi), got {x!r}")
    t = tuple(x)
    if len(t) != 2:
        raise ValueError(f"{name} must be a pair (lo, hi), got {len(t)} value(s)")
    return t


def check_span(t_span) -> tuple[float, float]:
    """``(t0, t1)`` from an integration span, finite with ``t1 > t0`` (errors name ``t_span``)."""
    ts = finite_array(t_span, "t_span")
    if ts.shape != (2,):
        raise ValueError(f"t_span must be (t0, t1), got shape {ts.shape}")
    t0, t1 = float(ts[0]), float(ts[1])
    if not t1 > t0:
        raise ValueError(f"t_span must have t1 > t0, got t0={t0}, t1={t1}")
    return t0, t1
