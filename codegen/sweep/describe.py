"""What identifies a sweep: task descriptions, canonical JSON, scalar checks, the package version."""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..model import DDEModel
from ..models import as_model

__all__ = ["canonical", "describe_task", "import_xarray", "json_default", "package_version", "real_number",
           "scalar", "task_model"]


def package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("codegen")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def import_xarray():
    try:
        import xarray as xr
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("sweeps return xarray Datasets: pip install 'codegen[dask]' "
                          "(or pip install xarray)") from None
    return xr


def describe_task(task: Callable) -> Any:
    """JSON-able description of a task (deterministic across processes)."""
    describe = getattr(task, "describe", None)
    if callable(describe):
        return describe()
    if dataclasses.is_dataclass(task) and not isinstance(task, type):
        d = {f.name: getattr(task, f.name) for f in dataclasses.fields(task)}
        return {"type": f"{type(task).__module__}.{type(task).__qualname__}", **d}
    if isinstance(task, functools.partial):
        return {"partial": describe_task(task.func), "args": list(task.args), "keywords": task.keywords}
    qn = getattr(task, "__qualname__", None)
    if qn is not None and callable(task):
        return {"function": f"{getattr(task, '__module__', '')}.{qn}"}
    r = repr(task)
    tname = f"{type(task).__module__}.{type(task).__qualname__}"
    return {"type": tname} if " at 0x" in r else {"type": tname, "repr": r}


def json_default(o):
    if isinstance(o, DDEModel):
        return o.name
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Mapping):
        return dict(o)
    if isinstance(o, (set, frozenset)):
        return sorted(o)
    return repr(o)


def canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=json_default, separators=(",", ":"))


def real_number(v, what: str) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (numbers.Real, np.number)):
        raise ValueError(f"{what} must be a real number, got {v!r}")
    fv = float(v)
    if not math.isfinite(fv):
        raise ValueError(f"{what} must be finite, got {v!r}")
    return fv


def task_model(task) -> DDEModel | None:
    m = getattr(task, "model", None)
    if m is None:
        return None
    if not isinstance(m, (str, DDEModel)):
        raise ValueError(f"task.model must be a model name or a DDEModel, got {type(m).__name__}")
    return as_model(m)


def scalar(v, name: str):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (numbers.Integral, np.integer)):
        return int(v)
    if isinstance(v, (numbers.Real, np.floating)):
        return float(v)
    raise ValueError(f"task result {name!r} must be a real scalar (float, int or bool), got {v!r}")
