"""Friction-induced vibrations under time-delayed feedback: symbolic model to compiled analysis.

Architecture (one-way at build time): ``models`` <- ``derive`` (SymPy) <- ``emit``
(CasADi, Jinja2 -> ``generated/``) <- ``build`` (CMake).  At run time: CLI ->
driver -> compiled extension.
"""

from . import models
from .drive import DDEResult, integrate
from .model import Constraint, DDEModel, Param, delayed_symbol, param_symbol, state_symbol

__all__ = ["Constraint", "DDEModel", "DDEResult", "Param", "delayed_symbol", "integrate", "models",
           "param_symbol", "state_symbol"]
