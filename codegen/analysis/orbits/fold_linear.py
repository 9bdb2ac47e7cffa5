"""The Newton systems of the fold extended system by block elimination on one bordered collocation LU.

In the unknowns ``X = (y, P)`` (profile and period), ``p = (p1, p2)`` and
``Q = (q_y, q_P)`` (the null vector) the Jacobian of :mod:`.fold_system` is

    [ Gh  B  0  ]      Gh = [G_x; phase row], (N+1) x (N+1)
    [ Kh  D  Gh ]      Kh = d(G_x q)/dX, D = d(G_x q)/dp (zero phase rows)
    [ 0   0  c^T]      c = qref (normalisation of q)
    [ eX  ep eQ ]      the closing row

``Gh`` is singular at the fold (``q`` spans its kernel), so the system is not
split on ``Gh`` itself but on the bordered matrix

    M = [[Gh, b], [c^T, 0]],   (N+2) x (N+2),

which is regular at a nondegenerate fold when ``c^T q != 0`` and ``b`` is not
in the range of ``Gh`` (``b`` the left null vector of ``Gh`` of the previous
solve; Govaerts, *Numerical Methods for Bifurcations of Dynamical
Equilibria*, SIAM 2000, ch. 3: bordered matrices and block elimination).
With two slack unknowns ``sigma_1, sigma_2`` (required to vanish) on ``b``
and the free value ``beta = c^T X``, the system is two solves with ``M`` per
right-hand side and a 3 x 3 system in ``(p1, p2, beta)``.  One LU of size
``N + 2`` instead of one of the ``2N + 4`` extended matrix (about 4x less
fill and time on the P0 fold curve); the columns of ``p1, p2, beta`` are
solved once per factorisation, so a chord step or another closing row (the
tangent) costs two solves.  The first solution with each closing row is
checked against the blocks (residual of the whole system); a failed check
raises :class:`BlockFailed` and the caller falls back to the LU of the
extended matrix.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .linsolve import factorize, one_blas_thread

__all__ = ["BlockFailed", "FoldBlocks", "Pattern", "left_null", "refined"]


class BlockFailed(RuntimeError):
    """The block elimination did not reach the residual it must (ill-conditioned border)."""


class Pattern:
    """CSC assembly from triplets with the sparsity pattern of the last call kept: while the pattern is
    the same (the same mesh and the delayed points in the same intervals) only the values are summed."""

    def __init__(self):
        self.key = None

    def csc(self, rows, cols, vals, shape) -> sps.csc_matrix:
        r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        if self.key is None or self.key[0] != shape or not (np.array_equal(self.key[1], r)
                                                          and np.array_equal(self.key[2], c)):
            keys = c * shape[0] + r
            uniq, inv = np.unique(keys, return_inverse=True)
            indptr = np.searchsorted(uniq // shape[0], np.arange(shape[1] + 1)).astype(np.int32)
            self.key = (shape, r, c, inv, (uniq % shape[0]).astype(np.int32), indptr)
        _, _, _, inv, indices, indptr = self.key
        data = np.bincount(inv, weights=v, minlength=len(indices))
        return sps.csc_matrix((data, indices, indptr), shape=shape)


def _splu(M):
    """SuperLU of the bordered matrix in SuperLU's symmetric mode: the ``A + A^T`` ordering and a
    diagonal pivot kept unless 100 times smaller than the column's largest (``diag_pivot_thresh =
    0.01``).  The collocation rows reference their own and the delayed interval, so the structure is
    nearly symmetric; 11k fill and 0.8 ms against 17k and 1.2 ms with partial pivoting (measured,
    N = 240).  A pivot that loses accuracy shows in the residual check of :meth:`FoldBlocks.solve`."""
    from .collocation import OrbitSolveError
    try:
        with one_blas_thread():
            return spla.splu(M, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.01)
    except RuntimeError as e:
        raise OrbitSolveError(f"singular bordered fold system ({e})") from None


def left_null(Gh: sps.csc_matrix) -> np.ndarray:
    """A unit left null vector of the (nearly singular) ``Gh`` by inverse iteration on its LU."""
    lu = factorize(Gh, "collocation system at the fold")
    v = np.random.default_rng(1).standard_normal(Gh.shape[0])
    for _ in range(4):
        v = lu.solve(v, trans="T")
        v /= np.linalg.norm(v)
    return v


class FoldBlocks:
    """The factorised blocks of one extended Jacobian (see the module docstring).

    Parameters
    ----------
    gx : (rows, cols, vals)
        Triplets of ``G_x`` (``N x (N+1)``).
    prow : ndarray, shape (N,)
        The phase row on the profile.
    B, D : ndarray, shape (N, 2)
        ``G_p`` and ``d(G_x q)/dp``.
    K : (rows, cols, vals)
        Triplets of ``d(G_x q)/dX`` (``N x (N+1)``).
    qref : ndarray, shape (N+1,)
        The normalisation row of ``q``.
    b : ndarray, shape (N+1,) or None
        The border column (an approximate left null vector of ``Gh``; ``None``: by inverse iteration).
    patterns : (Pattern, Pattern), optional
        The sparsity patterns of the previous bordered matrix and ``K`` on this mesh (reused when
        unchanged).
    """

    def __init__(self, gx, prow, B, D, K, qref, b, patterns: tuple[Pattern, Pattern] | None = None):
        N = len(prow)
        self.N = n1 = N + 1
        nz = np.flatnonzero(prow)
        rows, cols, vals = [list(u) for u in gx]
        pattern, kpattern = patterns or (Pattern(), Pattern())
        if b is None or len(b) != n1:
            b = left_null(sps.csc_matrix((np.concatenate(vals + [prow[nz]]),
                                          (np.concatenate(rows + [np.full(len(nz), N)]),
                                           np.concatenate(cols + [nz]))), shape=(n1, n1)))
        # border scaled like the matrix (partial pivoting compares entries across rows)
        scale = max(float(np.abs(np.concatenate(vals)).max()), float(np.abs(prow).max()))
        self.alpha = scale / max(float(np.abs(qref).max()), 1e-300)
        bb = b * (scale / max(float(np.abs(b).max()), 1e-300))
        nq = np.flatnonzero(qref)
        self.M = pattern.csc(rows + [np.full(len(nz), N), np.arange(n1), np.full(len(nq), n1)],
                             cols + [nz, np.full(n1, n1), nq], vals + [prow[nz], bb, self.alpha * qref[nq]],
                             (n1 + 1, n1 + 1))
        self.lu = _splu(self.M)
        self.K = kpattern.csc([K[0]], [K[1]], [K[2]], (N, n1))
        self.B = np.vstack([B, np.zeros((1, 2))])
        self.D = np.vstack([D, np.zeros((1, 2))])
        self.qref = qref
        self.anorm = (scale + float(np.abs(self.K.data).max()) + float(np.abs(self.B).max())
                      + float(np.abs(self.D).max()))
        # the columns of p1, p2 and beta = c^T X (independent of the right-hand side)
        F = np.zeros((n1 + 1, 3))
        F[:n1, :2] = -self.B
        F[n1, 2] = self.alpha
        S1 = self.lu.solve(F)
        H = np.zeros((n1 + 1, 3))
        H[:n1] = -self._kx(S1[:n1])
        H[:n1, :2] -= self.D
        S2 = self.lu.solve(H)
        self.X, self.s1 = S1[:n1], S1[n1]
        self.Q, self.s2 = S2[:n1], S2[n1]
        self._checked: list[np.ndarray] = []       # closing rows whose first solve passed the check

    def _kx(self, X):
        kx = self.K @ X
        return np.concatenate([kx, np.zeros((1,) + kx.shape[1:])])     # the phase row of K is zero

    def _gh(self, X):
        return (self.M @ np.concatenate([X, [0.0]]))[:self.N]

    def left_null(self) -> np.ndarray:
        """The left null vector of ``Gh`` from this LU (``M^T (psi, g) = (0, 1)``), unit norm."""
        e = np.zeros(self.N + 1)
        e[-1] = 1.0
        psi = self.lu.solve(e, trans="T")[:self.N]
        return psi / np.linalg.norm(psi)

    def solve(self, rhs: np.ndarray, extra: np.ndarray) -> np.ndarray:
        """``J^-1 rhs`` for the extended Jacobian closed by the row ``extra`` (length ``2N + 4``)."""
        n1 = self.N
        r1, r2, r3, r4 = rhs[:n1], rhs[n1:2 * n1], rhs[2 * n1], rhs[2 * n1 + 1]
        eX, ep, eQ = extra[:n1], extra[n1:n1 + 2], extra[n1 + 2:]
        u = self.lu.solve(np.concatenate([r1, [0.0]]))
        X0, s10 = u[:n1], u[n1]
        v = self.lu.solve(np.concatenate([r2 - self._kx(X0), [self.alpha * r3]]))
        Q0, s20 = v[:n1], v[n1]
        S = np.vstack([self.s1, self.s2, eX @ self.X + eQ @ self.Q + np.r_[ep, 0.0]])
        g = np.array([-s10, -s20, r4 - eX @ X0 - eQ @ Q0])
        try:
            c = np.linalg.solve(S, g)
        except np.linalg.LinAlgError:
            raise BlockFailed("singular 3 x 3 system") from None
        X = X0 + self.X @ c
        Q = Q0 + self.Q @ c
        dz = np.concatenate([X, c[:2], Q])
        if not np.all(np.isfinite(dz)):
            raise BlockFailed("not finite")
        if any(e is extra for e in self._checked):
            return dz
        # the residual of the whole system (the border must not have spoilt the solve), once per
        # closing row: the accuracy is the factorisation's and the 3 x 3 system's, not the rhs's
        p = c[:2]
        res = np.concatenate([self._gh(X) + self.B @ p - r1,
                              self._kx(X) + self.D @ p + self._gh(Q) - r2,
                              [self.qref @ Q - r3, eX @ X + ep @ p + eQ @ Q - r4]])
        lim = 1e-10 * (float(np.abs(rhs).max()) + self.anorm * float(np.abs(dz).max()))
        if not float(np.abs(res).max()) <= lim:
            raise BlockFailed(f"residual {float(np.abs(res).max()):.3g} above {lim:.3g}")
        self._checked.append(extra)
        return dz


def refined(fb: FoldBlocks, matvec, rhs: np.ndarray, extra: np.ndarray, rtol: float = 1e-8,
            maxiter: int = 6) -> np.ndarray | None:
    """``A^-1 rhs`` for a nearby matrix ``A`` (``matvec``) by iterative refinement on the blocks ``fb``
    (closed by ``extra``): corrections until the last is below ``rtol`` relative; ``None`` when they do
    not get there in ``maxiter`` (the blocks too far from ``A``).

    ``rtol``: the second-derivative block of ``A`` is a central difference, whose rounding makes two
    evaluations at nearby states differ by about 1e-9 relative (the corrections level off there,
    measured on the P0 fold curve), so the solution is not defined more closely than that.
    """
    try:
        x = fb.solve(rhs, extra)
        for _ in range(maxiter):
            dx = fb.solve(rhs - matvec(x), extra)
            x = x + dx
            if float(np.abs(dx).max()) <= rtol * float(np.abs(x).max()):
                return x
    except BlockFailed:
        pass
    return None
