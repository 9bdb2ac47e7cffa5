"""Branch switching: the period-doubled branch at a period doubling, the other branch at a branch point.

At a period doubling of a cycle ``u`` of period ``P`` a Floquet multiplier is
``-1``; its eigenfunction ``v`` solves the variational equation with
``v(t + P) = -v(t)``.  On the doubled period ``[0, 2P]`` the orbit ``u``
traversed twice is a solution of the collocation problem, and ``(v, -v)`` is
a null vector of its Jacobian orthogonal to the doubled branch: the period-2
branch leaves in that direction (a pitchfork of the doubled problem, the two
halves of the pitchfork are one orbit shifted by ``P``).  At a branch point
(a nontrivial multiplier ``+1``) the other branch leaves along the periodic
eigenfunction of ``+1`` on the same period.

The start is a continuation step, not a simulation: the predictor is the
orbit at the special point plus ``eps`` times the unit switching direction
(weighted norm of :func:`~.collocation.profile_weights`, the parameter free),
the corrector the pseudo-arclength plane orthogonal to that direction through
the predictor.  The old branch lies in that plane only at distance ``eps``
(it is orthogonal to the direction), so Newton converges onto the new branch.
``eps`` is halved until two successive solutions move the parameter as a
branch leaving a pitchfork (by ``eps^2``) or a transcritical point (by
``eps``) does; from there the branch is followed with ``eps`` (the distance
along the switching direction, a good parameter next to the point) doubled
at each step, each orbit on its own mesh (:func:`_walk_out`), until the
orbits are clear of the old branch; pseudo-arclength steps take over.  Next
to the point the new orbits have a second multiplier close to +1 (the pair
is ill-conditioned): those points are honestly ``uncertain``.

The period-2 branch of a window of period doubling ends at the window's
other end, where the two halves of the orbit become equal again: the
parameter of the branch is even in the antiperiodic part ``a(s) = (u(s) -
u(s + 1/2)) / 2`` there, so the end is a turning point of the branch in the
parameter, located as a fold and reported as the period doubling it is
(:func:`~.switch_loop.collapse_end`), or, when a point's antiperiodic part is
below ``COLLAPSE_TOL`` of the largest, bracketed by the last two points
(:func:`~.switch_loop.collapsed`).  Steps that fall back onto the doubled
cycle in one go are refused (:class:`~.switch_loop.FallBack`).

References: Doedel, Keller & Kernevez, Int. J. Bifurcation Chaos 1 (1991)
745 (branch switching at period doubling and branch points); Engelborghs,
Luzyanina & Roose, ACM TOMS 28 (2002) 1 (DDE-BIFTOOL's ``p_topsol``).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .branch_data import SpecialPoint
from .branch_steps import Ctx, from_z, own_mesh, tangent, weights, zvec
from .collocation import (
    Orbit,
    OrbitSolveError,
    assemble,
    correct,
    eval_profile,
    interpolate_orbit,
    phase_row,
)

__all__ = ["antiperiodic_part", "doubled", "floquet_eigenfunction", "max_antiperiodic", "switch_start"]


def floquet_eigenfunction(ext, model, orb: Orbit, target: float) -> tuple[complex, np.ndarray]:
    """The Floquet multiplier of ``orb`` nearest ``target`` (-1 or +1) and its eigenfunction.

    The monodromy matrix is assembled as in :func:`~.floquet.multipliers`
    (the collocation Jacobian split into the history columns ``M0`` and the
    new points ``M1``); its eigenvector is the history segment, and the
    eigenfunction on one period is the solution of the linearised DDE from
    that history: ``y_new = -M1^{-1} M0 phi``.  For ``target = +1`` the
    trivial multiplier (eigenfunction ``u'``) is skipped: of the two
    eigenvalues nearest +1 the one whose eigenvector is the farther from the
    history of ``u'`` is taken.

    Returns
    -------
    mu : complex
    v : ndarray, shape (L * degree, n)
        The eigenfunction at the orbit's representation points (real, unit
        largest entry).
    """
    n, d, mesh = model.n, orb.degree, orb.mesh
    Ld = (len(mesh) - 1) * d
    p = np.array([orb.params[k] for k in model.param_names], float)
    a = assemble(ext, model, p, mesh, d, orb.profile, orb.period)
    new = a.pos >= 1
    M1 = sps.csc_matrix((a.vals[new], (a.rows[new], (a.pos[new] - 1) * n + a.comp[new])),
                        shape=(Ld * n, Ld * n))
    hmin = int(min(0, a.pos[~new].min())) if np.any(~new) else 0
    H = -hmin + 1
    hc = (a.pos[~new] - hmin) * n + a.comp[~new]
    M0 = sps.csc_matrix((a.vals[~new], (a.rows[~new], hc)), shape=(Ld * n, H * n)).toarray()
    try:
        X = -spla.splu(M1).solve(M0)
    except RuntimeError as e:
        raise OrbitSolveError(f"singular monodromy system ({e})") from None
    M = np.zeros((H * n, H * n))
    for h in range(H):
        q = hmin + h + Ld
        if q >= 1:
            M[h * n:(h + 1) * n] = X[(q - 1) * n:q * n]
        else:
            j = q - hmin
            M[h * n:(h + 1) * n, j * n:(j + 1) * n] = np.eye(n)
    mu, V = np.linalg.eig(M)
    order = np.argsort(np.abs(mu - target))
    k = int(order[0])
    if target > 0 and len(mu) > 1:
        # skip the trivial multiplier: its eigenvector is the history of u'
        pos = hmin + np.arange(H)
        du = eval_profile(mesh, d, orb.profile, pos / Ld, deriv=1).ravel()
        du /= np.linalg.norm(du)

        def along(j: int) -> float:
            w = V[:, j] / np.linalg.norm(V[:, j])
            return abs(np.vdot(du, w))
        k = min(order[:2], key=along)
    phi = V[:, k]
    phi = phi * np.exp(-1j * np.angle(phi[np.argmax(np.abs(phi))]))
    phi = phi.real
    y = np.empty((Ld, n))
    y[0] = phi[(-hmin) * n:(-hmin + 1) * n]            # position 0 is in the history
    y[1:] = (X @ phi).reshape(Ld, n)[:-1]
    return complex(mu[k]), y / np.max(np.abs(y))


def doubled(orb: Orbit) -> Orbit:
    """``orb`` traversed twice: period ``2P``, mesh of ``2L`` intervals (the same on both halves)."""
    mesh = np.concatenate([orb.mesh[:-1] / 2, 0.5 + orb.mesh / 2])
    return Orbit(dict(orb.params), mesh, orb.degree, np.vstack([orb.profile, orb.profile]), 2 * orb.period)


def antiperiodic_part(orb: Orbit) -> tuple[np.ndarray, np.ndarray]:
    """``(s, a(s))`` with ``a(s) = (u(s) - u(s + 1/2)) / 2`` on the orbit's samples, scaled by each
    state's range: zero for an orbit that is a cycle of half the period traversed twice."""
    s, u = orb.samples(8)
    rng = np.ptp(u, axis=0)
    rng = np.where(rng > 0, rng, 1.0)
    return s, 0.5 * (u - orb(s + 0.5)) / rng


