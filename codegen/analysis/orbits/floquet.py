"""Floquet multipliers of a collocated periodic orbit: the discretised monodromy operator.

The linearised DDE along the orbit, ``y'(s) = P (A(s) y(s) + sum_k B_k(s) y(s - tau_k/P))``,
is collocated on ``[0, 1]`` with the orbit's mesh, as an initial-value problem
whose history is the segment ``[-tau_max/P, 0]`` on the mesh continued
backwards (Verheyden & Lust, BIT 45 (2005); DDE-BIFTOOL's
``dde_psol_monodromy``).  The collocation Jacobian splits into the columns of
the new points, ``M1`` (positions in ``(0, 1]``), and of the history, ``M0``
(positions ``<= 0``): ``M1 y_new = -M0 y_hist``.  The monodromy operator ``M``
maps the history to the same segment one period later: rows of new history
points that fall in ``(0, 1]`` come from the solve, the others (a delay longer
than the period) are a shift of the old history.

Only the columns of ``M`` that can reach its image matter: a history value
that no equation references and no shift carries forward is a zero column,
and removing such columns until none is left (:func:`active_history`) leaves
a principal submatrix ``A = M[S, S]`` with the same nonzero eigenvalues (the
removed part is strictly triangular in the order of removal, i.e. nilpotent).
With no delayed coupling (e.g. ``Kc = 0``) ``S`` is the point ``s = 0`` and
``A`` is the ``n x n`` monodromy matrix of an ODE; with one delayed state it
is essentially that state on the history, whatever ``n``.

``A`` is formed densely (``|S|`` solves with one sparse LU of ``M1``) when
``|S| <= DENSE_MAX``; above, the few multipliers of largest modulus come from
ARPACK (``scipy.sparse.linalg.eigs``) on the operator ``v -> A v``, one sparse
triangular solve with the same LU per product and no dense matrix of the size
of the history.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .collocation import Orbit, assemble
from .linsolve import coo_to_csc, factorize, one_blas_thread, settings

__all__ = ["DENSE_MAX", "MonodromySystem", "active_history", "monodromy_system", "multipliers",
           "split_multipliers"]

#: Largest reduced monodromy size formed densely; above it ARPACK (measured on P0, Kc = 0.1, 60
#: intervals: size 47 dense 10 ms, ARPACK 25 ms; size 319 dense 70 ms, ARPACK 17 ms).
DENSE_MAX = 160
METHODS = ("auto", "dense", "reduced", "arnoldi")


@dataclass
class MonodromySystem:
    """The split collocation system of the monodromy map of one orbit.

    Attributes
    ----------
    M1 : csc_matrix, shape (Ld n, Ld n)
        Columns of the new points ``s in (0, 1]``.
    M0 : csc_matrix, shape (Ld n, H n)
        Columns of the history points ``hmin .. 0`` (``H = 1 - hmin``).
    n, Ld, H : int
    """

    M1: sps.csc_matrix
    M0: sps.csc_matrix
    n: int
    Ld: int
    H: int

    @property
    def first_solved(self) -> int:
        """Index of the first new history position that comes from the solve (``H - Ld`` or 0)."""
        return max(0, self.H - self.Ld)

    def solve_row(self, h: np.ndarray) -> np.ndarray:
        """Row of the solution vector holding new history position ``h`` (``h >= first_solved``)."""
        return h + self.Ld - self.H                 # q - 1 with q = hmin + h + Ld


def monodromy_system(ext, model, orb: Orbit) -> MonodromySystem:
    """Assemble the collocation Jacobian of ``orb`` and split it into ``M1`` and ``M0``."""
    n, d, mesh = model.n, orb.degree, orb.mesh
    Ld = (len(mesh) - 1) * d
    p = np.array([orb.params[k] for k in model.param_names], float)
    a = assemble(ext, model, p, mesh, d, orb.profile, orb.period)
    new = a.pos >= 1
    M1 = coo_to_csc(a.rows[new], (a.pos[new] - 1) * n + a.comp[new], a.vals[new], (Ld * n, Ld * n))
    hmin = int(min(0, a.pos[~new].min())) if np.any(~new) else 0
    H = -hmin + 1                                   # history positions hmin..0
    hc = (a.pos[~new] - hmin) * n + a.comp[~new]
    M0 = coo_to_csc(a.rows[~new], hc, a.vals[~new], (Ld * n, H * n))
    M0.eliminate_zeros()
    return MonodromySystem(M1, M0, n, Ld, H)


def active_history(sy: MonodromySystem) -> np.ndarray:
    """Sorted indices ``S`` (into the ``H n`` history values) with ``eig(M) \\ {0} = eig(M[S, S]) \\ {0}``.

    Repeatedly drops every column ``j`` with ``M[S, j] = 0``: column ``j`` is
    nonzero in a solved row when ``M0[:, j] != 0`` (the solve fills it) and in
    the shift row ``j - Ld n`` when ``j >= Ld n``.
    """
    n, Ld, H = sy.n, sy.Ld, sy.H
    ref = np.diff(sy.M0.indptr) > 0                 # referenced by some equation
    S = np.ones(H * n, bool)
    f = sy.first_solved * n                         # rows < f are shifts, rows >= f solved
    while True:
        keep = ref & bool(S[f:].any())
        if H > Ld:                                  # column j is the source of shift row j - Ld n
            keep[Ld * n:] |= S[:H * n - Ld * n]
        new = S & keep
        if np.array_equal(new, S):
            return np.flatnonzero(S)
        S = new


def _reduced_parts(sy: MonodromySystem, S: np.ndarray):
    """Index maps of ``A = M[S, S]``: solved rows, their solution rows, shift rows and sources."""
    n = sy.n
    h = S // n
    solved = h >= sy.first_solved
    rows_solved = np.flatnonzero(solved)
    xrow = sy.solve_row(h[solved]) * n + S[solved] % n
    rows_shift = np.flatnonzero(~solved)
    src = S[~solved] + sy.Ld * n                    # history index carried into the shift row
    pos = np.full(sy.H * n, -1)
    pos[S] = np.arange(len(S))
    src_pos = pos[src]                              # -1: source not in S (dropped, zero in M[S, S])
    return rows_solved, xrow, rows_shift, src_pos


def _sort(mu: np.ndarray, keep: int, tiny: float) -> np.ndarray:
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    mu = mu[np.abs(mu) > tiny]
    for i in range(len(mu) - 1):                    # a conjugate pair: positive imaginary part first
        if mu[i].imag < 0 and abs(mu[i + 1] - np.conj(mu[i])) <= 1e-12 * abs(mu[i]):
            mu[i], mu[i + 1] = mu[i + 1], mu[i]
    return mu[:keep]


def _dense_full(sy: MonodromySystem, lu) -> np.ndarray:
    # the whole H n x H n monodromy matrix (reference path)
    n, Ld, H = sy.n, sy.Ld, sy.H
    X = -lu.solve(sy.M0.toarray())                  # (Ld n, H n): new points from the history
    M = np.zeros((H * n, H * n))
    for h in range(H):                              # new history position q = hmin + h + Ld
        q = 1 - H + h + Ld
        if q >= 1:
            M[h * n:(h + 1) * n] = X[(q - 1) * n:q * n]
        else:                                       # still inside the old history
            j = q - (1 - H)
            M[h * n:(h + 1) * n, j * n:(j + 1) * n] = np.eye(n)
    return np.linalg.eigvals(M)


def _dense_reduced(sy: MonodromySystem, lu, S: np.ndarray) -> np.ndarray:
    rs, xrow, rsh, src = _reduced_parts(sy, S)
    A = np.zeros((len(S), len(S)))
    if len(rs):
        A[rs] = -lu.solve(sy.M0[:, S].toarray())[xrow]
    ok = src >= 0
    A[rsh[ok], src[ok]] = 1.0
    return np.linalg.eigvals(A)


def _arnoldi(sy: MonodromySystem, lu, S: np.ndarray, keep: int) -> np.ndarray:
    rs, xrow, rsh, src = _reduced_parts(sy, S)
    M0S = sy.M0[:, S].tocsr()
    ok = src >= 0

    def matvec(v):
        v = np.ravel(v)
        out = np.zeros(len(S), dtype=np.result_type(v, float))
        if len(rs):
            out[rs] = -lu.solve(M0S @ v)[xrow]
        out[rsh[ok]] = v[src[ok]]
        return out

    op = spla.LinearOperator((len(S), len(S)), matvec=matvec, dtype=float)
    k = min(keep + 2, len(S) - 2)                   # two spare: a conjugate pair split at the cut
    v0 = np.ones(len(S)) / np.sqrt(len(S))          # deterministic start
    try:
        return spla.eigs(op, k=k, which="LM", tol=0.0, v0=v0, return_eigenvectors=False,
                         maxiter=100 * len(S))
    except spla.ArpackNoConvergence:
        return _dense_reduced(sy, lu, S)            # rare: exact, only slower


@one_blas_thread
def multipliers(ext, model, orb: Orbit, keep: int = 12, tiny: float = 1e-8,
                method: str | None = None) -> np.ndarray:
    """Floquet multipliers of ``orb``, by decreasing modulus (at most ``keep``, ``|mu| > tiny``).

    Parameters
    ----------
    ext, model
        The model's extension and the model.
    orb : Orbit
        A converged orbit (its own mesh).
    keep : int
        Number of multipliers returned (at most).
    tiny : float
        Multipliers of modulus at most this are dropped (the discretised
        operator has many near zero).
    method : {"auto", "dense", "reduced", "arnoldi"}, optional
        ``"dense"``: eigenvalues of the full ``H n x H n`` monodromy matrix
        (the reference); ``"reduced"``: of ``A = M[S, S]`` on the active
        history (:func:`active_history`), formed densely; ``"arnoldi"``: the
        ``keep + 2`` of largest modulus of ``A`` by ARPACK, matrix-free;
        ``"auto"``: ``"reduced"`` up to ``DENSE_MAX`` active values, else
        ``"arnoldi"``.  Default: that of :func:`.linsolve.settings` (``"auto"``).

    Returns
    -------
    ndarray of complex, shape (<= keep,)

    Raises
    ------
    OrbitSolveError
        When ``M1`` is singular.
    """
    method = settings().floquet if method is None else method
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    sy = monodromy_system(ext, model, orb)
    lu = factorize(sy.M1, "monodromy system")
    if method == "dense":
        return _sort(_dense_full(sy, lu), keep, tiny)
    S = active_history(sy)
    if len(S) == 0:
        return np.zeros(0, complex)
    if method == "reduced" or (method == "auto" and len(S) <= DENSE_MAX) or len(S) < keep + 5:
        return _sort(_dense_reduced(sy, lu, S), keep, tiny)
    return _sort(_arnoldi(sy, lu, S, keep), keep, tiny)


def split_multipliers(mu: np.ndarray) -> tuple[complex, np.ndarray]:
    """The trivial multiplier (closest to 1) and the others."""
    if len(mu) == 0:
        return complex(np.nan), mu
    k = int(np.argmin(np.abs(mu - 1.0)))
    return complex(mu[k]), np.delete(mu, k)
