"""The simulation room: compiled integration, its result types, history input, equilibrium, measures.

``integrate`` (``solve_ivp``-like), ``DDEResult``/``DenseSolution``, the history
conversion, the Newton equilibrium on the kernels, NumPy reference kernels and
measures of a motion.  May import: ``build.extension``, ``models``, ``model``
(never ``analysis``, ``sweep``, ``paper`` or ``cli``; no SymPy on the hot paths).
"""

from .equilibrium import equilibrium, state_offsets
from .integrate import METHODS, integrate
from .lyapunov import LyapunovResult, lyapunov_exponents
from .result import STATUS, DDEResult, DenseSolution

__all__ = ["METHODS", "STATUS", "DDEResult", "DenseSolution", "LyapunovResult", "equilibrium", "integrate",
           "lyapunov_exponents", "state_offsets"]
