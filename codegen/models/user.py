"""User models from Python files (``MODEL = DDEModel(...)`` or ``def model(): ...``) and by name.

A model compiled with ``python -m codegen build --model FILE.py`` (or built on first
use from a path) is recorded beside its extension (``_dde_<name>.source`` in the
extension folder, :func:`codegen.outputs.lib_dirs`), so that afterwards its *name*
is enough wherever a model is accepted: :func:`recorded_user_model` loads it again
from the recorded file.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import threading
import traceback
from pathlib import Path

from ..model import DDEModel
from ..outputs import lib_dirs, write_text_atomic

__all__ = ["is_model_path", "load_user_model", "record_user_model", "recorded_user_model", "source_of"]

_cache: dict[tuple, DDEModel] = {}
_lock = threading.Lock()


def is_model_path(text: str) -> bool:
    """Whether a ``--model`` value names a Python file rather than a model."""
    return text.endswith(".py") or os.sep in text or (os.altsep is not None and os.altsep in text)


def source_of(model: DDEModel) -> str | None:
    """The file a model was loaded from by :func:`load_user_model` (None otherwise)."""
    return getattr(model, "_source_file", None)


def _where(path: Path, exc: BaseException) -> str:
    """``file:line`` of the innermost frame of ``exc`` inside ``path``."""
    line = None
    for fr in traceback.extract_tb(exc.__traceback__):
        if Path(fr.filename).resolve() == path:
            line = fr.lineno
    return f"{path}:{line}" if line else str(path)


def load_user_model(path: Path | str) -> DDEModel:
    """The DDEModel defined in a Python file (``MODEL = ...`` or ``def model(): ...``).

    Parameters
    ----------
    path : path-like
        A Python file.

    Returns
    -------
    DDEModel
        Loaded once per content of the file (the same object while the file is unchanged).

    Raises
    ------
    ValueError
        When the file is missing, has a syntax error (file and line named), raises
        while it runs (file and line named), or defines no model.
    """
    try:
        path = Path(os.fspath(path)).resolve()
    except TypeError:
        raise ValueError(f"model file must be a path, got {path!r}") from None
    if not path.is_file():
        raise ValueError(f"model file {path} does not exist")
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    with _lock:
        if key in _cache:
            return _cache[key]
        source = path.read_bytes()
        try:
            code = compile(source, str(path), "exec")
        except SyntaxError as e:
            raise ValueError(f"{path}:{e.lineno}: syntax error in the model file: {e.msg}") from None
        except ValueError as e:  # null bytes
            raise ValueError(f"{path}: cannot compile the model file ({e})") from None
        spec = importlib.util.spec_from_file_location(f"codegen_user_{path.stem}", path)
        mod = importlib.util.module_from_spec(spec)
        try:
            exec(code, mod.__dict__)
            obj = getattr(mod, "MODEL", None)
            if obj is None:
                obj = getattr(mod, "model", None)
            if callable(obj) and not isinstance(obj, DDEModel):
                obj = obj()
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as e:
            raise ValueError(f"{_where(path, e)}: the model file raised {type(e).__name__}: {e}") from None
        if not isinstance(obj, DDEModel):
            raise ValueError(f"{path} must define MODEL (a DDEModel) or a function model() returning one")
        obj._source_file = str(path)
        _cache[key] = obj
        sys.modules.pop(spec.name, None)
        return obj


def _record(name: str, lib: Path) -> Path:
    return lib / f"_dde_{name}.source"


def record_user_model(model: DDEModel, lib: Path | None = None) -> Path | None:
    """Write the file a user model came from beside its extension; returns the record (None if no file)."""
    src = source_of(model)
    if src is None:
        return None
    lib = Path(lib) if lib is not None else lib_dirs()[0]
    lib.mkdir(parents=True, exist_ok=True)
    rec = _record(model.name, lib)
    write_text_atomic(rec, src + "\n")  # a reader in another process never sees half a path
    return rec


def recorded_user_model(name: str) -> DDEModel | None:
    """The user model compiled under ``name`` (loaded from its recorded file), or None."""
    for d in lib_dirs():
        rec = _record(name, d)
        if rec.is_file():
            src = rec.read_text().strip()
            if not Path(src).is_file():
                raise ValueError(f"model {name!r} was built from {src}, which no longer exists")
            m = load_user_model(src)
            if m.name != name:
                raise ValueError(f"model {name!r} was built from {src}, which now defines {m.name!r}")
            return m
    return None
