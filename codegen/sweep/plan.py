"""The points of a sweep: a grid (Cartesian product) or a list of parameter assignments."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterable, Mapping

import numpy as np

from .describe import real_number

__all__ = ["Plan", "make_plan"]


@dataclasses.dataclass
class Plan:
    layout: str                       # "grid" or "list"
    points: list[dict[str, float]]
    varied: list[str]
    grid: dict[str, np.ndarray]       # grid layout: coordinate arrays


def make_plan(points) -> Plan:
    if isinstance(points, Mapping):
        if not points:
            raise ValueError("points: the grid is empty (give at least one parameter with values)")
        grid: dict[str, np.ndarray] = {}
        for k, vs in points.items():
            if not isinstance(k, str):
                raise ValueError(f"points: grid names must be strings, got {k!r}")
            try:
                a = np.asarray(vs, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"points: grid values of {k!r} must be real numbers") from None
            if a.ndim != 1:
                raise ValueError(f"points: grid values of {k!r} must be a 1-D array, got shape {a.shape}")
            if a.size == 0:
                raise ValueError(f"points: the grid is empty (no values for {k!r})")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"points: grid values of {k!r} must be finite")
            if len(np.unique(a)) != a.size:
                raise ValueError(f"points: grid values of {k!r} must be distinct")
            grid[k] = a
        names = list(grid)
        pts = [dict(zip(names, map(float, combo))) for combo in itertools.product(*grid.values())]
        return Plan("grid", pts, names, grid)
    if isinstance(points, (str, bytes)) or not isinstance(points, Iterable):
        raise ValueError("points must be a list of parameter dicts or a dict of 1-D arrays (a grid)")
    pts = []
    for i, p in enumerate(points):
        if not isinstance(p, Mapping):
            raise ValueError(f"points[{i}] must be a dict of parameter values, got {type(p).__name__}")
        q = {}
        for k, v in p.items():
            if not isinstance(k, str):
                raise ValueError(f"points[{i}]: parameter names must be strings, got {k!r}")
            q[k] = real_number(v, f"points[{i}][{k!r}]")
        pts.append(q)
    if not pts:
        raise ValueError("points: the list of points is empty")
    varied = []
    for p in pts:
        varied.extend(k for k in p if k not in varied)
    return Plan("list", pts, varied, {})
