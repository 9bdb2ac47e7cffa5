"""Pure-NumPy reference of each compiled kernel (for tests and debugging).

Built from the model's SymPy right-hand side with ``sympy.lambdify``, and the
Jacobians by symbolic differentiation -- a path independent of CasADi's
algorithmic differentiation that produced the C kernels.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import sympy as sp

from ..model import TIME, DDEModel

__all__ = ["reference_kernels"]


def reference_kernels(model: DDEModel) -> dict[str, Callable]:
    """``{"rhs", "jac_u", "jac_ud"}`` -> ``fn(t, u, ud, p) -> ndarray`` (C layouts, flattened)."""
    n = model.n
    u = list(model.state_symbols)
    ud = [s for d in model.delays for s in model.delayed_symbols(d)]
    p = list(model.param_symbols)
    f = sp.Matrix(model.rhs)
    exprs = {
        "rhs": list(f),
        "jac_u": list(f.jacobian(sp.Matrix(u))),  # row-major, as the kernels
        "jac_ud": [e for k, d in enumerate(model.delays)
                   for e in f.jacobian(sp.Matrix(ud[k * n:(k + 1) * n]))],
    }
    out = {}
    for role, ex in exprs.items():
        ex = [e.replace(sp.DiracDelta, lambda *a: sp.Integer(0)) for e in ex]
        out[role] = _wrap(sp.lambdify([TIME, u, ud, p], ex, modules=[{"sign": np.sign}, "numpy"]))
    return out


def _wrap(fn: Callable) -> Callable:
    def call(t, uu, uud, pp):
        return np.array(fn(t, list(uu), list(uud), list(pp)), dtype=float).ravel()
    return call
