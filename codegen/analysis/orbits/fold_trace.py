"""Tracing a fold-of-cycles curve: the points, the continuation one way, the box, the ends, refinement.

Used by :mod:`.fold_curves` (see its docstring for what a curve is and how it ends).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .collocation import Orbit, OrbitSolveError, adapt_mesh, phase_row
from .fold_system import FoldSystem
from .special import switching_times

FAIL = (OrbitSolveError, RuntimeError, FloatingPointError)


@dataclass
class _Rec:
    """One point of a curve with what Newton needs to restart from it (``fs is None`` at a GH end)."""

    x: float
    y: float
    period: float
    ptp: float
    orbit: Orbit | None
    fs: FoldSystem | None = None
    z: np.ndarray | None = None
    t: np.ndarray | None = None
    ref: tuple | None = None          # (prow, qref, yref)


# ---------------------------------------------------------------- points

def _record(fs: FoldSystem, z, t, ref) -> _Rec:
    o = fs.orbit(z)
    _, u = o.samples(8)
    return _Rec(float(z[fs.N + 1]), float(z[fs.N + 2]), float(z[fs.N]), float(np.ptp(u[:, 0])), o, fs,
                z.copy(), t.copy(), ref)


def _solve_fixed(r: _Rec, axis: int, value: float, guess: np.ndarray | None = None,
                 tangent: bool = True) -> _Rec:
    """Newton on the extended system of ``r`` with parameter ``axis`` (0: x, 1: y) held at ``value``
    (without ``tangent`` the record's tangent is ``r.t``: :func:`_with_tangent` completes it)."""
    fs = r.fs
    idx = fs.N + 1 + axis
    if guess is None:
        ta = r.t[idx]
        s = (value - r.z[idx]) / ta if abs(ta) > 1e-12 else 0.0
        guess = r.z + s * r.t
    close = guess is not None
    guess = guess.copy()
    guess[idx] = value
    e = np.zeros_like(guess)
    e[idx] = 1.0
    z, _ = fs.correct(guess, (guess, e), *r.ref, close=close)
    t = fs.tangent(z, *r.ref, r.t) if tangent else r.t
    return _record(fs, z, t, r.ref)


def _with_tangent(r: _Rec, prev: np.ndarray) -> _Rec:
    """``r`` with its own tangent (oriented along ``prev``)."""
    r.t = r.fs.tangent(r.z, *r.ref, prev).copy()
    return r


def _inside(x, y, box, pad=0.0) -> bool:
    (xl, xh), (yl, yh) = box
    px, py = pad * (xh - xl), pad * (yh - yl)
    return xl - px <= x <= xh + px and yl - py <= y <= yh + py


def _edge_point(a: _Rec, b: _Rec, box) -> _Rec | None:
    """The Newton point on the box edge crossed between ``a`` and ``b`` (same mesh: ``b`` before remesh)."""
    best = None
    for axis, (lo, hi) in enumerate(box):
        va, vb = (a.x, b.x) if axis == 0 else (a.y, b.y)
        for edge in (lo, hi):
            if (va - edge) * (vb - edge) < 0:
                f = (edge - va) / (vb - va)
                if best is None or f < best[0]:
                    best = (f, axis, edge)
    if best is None:
        return None
    f, axis, edge = best
    guess = a.z + f * (b.z - a.z) if b.fs is a.fs else None
    try:
        return _solve_fixed(a, axis, edge, guess)
    except FAIL:
        return None


def _gh_end(gh) -> _Rec:
    """The generalised Hopf point closing a curve (no orbit: the fold's amplitude is zero there)."""
    return _Rec(float(gh.x), float(gh.y), 2 * math.pi / float(gh.omega), 0.0, None)


def _sdist(r: _Rec, gh, widths) -> float:
    return float(np.hypot((r.x - gh.x) / widths[0], (r.y - gh.y) / widths[1]))


# ---------------------------------------------------------------- tracing

def _trace(m, start: _Rec, direction: int, names, box, opts) -> tuple[list[_Rec], str, str, bool]:
    """One way from ``start``: the records inside the box (in order), end kind, message, start kept."""
    widths = (box[0][1] - box[0][0], box[1][1] - box[1][0])
    ghs = opts["ghs"]
    fs, z, ref = start.fs, start.z, start.ref
    prev = np.zeros_like(z)
    prev[fs.N + 2] = direction
    try:
        t = fs.tangent(z, *ref, prev)
    except FAIL as e:
        return [], "failed", f"no tangent at the start fold ({e})", False
    cur = _Rec(start.x, start.y, start.period, start.ptp, start.orbit, fs, z, t, ref)
    inside = _inside(cur.x, cur.y, box)
    recs = [cur] if inside else []
    kept_start = inside
    h = opts["step"]
    steps = 0
    amax = cur.ptp
    dmin = {id(g): _sdist(cur, g, widths) for g in ghs}
    total = 0
    prev_xy = (cur.x, cur.y)
    back = None                         # the point before ``cur`` (the predictor's second point)
    while True:
        if total >= opts["max_points"]:
            return recs, "max_points", f"reached max_points = {opts['max_points']}", kept_start
        # cap the change of the parameters per step (box units)
        dp = math.hypot(cur.t[fs.N + 1] / widths[0], cur.t[fs.N + 2] / widths[1])
        if dp * h > opts["max_dp"]:
            h = opts["max_dp"] / dp
        try:
            zp = _predict(cur, back, h)
            zn, its = fs.correct(zp, (zp, cur.t), *ref, maxiter=8)
            tn = fs.tangent(zn, *ref, cur.t)
            new = _record(fs, zn, tn, ref)
        except FAIL as e:
            h *= 0.5
            if h < opts["min_step"]:
                near = [g for g in ghs if _sdist(cur, g, widths) < opts["gh_near"]]
                if near and inside:
                    g = min(near, key=lambda g: _sdist(cur, g, widths))
                    recs.append(_gh_end(g))
                    return recs, "generalised_hopf", (
                        f"at the generalised Hopf point ({g.x:.6g}, {g.y:.6g}): the extended system "
                        f"degenerates there (corrector failed {_sdist(cur, g, widths):.2g} box units "
                        "before it)"), kept_start
                return recs, "failed", f"corrector failed at the minimum step ({e})", kept_start
            continue
        total += 1
        # ---- box: leaving it ends the curve on the edge; entering it starts the kept part
        new_in = _inside(new.x, new.y, box)
        if inside and not new_in:
            ep = _edge_point(cur, new, box)
            recs.append(ep if ep is not None else new)
            msg = "reached the box edge" + ("" if ep is not None else
                                            " (Newton on the edge failed: the last point is outside)")
            return recs, "box_edge", msg, kept_start
        if not inside and new_in:
            ep = _edge_point(cur, new, box)
            recs = [ep] if ep is not None else []
        if not new_in and not _inside(new.x, new.y, box, opts["margin"]):
            return recs, "failed", "left the box margin without entering the box", kept_start
        # ---- generalised Hopf points: stop there, never continue through
        hit = None
        for g in ghs:
            d = _sdist(new, g, widths)
            if d < opts["gh_tol"]:
                hit = (g, "came within the tolerance of it")
            elif dmin[id(g)] < opts["gh_near"] and d > dmin[id(g)] and new.ptp > cur.ptp:
                hit = (g, "the curve turned away from it (passed through)")
                new = None
            if hit:
                break
            dmin[id(g)] = min(dmin[id(g)], d)
        if new is not None and new.ptp < opts["amp_frac"] * amax and hit is None:
            near = [g for g in ghs if _sdist(new, g, widths) < opts["gh_near"]]
            if near:
                hit = (min(near, key=lambda g: _sdist(new, g, widths)), "the fold's amplitude vanishes")
            elif new_in:
                recs.append(new)
                return recs, "generalised_hopf_unlisted", (
                    f"the fold's amplitude vanishes at ({new.x:.6g}, {new.y:.6g}): a generalised Hopf point "
                    "not among the given ones"), kept_start
        if hit is None and new is not None and new.ptp < 0.2 * amax:
            # turning back where the amplitude is small: through a generalised Hopf point nobody gave
            c0 = np.array([(cur.x - prev_xy[0]) / widths[0], (cur.y - prev_xy[1]) / widths[1]])
            c1 = np.array([(new.x - cur.x) / widths[0], (new.y - cur.y) / widths[1]])
            if float(c0 @ c1) < 0:
                return recs, "generalised_hopf_unlisted", (
                    f"turned back at ({cur.x:.6g}, {cur.y:.6g}) where the fold's amplitude is small "
                    f"({cur.ptp:.3g}): a generalised Hopf point not among the given ones"), kept_start
        if hit is not None:
            g, why = hit
            if new is not None and new_in:
                recs.append(new)
            if new_in or inside:
                recs.append(_gh_end(g))
            return recs, "generalised_hopf", f"at the generalised Hopf point ({g.x:.6g}, {g.y:.6g}): {why}", \
                kept_start
        amax = max(amax, new.ptp)
        prev_xy = (cur.x, cur.y)
        back = cur
        cur, inside = new, new_in
        steps += 1
        if opts["adapt_every"] and steps % opts["adapt_every"] == 0:
            cur, fs, ref = _remesh(m, cur, names)
        else:
            # the new reference orbit for the phase condition and the null vector's scale
            ref = _refs(fs, cur.z)
            cur.ref = ref
        if inside:
            recs.append(cur)
        h_done = h
        h = min(opts["max_step"], h * (1.4 if its <= 3 else (1.0 if its <= 5 else 0.7)))
        if back.ptp > cur.ptp:
            # the amplitude at most halves per step: a fold whose amplitude vanishes (a generalised Hopf
            # point) is approached, not stepped over onto the mirror branch beyond it
            h = min(h, 0.5 * cur.ptp * h_done / (back.ptp - cur.ptp))


def _predict(cur: _Rec, back: _Rec | None, h: float) -> np.ndarray:
    """The predictor at arclength ``h`` from ``cur``: the parabola through ``back`` tangent at ``cur``.

    ``z(s) = z + s t + s^2 c`` with ``c`` from the previous point (``c`` is orthogonal to ``t`` in the
    weighted norm, so the arclength plane is unchanged); its error is ``O(h^3)`` against ``O(h^2)`` for
    the tangent alone.  Without a previous point, or with one too far back, the tangent alone.
    """
    fs = cur.fs
    if back is None or back.fs is None:
        return cur.z + h * cur.t
    bz = back.z if back.fs is fs else back.fs.transfer(back.z, fs.mesh)
    w = fs.weights()
    d = bz - cur.z
    sb = float(np.sum(w * d * cur.t))
    if not (sb < 0 and h <= 2.0 * -sb):                   # extrapolate at most twice the last spacing
        return cur.z + h * cur.t
    c = (d - sb * cur.t) / (sb * sb)
    return cur.z + h * cur.t + (h * h) * c


def _refs(fs: FoldSystem, z: np.ndarray) -> tuple:
    prow = phase_row(fs.mesh, fs.d, z[:fs.N].reshape(fs.Ld, -1))
    qref = z[fs.N + 3:].copy()
    qref /= float(qref @ qref)
    return prow, qref, z[:fs.N].copy()


def _remesh(m, cur: _Rec, names) -> tuple[_Rec, FoldSystem, tuple]:
    """Adapt the mesh to the current fold orbit and correct on it (kept as is when that fails)."""
    fs = cur.fs
    try:
        new_mesh = adapt_mesh(cur.orbit, snap=switching_times(m, cur.orbit))
        nfs = FoldSystem(m, names, new_mesh, fs.d, fs.base)
        zz, tt = fs.transfer(cur.z, new_mesh), fs.transfer(cur.t, new_mesh)
        ref = _refs(nfs, zz)
        zz, _ = nfs.correct(zz, (zz, tt), *ref)
        tt = nfs.tangent(zz, *ref, tt)
        ref = _refs(nfs, zz)
        return _record(nfs, zz, tt, ref), nfs, ref
    except FAIL:
        ref = _refs(fs, cur.z)
        cur.ref = ref
        return cur, fs, ref


def _hermite_guess(a: _Rec, b: _Rec, axis: int, value: float) -> np.ndarray | None:
    """The state where the cubic Hermite interpolant of ``a`` and ``b`` (states and unit tangents in the
    weighted norm) has parameter ``axis`` at ``value``, on ``a``'s mesh (``b`` carried to it across a
    remesh).

    Its error is ``O(h^4)`` against ``O(h^2)`` for ``a``'s tangent alone, so Newton from it takes
    two iterations instead of three to seven (measured on the P0 fold curve).
    """
    fs = a.fs
    if b.fs is None or a.t is None or b.t is None:
        return None
    bz, bt = (b.z, b.t) if b.fs is fs else (b.fs.transfer(b.z, fs.mesh), b.fs.transfer(b.t, fs.mesh))
    w = fs.weights()
    d = bz - a.z
    L = math.sqrt(float(np.sum(w * d * d)))
    if not L > 0:
        return None
    # tangents along the segment (a curve's records may run against the traced direction)
    ta = a.t if float(np.sum(w * d * a.t)) >= 0 else -a.t
    tb = bt if float(np.sum(w * d * bt)) >= 0 else -bt

    def at(th):
        h00, h10 = 2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th
        h01, h11 = -2 * th ** 3 + 3 * th ** 2, th ** 3 - th ** 2
        return h00 * a.z + h10 * L * ta + h01 * bz + h11 * L * tb

    idx = fs.N + 1 + axis
    # theta of the parameter value: the cubic of one component, by Newton from the linear guess
    c0, c1 = a.z[idx], bz[idx]
    m0, m1 = L * ta[idx], L * tb[idx]
    coef = np.array([c0, m0, 3 * (c1 - c0) - 2 * m0 - m1, 2 * (c0 - c1) + m0 + m1])
    th = (value - c0) / (c1 - c0) if c1 != c0 else 0.5
    for _ in range(8):
        f = coef @ np.array([1.0, th, th * th, th ** 3]) - value
        df = coef @ np.array([0.0, 1.0, 2 * th, 3 * th * th])
        if not df != 0:
            return None
        th -= f / df
    if not 0.0 <= th <= 1.0:
        return None
    return at(th)


def _refine(recs: list[_Rec], curve, tol: float, budget: int) -> float:
    """Check every segment's Hermite midpoint against Newton; insert solutions where they differ."""
    worst = 0.0
    k = 0
    while k < len(curve.x) - 1:
        a, b = recs[k], recs[k + 1]
        if a.fs is None or b.fs is None or budget <= 0:
            k += 1
            continue
        C = curve._hermite(k)
        mid = np.array([1.0, 0.5, 0.25, 0.125]) @ C
        dx, dy = abs(b.x - a.x) / curve.widths[0], abs(b.y - a.y) / curve.widths[1]
        axis = 0 if dx >= dy else 1
        val = mid[axis] * curve.widths[axis]
        budget -= 1
        try:
            # the tangent only for a point that is kept (most midpoints only check the segment)
            r = _solve_fixed(a, axis, val, _hermite_guess(a, b, axis, val), tangent=False)
        except FAIL:
            k += 1
            continue
        other = 1 - axis
        got = (r.x, r.y)[other] / curve.widths[other]
        err = abs(got - mid[other])
        if err > tol and min(dx, dy) + max(dx, dy) > 1e-9:
            try:
                r = _with_tangent(r, a.t)
            except FAIL:
                k += 1
                continue
            recs.insert(k + 1, r)
            _fill(curve, recs)
            continue                       # check the first half again
        worst = max(worst, err)
        k += 1
    return worst


def _fill(curve, recs: list[_Rec]) -> None:
    curve.x = np.array([r.x for r in recs])
    curve.y = np.array([r.y for r in recs])
    curve.period = np.array([r.period for r in recs])
    curve.peak_to_peak = np.array([r.ptp for r in recs])
    curve.orbits = [r.orbit for r in recs]
    wx, wy = curve.widths
    T = []
    for k, r in enumerate(recs):
        if r.t is not None:
            N = r.fs.N
            v = np.array([r.t[N + 1] / wx, r.t[N + 2] / wy])
        else:                              # a generalised Hopf end: the chord from its neighbour
            j = k - 1 if k > 0 else k + 1
            v = np.array([(r.x - recs[j].x) / wx, (r.y - recs[j].y) / wy]) * (1 if k > 0 else -1)
        nv = float(np.hypot(*v))
        T.append(v / nv if nv > 0 else np.array([1.0, 0.0]))
    # tangents follow the curve's order
    for k in range(len(T) - 1):
        ch = np.array([(recs[k + 1].x - recs[k].x) / wx, (recs[k + 1].y - recs[k].y) / wy])
        if k == 0 and float(T[0] @ ch) < 0:
            T[0] = -T[0]
        if float(T[k + 1] @ T[k]) < 0:
            T[k + 1] = -T[k + 1]
    curve.tangent = np.array(T).reshape(-1, 2)
    curve._recs = recs