def _unit(ctx: Ctx, orb: Orbit, v: np.ndarray, base_t: np.ndarray) -> np.ndarray:
    """The switching direction ``(v, 0, 0)``: phase condition met, orthogonal to the old branch's
    tangent ``base_t``, unit weighted norm."""
    n = ctx.m.n
    W = weights(orb, n)
    prow = phase_row(orb.mesh, orb.degree, orb.profile)
    du = eval_profile(orb.mesh, orb.degree, orb.profile, _rep_points(orb), deriv=1).ravel()
    t = np.concatenate([v.ravel(), [0.0, 0.0]])
    c = float(prow @ du)
    if abs(c) > 0:
        t[:-2] -= float(prow @ t[:-2]) / c * du       # no component along the phase shift
    t -= float(np.sum(W * t * base_t)) * base_t
    nrm = math.sqrt(float(np.sum(W * t * t)))
    if not nrm > 0:
        raise OrbitSolveError("the switching direction is the old branch's tangent")
    return t / nrm


def _rep_points(orb: Orbit) -> np.ndarray:
    d, mesh = orb.degree, orb.mesh
    return (mesh[:-1, None] + (np.arange(d) / d)[None, :] * np.diff(mesh)[:, None]).ravel()


def switch_start(ctx: Ctx, sp: SpecialPoint, amplitude: float = 0.02) -> tuple[Orbit, np.ndarray, dict]:
    """The first orbit of the branch that leaves the special point ``sp`` and the direction it leaves in.

    ``sp`` is a located (or bracketed) period doubling or branch point with
    its orbit; ``amplitude`` is ``eps`` relative to the largest peak-to-peak
    of the orbit, halved until the orbits at ``eps`` and ``eps/2`` move the
    parameter by ``eps^2`` (pitchfork) or ``eps`` (transcritical) (at most 16
    times).

    Returns
    -------
    orbit : Orbit
        On the new branch (period ``2P`` for a period doubling; the mesh of
        ``sp.orbit`` doubled, ``2L`` intervals).
    direction : ndarray
        The switching direction in ``z = (profile, period, parameter)``, to
        orient the first tangent.
    info : dict
        The start's description (``kind``, ``value``, ``multiplier``, ``eps``).
    """
    if sp.kind not in ("period_doubling", "branch_point"):
        raise ValueError(f"start: a special point of kind period_doubling or branch_point is needed, "
                         f"got {sp.kind!r}")
    if sp.orbit is None:
        raise ValueError("start: the special point has no orbit")
    m = ctx.m
    o = sp.orbit
    if ctx.vary not in o.params:
        raise ValueError(f"start: the special point's orbit has no parameter {ctx.vary!r}")
    pd = sp.kind == "period_doubling"
    base = doubled(o) if pd else o
    try:
        mu, v = floquet_eigenfunction(ctx.ext, m, o, -1.0 if pd else 1.0)
        if pd:
            v = np.vstack([v, -v])
        e = np.zeros(base.profile.size + 2)
        e[-1] = 1.0
        t_old = tangent(ctx, base, e)
        t2 = _unit(ctx, base, v, t_old)
    except OrbitSolveError as err:
        raise ValueError(f"start: no switching direction at the {sp.kind} {ctx.vary} = {sp.value:.10g} "
                         f"({err})") from None
    z0 = zvec(ctx, base)
    eps = eps0 = amplitude * max(float(np.max(np.ptp(base.profile, axis=0))), 1e-12)
    W = weights(base, m.n)
    v0 = float(sp.value)

    def solve(eps: float):
        """The orbit of the new branch in the plane at distance ``eps`` along ``t2``, or a reason."""
        zp = z0 + eps * t2
        try:
            new, _ = correct(ctx.ext, m, from_z(ctx, zp, base), ivary=ctx.iv, plane=(zp, t2), ref=base,
                             maxiter=15)
        except OrbitSolveError as err:
            return str(err)
        dz = zvec(ctx, new) - z0
        # on the new branch the step is along t2 (on the old one it would be along t_old)
        if not abs(float(np.sum(W * dz * t2))) > 2 * abs(float(np.sum(W * dz * t_old))):
            return "the corrector fell back onto the old branch"
        return new

    # eps from amplitude down by halves, until the orbits at eps and eps/2 move the parameter as a branch
    # leaving a pitchfork (by eps^2) or a transcritical branch point (by eps) does: a predictor that
    # changes the orbit's switching structure (a short stick phase of a stick-slip cycle) converges,
    # if at all, to orbits that do not scale so
    last, prev = "no attempt", None
    for _ in range(16):
        got = solve(eps)
        if isinstance(got, str):
            last, prev = got, None
        else:
            if prev is not None:
                d1, d2 = abs(float(prev.params[ctx.vary]) - v0), abs(float(got.params[ctx.vary]) - v0)
                if d2 <= 1e-14 * max(1.0, abs(v0)) or 1.5 <= d1 / d2 <= 6.0:
                    out, d, e = _walk_out(ctx, base, t2, prev, 2 * eps, eps0, pd)
                    info = {"kind": sp.kind, "value": v0, "multiplier": [float(mu.real), float(mu.imag)],
                            "eps": float(e), "from_period": float(o.period)}
                    return out, d, info
                last = (f"the parameter does not scale with eps ({d1:.2g} at {2 * eps:.2g}, {d2:.2g} at "
                        f"{eps:.2g})")
            prev = got
        eps *= 0.5
    raise ValueError(f"start: no orbit of the new branch found at the {sp.kind} {ctx.vary} = {v0:.10g} "
                     f"({last})")


