"""The result of a sweep as a self-describing xarray Dataset, and its atomic write to NetCDF."""

from __future__ import annotations

import contextlib
import math
import os
import re
from collections.abc import Mapping

import numpy as np

from ..outputs import atomic_path, pid_alive
from .describe import import_xarray, scalar
from .plan import Plan

__all__ = ["MEASURES", "annotate", "build_dataset", "check_result", "column", "write_dataset"]

#: What each measure of the ready tasks and of :func:`codegen.sweep.bifurcation_sweep` is:
#: ``(long_name, units)`` written on the variable (NetCDF/CF attributes; units ``"1"``:
#: a pure number; None: in the model's own units, which the model does not declare).
MEASURES: dict[str, tuple[str, str | None]] = {
    "ptp_x": ("peak-to-peak of the first state over the measured window", None),
    "max_abs_v": ("largest |velocity| over the measured window", None),
    "stick_fraction": ("fraction of the window's samples that stick (v_b - velocity <= 0)", "1"),
    "period": ("mean spacing of the upward crossings of the mean (model time)", None),
    "capped": ("1: the time budget t_max ended before the amplitude converged", None),
    "t_used": ("time integrated at the point (model time)", None),
    "status": ("integrator status, 0 on success", None),
    "unstable_roots": ("characteristic roots of the equilibrium with Re > 0 (-1: not computable)", "1"),
    "n_hopf": ("Hopf points in the searched interval", "1"),
    "first_value": ("the searched parameter at the lowest Hopf point", None),
    "first_omega": ("frequency of the lowest Hopf point (rad per model time)", None),
    "first_crossing": ("+1: the pair enters the right half-plane as the parameter grows, -1: leaves, 0: none",
                       None),
}


def write_dataset(ds, path: str) -> None:
    """Write ``ds`` to NetCDF ``path`` atomically (:func:`codegen.outputs.atomic_path`).

    A kill during the write leaves the previous ``path`` (or none) and a temporary that
    the next write into the folder removes; temporaries of the form ``out.PID-TID.tmp``
    left by earlier versions of the package are removed too once their PID is gone.
    """
    folder, name = os.path.split(os.path.abspath(path))
    legacy = re.compile(re.escape(name) + r"\.(\d+)-\d+\.tmp")
    for entry in os.listdir(folder):
        m = legacy.fullmatch(entry)
        if m and int(m.group(1)) != os.getpid() and not pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                os.remove(os.path.join(folder, entry))
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="scipy")


def annotate(ds, model=None):
    """Write ``long_name`` (and ``units`` where known) on the measures and coordinates of ``ds``.

    Measures named in :data:`MEASURES` get theirs; a coordinate that is a parameter of
    ``model`` (a DDEModel, or None) gets the parameter's ``doc`` and, when declared,
    ``units``.  Attributes already present are kept.  Returns ``ds`` (changed in place).
    """
    params = {p.name: p for p in getattr(model, "params", ())}
    for name, var in ds.variables.items():
        if name in MEASURES:
            long_name, units = MEASURES[name]
        elif name in params:
            par = params[name]
            long_name, units = par.doc or f"parameter {name}", getattr(par, "units", "") or None
        else:
            continue
        var.attrs.setdefault("long_name", long_name)
        if units:
            var.attrs.setdefault("units", units)
    return ds


def column(values: list):
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values) and \
            all(-2 ** 31 <= v < 2 ** 31 for v in values):
        return np.array(values, dtype=np.int32)          # NetCDF 3 has no 64-bit integers
    return np.array([float(v) for v in values], dtype=np.float64)


def build_dataset(plan: Plan, results: dict[int, dict], names: list[str], attrs: dict,
                   fixed_base: dict[str, float]):
    xr = import_xarray()
    n = len(plan.points)
    cols = {k: column([results[i][k] for i in range(n)]) for k in names}
    if plan.layout == "grid":
        dims = tuple(plan.varied)
        shape = tuple(len(plan.grid[k]) for k in dims)
        coords = {k: (k, plan.grid[k].astype(np.float64)) for k in dims}
        data = {k: (dims, c.reshape(shape)) for k, c in cols.items()}
    else:
        coords = {k: ("point", np.array([p.get(k, fixed_base.get(k, math.nan)) for p in plan.points],
                                        dtype=np.float64)) for k in plan.varied}
        data = {k: (("point",), c) for k, c in cols.items()}
    clash = set(coords) & set(data)
    if clash:
        raise ValueError(f"task result names clash with swept parameters: {', '.join(sorted(clash))}")
    model = None
    if "model" in attrs:
        from ..models import as_model

        with contextlib.suppress(ValueError, KeyError, ImportError):
            model = as_model(attrs["model"])
    return annotate(xr.Dataset(data, coords=coords, attrs=attrs), model)


def check_result(res, names: list[str] | None, point: dict) -> dict:
    if not isinstance(res, Mapping) or not res:
        raise ValueError(f"the task must return a non-empty dict of named scalars, got {res!r} "
                         f"at point {point}")
    out = {}
    for k, v in res.items():
        if not isinstance(k, str):
            raise ValueError(f"task result names must be strings, got {k!r}")
        out[k] = scalar(v, k)
    if names is not None and sorted(out) != sorted(names):
        raise ValueError(f"the task returned results {sorted(out)} at point {point}, "
                         f"but {sorted(names)} elsewhere")
    return out
