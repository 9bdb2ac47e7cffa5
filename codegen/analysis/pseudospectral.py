"""Pseudospectral discretisation of the DDE's infinitesimal generator (Breda, Maset & Vermiglio 2005).

Chebyshev extremal nodes on ``[-tau_max, 0]``, the differentiation matrix, the
barycentric splicing row and a diagonal balancing for stiff models; the
eigenvalues of :func:`generator_matrix` converge spectrally to the rightmost
characteristic roots (used by :mod:`codegen.analysis.spectrum`).

References
----------
D. Breda, S. Maset, R. Vermiglio, SIAM J. Sci. Comput. 27 (2005) 482-495;
L. N. Trefethen, Spectral Methods in MATLAB, SIAM 2000, ch. 6; J.-P. Berrut,
L. N. Trefethen, SIAM Review 46 (2004) 501-517.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..simulate.validate import check_int

__all__ = ["N_MIN", "balance", "bary_row", "cheb_diff", "cheb_nodes", "generator_matrix"]

#: Smallest number of Chebyshev intervals accepted.
N_MIN = 4


def balance(A0: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``S^{-1} A_0 S`` and ``S^{-1} A_k S``, ``S`` diagonal (powers of 2) balancing ``|A_0| + sum |A_k|``.

    A similarity of the state space: the characteristic roots are unchanged,
    but the pseudospectral matrix, whose differentiation blocks hide the
    state scales from LAPACK's own balancing, becomes well scaled.  For LuGre
    friction at ``sigma0 = 1e5`` (``|A_0| ~ 5e6``) this takes the error of the
    raw rightmost roots from ~1e-8 to ~1e-12.
    """
    _, (s, _) = scipy.linalg.matrix_balance(np.abs(A0) + np.abs(A).sum(axis=0), permute=False,
                                            separate=True)
    ratio = s[None, :] / s[:, None]
    return A0 * ratio, A * ratio[None, :, :]


def cheb_nodes(N: int) -> np.ndarray:
    """Chebyshev extremal nodes ``x_j = cos(j pi / N)``, ``j = 0..N`` (from 1 down to -1)."""
    # sin form: symmetric to the last bit (Trefethen, Spectral Methods in MATLAB, cheb.m note)
    return np.sin(np.pi * (N - 2.0 * np.arange(N + 1)) / (2.0 * N))


def cheb_diff(x: np.ndarray) -> np.ndarray:
    """Differentiation matrix on the Chebyshev extremal nodes ``x`` (shape (N+1, N+1)).

    ``D_ij = (c_i / c_j) (-1)^(i+j) / (x_i - x_j)`` for ``i != j`` with
    ``c_0 = c_N = 2``, ``c_j = 1`` otherwise; the diagonal by the negative row
    sum (exact differentiation of constants, better rounding).
    """
    N = len(x) - 1
    c = np.ones(N + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(N + 1)
    dx = x[:, None] - x[None, :] + np.eye(N + 1)
    D = np.outer(c, 1.0 / c) / dx
    D -= np.diag(D.sum(axis=1))
    return D


def bary_row(x: np.ndarray, s: float) -> np.ndarray:
    """Lagrange basis ``l_j(s)`` on the Chebyshev extremal nodes (barycentric formula)."""
    N = len(x) - 1
    diff = s - x
    hit = np.flatnonzero(diff == 0.0)
    if hit.size:
        row = np.zeros(N + 1)
        row[hit[0]] = 1.0
        return row
    w = (-1.0) ** np.arange(N + 1)
    w[0] *= 0.5
    w[-1] *= 0.5
    t = w / diff
    return t / t.sum()


def generator_matrix(A0: np.ndarray, A: np.ndarray, taus: np.ndarray, N: int) -> np.ndarray:
    """Pseudospectral approximation of the infinitesimal generator.

    Parameters
    ----------
    A0 : ndarray, shape (n, n)
        Jacobian with respect to ``u(t)``.
    A : ndarray, shape (nd, n, n)
        Jacobians with respect to ``u(t - tau_k)``.
    taus : ndarray, shape (nd,)
        Delays, ``> 0``, ``nd >= 1``.
    N : int
        Number of Chebyshev intervals on ``[-tau_max, 0]``, ``>= N_MIN``.

    Returns
    -------
    ndarray, shape (n (N + 1), n (N + 1))
        Block ``(i, j)`` (``n x n``) acts on ``phi(theta_j)``; block row 0 is the
        splicing condition ``A_0 phi(0) + sum_k A_k phi(-tau_k)``, block rows
        ``1..N`` the derivative ``phi'(theta_i)``.
    """
    A0 = np.asarray(A0, dtype=float)
    A = np.asarray(A, dtype=float)
    taus = np.asarray(taus, dtype=float)
    n = A0.shape[0] if A0.ndim == 2 else -1
    if A0.shape != (n, n) or A.shape != (len(taus), n, n) or taus.ndim != 1:
        raise ValueError(f"A0 must have shape (n, n), A shape (nd, n, n) and taus shape (nd,); got "
                         f"{A0.shape}, {A.shape}, {taus.shape}")
    if not len(taus) or not np.all(np.isfinite(taus)) or np.any(taus <= 0):
        raise ValueError(f"taus must be non-empty, finite and > 0, got {taus}")
    N = check_int(N, "N", N_MIN)
    tmax = float(np.max(taus))
    x = cheb_nodes(N)
    D = cheb_diff(x) * (2.0 / tmax)          # d/dtheta, theta = tmax (x - 1) / 2
    M = np.kron(D, np.eye(n))
    top = np.zeros((n, n * (N + 1)))
    top[:, :n] = A0
    for Ak, tk in zip(A, taus):
        xk = 2.0 * (-tk) / tmax + 1.0
        ell = bary_row(x, -1.0 if tk == tmax else xk)
        top += np.kron(ell[None, :], Ak)
    M[:n, :] = top
    return M

