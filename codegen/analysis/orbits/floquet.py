"""Floquet multipliers of a collocated periodic orbit: the discretised monodromy operator.

The linearised DDE along the orbit, ``y'(s) = P (A(s) y(s) + sum_k B_k(s) y(s - tau_k/P))``,
is collocated on ``[0, 1]`` with the orbit's mesh, as an initial-value problem
whose history is the segment ``[-tau_max/P, 0]`` on the mesh continued
backwards (Verheyden & Lust, BIT 45 (2005); DDE-BIFTOOL's
``dde_psol_monodromy``).  The collocation Jacobian splits into the columns of
the new points, ``M1`` (positions in ``(0, 1]``), and of the history, ``M0``
(positions ``<= 0``): ``M1 y_new = -M0 y_hist``.  The monodromy operator maps
the history to the same segment one period later; its matrix is assembled
only on the history points that the equations actually reference (the other
columns of the full map are zero and add only zero multipliers).  With no
delayed coupling (e.g. ``Kc = 0``) that is the single point ``s = 0`` and the
operator is the ``n x n`` monodromy matrix of an ODE.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .collocation import Orbit, OrbitSolveError, assemble

__all__ = ["multipliers", "split_multipliers"]


def multipliers(ext, model, orb: Orbit, keep: int = 12, tiny: float = 1e-8) -> np.ndarray:
    """Floquet multipliers of ``orb``, by decreasing modulus (at most ``keep``, ``|mu| > tiny``)."""
    n, d, mesh = model.n, orb.degree, orb.mesh
    L = len(mesh) - 1
    Ld = L * d
    p = np.array([orb.params[k] for k in model.param_names], float)
    a = assemble(ext, model, p, mesh, d, orb.profile, orb.period)
    new = a.pos >= 1
    M1 = sps.csc_matrix((a.vals[new], (a.rows[new], (a.pos[new] - 1) * n + a.comp[new])),
                        shape=(Ld * n, Ld * n))
    hmin = int(min(0, a.pos[~new].min())) if np.any(~new) else 0
    H = -hmin + 1                                   # history positions hmin..0
    hc = (a.pos[~new] - hmin) * n + a.comp[~new]
    M0 = sps.csc_matrix((a.vals[~new], (a.rows[~new], hc)), shape=(Ld * n, H * n)).toarray()
    try:
        X = -spla.splu(M1).solve(M0)                # (Ld n, H n): new points from the history
    except RuntimeError as e:
        raise OrbitSolveError(f"singular monodromy system ({e})") from None
    M = np.zeros((H * n, H * n))
    for h in range(H):                              # new history position q = hmin + h + Ld
        q = hmin + h + Ld
        if q >= 1:
            M[h * n:(h + 1) * n] = X[(q - 1) * n:q * n]
        else:                                       # still inside the old history
            j = q - hmin
            M[h * n:(h + 1) * n, j * n:(j + 1) * n] = np.eye(n)
    mu = np.linalg.eigvals(M)
    mu = mu[np.argsort(-np.abs(mu))]
    mu = mu[np.abs(mu) > tiny]
    return mu[:keep]


def split_multipliers(mu: np.ndarray) -> tuple[complex, np.ndarray]:
    """The trivial multiplier (closest to 1) and the others."""
    if len(mu) == 0:
        return complex(np.nan), mu
    k = int(np.argmin(np.abs(mu - 1.0)))
    return complex(mu[k]), np.delete(mu, k)
