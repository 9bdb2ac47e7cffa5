"""The one rule that labels the danger zone along a line of a chart.

Along a row ``y = const`` the Hopf crossings and the fold-of-cycles
crossings cut ``[xlo, xhi]`` into pieces.  Each crossing *claims* what lies
on either side of it while the equilibrium is stable there:

* a subcritical Hopf crossing (``Re beta > 0``) whose segment has a fold of
  cycles claims both sides bistable: on its stable side the unstable cycle
  born there separates the equilibrium from the stable large cycle it meets
  at the fold (on the unstable side the code is "unstable" anyway);
* a fold crossing claims bistable the side where its two cycles exist
  (``FoldCurve.cycle_side``) and not bistable the other side;
* a supercritical Hopf crossing claims nothing.

A piece is bistable when a crossing at one of its ends claims it.  Because
the claims are made by each curve on its own, a piece is labelled right when
the other curve bounding the danger zone lies outside the box (a fold curve
that leaves through an edge, a Hopf curve that does); a row that crosses
neither takes the state of its ends from the same rule along the box's left
and right edges (:class:`DangerRule`).  Grid labels
(:func:`~.danger.danger_zone`), exact row lengths (:func:`region_fractions`)
and the shading of the figures (``codegen.paper.figures.danger_raster``) all
use :func:`row_pieces`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["REGIONS", "DangerRule", "danger_codes", "hopf_events", "region_fractions", "row_pieces"]

REGIONS = {0: "equilibrium", 1: "bistable", 2: "unstable"}


def row_pieces(lo: float, hi: float, hopf: list[tuple[float, bool]],
               folds: list[tuple[float, int]], left: bool = False,
               right: bool = False) -> list[tuple[float, float, bool]]:
    """Cut ``[lo, hi]`` at the crossings; each piece with whether it is bistable (where stable).

    Parameters
    ----------
    lo, hi : float
        The line's extent.
    hopf : list of (x, claims)
        Hopf crossings; ``claims`` is True for a subcritical crossing whose
        segment has a fold of cycles.
    folds : list of (x, side)
        Fold crossings; ``side`` +1 when the fold's cycles lie towards larger
        ``x``, -1 towards smaller, 0 unknown (no claim).
    left, right : bool
        Claims of the line's ends (the state on the box edge there, from the
        crossings of that edge: a row that lies wholly between the curves).

    Returns
    -------
    list of (xa, xb, bistable)
        Consecutive pieces covering ``[lo, hi]``.
    """
    ev = []          # (x, claim on the left, claim on the right); None: no claim
    for x, sub in hopf:
        ev.append((x, True if sub else None, True if sub else None))
    for x, side in folds:
        ev.append((x, {1: False, -1: True}.get(side), {1: True, -1: False}.get(side)))
    ev = sorted((e for e in ev if lo <= e[0] <= hi), key=lambda e: e[0])
    cuts = [(lo, None, True if left else None)] + ev + [(hi, True if right else None, None)]
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        out.append((a[0], b[0], a[2] is True or b[1] is True))
    return out


def _polyline_crossings(xs: np.ndarray, ys: np.ndarray, yv: float) -> list[tuple[float, int, float]]:
    """``(x, segment, fraction)`` where the polyline crosses ``y = yv`` (a shared vertex counts once)."""
    out = []
    d = np.asarray(ys, float) - yv
    for k in range(len(d) - 1):
        a, b = d[k], d[k + 1]
        if not (np.isfinite(a) and np.isfinite(b)) or a == b or a * b > 0 or (b == 0 and k < len(d) - 2):
            continue
        f = a / (a - b)
        out.append((float(xs[k] + f * (xs[k + 1] - xs[k])), k, float(f)))
    return out


def _claim(c, cl, k: int, f: float, ghs) -> bool:
    """Whether the point at fraction ``f`` of segment ``k`` of ``c`` claims (see :func:`hopf_events`)."""
    a, b = cl[k], cl[k + 1]
    pa, pb = bool(np.isfinite(a) and a > 0), bool(np.isfinite(b) and b > 0)
    if pa == pb:
        return pa
    # the segment holds the generalised Hopf point: which side of it is the point on
    xa, ya, xb, yb = c.x[k], c.y[k], c.x[k + 1], c.y[k + 1]
    L2 = (xb - xa) ** 2 + (yb - ya) ** 2
    fg = None
    if ghs and L2 > 0:
        g = min(ghs, key=lambda g: np.hypot(g.x - 0.5 * (xa + xb), g.y - 0.5 * (ya + yb)))
        fg = float(((g.x - xa) * (xb - xa) + (g.y - ya) * (yb - ya)) / L2)
    if fg is None or not np.isfinite(fg):
        fa = a if np.isfinite(a) else 0.0
        fb = b if np.isfinite(b) else 0.0
        fg = fa / (fa - fb) if fa != fb else 0.5
    return pa if f < fg else pb


def hopf_events(curves, claims, yv: float, ghs=None) -> list[tuple[float, bool]]:
    """Hopf crossings of the row ``y = yv`` with their claims (see :func:`row_pieces`).

    ``claims[i]`` is an array over the points of ``curves[i]``: ``Re beta``
    where the point's subcritical segment has a fold of cycles, else a
    non-positive number (or nan).  On a segment whose ends differ in sign the
    crossing claims on the subcritical side of the generalised Hopf point of
    ``ghs`` on it (of the zero of the interpolated ``Re beta`` without them).
    """
    out = []
    for c, cl in zip(curves, claims):
        for x, k, f in _polyline_crossings(c.x, c.y, yv):
            out.append((x, _claim(c, cl, k, f, ghs)))
    return out


class DangerRule:
    """The labelling rule of one chart: its Hopf curves with their claims and its fold curves.

    ``pieces(yv)`` labels the row ``y = yv`` (:func:`row_pieces`); the state
    at the row's ends comes from the same rule applied along the box's left
    and right edges (columns), so a row that crosses no curve but lies
    between a fold curve and a subcritical Hopf curve is bistable.
    """

    def __init__(self, box, curves, claims, folds, ghs=None):
        (self.xlo, self.xhi), (self.ylo, self.yhi) = box
        self.ghs = list(ghs or [])
        self.curves = list(curves or [])
        self.claims = list(claims or [])
        self.folds = [f for f in folds if len(f.x) > 1]
        self.edges = [self._column(xe) for xe in (self.xlo, self.xhi)]

    def _column(self, xe: float) -> list[tuple[float, float, bool]]:
        hop = []
        for c, cl in zip(self.curves, self.claims):
            for yc, k, f in _polyline_crossings(c.y, c.x, xe):
                hop.append((yc, _claim(c, cl, k, f, self.ghs)))
        fev = [(min(max(yc, self.ylo), self.yhi), side) for fc in self.folds
               for yc, _, side in fc.crossings(x=xe)]
        return row_pieces(self.ylo, self.yhi, hop, fev)

    def _edge(self, i: int, yv: float) -> bool:
        for ya, yb, bi in self.edges[i]:
            if ya <= yv <= yb:
                return bi
        return False

    def pieces(self, yv: float, exact: list | None = None) -> list[tuple[float, float, bool]]:
        """The pieces of the row ``y = yv``; ``exact``: its Newton Hopf crossings ``(x, step)`` to use."""
        hop = hopf_events(self.curves, self.claims, yv, self.ghs) if self.curves else []
        if exact is not None:
            hop = _match(exact, hop)
        return row_pieces(self.xlo, self.xhi, hop, _fold_events(self.folds, yv, self.xlo, self.xhi),
                          self._edge(0, yv), self._edge(1, yv))


def _match(exact: list[tuple[float, int]], approx: list[tuple[float, bool]]) -> list[tuple[float, bool]]:
    """The claims of the polyline crossings given to the exact (Newton) crossings of the same row."""
    out = []
    for x, _ in exact:
        if approx:
            j = int(np.argmin([abs(x - a[0]) for a in approx]))
            out.append((x, approx[j][1]))
        else:
            out.append((x, False))
    return out


def _fold_events(folds, yv: float, lo: float, hi: float) -> list[tuple[float, int]]:
    return [(min(max(x, lo), hi), side) for f in folds if len(f.x) > 1 for x, _, side in f.crossings(y=yv)]


def danger_codes(raster, folds, curves=None, claims=None, ghs=None) -> np.ndarray:
    """Region codes (0 equilibrium, 1 bistable, 2 unstable) at the pixels of ``raster``, shape (ny, nx).

    ``raster`` is a :class:`~codegen.analysis.raster.ChartRaster` (counts and
    exact Hopf crossings per row); ``curves`` and ``claims`` (as in
    :func:`hopf_events`) give the Hopf crossings their claims, without them
    only the fold curves claim; ``ghs`` are the generalised Hopf points.
    """
    e = raster.extent
    rule = DangerRule(((e[0], e[1]), (e[2], e[3])), curves, claims, folds, ghs)
    codes = np.where(raster.counts > 0, 2, 0)
    for j, yv in enumerate(raster.ys):
        for xa, xb, bi in rule.pieces(float(yv), raster.crossings[j]):
            if bi:
                inside = (raster.xs >= xa) & (raster.xs < xb) & (codes[j] == 0)
                codes[j, inside] = 1
    return codes


def region_fractions(raster, folds: list, rows: bool = False, curves=None, claims=None, ghs=None):
    """Share of the box taken by each region, from the exact crossings along raster rows.

    Along each row of ``raster`` (:func:`~codegen.analysis.raster.chart_raster`:
    Newton-polished Hopf crossings with their count steps) the fold-of-cycles
    crossings (the dense fold curve) are merged in and the pieces labelled by
    :func:`row_pieces` (``curves``, ``claims``, ``ghs``: see :func:`danger_codes`).
    Interval lengths are exact in ``x``; rows are weighted equally (midpoint
    rule in ``y``).  Returns ``{region name: fraction}`` (each in ``[0, 1]``,
    summing to 1: lengths are taken relative to the box, so a box as wide as
    the doubles allow does not overflow), and with ``rows`` also the per-row
    lengths, shape ``(ny, 3)``, in units of ``x`` (``inf`` where such a
    length is not representable).
    """
    e = raster.extent
    xlo, xhi = e[:2]
    rule = DangerRule(((e[0], e[1]), (e[2], e[3])), curves, claims, folds, ghs)
    half = 0.5 * xhi - 0.5 * xlo
    if not half > 0:
        raise ValueError(f"region_fractions: the box's x range ({xlo!r}, {xhi!r}) is empty")
    per_row = np.zeros((len(raster.ys), 3))
    for j, (yv, c0, row) in enumerate(zip(raster.ys, raster.left, raster.crossings)):
        steps = sorted((min(max(x, xlo), xhi), st) for x, st in row)
        for xa, xb, bi in rule.pieces(float(yv), row):
            xm = 0.5 * (xa + xb)
            c = int(c0) + sum(st for x, st in steps if x < xm)
            # halves, normalised by the box: no overflow on a box as wide as the doubles allow
            per_row[j, 2 if c > 0 else (1 if bi else 0)] += (0.5 * xb - 0.5 * xa) / half
    per_row = np.clip(per_row, 0.0, 1.0)
    frac = {REGIONS[k]: float(np.mean(per_row[:, k])) for k in REGIONS}
    if not rows:
        return frac
    with np.errstate(over="ignore"):
        return frac, per_row * half * 2.0