def _walk_out(ctx: Ctx, base: Orbit, t2: np.ndarray, orb: Orbit, eps: float, eps_max: float,
              pd: bool) -> tuple[Orbit, np.ndarray, float]:
    """From the first orbit, at distance ``eps`` along ``t2`` from ``base``, the orbits at ``2 eps, 4 eps,
    ...`` each on its own mesh, until ``eps_max`` or (period doubling) an antiperiodic part of 5 %.

    The distance along the switching direction is a good parameter of the new branch next to the
    special point, where the branch's tangent is not (the two branches nearly coincide, and the
    multipliers of the new orbit are a nearly double +1): the walk leaves that neighbourhood before
    the pseudo-arclength steps start.  Each orbit is corrected with the parameter free in the plane
    ``<W (z - z_base), t2> = eps``, ``z_base`` and ``t2`` interpolated onto its mesh; the predictor is
    the secant.  Returns the last orbit reached, the secant direction there, and its ``eps``.
    """
    m, n = ctx.m, ctx.m.n
    N0 = base.profile.size
    z0 = zvec(ctx, base)

    def on(o: Orbit, vec: np.ndarray) -> np.ndarray:
        tp = Orbit(base.params, base.mesh, base.degree, vec[:N0].reshape(-1, n), 1.0)
        return np.concatenate([interpolate_orbit(tp, o.mesh).ravel(), vec[N0:]])

    def unit(o: Orbit, v: np.ndarray) -> np.ndarray:
        return v / math.sqrt(float(np.sum(weights(o, n) * v * v)))

    def done(o: Orbit, e: float) -> bool:
        return e >= eps_max or (pd and max_antiperiodic(o) >= 0.05)

    cur, e, last = orb, eps, None
    d = t2
    for _ in range(16):
        try:
            cur = own_mesh(ctx, cur, direction=unit(cur, on(cur, t2)))[0]
        except OrbitSolveError:
            break
        if last is not None:
            zl = np.concatenate([interpolate_orbit(last[0], cur.mesh).ravel(), zvec(ctx, last[0])[-2:]])
            d = unit(cur, zvec(ctx, cur) - zl)
        else:
            d = unit(cur, on(cur, t2))
        if done(cur, e):
            break
        tc = unit(cur, on(cur, t2))
        e2 = 2 * e
        zc = zvec(ctx, cur)
        step = float(np.sum(weights(cur, n) * d * tc))
        zp = zc + (e2 - e) / step * d if step > 0.1 else zc + (e2 - e) * tc
        try:
            new, _ = correct(ctx.ext, m, from_z(ctx, zp, cur), ivary=ctx.iv,
                             plane=(on(cur, z0) + e2 * tc, tc), ref=cur, maxiter=15)
        except OrbitSolveError:
            break
        last, cur, e = (cur, e), new, e2
    return cur, d, e


def max_antiperiodic(orb: Orbit) -> float:
    """The largest entry of :func:`antiperiodic_part` (0 on a doubled cycle)."""
    return float(np.max(np.abs(antiperiodic_part(orb)[1])))

