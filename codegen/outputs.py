"""Output paths checked before any work is done: one rule for files and one for folders.

Used by every room that writes (sweeps, the reproduction, the commands), so a
bad path is refused up front with the argument named, never after the work.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["LIB_DIR", "check_output_dir", "check_output_file", "lib_dirs"]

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
