"""The extended system of a fold of cycles in two parameters, and Newton on it.

Unknowns ``x = (profile, period)``, the two parameters ``(p1, p2)`` and a null
vector ``q`` of ``G_x``, where ``G = (collocation, phase)``:

    G(x, p) = 0,   G_x(x, p) q = 0,   <q_ref, q> = 1,

plus one closing row: the pseudo-arclength plane in ``(x, p1, p2)`` or one
parameter held fixed (the standard extended system for folds, as in
DDE-BIFTOOL's ``POfold``).  ``G``, ``G_x`` and ``G_p`` are exact (C kernels).
The second-derivative blocks ``d(G_x q)/dx`` and ``d(G_x q)/dp`` are central
differences of the exact Jacobian along ``q`` and along each parameter (two
and four extra assemblies); the residual is exact, so the fold is located to
the Newton tolerance and only Newton's rate depends on the difference step.
The system is regular at a nondegenerate fold and singular at a generalised
Hopf point (the fold's amplitude vanishes there), where a curve must stop.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ...build.extension import extension_for_model
from .collocation import (
    Orbit,
    OrbitSolveError,
    assemble,
    interpolate_orbit,
    profile_weights,
    sparse_newton_step,
    unit_tangent,
)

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

    def system(self, z, prow, qref, yref):
        """Residual and Jacobian of the extended system (without the closing row)."""
        N = self.N
        y, P, p1, p2, qy, qP = self.split(z)
        p, _ = self.pvec(p1, p2)
        a1, Gx = self.gx(y, P, p, self.i1)
        a2 = assemble(self.ext, self.m, p, self.mesh, self.d, y.reshape(self.Ld, -1), P, self.i2, False)
        q = np.concatenate([qy, [qP]])
        Gxq = Gx @ q
        # second-derivative blocks by central differences of the exact Jacobian
        qs = math.sqrt(float(np.sum(self.W * qy * qy)) + qP * qP)
        eps = 1e-6 / max(qs, 1e-300)
        _, Gp = self.gx(y + eps * qy, P + eps * qP, p, -1)
        _, Gm = self.gx(y - eps * qy, P - eps * qP, p, -1)
        K = (Gp - Gm) / (2 * eps)
        cols = []
        for i in (self.i1, self.i2):
            h = 1e-6 * max(1.0, abs(p[i]))
            pp, pm = p.copy(), p.copy()
            pp[i] += h
            pm[i] -= h
            cols.append(((self.gx(y, P, pp, -1)[1] @ q) - (self.gx(y, P, pm, -1)[1] @ q)) / (2 * h))
        ph = float(prow @ (y - yref))
        res = np.concatenate([a1.res, [ph], Gxq, [float(prow @ qy)],
                              [float(qref @ np.concatenate([qy, [qP]])) - 1.0]])
        Z = sps.csc_matrix((N, N + 1))
        prow_x = sps.csc_matrix(np.concatenate([prow, [0.0]])[None, :])
        top = sps.hstack([Gx, sps.csc_matrix(a1.dpar.reshape(-1, 1)), sps.csc_matrix(a2.dpar.reshape(-1, 1)),
                          Z])
        r_ph = sps.hstack([prow_x, sps.csc_matrix((1, 2)), sps.csc_matrix((1, N + 1))])
        mid = sps.hstack([K, sps.csc_matrix(cols[0].reshape(-1, 1)), sps.csc_matrix(cols[1].reshape(-1, 1)),
                          Gx])
        r_qph = sps.hstack([sps.csc_matrix((1, N + 1)), sps.csc_matrix((1, 2)), prow_x])
        r_norm = sps.hstack([sps.csc_matrix((1, N + 3)), sps.csc_matrix(qref[None, :])])
        A = sps.vstack([top, r_ph, mid, r_qph, r_norm]).tocsc()
        return res, A

    def weights(self):
        return np.concatenate([self.W, [1.0, 1.0, 1.0], np.zeros(self.N + 1)])

    def correct(self, z0, plane, prow, qref, yref, tol=1e-10, maxiter=10):
        """Newton from ``z0`` closed by the plane ``<W (z - zp), t> = 0`` (``plane = (zp, t)``).

        With ``t`` a unit vector on one parameter this holds that parameter
        fixed.  Raises :class:`OrbitSolveError` when Newton fails.
        """
        z = z0.copy()
        zp, t = plane
        w = self.weights() * t
        last = math.inf
        N = self.N
        for it in range(1, maxiter + 1):
            res, A = self.system(z, prow, qref, yref)
            A = sps.vstack([A, sps.csc_matrix(w[None, :])]).tocsc()
            rhs = -np.concatenate([res, [float(w @ (z - zp))]])
            dz = sparse_newton_step(A, rhs, "fold system", "fold Newton step")
            z += dz
            if not (z[N] > 0 and math.isfinite(z[N])):
                raise OrbitSolveError(f"fold Newton: the period left the positive numbers (P = {z[N]:g})")
            step = (math.sqrt(float(np.sum(self.W * dz[:N] ** 2))) + abs(dz[N]) + abs(dz[N + 1])
                    + abs(dz[N + 2]))
            if step < tol:
                return z, it
            if it > 3 and step > 2 * last:
                raise OrbitSolveError(f"fold Newton diverges (step {step:.3g} after {it} iterations)")
            last = step
        raise OrbitSolveError(f"fold Newton did not converge in {maxiter} iterations (last step {last:.3g})")

    def tangent(self, z, prow, qref, yref, prev):
        """Unit tangent (weighted norm) of the fold curve at ``z``, oriented along ``prev``."""
        _, A = self.system(z, prow, qref, yref)
        w = self.weights()
        A = sps.vstack([A, sps.csc_matrix((w * prev)[None, :])]).tocsc()
        return unit_tangent(A, w, prev, "fold tangent")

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
    try:
        lu = spla.splu(A)
    except RuntimeError as e:
        raise OrbitSolveError(f"singular collocation system at the fold ({e})") from None
    v = np.random.default_rng(0).standard_normal(fs.N + 1)
    for _ in range(6):
        v = lu.solve(v)
        v /= np.linalg.norm(v)
    return v
