"""User models from Python files: ``MODEL = DDEModel(...)`` or ``def model(): ...``."""

from __future__ import annotations

from pathlib import Path

from ..model import DDEModel

__all__ = ["load_user_model"]


def load_user_model(path: Path) -> DDEModel:
    """The DDEModel defined in a Python file (``MODEL = ...`` or ``def model(): ...``)."""
    import importlib.util

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"--model file {path} does not exist")
    spec = importlib.util.spec_from_file_location(f"codegen_user_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    obj = getattr(mod, "MODEL", None) or getattr(mod, "model", None)
    if callable(obj) and not isinstance(obj, DDEModel):
        obj = obj()
    if not isinstance(obj, DDEModel):
        raise ValueError(f"{path} must define MODEL (a DDEModel) or a function model() returning one")
    return obj
