"""The pieces of one continuation step: tangent, own-mesh correction, the point's verdict, step bounds.

Every reported orbit is corrected on a mesh adapted to *itself*: the mesh is
adapted (equidistribution of ``|u^(d+1)|^(1/(d+1))``, the switching times
snapped, :func:`~.collocation.adapt_mesh`) and the orbit corrected at the same
parameter, repeatedly, until the trivial multiplier is within ``trivial_tol``
of 1 or stops improving (:func:`own_mesh`).  Multipliers computed on a mesh
adapted to another orbit are never reported: a kink between mesh points drops
the local order to one and moves the multipliers by far more than the
collocation error elsewhere.

Step bounds by the orbit's structure (:func:`structure_change`): the largest
change of the leading nontrivial multipliers and whether a switching
function started or stopped changing sign (grazing).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ...build.extension import extension_for_model
from .branch_data import BranchPoint
from .collocation import (
    Orbit,
    OrbitSolveError,
    adapt_mesh,
    assemble,
    bordered,
    correct,
    interpolate_orbit,
    phase_row,
    profile_weights,
    unit_tangent,
)
from .floquet import multipliers, split_multipliers
from .linsolve import refined_solve
from .special import switching_functions, switching_times

__all__ = ["Ctx", "TRIVIAL_TOL", "evaluate", "measures", "own_mesh", "structure_change", "tangent"]

#: the trivial multiplier must be within this of 1 for a stable/unstable verdict
TRIVIAL_TOL = 1e-6


class Ctx:
    """What a continuation needs about the model: extension, parameter indices, switching functions."""

    def __init__(self, model, vary: str, intervals: int | None = None, trivial_tol: float = TRIVIAL_TOL):
        self.m = model
        self.ext = extension_for_model(model)
        self.names = model.param_names
        self.iv = self.names.index(vary)
        self.vary = vary
        self.switch = switching_functions(model)
        self.intervals = intervals
        self.trivial_tol = trivial_tol

    def pvec(self, params: Mapping[str, float]) -> np.ndarray:
        return np.array([params[k] for k in self.names], float)


def measures(m, orb: Orbit) -> tuple[dict, dict, dict]:
    """Peak-to-peak, minimum and maximum of every state along ``orb``."""
    _, u = orb.samples(8)
    lo, hi = u.min(axis=0), u.max(axis=0)
    return ({s: float(hi[i] - lo[i]) for i, s in enumerate(m.states)},
            {s: float(lo[i]) for i, s in enumerate(m.states)},
            {s: float(hi[i]) for i, s in enumerate(m.states)})


def verdict(mu: np.ndarray, tol: float) -> tuple[bool | None, int, float, np.ndarray]:
    """(stable or None, number outside the unit circle, trivial error, nontrivial multipliers)."""
    triv, rest = split_multipliers(mu)
    err = float(abs(triv - 1.0))
    eps = max(tol, 10 * err)
    nun = int(np.sum(np.abs(rest) > 1 + eps))
    if not err <= tol:
        return None, nun, err, rest
    return nun == 0, nun, err, rest


def own_mesh(ctx: Ctx, orb: Orbit, rounds: int = 4, direction: np.ndarray | None = None,
             info: dict | None = None, chord: bool = False) -> tuple[Orbit, np.ndarray]:
    """``orb`` corrected on a mesh adapted to itself (switching times snapped) and its multipliers.

    Adapt and correct at the same parameter until the trivial multiplier is
    within ``ctx.trivial_tol / 100`` of 1 (each round also moves the snapped
    mesh points onto the corrected orbit's kinks), at most ``rounds`` times;
    the round with the smallest trivial error is returned (the verdict needs
    ``ctx.trivial_tol``).  Once that error meets ``ctx.trivial_tol``, a round
    that does not at least halve it ends the rounds: the mesh is then adapted
    to the orbit's kinks and the error has reached its floor on this number
    of intervals (measured on the P0 branch at ``Kc = 0.1``: 1.4e-8, 2.9e-8,
    9.2e-9 in rounds 2-4).  ``info``: a dict that receives the LU of the
    returned round's correction (``correct(out=...)``, for :func:`tangent`).
    ``chord``: the corrections at the fixed parameter with eager chord steps
    (``correct(eager_chord=True)``: one factorisation instead of two per
    round); not next to a period doubling of a doubled branch, where an old LU
    lets Newton at the fixed parameter fall onto the cycle of half the period
    (measured: the period-2 branch of ``tests/test_stick_slip.py`` then ended
    at 18 of its 69 points).

    With ``direction`` (a unit vector in ``z = (profile, period, parameter)``
    on ``orb``'s mesh) each correction is made with the parameter free in the
    plane through the interpolated orbit orthogonal to the interpolated
    ``direction``, instead of at the fixed parameter: next to a branch point
    Newton at a fixed parameter can fall onto the other branch (the period-2
    orbit next to a period doubling onto the doubled cycle).
    """
    L = ctx.intervals or orb.intervals
    # the incoming mesh never counts: the trivial multiplier can be 1 to 1e-11 on a mesh whose points
    # miss a short stick phase while the other multipliers are wrong by O(1) (measured just below
    # grazing, P0, Kc = 0): at least one adaptation to the orbit itself
    best = None
    pending = None          # a first round's orbit whose multipliers were skipped
    cur = orb
    for k in range(rounds):
        # aim well below the verdict's tolerance: near a period doubling a trivial error just under
        # it can leave a nontrivial multiplier 1e-4 off (measured at 60 intervals, P0, Kc = 0)
        if best is not None and best[0] <= 1e-2 * ctx.trivial_tol:
            break
        snap = switching_times(ctx.m, cur, ctx.switch)
        nm = adapt_mesh(cur, L, snap=snap)
        guess = Orbit(dict(cur.params), nm, cur.degree, interpolate_orbit(cur, nm), cur.period)
        out: dict = {}
        try:
            if direction is None:
                cur, _ = correct(ctx.ext, ctx.m, guess, maxiter=15, eager_chord=chord, out=out)
            else:
                n, N = ctx.m.n, cur.profile.size
                tp = Orbit(cur.params, cur.mesh, cur.degree, direction[:N].reshape(-1, n), 1.0)
                direction = np.concatenate([interpolate_orbit(tp, nm).ravel(), direction[N:]])
                direction /= np.sqrt(np.sum(weights(guess, n) * direction ** 2))
                zg = zvec(ctx, guess)
                cur, _ = correct(ctx.ext, ctx.m, guess, ivary=ctx.iv, plane=(zg, direction), maxiter=15)
        except OrbitSolveError:
            break
        if k == 0 and len(snap) and rounds > 1:
            # an orbit with kinks: the first mesh snaps them where the incoming orbit, on a mesh that
            # does not resolve them, has them; they move with the correction and a second round
            # follows (its trivial error 1e-7..1e-4 on the P0 branch at Kc = 0.1, measured): no
            # multipliers for this round unless it stays the only one
            pending = (cur, out)
            continue
        pending = None
        mu = multipliers(ctx.ext, ctx.m, cur)
        err = abs(split_multipliers(mu)[0] - 1.0)
        if best is not None and best[0] <= ctx.trivial_tol and not err < 0.5 * best[0]:
            if err < best[0]:
                best = (err, cur, mu, out)
            break
        if best is None or err < best[0]:
            best = (err, cur, mu, out)
        elif err > 10 * best[0]:
            break
    if best is None and pending is not None:
        mu = multipliers(ctx.ext, ctx.m, pending[0])
        best = (abs(split_multipliers(mu)[0] - 1.0), pending[0], mu, pending[1])
    if best is None:
        raise OrbitSolveError("no orbit on its own mesh")
    if info is not None:
        info.clear()
        info.update(best[3])
    return best[1], best[2]


def evaluate(ctx: Ctx, orb: Orbit, remesh: bool = True, direction: np.ndarray | None = None,
             info: dict | None = None, chord: bool = False) -> tuple[BranchPoint, int, np.ndarray]:
    """The branch point of ``orb`` (on its own mesh when ``remesh``, corrected in the plane orthogonal
    to ``direction`` when given, see :func:`own_mesh`, which fills ``info`` and takes ``chord``), its
    unstable count and multipliers."""
    if remesh:
        orb, mu = own_mesh(ctx, orb, direction=direction, info=info, chord=chord)
    else:
        mu = multipliers(ctx.ext, ctx.m, orb)
    stable, nun, err, rest = verdict(mu, ctx.trivial_tol)
    ptp, lo, hi = measures(ctx.m, orb)
    return (BranchPoint(float(orb.params[ctx.vary]), float(orb.period), ptp, lo, hi, stable, mu, err, orb),
            nun, rest)


def zvec(ctx: Ctx, orb: Orbit) -> np.ndarray:
    return np.concatenate([orb.profile.ravel(), [orb.period, orb.params[ctx.vary]]])


def from_z(ctx: Ctx, z: np.ndarray, like: Orbit) -> Orbit:
    n = ctx.m.n
    N = len(z) - 2
    vals = dict(like.params)
    vals[ctx.vary] = float(z[-1])
    return Orbit(vals, like.mesh, like.degree, z[:N].reshape(N // n, n).copy(), float(z[N]))


def weights(orb: Orbit, n: int) -> np.ndarray:
    return np.concatenate([profile_weights(orb.mesh, orb.degree, n), [1.0, 1.0]])


def tangent(ctx: Ctx, orb: Orbit, prev: np.ndarray, lu_info: dict | None = None) -> np.ndarray:
    """Unit tangent (weighted norm) of the branch at ``orb``, oriented along ``prev``.

    ``lu_info``: the ``out`` of the :func:`~.collocation.correct` that gave
    ``orb`` (its last LU): the tangent then costs solves with that LU
    (:func:`~.linsolve.refined_solve`, to the backward error of a direct
    solve) instead of a factorisation.  From a pseudo-arclength corrector
    with the plane of ``prev`` the matrix is the tangent system's but for the
    phase row; from a correction at a fixed parameter it is the system
    without the parameter column, and the tangent is ``(-A0^-1 dpar, 1)``
    normalised (bordering; a singular ``A0``, i.e. a fold, falls back to the
    factorisation of the whole system).
    """
    m, d, mesh = ctx.m, orb.degree, orb.mesh
    n = m.n
    Ld = (len(mesh) - 1) * d
    N = Ld * n
    a = assemble(ctx.ext, m, ctx.pvec(orb.params), mesh, d, orb.profile, orb.period, ctx.iv)
    prow = phase_row(mesh, d, orb.profile)
    W = weights(orb, n)
    A = bordered(a, Ld, n, [a.dP, a.dpar], [np.concatenate([prow, [0.0, 0.0]]), W * prev])
    if lu_info is not None and lu_info.get("plane") and lu_info["prow"].size == N and \
            np.array_equal(lu_info["last_row"], W * prev):
        delta = np.concatenate([prow - lu_info["prow"], [0.0, 0.0]])
        return unit_tangent(A, W, prev, "tangent", solve=lambda b: refined_solve(
            lu_info["lu"], A, b, "tangent system", row=N, delta=delta))
    if lu_info is not None and lu_info.get("plane") is False and lu_info["prow"].size == N:
        A0 = bordered(a, Ld, n, [a.dP], [np.concatenate([prow, [0.0]])])
        # no fallback to a factorisation of A0 (singular at a fold): then that of the whole system
        x0 = refined_solve(lu_info["lu"], A0, np.concatenate([a.dpar, [0.0]]), "tangent system", row=N,
                           delta=np.concatenate([prow - lu_info["prow"], [0.0]]), fallback=False)
        if x0 is not None:
            t = np.concatenate([-x0, [1.0]])
            r = W * prev
            nrm = float(np.sqrt(np.sum(W * t * t)))
            # (r @ t) / |t| is the cosine to prev (the full system is singular when it is 0)
            if np.all(np.isfinite(t)) and abs(float(r @ t)) > 1e-8 * nrm * float(np.sqrt(r @ prev)):
                t /= nrm
                return -t if float(r @ t) < 0 else t
    return unit_tangent(A, W, prev, "tangent")


def carry_tangent(ctx: Ctx, old: Orbit, t: np.ndarray, new: Orbit, lu_info: dict | None = None) -> np.ndarray:
    """The tangent ``t`` of ``old`` carried to ``new``'s mesh and recomputed there (with the LU of the
    correction that gave ``new`` when ``lu_info``, see :func:`tangent`)."""
    n = ctx.m.n
    N = old.profile.size
    tp = Orbit(old.params, old.mesh, old.degree, t[:N].reshape(-1, n), 1.0)
    ty = interpolate_orbit(tp, new.mesh).ravel()
    return tangent(ctx, new, np.concatenate([ty, t[N:]]), lu_info)


def switch_values(ctx: Ctx, orb: Orbit) -> list[tuple[float, float]]:
    """(min, max) of each switching function along the orbit (current and delayed states).

    The extremes of 16 samples per mesh interval are refined by bounded Brent
    between the neighbouring samples: the grazing indicator is then a smooth
    function of the orbit, not of its mesh.
    """
    if not ctx.switch:
        return []
    from scipy.optimize import minimize_scalar
    p = ctx.pvec(orb.params)
    taus = [orb.params[k] for k in ctx.m.delays]

    def states(s: np.ndarray):
        ud = np.stack([orb(s - tau / orb.period) for tau in taus], axis=1) if taus else \
            np.zeros((len(s), 0, ctx.m.n))
        return orb(s), ud
    s, _ = orb.samples(16)
    u, ud = states(s)
    out = []
    for _, fn in ctx.switch:
        g = np.asarray(fn(u, ud, p), float)
        ext = []
        for sgn in (1.0, -1.0):
            i = int(np.argmin(sgn * g))
            a, b = s[i - 1] if i > 0 else s[-1] - 1.0, s[i + 1] if i + 1 < len(s) else 1.0 + s[0]

            def f(x, fn=fn, sgn=sgn):
                uu, dd = states(np.array([x]))
                return sgn * float(fn(uu, dd, p)[0])
            r = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 1e-12})
            ext.append(min(sgn * g[i], float(r.fun)) * sgn)
        out.append((ext[0], ext[1]))
    return out


def graze_sign(vals: list[tuple[float, float]]) -> list[int]:
    """+1: the switching function keeps one sign along the orbit; -1: it changes sign."""
    return [1 if lo * hi > 0 else -1 for lo, hi in vals]


def structure_change(rest_a: np.ndarray, rest_b: np.ndarray, k: int = 3) -> float:
    """Largest change of the ``k`` leading nontrivial multipliers between two points (paired greedily)."""
    a = sorted(map(complex, rest_a), key=lambda z: -abs(z))[:k]
    b = list(sorted(map(complex, rest_b), key=lambda z: -abs(z))[:k])
    a += [0j] * (k - len(a))
    b += [0j] * (k - len(b))
    worst = 0.0
    for z in a:
        j = int(np.argmin([abs(z - w) for w in b]))
        worst = max(worst, abs(z - b[j]))
        b.pop(j)
    return worst


def natural_step(ctx: Ctx, orb: Orbit, t: np.ndarray, dv: float, sgn: float):
    """Newton at the fixed parameter ``value + sgn |dv|`` (``sgn``: the direction of travel).

    Returns ``(orbit, tangent)`` or None; the orbit is on ``orb``'s mesh.
    """
    N = orb.profile.size
    dv = sgn * abs(dv)
    g = from_z(ctx, zvec(ctx, orb) + (dv / t[-1]) * t, orb) if abs(t[-1]) > 1e-3 else \
        Orbit(dict(orb.params), orb.mesh, orb.degree, orb.profile.copy(), orb.period)
    g.params[ctx.vary] = float(orb.params[ctx.vary] + dv)
    for guess in (g, Orbit(dict(orb.params, **{ctx.vary: g.params[ctx.vary]}), orb.mesh, orb.degree,
                           orb.profile.copy(), orb.period)):
        try:
            new, _ = correct(ctx.ext, ctx.m, guess, maxiter=20)
            prev = np.zeros(N + 2)
            prev[-1] = sgn
            return new, tangent(ctx, new, prev)
        except OrbitSolveError:
            continue
    return None
