"""Output paths checked before any work is done: one rule for files and one for folders.

Used by every room that writes (sweeps, the reproduction, the commands), so a
bad path is refused up front with the argument named, never after the work.
``dumps_json`` is the one rule for JSON: strict JSON (RFC 8259) whatever the numbers.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

__all__ = ["LIB_DIR", "check_output_dir", "check_output_file", "dumps_json", "json_safe", "lib_dirs"]

#: Where compiled extension modules are written (``codegen/_lib``) unless ``$CODEGEN_LIB_DIR`` is set.
LIB_DIR = Path(__file__).resolve().parent / "_lib"


def lib_dirs() -> list[Path]:
    """Where compiled modules are written and searched: ``$CODEGEN_LIB_DIR`` first, if set."""
    env = os.environ.get("CODEGEN_LIB_DIR")
    return ([Path(env)] if env else []) + [LIB_DIR]


def _probe(folder: str, what: str) -> None:
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".codegen-probe-")
        os.close(fd)
        os.remove(probe)
    except OSError as e:
        raise ValueError(f"{what}: the folder {folder!r} is not writable ({e.strerror})") from None


def _path(path, argname: str) -> tuple[str, str]:
    try:
        name = os.fspath(path)
    except TypeError:
        raise ValueError(f"{argname} must be a path, got {path!r}") from None
    return name, os.path.abspath(name)


def check_output_file(path, argname: str) -> str:
    """Absolute path of a file to write; ValueError naming ``argname`` unless its folder is writable."""
    name, full = _path(path, argname)
    folder = os.path.dirname(full)
    if os.path.isdir(full):
        raise ValueError(f"{argname} {name!r} is a directory; give a file path")
    if os.path.exists(full) and not os.path.isfile(full) and full != os.path.abspath(os.devnull):
        # a device or a pipe (e.g. /dev/full): writing would fail, or block, after the work
        raise ValueError(f"{argname} {name!r} exists and is not a regular file")
    if not os.path.isdir(folder):
        raise ValueError(f"{argname} {name!r}: the folder {folder!r} does not exist or is not a directory")
    _probe(folder, f"{argname} {name!r}")
    return full


def check_output_dir(path, argname: str) -> str:
    """Absolute path of a folder to write into (created if missing); ValueError naming ``argname``."""
    name, full = _path(path, argname)
    try:
        os.makedirs(full, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{argname}: cannot create the folder {name!r} ({e.strerror})") from None
    _probe(full, argname)
    return full


def json_safe(obj, _path: str = "$", _found: list | None = None):
    """A copy of ``obj`` fit for strict JSON: non-finite floats become ``None``.

    Parameters
    ----------
    obj : any
        Nested dicts, lists, tuples, NumPy arrays and scalars, strings, ints, floats, bools, None;
        anything else goes through ``str``.

    Returns
    -------
    The converted object.  When ``_found`` is a list, the paths (``$.a[2]``) of the
    replaced values are appended to it.
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v, f"{_path}.{k}", _found) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v, f"{_path}[{i}]", _found) for i, v in enumerate(obj)]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):   # NumPy array or scalar
        return json_safe(obj.tolist(), _path, _found)
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        if math.isfinite(obj):
            return float(obj)
        if _found is not None:
            _found.append(f"{_path} ({obj!r})")
        return None
    return str(obj)


def dumps_json(obj, **kwargs) -> str:
    """``json.dumps`` that never writes a bare ``NaN`` or ``Infinity`` (they are not JSON).

    Non-finite numbers are written as ``null``; a mapping at the top level then gets a key
    ``null_values`` that says which entries were not finite and why they are null.  Keyword
    arguments go to :func:`json.dumps` (``allow_nan`` is always False).
    """
    found: list[str] = []
    safe = json_safe(obj, "$", found)
    if found and isinstance(safe, dict):
        shown = found[:20] + ([f"... {len(found) - 20} more"] if len(found) > 20 else [])
        why = "not finite (NaN or Infinity: not computed, or failed); written as null"
        safe["null_values"] = {"reason": why, "count": len(found), "paths": shown}
    kwargs.pop("allow_nan", None)
    return json.dumps(safe, allow_nan=False, **kwargs)
