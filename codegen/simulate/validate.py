"""Argument checks shared by the run-time rooms: each error names the argument."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["check_int", "check_span", "finite_array", "positive"]

def finite_array(x, name: str, shape: tuple | None = None) -> np.ndarray:
    try:
        a = np.ascontiguousarray(np.asarray(x, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of real numbers") from None
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def positive(x, name: str, allow_inf: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {x!r}") from None
    if math.isnan(v) or v <= 0 or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} must be > 0{'' if allow_inf else ' and finite'}, got {x!r}")
    return v


def check_int(v, name: str, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    return int(v)


def check_span(t_span) -> tuple[float, float]:
    """``(t0, t1)`` from an integration span, finite with ``t1 > t0`` (errors name ``t_span``)."""
    ts = finite_array(t_span, "t_span")
    if ts.shape != (2,):
        raise ValueError(f"t_span must be (t0, t1), got shape {ts.shape}")
    t0, t1 = float(ts[0]), float(ts[1])
    if not t1 > t0:
        raise ValueError(f"t_span must have t1 > t0, got t0={t0}, t1={t1}")
    return t0, t1
