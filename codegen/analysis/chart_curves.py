"""Hopf curves of a certified chart: the plane's data, edge-exact ends, jump checks, retraces.

The C continuation (``csrc/dde_hopf.c``) accepts a step whose corrector lands
within three steps of the last point; where two branches pass close it can
land on the other branch and carry on along it.  The chord of such a jump is
no part of any curve (a grid line through it gets a crossing that no Hopf
point explains, and the true curve is missing).  Here every segment of a
traced curve is checked by Newton at its midpoint (:func:`refine_curve`), a
curve with a jump is traced again with smaller steps (:func:`repair_curve`),
copies of a curve are dropped (:func:`dedupe_curves`), and ends on the box
edge are replaced by Newton points on the edge (:func:`polish_edges`).
"""

from __future__ import annotations

import math

import numpy as np

from ..model import DDEModel
from .charfun import HopfCurve
from .hopf_multi import char_terms, delay_split, hopf_points_multi

__all__ = ["ChartPlane", "dedupe_curves", "extend_curve", "hopf_continuation", "polish_edges", "refine_curve",
           "repair_curve"]


class ChartPlane:
    """The fixed data of one chart: model, extension, parameters, box, grid and continuation options.

    ``count(x, y)`` is the pseudospectral unstable-root count (cached);
    ``exact`` says, for the rows and the columns, whether the Hopf points
    along them come from a complete scan without counts; ``hopf_on`` is that
    scan on one line.
    """

    def __init__(self, m: DDEModel, ext, vals: dict, ix: int, iy: int, gx: np.ndarray, gy: np.ndarray,
                 cont: tuple):
        self.m, self.ext, self.vals, self.ix, self.iy = m, ext, vals, ix, iy
        self.gx, self.gy = gx, gy
        self.box = (float(gx[0]), float(gx[-1]), float(gy[0]), float(gy[-1]))
        self.L = (self.box[1] - self.box[0], self.box[3] - self.box[2])
        self.base = np.ascontiguousarray(m.param_vector(vals), dtype=float)
        self.cont = cont
        self._cache: dict[tuple[float, float], int] = {}
        self.ncount = 0
        self.exact = (self._exact_along(ix), self._exact_along(iy))

    def p(self, x: float, y: float) -> np.ndarray:
        q = self.base.copy()
        q[self.ix], q[self.iy] = x, y
        return q

    def count(self, x: float, y: float) -> int:
        """Unstable roots at ``(x, y)`` by the pseudospectral discretisation (cached)."""
        key = (float(x), float(y))
        if key not in self._cache:
            names = self.m.param_names
            from .spectrum import count_unstable
            self._cache[key] = int(count_unstable(self.m, dict(self.vals, **{names[self.ix]: key[0],
                                                                              names[self.iy]: key[1]})))
            self.ncount += 1
        return self._cache[key]

    def counted(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` has been counted already."""
        return (float(x), float(y)) in self._cache

    def _exact_along(self, iv: int) -> bool:
        """Whether the Hopf points along parameter ``iv`` come from a complete scan without counts."""
        if len(self.m.delays) == 1:
            return True
        name = self.m.param_names[iv]
        if name not in self.m.delays:
            return False
        c, pw = char_terms(self.ext, self.m.name, self.base)
        q = self.base.copy()
        q[iv] = q[iv] * 1.37 + 0.5
        c1, _ = char_terms(self.ext, self.m.name, q)
        taus = np.array([self.vals[d] for d in self.m.delays], dtype=float)
        return bool(np.allclose(c, c1, rtol=1e-14, atol=0.0)) and delay_split(
            c, pw, taus, self.m.delays.index(name)) is not None

    def hopf_on(self, axis: int, value: float, lo: float, hi: float, grid: int) -> list[tuple[float, float]]:
        """Hopf points ``(position, omega)`` on the line ``coordinate[axis] = value`` for ``lo..hi``.

        ``axis = 1``: the row ``y = value``, positions in ``x``; ``axis = 0``: the column."""
        iv, ifix = (self.ix, self.iy) if axis == 1 else (self.iy, self.ix)
        q = self.base.copy()
        q[ifix] = value
        q[iv] = 0.5 * (lo + hi)
        try:
            if len(self.m.delays) == 1:
                r = self.ext.hopf_line(self.m.name, q, iv, lo, hi, int(grid), 1e-13)
                if r["status"] != 0:
                    return []
                return list(zip(np.frombuffer(r["value"]).tolist(), np.frombuffer(r["omega"]).tolist()))
            vals = dict(self.vals, **{self.m.param_names[ifix]: float(value)})
            pts = hopf_points_multi(self.m, self.ext, vals, self.m.param_names[iv], lo, hi, grid=int(grid))
        except ValueError:
            return []
        return [(h.value, h.omega) for h in pts]


def polish_edges(plane: ChartPlane, c: HopfCurve) -> HopfCurve:
    """The curve with each end on a box edge replaced by the Newton point on that edge."""
    x, y, w = c.x.copy(), c.y.copy(), c.omega.copy()
    xlo, xhi, ylo, yhi = plane.box
    Lx, Ly = plane.L
    for k in (0, len(x) - 1) if len(x) > 1 else ():
        for fixed, edge, vary, span in ((0, xlo, plane.iy, Ly), (0, xhi, plane.iy, Ly),
                                        (1, ylo, plane.ix, Lx), (1, yhi, plane.ix, Lx)):
            coord = x if fixed == 0 else y
            if abs(coord[k] - edge) > 1e-9 * (Lx if fixed == 0 else Ly):
                continue
            p = plane.p(edge, y[k]) if fixed == 0 else plane.p(x[k], edge)
            r = plane.ext.hopf_newton(plane.m.name, p, vary, float(w[k]), 1e-13, 30)
            other = y if fixed == 0 else x
            if r["status"] == 0 and abs(r["value"] - other[k]) <= 0.05 * span:
                coord[k], other[k], w[k] = edge, r["value"], r["omega"]
            break
    return HopfCurve(c.x_name, c.y_name, x, y, w, c.message)


def _midpoint(plane: ChartPlane, a: tuple, b: tuple) -> tuple[tuple | None, float, float]:
    """Newton from the midpoint of the segment ``a -> b`` (``(x, y, w)``), transversally.

    Returns the Hopf point found (or None), its distance from the midpoint
    relative to the segment length, and the segment length, in box-scaled
    ``(x, y, w/w_mid)`` (``(None, 0, 0)`` for a degenerate segment).
    """
    Lx, Ly = plane.L
    xm, ym, wm = 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])
    dx, dy, dw = (b[0] - a[0]) / Lx, (b[1] - a[1]) / Ly, (b[2] - a[2]) / max(abs(wm), 1e-300)
    seg = math.sqrt(dx * dx + dy * dy + dw * dw)
    if not (math.isfinite(seg) and wm > 0) or seg == 0.0:
        return None, 0.0, 0.0
    vary, L = (plane.ix, Lx) if abs(dx) <= abs(dy) else (plane.iy, Ly)
    r = plane.ext.hopf_newton(plane.m.name, plane.p(xm, ym), vary, float(wm), 1e-13, 20)
    if r["status"] != 0:
        return None, math.inf, seg
    dv = (r["value"] - (xm if vary == plane.ix else ym)) / L
    dev = math.sqrt(dv * dv + ((r["omega"] - wm) / wm) ** 2)
    pt = (r["value"], ym, r["omega"]) if vary == plane.ix else (xm, r["value"], r["omega"])
    return pt, dev / seg, seg


def refine_curve(plane: ChartPlane, c: HopfCurve, rel: float = 0.05, depth: int = 4,
                 atol: float = 1e-4, adepth: int = 8) -> tuple[HopfCurve, list[int]]:
    """Check every segment of a traced curve against ``D(i w) = 0``; refine it; find its jumps.

    At the midpoint of each segment Newton moves transversally (along the
    coordinate in which the segment moves least).  On an arc of the curve it
    lands within about ``kappa s / 8`` of the segment length ``s``; where it
    lands farther than ``rel s`` the Newton point is inserted and both halves
    are checked again (up to ``depth`` levels).  A continuation step that
    landed on another branch leaves a chord that is no part of any curve:
    Newton fails there, or halving does not bring the relative deviation
    down.  Segments whose chord is farther than ``atol`` (box-scaled) from the
    curve are halved too (up to ``adepth`` levels), so that the polyline
    follows sharp turns (the tips of stability lobes) closely enough for the
    crossings of raster lines.

    Returns
    -------
    (HopfCurve, list of int)
        The refined curve and the indices ``k`` (in it) of the segments
        ``k -> k+1`` that are jumps.
    """
    pts = [(float(x), float(y), float(w)) for x, y, w in zip(c.x, c.y, c.omega)]
    out = [pts[0]] if pts else []
    jumps: list[int] = []

    wref = float(np.nanmax(np.abs(c.omega))) if len(c.omega) else 0.0

    def walk(a, b, level):
        m, ratio, seg = _midpoint(plane, a, b)
        if m is None and (ratio == 0.0 or max(a[2], b[2]) < 1e-2 * wref):
            # a degenerate segment, or the frequency running to 0 (the curve ends on a zero root,
            # where Newton on D(i w) = 0 is singular): kept as traced
            out.append(b)
            return
        if m is None or (ratio > rel and level >= depth):
            jumps.append(len(out) - 1)
            out.append(b)
            return
        if ratio <= rel and (ratio * seg <= atol or level >= adepth):
            out.append(b)
            return
        walk(a, m, level + 1)
        walk(m, b, level + 1)

    for a, b in zip(pts[:-1], pts[1:]):
        walk(a, b, 0)
    arr = np.array(out, dtype=float).reshape(-1, 3)
    rc = HopfCurve(c.x_name, c.y_name, arr[:, 0].copy(), arr[:, 1].copy(), arr[:, 2].copy(), c.message)
    return rc, jumps


def _split(c: HopfCurve, jumps: list[int]) -> list[HopfCurve]:
    """The pieces of ``c`` between its jump segments (pieces of one point dropped)."""
    cuts = [-1] + sorted(jumps) + [len(c.x) - 1]
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a >= 2:
            sl = slice(a + 1, b + 1)
            out.append(HopfCurve(c.x_name, c.y_name, c.x[sl].copy(), c.y[sl].copy(), c.omega[sl].copy(),
                                 c.message + "; a piece between jumps to another branch"))
    return out


def repair_curve(plane: ChartPlane, c: HopfCurve, tries: int = 3) -> tuple[list[HopfCurve], str | None]:
    """A traced curve checked (:func:`refine_curve`); one with jumps is traced again with smaller steps.

    Returns the curve(s) and a note (None when the curve had no jump).  When
    every retrace still jumps, the pieces between the jumps are returned.
    """
    rc, jumps = refine_curve(plane, c)
    if not jumps:
        return [rc], None
    h, hmax, tol, maxpts = plane.cont
    pieces = _split(rc, jumps)
    if not pieces:
        return [], f"curve '{c.message}' dropped: no piece between its jumps"
    seed = max(pieces, key=lambda q: len(q.x))
    k = len(seed.x) // 2
    for t in range(1, tries + 1):
        f = 3.0 ** -t
        new = _continue(plane, float(seed.x[k]), float(seed.y[k]), float(seed.omega[k]),
                        (min(h, hmax * f), hmax * f, tol, int(maxpts / f)))
        if new is None:
            break
        rn, jn = refine_curve(plane, new)
        if not jn:
            return [rn], f"a curve jumped between branches; traced again with steps {f:.3g} x smaller"
    return pieces, f"a curve jumps between branches even with smaller steps: {len(pieces)} piece(s) kept"


def _near_polyline(c: HopfCurve, x: np.ndarray, y: np.ndarray, w: np.ndarray, L: tuple,
                   tol: float) -> np.ndarray:
    """Which points ``(x, y, w)`` lie within ``tol`` (box-scaled) of a segment of ``c`` at its frequency."""
    out = np.zeros(len(x), dtype=bool)
    if len(c.x) < 2:
        return out
    ax, ay = c.x[:-1] / L[0], c.y[:-1] / L[1]
    ex, ey = np.diff(c.x) / L[0], np.diff(c.y) / L[1]
    ll = ex * ex + ey * ey
    for k in range(len(x)):
        px, py = x[k] / L[0] - ax, y[k] / L[1] - ay
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.clip(np.where(ll > 0, (px * ex + py * ey) / ll, 0.0), 0.0, 1.0)
        dd = (px - s * ex) ** 2 + (py - s * ey) ** 2
        wn = c.omega[:-1] + s * np.diff(c.omega)
        ok = (dd < tol * tol) & (np.abs(wn - w[k]) <= tol * np.maximum(1.0, np.abs(w[k])))
        out[k] = bool(np.any(ok))
    return out


def dedupe_curves(plane: ChartPlane, curves: list[HopfCurve]) -> tuple[list[HopfCurve], int]:
    """Drop curves that are copies of (or contained in) another: ``(kept, number dropped)``.

    A curve is a copy when all of its points lie on another curve (within
    ``1e-3`` of the box, at the same frequency to ``1e-3``): two seeds of
    one branch continued twice.  Of two copies the longer is kept.
    """
    order = sorted(range(len(curves)), key=lambda k: -len(curves[k].x))
    kept: list[HopfCurve] = []
    for k in order:
        c = curves[k]
        pick = np.unique(np.linspace(0, len(c.x) - 1, min(len(c.x), 9)).round().astype(int))
        fin = np.isfinite(c.x[pick]) & np.isfinite(c.y[pick])
        pick = pick[fin]
        if len(pick) and any(np.all(_near_polyline(o, c.x[pick], c.y[pick], c.omega[pick], plane.L, 1e-3))
                             for o in kept):
            continue
        kept.append(c)
    kept_ids = {id(c) for c in kept}
    out = [c for c in curves if id(c) in kept_ids]   # the traced order
    return out, len(curves) - len(out)


def _continue(plane: ChartPlane, xs: float, ys: float, ws: float, cont: tuple) -> HopfCurve | None:
    """The Hopf curve through ``(xs, ys, ws)`` by the C continuation, both ways to the box edges."""
    (h, hmax, tol, maxpts) = cont
    p = plane.p(xs, ys)
    halves = []
    for direction in (1, -1):
        r = plane.ext.hopf_continue(plane.m.name, p, plane.ix, plane.iy, plane.box, float(ws), direction,
                                    (h, min(1e-7, h), hmax), tol, 8, int(maxpts))
        halves.append((np.frombuffer(r["omega"]), np.frombuffer(r["x"]), np.frombuffer(r["y"]), r["message"]))
        if r["status"] == 1:  # closed: one direction is the whole curve
            break
    if len(halves) == 2:
        (w1, x1, y1, m1), (w2, x2, y2, m2) = halves
        w = np.concatenate([w2[::-1], w1[1:]])
        x = np.concatenate([x2[::-1], x1[1:]])
        y = np.concatenate([y2[::-1], y1[1:]])
        msg = f"seeded at ({xs:.6g}, {ys:.6g}); backward: {m2}; forward: {m1}"
    else:
        w, x, y, m1 = halves[0]
        msg = f"seeded at ({xs:.6g}, {ys:.6g}); {m1}"
    if len(x) < 2:
        return None
    names = plane.m.param_names
    c = HopfCurve(names[plane.ix], names[plane.iy], x.copy(), y.copy(), w.copy(), msg)
    return polish_edges(plane, extend_curve(plane, c, cont))


_CUT = "output buffer full"
#: a curve cut at maxpts is extended from its cut ends up to this many times maxpts points
EXTEND_FACTOR = 20


def _directions(msg: str) -> tuple[str, str, str]:
    """``(prefix, backward message, forward message)`` of a curve's message (backward empty: one way)."""
    if "backward: " in msg and "; forward: " in msg:
        pre, rest = msg.split("backward: ", 1)
        back, fwd = rest.split("; forward: ", 1)
        return pre, back, fwd
    return "", "", msg


def _outward(plane: ChartPlane, x: float, y: float, w: float, px: float, py: float, cont: tuple
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str] | None:
    """The continuation from the end ``(x, y, w)`` away from its neighbour ``(px, py)`` (seed excluded)."""
    h, hmax, tol, maxpts = cont
    for direction in (1, -1):
        r = plane.ext.hopf_continue(plane.m.name, plane.p(x, y), plane.ix, plane.iy, plane.box, float(w),
                                    direction, (h, min(1e-7, h), hmax), tol, 8, int(maxpts))
        X, Y, W = (np.frombuffer(r[k]) for k in ("x", "y", "omega"))
        if len(X) >= 2 and ((X[1] - x) * (x - px) / plane.L[0] ** 2
                            + (Y[1] - y) * (y - py) / plane.L[1] ** 2) > 0:
            return X[1:].copy(), Y[1:].copy(), W[1:].copy(), r["message"]
    return None


def _closing(plane: ChartPlane, X: np.ndarray, Y: np.ndarray, x0: float, y0: float,
             hmax: float) -> int | None:
    """Index of the first point of ``(X, Y)`` back at ``(x0, y0)`` (a loop closed), or None."""
    tol = 2.0 * hmax
    d = np.hypot((X - x0) / plane.L[0], (Y - y0) / plane.L[1])
    k = np.flatnonzero(d < tol)
    return int(k[0]) if len(k) else None


def extend_curve(plane: ChartPlane, c: HopfCurve, cont: tuple | None = None) -> HopfCurve:
    """A curve whose ends were cut at ``maxpts`` continued from them, to ``EXTEND_FACTOR maxpts`` points.

    Each cut end (its direction's message says ``output buffer full``) is
    continued outward in steps of ``maxpts`` points until it leaves the box,
    closes onto the curve's other end, or the budget is spent; then the
    message still says ``output buffer full`` (``HopfCurve.truncated``).
    Without this, pieces of one branch traced from different seeds
    overlapped (each crossing counted twice) and none reached the box edge.
    ``cont`` (default ``plane.cont``): the continuation options the curve was traced with.
    """
    cont = plane.cont if cont is None else cont
    pre, mb, mf = _directions(c.message)
    cut = [_CUT in mb, _CUT in mf]
    if not any(cut) or len(c.x) < 2:
        return c
    x, y, w = c.x, c.y, c.omega
    limit = EXTEND_FACTOR * int(cont[3])
    grown = [0, 0]
    while any(cut) and len(x) < limit:
        end = 1 if cut[1] else 0
        if end == 1:
            got = _outward(plane, x[-1], y[-1], w[-1], x[-2], y[-2], cont)
        else:
            got = _outward(plane, x[0], y[0], w[0], x[1], y[1], cont)
        if got is None:
            break
        X, Y, W, msg = got
        k = _closing(plane, X, Y, *((x[0], y[0]) if end == 1 else (x[-1], y[-1])), cont[1])
        if k is not None and len(x) > 10:      # back at the other end: a closed curve
            X, Y, W, msg = X[:k], Y[:k], W[:k], "closed curve"
            cut = [False, False]
        grown[end] += 1
        if end == 1:
            x, y, w = np.concatenate([x, X]), np.concatenate([y, Y]), np.concatenate([w, W])
            mf, cut[1] = msg, cut[1] and _CUT in msg
        else:
            x, y, w = (np.concatenate([X[::-1], x]), np.concatenate([Y[::-1], y]),
                       np.concatenate([W[::-1], w]))
            mb, cut[0] = msg, cut[0] and _CUT in msg
    mb += f" (extended {grown[0]} times)" if grown[0] else ""
    mf += f" (extended {grown[1]} times)" if grown[1] else ""
    msg = f"{pre}backward: {mb}; forward: {mf}" if mb else f"{pre}{mf}"
    return HopfCurve(c.x_name, c.y_name, x, y, w, msg)


def hopf_continuation(plane: ChartPlane, xs: float, ys: float,
                      ws: float) -> tuple[list[HopfCurve], str | None]:
    """The Hopf curve through the seed ``(xs, ys, ws)``, continued both ways, checked and refined.

    Returns the curve (or its pieces, see :func:`repair_curve`) and a note."""
    c = _continue(plane, xs, ys, ws, plane.cont)
    if c is None:
        return [], f"no curve could be continued from ({xs:.6g}, {ys:.6g})"
    return repair_curve(plane, c)
