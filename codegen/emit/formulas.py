"""Write derived formulas into ``generated/<model>/formulas/`` (LaTeX + exact srepr).

Each formula ``name`` becomes ``name.tex`` (for people) and ``name.srepr`` (exact,
for diffs and for reloading with :func:`load_formula`), plus one ``index.json``.
Files are deterministic to the byte: fixed order, no dates, versions or paths.
"""

from __future__ import annotations

import json
from pathlib import Path

import sympy as sp

from ..derive.formulas import EXTRA_SYMBOLS, Formula
from ..model import DDEModel

__all__ = ["formula_files", "load_formula"]


def _latex(model: DDEModel, expr: sp.Basic) -> str:
    names = dict(EXTRA_SYMBOLS)
    names.update(model.latex_symbol_names())
    return sp.latex(expr, symbol_names=names)


def formula_files(model: DDEModel, formulas: list[Formula]) -> dict[str, str]:
    """Relative path (under ``generated/``) -> file content, for one model."""
    base = f"{model.name}/formulas"
    files: dict[str, str] = {}
    index = []
    for f in formulas:
        files[f"{base}/{f.name}.tex"] = (
            f"% {model.name}: {f.description}\n"
            f"% symbols: lam = characteristic exponent, omega = crossing frequency, "
            f"k = branch index, x(t - T) = delayed state\n"
            f"\\begin{{equation}}\n{_latex(model, f.expr)}\n\\end{{equation}}\n"
        )
        files[f"{base}/{f.name}.srepr"] = sp.srepr(f.expr) + "\n"
        index.append({"name": f.name, "description": f.description})
    files[f"{base}/index.json"] = json.dumps(
        {"model": model.name, "states": list(model.states),
         "params": {p.name: p.default for p in model.params},
         "delays": list(model.delays), "description": model.description,
         "formulas": index}, indent=1, sort_keys=False) + "\n"
    return files


def load_formula(generated: str | Path, model: str, name: str) -> sp.Basic:
    """Reload a formula exactly from its ``.srepr`` file."""
    path = Path(generated) / model / "formulas" / f"{name}.srepr"
    if not path.is_file():
        raise ValueError(f"no formula {name!r} for model {model!r} in {generated}")
    return sp.sympify(path.read_text(), locals={"Symbol": sp.Symbol, "Integer": sp.Integer})
