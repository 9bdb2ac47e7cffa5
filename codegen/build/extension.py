"""Load the compiled extension(s) and check that they hold the model asked for.

The built-in models live in ``_dde`` (compiled into an installed package, or into
``codegen/_lib`` of a checkout); a user's model compiled by ``python -m codegen build
--model FILE`` (or built here on first use) lives in ``_dde_<name>`` in the per-user
build folder (:func:`codegen.outputs.build_dir`).  Modules are searched in
:func:`codegen.outputs.lib_dirs` order, then in the package itself.  Every model
table carries the content hash of the equations it was emitted from
(:func:`codegen.models.identity.model_hash`); :func:`extension_for_model` compares
it with the model it is given, so that a model never runs another model's kernels:
a user model with a built-in's name, or an edited model whose extension is older, is
rebuilt (a model from a file, or with ``rebuild=True``) or refused with a ValueError
naming what differs.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import shutil
import sysconfig
import tempfile
import threading
from functools import lru_cache
from pathlib import Path
from types import ModuleType

from ..model import DDEModel
from ..models import BUILTIN_MODELS, as_model, check_builtin_name, model_hash
from ..models.identity import hash_difference
from ..models.user import record_user_model, source_of
from ..outputs import write_text_atomic
from .compile import build_folders, build_lock, core_changes, lib_dirs

__all__ = ["build_model_extension", "load_extension", "extension_for_model"]

_SUFFIX = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
_build_lock = threading.RLock()
_fresh: dict[str, ModuleType] = {}       # user model name -> extension loaded after a rebuild here
_verified: set[tuple[int, str, str]] = set()  # (id(extension), model name, hash) already checked


def _load_file(module: str, path: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(module, str(path))
    spec = importlib.util.spec_from_file_location(module, str(path), loader=loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


@lru_cache(maxsize=None)
def load_extension(module: str = "_dde") -> ModuleType:
    """The compiled module ``module``: the first of :func:`lib_dirs` holding it, else ``codegen.<module>``."""
    for d in lib_dirs():
        path = d / f"{module}{_SUFFIX}"
        if path.is_file():
            return _load_file(module, path)
    try:
        return importlib.import_module(f"codegen.{module}")
    except ImportError:
        raise ImportError(
            f"compiled extension {module} not found; run `python -m codegen build`"
            + ("" if module == "_dde" else " --model FILE for a user model")) from None


@lru_cache(maxsize=None)
def _builtin_candidates() -> tuple[ModuleType, ...]:
    """Every ``_dde`` on the search path after the first (an older build may shadow a current one)."""
    first = load_extension("_dde")
    seen = {getattr(first, "__file__", None)}
    out = []
    for path in [d / f"_dde{_SUFFIX}" for d in lib_dirs()]:
        if path.is_file() and str(path) not in seen:
            seen.add(str(path))
            out.append(_load_file("_dde", path))
    try:
        pkg = importlib.import_module("codegen._dde")
        if getattr(pkg, "__file__", None) not in seen:
            out.append(pkg)
    except ImportError:
        pass
    return tuple(out)


def build_model_extension(model: DDEModel, build_root: Path | None = None, jobs: int = 2) -> Path:
    """Derive, emit and compile ``model`` into its own extension ``_dde_<name>``.

    Parameters
    ----------
    model : DDEModel
        A user model (not one with a built-in's name).
    build_root : path, optional
        Folder for the generated files and CMake's trees (default: ``build/`` in the
        per-user build folder, see :func:`codegen.build.compile.build_folders`).
    jobs : int
        Compiler processes.

    Returns
    -------
    Path
        The compiled module; the file the model came from, if any, is recorded beside
        it so that the model's name finds it afterwards.
    """
    from .compile import compile_extension
    from .pipeline import derive_and_emit

    check_builtin_name(model)
    if model.name in BUILTIN_MODELS:
        raise ValueError(f"model {model.name!r} is built-in: run `python -m codegen build`")
    lib, trees = build_folders()
    root = Path(build_root) if build_root is not None else trees
    gen = root / "models" / model.name
    module = f"_dde_{model.name}"
    # threads of this process by _build_lock, processes by a flock on the model's build folder
    with _build_lock, build_lock(gen):
        mark = lib / f"{module}.built"
        done = _built_mark(model, gen, module)
        path = lib / f"{module}{_SUFFIX}"
        if not (path.is_file() and mark.is_file() and mark.read_text().strip() == done):
            derive_and_emit(gen, [model], jobs=1)
            path, _ = compile_extension(gen, module, build_root=root, jobs=jobs, lib=lib)
            write_text_atomic(mark, _built_mark(model, gen, module) + "\n")
        # else: another process finished this very build while we waited for the lock
        record_user_model(model, lib)
    return path


def _built_mark(model: DDEModel, gen: Path, module: str) -> str:
    """What a finished build of ``model`` depends on: its equations, the generator, the compile inputs."""
    from .compile import input_hash
    from .pipeline import _source_hash

    return f"{model_hash(model)} {_source_hash()} {input_hash(gen, module)}"


def _holds(ext: ModuleType | None, name: str, digest: str) -> str | None:
    """None when ``ext`` holds ``name`` with hash ``digest``; else what is wrong."""
    if ext is None:
        return "not compiled"
    if name not in ext.models():
        return "not in the extension"
    key = (id(ext), name, digest)
    if key in _verified:
        return None
    found = ext.info(name).get("hash", "")
    if found == digest:
        _verified.add(key)
        return None
    return f"{', '.join(hash_difference(digest, found))} differ from the compiled kernels"


def _core_stale(ext: ModuleType | None) -> str | None:
    """None when ``ext`` was compiled from the C core this package carries; else which files changed.

    A user model's module outlives upgrades and edits of the package (it sits in the per-user
    build folder): its model table can be current while the core it was linked with is not.
    Modules rebuilt in this process (``_fresh``, loaded from a copy) are current by construction.
    """
    if ext is None or any(ext is f for f in _fresh.values()):
        return None
    key = (id(ext), "<core>", "")
    if key in _verified:
        return None
    changed = core_changes(Path(ext.__file__))
    if not changed:
        _verified.add(key)
        return None
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    return f"compiled against other C sources (changed {', '.join(changed[:3])}{more})"


def _user_extension(name: str) -> ModuleType | None:
    if name in _fresh:
        return _fresh[name]
    try:
        return load_extension(f"_dde_{name}")
    except ImportError:
        return None


def extension_for_model(model: str | DDEModel, *, rebuild: bool | None = None) -> ModuleType:
    """The extension that holds ``model``'s kernels, checked against the model's content hash.

    Parameters
    ----------
    model : DDEModel, str or path
        A model, a model name (built-in, registered, or built with ``build --model``) or a
        file defining one (see :func:`codegen.models.as_model`).
    rebuild : bool, optional
        What to do when a user model's extension is missing, was compiled from other
        equations, or against other C sources than the package carries (an upgrade or an
        edit of ``csrc/``): ``True`` builds it, ``False`` raises.  Default: build when it is
        missing, when only the C sources differ, or when the model comes from a file; raise
        otherwise.

    Raises
    ------
    ValueError
        Naming the model and what differs (states, params, delays, rhs, equilibrium): a
        user model with a built-in's name; a built-in whose compiled kernels are stale
        (run ``python -m codegen build``); a stale user model that is not rebuilt.
    """
    m = as_model(model)
    check_builtin_name(m)
    name, digest = m.name, model_hash(m)
    if name in BUILTIN_MODELS:
        ext = load_extension("_dde")
        why = _holds(ext, name, digest)
        if why is None:
            return ext
        for other in _builtin_candidates():
            if _holds(other, name, digest) is None:
                return other
        raise ValueError(f"built-in model {name!r}: {why}; run `python -m codegen build`")
    ext = _user_extension(name)
    held = _holds(ext, name, digest)
    why = held or _core_stale(ext)
    if why is None:
        return ext
    # the same equations on another C core: rebuilding cannot run other kernels than asked for
    auto = rebuild if rebuild is not None else (ext is None or source_of(m) is not None or held is None)
    if not auto:
        raise ValueError(f"model {name!r}: {why}; rebuild it (`python -m codegen build --model FILE`, "
                         "or rebuild=True)")
    with _build_lock:
        ext = _user_extension(name)
        if _holds(ext, name, digest) is None and _core_stale(ext) is None:
            return ext
        path = build_model_extension(m)
        module = f"_dde_{name}"
        if ext is None and name not in _fresh:
            load_extension.cache_clear()
            fresh = _load_file(module, path)
        else:
            # a module already loaded under this file is cached by the interpreter: load a copy
            tmp = Path(tempfile.mkdtemp(prefix="codegen-ext-")) / f"{module}{_SUFFIX}"
            shutil.copy2(path, tmp)
            fresh = _load_file(module, tmp)
        _fresh[name] = fresh
        why = _holds(fresh, name, digest)
        if why is not None:
            raise ValueError(f"model {name!r}: {why} even after a rebuild")
        return fresh
