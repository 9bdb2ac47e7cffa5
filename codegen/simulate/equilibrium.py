"""Numeric equilibrium from the compiled kernels (Newton), no SymPy needed.

Solves ``f(u, u, ..., u; p) = 0`` with the Jacobian ``A_0 + sum_k A_k`` from the
emitted ``jac_u``/``jac_ud`` kernels, starting from the compiled equilibrium
(closed form, or the C Newton from the model's ``equilibrium_guess``).  The
symbolic closed form (``generated/<model>/formulas/equilibrium.srepr``) is the
independent check used by the tests.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from .validate import check_int, check_mapping, positive

__all__ = ["state_scales", "equilibrium", "state_offsets"]


def equilibrium(model: str | DDEModel, params: Mapping[str, float] | None = None, *,
                guess: np.ndarray | None = None, tol: float = 1e-13, maxiter: int = 50) -> np.ndarray:
    """Equilibrium state ``u*`` (shape (n,)) of a compiled model at ``params``.

    Without ``guess``: the equilibrium the characteristic kernels linearise at (the
    closed form where one was derived, else Newton in C from the start held in the
    extension, see :func:`codegen.equilibrium_near`), polished by Newton here; with
    ``guess`` (shape (n,)): Newton from it.

    Raises
    ------
    ValueError
        For invalid parameters (equilibrium scope: e.g. ``v_b <= 0`` for the
        friction oscillator) or when Newton does not converge.
    """
    model = as_model(model)
    maxiter, tol = check_int(maxiter, "maxiter", 1, 10**4), positive(tol, "tol")
    vals = model.resolve(params, scope="equilibrium")
    p = np.ascontiguousarray(model.param_vector(vals), dtype=float)
    ext = extension_for_model(model)
    n, nd = model.n, len(model.delays)
    if guess is None:
        g = model.equilibrium_guess or {}
        u = np.array([float(g.get(s, 0.0)) for s in model.states])
        if hasattr(ext, "equilibrium"):
            # the compiled equilibrium: the closed form where one was derived (a trivial
            # solution without a linearisation skipped), else Newton from the start the
            # characteristic kernels use (see equilibrium_guess); polished below
            try:
                u = np.frombuffer(ext.equilibrium(model.name, p, None)[0], dtype=float).copy()
            except ValueError:
                pass
    else:
        try:
            u = np.asarray(guess, dtype=float).copy()
        except (TypeError, ValueError):
            raise ValueError(f"guess must be {n} numbers, got {guess!r}") from None
        if u.shape != (n,):
            raise ValueError(f"guess must have shape ({n},), got {u.shape}")
    for _ in range(maxiter):
        ud = np.ascontiguousarray(np.tile(u, nd))
        f = np.frombuffer(ext.kernel(model.name, "rhs", 0.0, u, ud, p), dtype=float)
        J = np.frombuffer(ext.kernel(model.name, "jac_u", 0.0, u, ud, p), dtype=float).reshape(n, n).copy()
        if nd:
            J += np.frombuffer(ext.kernel(model.name, "jac_ud", 0.0, u, ud, p),
                               dtype=float).reshape(nd, n, n).sum(axis=0)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(J))):
            break
        try:
            du = np.linalg.solve(J, -f)
        except np.linalg.LinAlgError:
            break
        u = u + du
        if np.max(np.abs(du)) <= tol * max(1.0, np.max(np.abs(u))):
            return u
    raise ValueError(f"no equilibrium of model {model.name} found by Newton from {list(u)}")


def state_scales(model: DDEModel, params: Mapping[str, float], u0: np.ndarray) -> np.ndarray:
    """Typical magnitude of each state, shape (n,): for the default absolute tolerances.

    ``|u*_i|`` at the equilibrium where it is non-zero (the LuGre bristle deflection
    ``z* = g(v_b)/sigma0``, however large sigma0), else ``|u0_i|`` of the initial state,
    else 1.  A model without a computable equilibrium uses the initial state.
    """
    u0 = np.abs(np.asarray(u0, dtype=float))
    try:
        ue = np.abs(equilibrium(model, params))
    except ValueError:
        ue = np.zeros(model.n)
    ue = np.where(np.isfinite(ue), ue, 0.0)
    return np.where(ue > 0, ue, np.where((u0 > 0) & np.isfinite(u0), u0, 1.0))


def state_offsets(model: DDEModel, perturb: Mapping[str, float] | None, name: str) -> np.ndarray:
    """Offsets from the equilibrium by state name, shape (n,); ``name`` names the argument in errors."""
    d = np.zeros(model.n)
    for k, v in check_mapping(perturb, name).items():
        if k not in model.states:
            raise ValueError(f"{name}: unknown state {k!r}; states: {', '.join(model.states)}")
        try:
            d[model.states.index(k)] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name}[{k!r}] must be a number, got {v!r}") from None
    if not np.all(np.isfinite(d)):
        raise ValueError(f"{name} must be finite")
    return d
