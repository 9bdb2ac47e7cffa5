"""The extended system of a fold of cycles in two parameters, and Newton on it.

Unknowns ``x = (profile, period)``, the two parameters ``(p1, p2)`` and a null
vector ``q`` of ``G_x``, where ``G = (collocation, phase)``:

    G(x, p) = 0,   G_x(x, p) q = 0,   <q_ref, q> = 1,

plus one closing row: the pseudo-arclength plane in ``(x, p1, p2)`` or one
parameter held fixed (the standard extended system for folds, as in
DDE-BIFTOOL's ``POfold``).  ``G``, ``G_x`` and ``G_p`` are exact (C kernels).
The second-derivative blocks ``d(G_x q)/dx`` and ``d(G_x q)/dp = d(G_p)/dx q``
are central differences along ``q`` of the exact Jacobian and of the exact
parameter derivatives (four extra assemblies, two without the Jacobian); the
residual is exact, so the fold is located to the Newton tolerance and only
Newton's rate depends on the difference step.
The system is regular at a nondegenerate fold and singular at a generalised
Hopf point (the fold's amplitude vanishes there), where a curve must stop.
Newton's linear systems are solved by block elimination on one LU of the
bordered collocation matrix (:mod:`.fold_linear`), the LU of the whole
extended matrix kept as the fallback and as the old path (``linsolve.OLD``).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sps

from ...build.extension import extension_for_model
from .collocation import (
    Orbit,
    OrbitSolveError,
    assemble,
    interpolate_orbit,
    profile_weights,
    unit_tangent,
)
from .fold_linear import BlockFailed, FoldBlocks, Pattern, refined
from .linsolve import chord_next, factorize, finite, settings

__all__ = ["FoldSystem", "null_vector"]


class FoldSystem:
    """The fold extended system on one collocation mesh (``names``: the two free parameters)."""

    def __init__(self, model, names: tuple[str, str], mesh, degree, base: dict):
        self.m = model
        self.ext = extension_for_model(model)
        self.i1 = model.param_names.index(names[0])
        self.i2 = model.param_names.index(names[1])
        self.names = names
        self.mesh, self.d = mesh, degree
        self.base = dict(base)
        n = model.n
        self.Ld = (len(mesh) - 1) * degree
        self.N = self.Ld * n
        self.W = profile_weights(mesh, degree, n)
        self._patterns = (Pattern(), Pattern())  # sparsity of the bordered matrix and K, kept per mesh

    def split(self, z):
        N = self.N
        return z[:N], z[N], z[N + 1], z[N + 2], z[N + 3:N + 3 + N], z[2 * N + 3]

    def pvec(self, p1, p2):
        vals = dict(self.base)
        vals[self.names[0]], vals[self.names[1]] = p1, p2
        return np.array([vals[k] for k in self.m.param_names], float), vals

    def orbit(self, z) -> Orbit:
        """The periodic orbit of the state ``z``."""
        yy, P, p1, p2, _, _ = self.split(z)
        return Orbit(dict(self.base, **{self.names[0]: float(p1), self.names[1]: float(p2)}), self.mesh,
                     self.d, yy.reshape(self.Ld, -1).copy(), float(P))

    def gx(self, y, P, p, iv):
        a = assemble(self.ext, self.m, p, self.mesh, self.d, y.reshape(self.Ld, -1), P, iv)
        J = a.periodic_matrix(self.Ld, self.m.n)
        return a, sps.hstack([J, sps.csc_matrix(a.dP.reshape(-1, 1))]).tocsc()

    def _asm(self, y, P, p, iv=-1, jacobian=True):
        return assemble(self.ext, self.m, p, self.mesh, self.d, y.reshape(self.Ld, -1), P, iv, jacobian)

    def _gx_triplets(self, a):
        """``G_x = [J, dP]`` of an assembly as (rows, cols, vals) (columns ``0..N``)."""
        N, n = self.N, self.m.n
        return ([a.rows.astype(np.int64), np.arange(N)], [(a.pos % self.Ld) * n + a.comp, np.full(N, N)],
                [a.vals, a.dP])

    def _gx_apply(self, a, q):
        """``G_x q`` from an assembly, without forming the matrix."""
        N, n = self.N, self.m.n
        cols = (a.pos % self.Ld) * n + a.comp
        return np.bincount(a.rows, weights=a.vals * q[cols], minlength=N) + a.dP * q[N]

    def _parts(self, z):
        """The assemblies of the extended Jacobian at ``z``: ``a1`` (``G``, ``G_x``, ``G_p1``), ``a2``
        (``G_p2``), ``ap``, ``am`` (``G_x`` at ``x +- eps q``), ``d(G_x q)/dp`` and ``eps``."""
        y, P, p1, p2, qy, qP = self.split(z)
        p, _ = self.pvec(p1, p2)
        a1 = self._asm(y, P, p, self.i1)
        a2 = self._asm(y, P, p, self.i2, False)
        # second-derivative blocks by central differences of the exact Jacobian
        qs = math.sqrt(float(np.sum(self.W * qy * qy)) + qP * qP)
        eps = 1e-6 / max(qs, 1e-300)
        ap = self._asm(y + eps * qy, P + eps * qP, p, self.i1)
        am = self._asm(y - eps * qy, P - eps * qP, p, self.i1)
        # d(G_x q)/dp = d(G_p)/dx q (mixed partials): the exact G_p at x +- eps q, two of the four
        # assemblies without their Jacobian (differences in p of G_x q needed four full ones)
        bp = self._asm(y + eps * qy, P + eps * qP, p, self.i2, False)
        bm = self._asm(y - eps * qy, P - eps * qP, p, self.i2, False)
        cols = [(ap.dpar - am.dpar) / (2 * eps), (bp.dpar - bm.dpar) / (2 * eps)]
        return a1, a2, ap, am, cols, eps

    def _res(self, a1, z, prow, qref, yref):
        y, _, _, _, qy, qP = self.split(z)
        q = np.concatenate([qy, [qP]])
        return np.concatenate([a1.res, [float(prow @ (y - yref))], self._gx_apply(a1, q), [float(prow @ qy)],
                               [float(qref @ q) - 1.0]])

    def blocks(self, z, prow, qref, yref) -> tuple[np.ndarray, FoldBlocks]:
        """Residual and the factorised blocks (:class:`.fold_linear.FoldBlocks`) of the Jacobian at ``z``.

        The border is the left null vector of the last factorisation on this mesh (a fresh one by
        inverse iteration on the first); the new one is kept for the next.
        """
        a1, a2, ap, am, cols, eps = self._parts(z)
        rp, cp, vp = self._gx_triplets(ap)
        rm, cm, vm = self._gx_triplets(am)
        K = (np.concatenate(rp + rm), np.concatenate(cp + cm),
             np.concatenate([v / (2 * eps) for v in vp] + [-v / (2 * eps) for v in vm]))
        fb = FoldBlocks(self._gx_triplets(a1), prow, np.column_stack([a1.dpar, a2.dpar]),
                        np.column_stack(cols), K, qref, getattr(self, "_psi", None), self._patterns)
        self._psi = fb.left_null()
        return self._res(a1, z, prow, qref, yref), fb

    def system(self, z, prow, qref, yref, extra=None):
        """Residual and Jacobian of the extended system (without the closing row, or with ``extra``).

        The matrix is built from triplets in one CSC (no sparse block stacking): rows ``0..N-1``
        ``[G_x, G_p1, G_p2, 0]``, ``N`` the phase, ``N+1..2N`` ``[(G_x q)_x, (G_x q)_p, G_x]``, then the
        phase of ``q``, its normalisation and the optional closing row ``extra``.
        """
        N = self.N
        y, P, p1, p2, qy, qP = self.split(z)
        a1, a2, ap, am, cols, eps = self._parts(z)
        q = np.concatenate([qy, [qP]])
        Gxq = self._gx_apply(a1, q)
        ph = float(prow @ (y - yref))
        res = np.concatenate([a1.res, [ph], Gxq, [float(prow @ qy)],
                              [float(qref @ np.concatenate([qy, [qP]])) - 1.0]])
        R, C, V = [], [], []

        def put(rows, cols_, vals, r0=0, c0=0):
            R.extend(np.asarray(r, np.int64) + r0 for r in rows)
            C.extend(np.asarray(c, np.int64) + c0 for c in cols_)
            V.extend(vals)

        ar = np.arange(N)
        put(*self._gx_triplets(a1))                                          # G_x
        put([ar, ar], [np.full(N, N + 1), np.full(N, N + 2)], [a1.dpar, a2.dpar])
        nz = np.flatnonzero(prow)
        put([np.full(len(nz), N)], [nz], [prow[nz]])                          # phase
        rp, cp, vp = self._gx_triplets(ap)
        rm, cm, vm = self._gx_triplets(am)
        put(rp + rm, cp + cm, [v / (2 * eps) for v in vp] + [-v / (2 * eps) for v in vm], r0=N + 1)  # K
        put([ar, ar], [np.full(N, N + 1), np.full(N, N + 2)], cols, r0=N + 1)
        put(*self._gx_triplets(a1), r0=N + 1, c0=N + 3)                      # G_x on q
        put([np.full(len(nz), 2 * N + 1)], [nz + N + 3], [prow[nz]])          # phase of q
        nq = np.flatnonzero(qref)
        put([np.full(len(nq), 2 * N + 2)], [nq + N + 3], [qref[nq]])          # normalisation
        nrows = 2 * N + 3
        if extra is not None:
            ne = np.flatnonzero(extra)
            put([np.full(len(ne), nrows)], [ne], [extra[ne]])
            nrows += 1
        A = sps.csc_matrix((np.concatenate(V), (np.concatenate(R), np.concatenate(C))),
                           shape=(nrows, 2 * N + 4))
        return res, A

    def weights(self):
        return np.concatenate([self.W, [1.0, 1.0, 1.0], np.zeros(self.N + 1)])

    def residual(self, z, prow, qref, yref):
        """The residual of :meth:`system` alone (one assembly: a chord step needs no Jacobian)."""
        y, P, p1, p2, qy, qP = self.split(z)
        p, _ = self.pvec(p1, p2)
        a1 = self._asm(y, P, p)
        Gxq = self._gx_apply(a1, np.concatenate([qy, [qP]]))
        return np.concatenate([a1.res, [float(prow @ (y - yref))], Gxq, [float(prow @ qy)],
                               [float(qref @ np.concatenate([qy, [qP]])) - 1.0]])

    def correct(self, z0, plane, prow, qref, yref, tol=1e-10, maxiter=10, close=False):
        """Newton from ``z0`` closed by the plane ``<W (z - zp), t> = 0`` (``plane = (zp, t)``).

        With ``t`` a unit vector on one parameter this holds that parameter
        fixed.  Chord steps as in :func:`.collocation.correct` (:mod:`.linsolve`):
        once the step, the null vector's included, is below ``chord_start``
        relative to the orbit's amplitude, the LU is kept while the steps
        contract by ``chord_rate``; a chord step that does not is refused.
        With ``close`` (``z0`` an interpolated state of the curve) the first
        LU is kept for the second iteration when the first step is below
        ``chord_start / 100``.  Raises :class:`OrbitSolveError` when Newton
        fails.
        """
        z = z0.copy()
        zp, t = plane
        w = self.weights() * t
        last = math.inf
        N = self.N
        opt = settings()
        y0 = z[:N].reshape(self.Ld, -1)
        yc = y0 - np.sum(self.W.reshape(self.Ld, -1) * y0, axis=0)           # minus the mean
        amp = float(np.sqrt(np.sum(self.W * yc.ravel() ** 2)))
        solve, reuse = None, False
        self._lu = self._fb = None
        for it in range(1, maxiter + 1):
            if reuse:
                res = self.residual(z, prow, qref, yref)
            else:
                res, solve = self._newton_matrix(z, prow, qref, yref, w)
            rhs = -np.concatenate([res, [float(w @ (z - zp))]])
            dz = finite(solve(rhs), "fold Newton step")
            step = (math.sqrt(float(np.sum(self.W * dz[:N] ** 2))) + abs(dz[N]) + abs(dz[N + 1])
                    + abs(dz[N + 2]))
            if reuse and not step < opt.chord_rate * last:
                reuse = False                       # a chord step that does not contract: refactor here
                continue
            z += dz
            if not (z[N] > 0 and math.isfinite(z[N])):
                raise OrbitSolveError(f"fold Newton: the period left the positive numbers (P = {z[N]:g})")
            if step < tol:
                return z, it
            if it > 3 and step > 2 * last:
                raise OrbitSolveError(f"fold Newton diverges (step {step:.3g} after {it} iterations)")
            dq = float(np.linalg.norm(dz[N + 3:])) / max(float(np.linalg.norm(z[N + 3:])), 1e-300)
            was = reuse
            reuse = chord_next(step, last, was, tol) and step < opt.chord_start * min(1.0, amp) \
                and dq < opt.chord_start
            if close and it == 1 and opt.chord and step < 1e-2 * opt.chord_start * min(1.0, amp) \
                    and dq < opt.chord_start:
                # a start within O(h^4) (a Hermite state): the second step is a chord step, its error
                # O(step^2) like Newton's (no rate estimate from one step)
                reuse = True
            if not was:
                last = step
        raise OrbitSolveError(f"fold Newton did not converge in {maxiter} iterations (last step {last:.3g})")

    def _newton_matrix(self, z, prow, qref, yref, w):
        """Residual at ``z`` and a solver of the Newton system closed by ``w``: block elimination
        (:mod:`.fold_linear`; ``linsolve.OLD``, without chord steps, keeps the LU of the whole
        extended matrix), falling back to that LU when the blocks fail their residual check."""
        zk = z.copy()
        full = []

        def lu_solve(rhs):
            if not full:
                _, A = self.system(zk, prow, qref, yref, extra=w)
                full.append(factorize(A, "fold system", settings().fold_permc_spec))
                self._lu = (full[0], w.copy(), zk)
            return full[0].solve(rhs)

        if not settings().chord:
            res, A = self.system(z, prow, qref, yref, extra=w)
            full.append(factorize(A, "fold system", settings().fold_permc_spec))
            self._lu = (full[0], w.copy(), zk)
            return res, full[0].solve
        try:
            res, fb = self.blocks(z, prow, qref, yref)
        except (OrbitSolveError, BlockFailed):
            return self.residual(z, prow, qref, yref), lu_solve
        self._fb = fb

        def solve(rhs):
            if not full:
                try:
                    return fb.solve(rhs, w)
                except BlockFailed:
                    pass
            return lu_solve(rhs)
        return res, solve

    def _matvec(self, z, prow, qref, extra):
        """``v -> A v`` for the extended Jacobian at ``z`` closed by ``extra`` (assemblies only)."""
        a1, a2, ap, am, cols, eps = self._parts(z)
        N = self.N
        n1 = N + 1
        B, D = np.column_stack([a1.dpar, a2.dpar]), np.column_stack(cols)

        def mv(v):
            X, p, Q = v[:n1], v[n1:n1 + 2], v[n1 + 2:]
            kx = (self._gx_apply(ap, X) - self._gx_apply(am, X)) / (2 * eps)
            return np.concatenate([self._gx_apply(a1, X) + B @ p, [prow @ X[:N]],
                                   kx + D @ p + self._gx_apply(a1, Q), [prow @ Q[:N]],
                                   [qref @ Q, extra @ v]])
        return mv

    def tangent(self, z, prow, qref, yref, prev):
        """Unit tangent (weighted norm) of the fold curve at ``z``, oriented along ``prev``.

        With the blocks of the last :meth:`correct` (factored at its last iterate ``z_k``): another
        closing row costs nothing in block elimination, and ``A(z) - A(z_k)`` is removed by
        iterative refinement against the exact matrix at ``z`` (products only, to 1e-12).  On the
        extended LU (``linsolve.OLD`` and fallback): Sherman-Morrison for the last row, the same
        refinement.
        """
        wts = self.weights()
        r = wts * prev
        if settings().chord:
            # the blocks of the last Newton LU refined against the exact matrix at z, else blocks at z;
            # the LU of the whole matrix if both fail
            e = np.zeros(2 * self.N + 4)
            e[-1] = 1.0
            try:
                fb = getattr(self, "_fb", None)
                t = None if fb is None else refined(fb, self._matvec(z, prow, qref, r), e, r)
                if t is None:
                    t = self.blocks(z, prow, qref, yref)[1].solve(e, r)
                return self._unit(finite(t, "fold tangent"), wts, prev)
            except (OrbitSolveError, BlockFailed):
                pass
        _, A = self.system(z, prow, qref, yref, extra=r)
        saved = getattr(self, "_lu", None)
        if saved is None or not settings().chord:
            return unit_tangent(A, wts, prev, "fold tangent")
        lu, c, _ = saved
        e = np.zeros(A.shape[0])
        e[-1] = 1.0
        u = r - c                                   # A_t = B + e u^T (+ the Jacobian's change)
        Be = lu.solve(e)
        den = 1.0 + float(u @ Be)
        if not abs(den) > 1e-8:
            return unit_tangent(A, wts, prev, "fold tangent")

        def solve(v):
            x = lu.solve(v)
            return x - Be * (float(u @ x) / den)

        t = solve(e)
        anorm = float(abs(A).sum(axis=1).max())
        for _ in range(6):
            rr = e - A @ t
            if float(np.abs(rr).max()) <= 1e-13 * anorm * float(np.abs(t).max()):
                break
            t = t + solve(rr)
        else:
            return unit_tangent(A, wts, prev, "fold tangent")
        finite(t, "fold tangent")
        return self._unit(t, wts, prev)

    @staticmethod
    def _unit(t, wts, prev):
        nrm = math.sqrt(float(np.sum(wts * t * t)))
        if not nrm > 0:
            raise OrbitSolveError("fold tangent is zero")
        t = t / nrm
        return -t if float(np.sum(wts * t * prev)) < 0 else t

    def transfer(self, v, mesh) -> np.ndarray:
        """A state or tangent ``v`` of this mesh carried to ``mesh`` (profile parts interpolated)."""
        N = self.N

        def ip(u):
            return interpolate_orbit(Orbit(self.base, self.mesh, self.d, u.reshape(self.Ld, -1), 1.0),
                                     mesh).ravel()
        return np.concatenate([ip(v[:N]), v[N:N + 3], ip(v[N + 3:2 * N + 3]), [v[-1]]])


def null_vector(fs: FoldSystem, orb: Orbit, prow) -> np.ndarray:
    """The null vector of ``G_x`` (profile and period) at a fold orbit, by inverse iteration."""
    p, _ = fs.pvec(orb.params[fs.names[0]], orb.params[fs.names[1]])
    _, Gx = fs.gx(orb.profile.ravel(), orb.period, p, -1)
    A = sps.vstack([Gx, sps.csc_matrix(np.concatenate([prow, [0.0]])[None, :])]).tocsc()
    lu = factorize(A, "collocation system at the fold")     # the collocation ordering
    v = np.random.default_rng(0).standard_normal(fs.N + 1)
    for _ in range(6):
        v = lu.solve(v)
        v /= np.linalg.norm(v)
    return v
