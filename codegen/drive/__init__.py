"""Run-time driver: calls the compiled extension (no SymPy on the hot paths)."""

from .integrate import METHODS, STATUS, DDEResult, DenseSolution, integrate

__all__ = ["METHODS", "STATUS", "DDEResult", "DenseSolution", "integrate"]
