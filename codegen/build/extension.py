"""Load the compiled extension(s): the in-place build first, else the installed one.

The built-in models live in ``_dde``; a user's model compiled by
``python -m codegen build --model FILE`` lives in ``_dde_<name>``.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sysconfig
from functools import lru_cache
from types import ModuleType

from .compile import lib_dirs

__all__ = ["load_extension", "extension_for_model"]


@lru_cache(maxsize=None)
def load_extension(module: str = "_dde") -> ModuleType:
    """The compiled module ``module`` (``$CODEGEN_LIB_DIR``, ``codegen/_lib``, then ``codegen.<module>``)."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    for d in lib_dirs():
        path = d / f"{module}{suffix}"
        if path.is_file():
            loader = importlib.machinery.ExtensionFileLoader(module, str(path))
            spec = importlib.util.spec_from_file_location(module, str(path), loader=loader)
            mod = importlib.util.module_from_spec(spec)
            loader.exec_module(mod)
            return mod
    try:
        return importlib.import_module(f"codegen.{module}")
    except ImportError:
        raise ImportError(
            f"compiled extension {module} not found; run `python -m codegen build`"
            + ("" if module == "_dde" else " --model FILE for a user model")) from None


def extension_for_model(name: str) -> ModuleType:
    """The extension that holds model ``name``'s kernels."""
    ext = load_extension("_dde")
    if name in ext.models():
        return ext
    try:
        user = load_extension(f"_dde_{name}")
    except ImportError:
        raise ValueError(
            f"model {name!r} is not compiled; run `python -m codegen build --model FILE`") from None
    if name not in user.models():
        raise ValueError(f"extension _dde_{name} does not hold model {name!r}")
    return user
