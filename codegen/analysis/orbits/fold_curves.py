"""Two-parameter curves of folds of cycles, by continuation of the extended system.

Unknowns ``x = (profile, period)``, the two parameters ``(p1, p2)`` and a null
vector ``q`` of ``G_x``, where ``G = (collocation, phase)``:

    G(x, p) = 0,   G_x(x, p) q = 0,   <q_ref, q> = 1,

plus the pseudo-arclength plane in ``(x, p1, p2)`` (the standard extended
system for folds, as in DDE-BIFTOOL's ``POfold``).  ``G``, ``G_x`` and
``G_p`` are exact (C kernels).  The second-derivative blocks ``d(G_x q)/dx``
and ``d(G_x q)/dp`` are central differences of the exact Jacobian along
``q`` and along each parameter (two and four extra assemblies); the residual
is exact, so the fold is located to the Newton tolerance and only Newton's
rate depends on the difference step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ...build.extension import extension_for_model
from ...models import as_model as _as_model
from .collocation import (
    Orbit,
    OrbitSolveError,
    adapt_mesh,
    assemble,
    interpolate_orbit,
    phase_row,
    profile_weights,
    sparse_newton_step,
)
from .special import switching_times

__all__ = ["FoldCurve", "fold_curve"]


@dataclass
class FoldCurve:
    """A curve of folds of cycles in the plane ``(x_name, y_name)``."""

    x_name: str
    y_name: str
    x: np.ndarray
    y: np.ndarray
    period: np.ndarray
    peak_to_peak: np.ndarray        # of the first state
    ends: list[str] = field(default_factory=list)
    orbits: list = field(default_factory=list, repr=False)

    def to_json(self) -> dict:
        return {"x": [float(v) for v in self.x], "y": [float(v) for v in self.y],
                "period": [float(v) for v in self.period],
                "peak_to_peak": [float(v) for v in self.peak_to_peak], "ends": self.ends}


class _FoldSystem:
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

    def gx(self, y, P, p, iv):
        a = assemble(self.ext, self.m, p, self.mesh, self.d, y.reshape(self.Ld, -1), P, iv)
        J = a.periodic_matrix(self.Ld, self.m.n)
        return a, sps.hstack([J, sps.csc_matrix(a.dP.reshape(-1, 1))]).tocsc()

    def system(self, z, prow, qref, yref):
        """Residual and Jacobian of the extended system (without the arclength row)."""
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
        zc = sps.csc_matrix((N, 1))
        prow_x = sps.csc_matrix(np.concatenate([prow, [0.0]])[None, :])
        top = sps.hstack([Gx, sps.csc_matrix(a1.dpar.reshape(-1, 1)), sps.csc_matrix(a2.dpar.reshape(-1, 1)),
                          Z])
        r_ph = sps.hstack([prow_x, sps.csc_matrix((1, 2)), sps.csc_matrix((1, N + 1))])
        mid = sps.hstack([K, sps.csc_matrix(cols[0].reshape(-1, 1)), sps.csc_matrix(cols[1].reshape(-1, 1)),
                          Gx])
        r_qph = sps.hstack([sps.csc_matrix((1, N + 1)), sps.csc_matrix((1, 2)), prow_x])
        r_norm = sps.hstack([sps.csc_matrix((1, N + 3)), sps.csc_matrix(qref[None, :])])
        del zc
        A = sps.vstack([top, r_ph, mid, r_qph, r_norm]).tocsc()
        return res, A

    def weights(self):
        return np.concatenate([self.W, [1.0, 1.0, 1.0], np.zeros(self.N + 1)])

    def correct(self, z0, plane, prow, qref, yref, tol=1e-10, maxiter=10):
        z = z0.copy()
        zp, t = plane
        w = self.weights() * t
        last = math.inf
        for it in range(1, maxiter + 1):
            res, A = self.system(z, prow, qref, yref)
            A = sps.vstack([A, sps.csc_matrix(w[None, :])]).tocsc()
            rhs = -np.concatenate([res, [float(w @ (z - zp))]])
            dz = sparse_newton_step(A, rhs, "fold system", "fold Newton step")
            z += dz
            N = self.N
            step = (math.sqrt(float(np.sum(self.W * dz[:N] ** 2))) + abs(dz[N]) + abs(dz[N + 1])
                    + abs(dz[N + 2]))
            if step < tol:
                return z, it
            if it > 3 and step > 2 * last:
                raise OrbitSolveError("fold Newton diverges")
            last = step
        raise OrbitSolveError(f"fold Newton did not converge in {maxiter} iterations")

    def tangent(self, z, prow, qref, yref, prev):
        _, A = self.system(z, prow, qref, yref)
        w = self.weights()
        A = sps.vstack([A, sps.csc_matrix((w * prev)[None, :])]).tocsc()
        rhs = np.zeros(A.shape[0])
        rhs[-1] = 1.0
        t = spla.splu(A).solve(rhs)
        t /= math.sqrt(float(np.sum(w * t * t)))
        if float(np.sum(w * t * prev)) < 0:
            t = -t
        return t


def _null_vector(fs: _FoldSystem, orb: Orbit, prow) -> np.ndarray:
    p, _ = fs.pvec(orb.params[fs.names[0]], orb.params[fs.names[1]])
    _, Gx = fs.gx(orb.profile.ravel(), orb.period, p, -1)
    N = fs.N
    A = sps.vstack([Gx, sps.csc_matrix(np.concatenate([prow, [0.0]])[None, :])]).tocsc()
    # smallest singular direction of the (N+1)x(N+1) matrix by inverse iteration
    lu = spla.splu(A)
    v = np.random.default_rng(0).standard_normal(N + 1)
    for _ in range(6):
        v = lu.solve(v)
        v /= np.linalg.norm(v)
    return v


def fold_curve(model, fold_orbit: Orbit, x: tuple, y: tuple, *, direction: int = 0, step: float = 0.02,
               max_step: float = 0.1, max_points: int = 200, adapt_every: int = 5,
               params: Mapping[str, float] | None = None) -> FoldCurve:
    """Continue a fold of cycles in two parameters from a located fold (``SpecialPoint.orbit``).

    Parameters
    ----------
    model : str or DDEModel
    fold_orbit : Orbit
        The orbit at a located fold (e.g. ``branch.folds()[0].orbit``).
    x, y : (name, lo, hi)
        The two parameters and the box; the curve ends where it leaves the
        box, where its amplitude vanishes (a generalised Hopf point) or when
        the corrector fails at the smallest step.
    direction : int
        +1 or -1: one way from the start (the sign of the first step in
        ``y``); 0: both ways, joined into one curve.

    Returns
    -------
    FoldCurve
    """
    m = _as_model(model)
    for ax in (x, y):
        if len(ax) != 3 or ax[0] not in m.param_names:
            raise ValueError(f"x and y must be (parameter, lo, hi) with a parameter of {m.name}, got {ax!r}")
        if not float(ax[1]) < float(ax[2]):
            raise ValueError(f"{ax[0]}: need lo < hi, got {ax[1:]}")
    if direction not in (-1, 0, 1):
        raise ValueError(f"direction must be -1, 0 or +1, got {direction!r}")
    if direction == 0:
        a = fold_curve(m, fold_orbit, x, y, direction=-1, step=step, max_step=max_step,
                       max_points=max_points, adapt_every=adapt_every)
        b = fold_curve(m, fold_orbit, x, y, direction=1, step=step, max_step=max_step,
                       max_points=max_points, adapt_every=adapt_every)
        return FoldCurve(a.x_name, a.y_name, np.concatenate([a.x[::-1], b.x[1:]]),
                         np.concatenate([a.y[::-1], b.y[1:]]), np.concatenate([a.period[::-1], b.period[1:]]),
                         np.concatenate([a.peak_to_peak[::-1], b.peak_to_peak[1:]]), a.ends[::-1] + b.ends,
                         a.orbits[::-1] + b.orbits[1:])
    names = (x[0], y[0])
    box = ((float(x[1]), float(x[2])), (float(y[1]), float(y[2])))
    orb = fold_orbit
    fs = _FoldSystem(m, names, orb.mesh, orb.degree, orb.params)
    prow = phase_row(orb.mesh, orb.degree, orb.profile)
    q = _null_vector(fs, orb, prow)
    qref = q.copy()
    z = np.concatenate([orb.profile.ravel(), [orb.period, orb.params[names[0]], orb.params[names[1]]], q])
    yref = orb.profile.ravel().copy()
    fix = np.zeros_like(z)
    fix[fs.N + 2] = 1.0                      # first correction at the fold's own y
    z, _ = fs.correct(z, (z.copy(), fix), prow, qref, yref)
    prev = np.zeros_like(z)
    prev[fs.N + 2] = direction
    t = fs.tangent(z, prow, qref, yref, prev)
    xs, ys, pers, ptps, orbs = [], [], [], [], []
    ends: list[str] = []
    h = step
    amp0 = None

    def record(z):
        yy, P, p1, p2, _, _ = fs.split(z)
        o = Orbit(dict(fs.base, **{names[0]: float(p1), names[1]: float(p2)}), fs.mesh, fs.d,
                  yy.reshape(fs.Ld, -1).copy(), float(P))
        _, u = o.samples(8)
        xs.append(float(p1))
        ys.append(float(p2))
        pers.append(float(P))
        ptps.append(float(np.ptp(u[:, 0])))
        orbs.append(o)
    record(z)
    amp0 = ptps[0]
    steps = 0
    while len(xs) < max_points:
        try:
            zn, its = fs.correct(z + h * t, (z + h * t, t), prow, qref, yref, maxiter=8)
            tn = fs.tangent(zn, prow, qref, yref, t)
        except (OrbitSolveError, RuntimeError) as e:
            h *= 0.5
            if h < 1e-6:
                if ptps[-1] < 0.05 * max(ptps):
                    ends.append("amplitude vanishing: at a generalised Hopf point (the extended system "
                                "is singular there)")
                else:
                    ends.append(f"corrector failed at the minimum step ({e})")
                break
            continue
        z, t = zn, tn
        record(z)
        steps += 1
        p1, p2 = xs[-1], ys[-1]
        if not (box[0][0] <= p1 <= box[0][1] and box[1][0] <= p2 <= box[1][1]):
            ends.append("left the box")
            break
        if ptps[-1] < 1e-3 * max(amp0, max(ptps)):
            ends.append("amplitude vanished: a generalised Hopf point")
            break
        # the new reference orbit for the phase condition and the null vector
        prow = phase_row(fs.mesh, fs.d, z[:fs.N].reshape(fs.Ld, -1))
        yref = z[:fs.N].copy()
        qref = z[fs.N + 3:].copy()
        qref /= float(qref @ qref)
        if adapt_every and steps % adapt_every == 0:
            o = orbs[-1]
            new_mesh = adapt_mesh(o, snap=switching_times(m, o))
            nfs = _FoldSystem(m, names, new_mesh, fs.d, fs.base)
            def ip(v, o=o, fs=fs, new_mesh=new_mesh):
                return interpolate_orbit(Orbit(o.params, fs.mesh, fs.d, v.reshape(fs.Ld, -1), 1.0),
                                         new_mesh).ravel()
            zz = np.concatenate([ip(z[:fs.N]), z[fs.N:fs.N + 3], ip(z[fs.N + 3:2 * fs.N + 3]), [z[-1]]])
            tt = np.concatenate([ip(t[:fs.N]), t[fs.N:fs.N + 3], ip(t[fs.N + 3:2 * fs.N + 3]), [t[-1]]])
            try:
                prow2 = phase_row(new_mesh, fs.d, zz[:nfs.N].reshape(nfs.Ld, -1))
                qref2 = zz[nfs.N + 3:].copy()
                qref2 /= float(qref2 @ qref2)
                zz, _ = nfs.correct(zz, (zz, tt), prow2, qref2, zz[:nfs.N].copy())
                tt = nfs.tangent(zz, prow2, qref2, zz[:nfs.N].copy(), tt)
                fs, z, t, prow, qref, yref = nfs, zz, tt, prow2, qref2, zz[:nfs.N].copy()
            except (OrbitSolveError, RuntimeError):
                pass
        h = min(max_step, h * (1.4 if its <= 3 else (1.0 if its <= 5 else 0.7)))
    else:
        ends.append(f"reached max_points = {max_points}")
    return FoldCurve(names[0], names[1], np.array(xs), np.array(ys), np.array(pers), np.array(ptps), ends,
                     orbs)
