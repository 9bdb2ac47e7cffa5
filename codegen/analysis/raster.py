"""Fine rasters of a stability chart: unstable-root counts bounded by the exact Hopf curves.

A :class:`~codegen.analysis.charts.StabilityChart` holds exact counts on a
coarse grid.  Between two crossings of a Hopf curve the count along a line is
constant, so a fine raster needs no new spectra: along each raster row the
count starts from its value on the chart's left edge and changes by ``±2``
exactly where the row crosses a curve (the crossing polished by Newton on the
row, its direction the sign of ``Re dlam/dx``).  The left-edge values come from
the chart's own counts on its rows, carried up or down the edge across the
curves that meet it.  The shading of a figure is then exact in ``x`` to the
Newton tolerance and resolved to one raster row in ``y``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from .charfun import HopfCurve, crossing_rate
from .chart_curves import ChartPlane

__all__ = ["ChartRaster", "chart_raster", "line_crossings", "polish_crossing", "zero_root_crossings"]


@dataclass
class ChartRaster:
    """Unstable-root counts at the centres of a fine raster, with the exact row crossings.

    Attributes
    ----------
    xs : ndarray, shape (nx,)
        Pixel centres in ``x``.
    ys : ndarray, shape (ny,)
        Pixel centres (row values) in ``y``.
    counts : ndarray of int, shape (ny, nx)
        Number of characteristic roots with positive real part.
    left : ndarray of int, shape (ny,)
        Count on the left edge ``x = xlo`` of each row.
    crossings : list of list of (float, int)
        Per row, the crossings ``(x, step)`` sorted in ``x``; ``step`` is ``+2``
        or ``-2`` (a Hopf curve), ``+1`` or ``-1`` (a real root through
        ``lam = 0``, where ``D(0)`` changes sign), the change of the count when
        ``x`` increases through it.
    extent : tuple of float
        ``(xlo, xhi, ylo, yhi)``, the box of the chart.
    unresolved : ndarray of bool, shape (ny, nx), optional
        Pixels whose count is not certified: the nearest label of a certified
        chart is unresolved, or the count carried along the row is negative
        (a curve missing or its step wrong).  Drawn hatched.
    line_fixes : int
        Crossings added to the rows and the left edge: Hopf points of the
        line's exact scan (one delay; a delay entering linearly) that no traced
        curve crosses (0 when the curves are complete).
    """

    xs: np.ndarray
    ys: np.ndarray
    counts: np.ndarray
    left: np.ndarray
    crossings: list
    extent: tuple
    unresolved: np.ndarray | None = None
    line_fixes: int = 0

    def areas(self) -> dict[int, float]:
        """Exact share of the box taken by each count, from the crossings (not the pixels).

        Along each row the length of every constant-count interval is summed;
        rows are weighted equally.  Returns ``{count: fraction}``, fractions
        summing to 1.
        """
        xlo, xhi = self.extent[:2]
        out: dict[int, float] = {}
        for c0, row in zip(self.left, self.crossings):
            edges = [xlo] + [min(max(x, xlo), xhi) for x, _ in row] + [xhi]
            c = int(c0)
            for k in range(len(edges) - 1):
                out[c] = out.get(c, 0.0) + (edges[k + 1] - edges[k]) / (xhi - xlo) / len(self.ys)
                if k < len(row):
                    c += row[k][1]
        return out


def line_crossings(curves: list[HopfCurve], axis: int, value: float,
                   tol: float = 0.0) -> list[tuple[float, float]]:
    """Where the polylines cross the line ``coordinate[axis] = value``.

    Parameters
    ----------
    curves : list of HopfCurve
    axis : {0, 1}
        0: the vertical line ``x = value``; 1: the horizontal line ``y = value``.
    value : float
    tol : float
        Distances up to ``tol`` count as on the line (for end points that
        continuation interpolated onto a box edge).

    Returns
    -------
    list of (float, float)
        ``(other coordinate, omega)`` of each crossing, linearly interpolated.
        A vertex on the line counts once, and only where the curve passes
        through (or ends there), not where it touches the line.
    """
    out = []
    for c in curves:
        a, b = (c.x, c.y) if axis == 0 else (c.y, c.x)
        d = np.asarray(a, dtype=float) - value
        d = np.where(np.abs(d) <= tol, 0.0, d)
        n = len(d)
        for i in range(n - 1):
            if d[i] * d[i + 1] < 0:
                s = d[i] / (d[i] - d[i + 1])
                out.append((float(b[i] + s * (b[i + 1] - b[i])),
                            float(c.omega[i] + s * (c.omega[i + 1] - c.omega[i]))))
        for i in np.nonzero(d == 0)[0]:
            through = i == 0 or i == n - 1 or d[i - 1] * d[i + 1] < 0
            if through:
                out.append((float(b[i]), float(c.omega[i])))
    return out


def polish_crossing(ext, name: str, p: np.ndarray, ivary: int, omega: float,
                    span: float) -> tuple[float, float, int, bool]:
    """Newton on parameter ``ivary`` from ``p`` (a crossing seed): ``(value, omega, step, polished)``.

    ``step`` is ``+2`` or ``-2``, the sign of ``Re dlam/d(ivary)`` at the
    crossing.  A Newton result farther than ``span`` from the seed (another
    crossing) is not taken: the seed is kept and ``polished`` is False.
    """
    r = ext.hopf_newton(name, p, ivary, omega, 1e-13, 20)
    q = p.copy()
    ok = r["status"] == 0 and abs(r["value"] - p[ivary]) <= span
    if ok:   # the same crossing, polished
        q[ivary], omega = r["value"], r["omega"]
    rate = crossing_rate(ext, name, q, omega, ivary)
    return float(q[ivary]), float(omega), 2 if rate > 0 else -2, bool(ok)


def zero_root_crossings(ext, name: str, p: np.ndarray, ivary: int, lo: float, hi: float,
                        n: int = 64) -> list[tuple[float, int]]:
    """Where a real root crosses ``lam = 0`` as parameter ``ivary`` runs over ``[lo, hi]``.

    There ``D(0)`` changes sign (sampled at ``n`` points, each change located
    by Brent's method); the step is ``+1`` or ``-1``, the sign of
    ``dlam/dq = -D_q(0) / D_lam(0)``.  A ``D(0)`` that vanishes identically
    (a permanent zero root, not counted as unstable) gives no crossing.

    Returns
    -------
    list of (float, int)
        ``(value, step)``, sorted.
    """
    from scipy.optimize import brentq

    q = np.array(p, dtype=float)

    def d0(v: float) -> float:
        q[ivary] = v
        return float(ext.char_eval(name, q, 0j, False)[0].real)

    vs = np.linspace(lo, hi, n)
    ds = np.array([d0(v) for v in vs])
    out = []
    for k in np.flatnonzero(ds[:-1] * ds[1:] < 0):
        try:
            v = brentq(d0, vs[k], vs[k + 1], xtol=1e-14 * max(1.0, abs(vs[k])), rtol=1e-14)
        except ValueError:
            continue
        q[ivary] = v
        out.append((float(v), 1 if crossing_rate(ext, name, q, 0.0, ivary) > 0 else -1))
    return out


def chart_raster(model: str | DDEModel, params: Mapping[str, float] | None, chart, nx: int = 600,
                 ny: int = 400) -> ChartRaster:
    """The counts of ``chart`` on a fine ``ny`` x ``nx`` raster, bounded by the exact curves.

    Parameters
    ----------
    model : str or DDEModel
        The model of the chart.
    params : mapping or None
        The fixed parameters the chart was computed with.
    chart : StabilityChart
        From :func:`codegen.stability_chart`; its box is ``gx[0]..gx[-1]`` by
        ``gy[0]..gy[-1]``.
    nx, ny : int
        Raster columns and rows (pixel centres).

    Returns
    -------
    ChartRaster
        ``counts`` has shape ``(ny, nx)``.

    Notes
    -----
    Cost: one Newton polish and one crossing rate (both in C) per crossing of
    a row or of the left edge; no spectrum is computed.  Each row's left-edge
    count is taken from the nearest chart row and carried along the edge
    across the curves that meet it (end points within ``1e-9`` of the box
    width count as on the edge).
    """
    for name, v in (("nx", nx), ("ny", ny)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 2:
            raise ValueError(f"{name} must be an integer >= 2, got {v!r}")
    m = as_model(model)
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m)
    ix, iy = m.param_names.index(chart.x_name), m.param_names.index(chart.y_name)
    xlo, xhi, ylo, yhi = float(chart.gx[0]), float(chart.gx[-1]), float(chart.gy[0]), float(chart.gy[-1])
    xs = xlo + (np.arange(nx) + 0.5) / nx * (xhi - xlo)   # no overflow on a box of width ~1e308
    ys = ylo + (np.arange(ny) + 0.5) / ny * (yhi - ylo)
    base = np.ascontiguousarray(m.param_vector(vals), dtype=float)

    gx, gy = np.asarray(chart.gx, dtype=float), np.asarray(chart.gy, dtype=float)
    plane = ChartPlane(m, ext, vals, ix, iy, gx, gy, (0.01, 0.03, 1e-12, 2))   # its exact line scans
    fixes = [0]

    def line(axis: int, value: float) -> list[tuple[float, int]]:
        """Crossings ``(position, step)`` of the line ``coordinate[axis] = value`` by the curves, polished;
        where the Hopf points of the line come from an exact scan (:meth:`ChartPlane.hopf_on`), a Hopf
        point no curve crosses is added (a traced crossing the scan does not find is kept: the scan
        can miss a point where the delayed term nearly vanishes, a curve is Newton-exact)."""
        iv, (lo, hi) = (ix, (xlo, xhi)) if axis == 1 else (iy, (ylo, yhi))
        L = hi - lo
        got = []
        edge_tol = 1e-9 * ((yhi - ylo) if axis == 1 else L)
        for pos, wc in line_crossings(chart.curves, axis, value, tol=edge_tol):
            p = base.copy()
            p[ix], p[iy] = (pos, value) if axis == 1 else (value, pos)
            got.append(polish_crossing(ext, m.name, p, iv, wc, 0.01 * L))
        if not plane.exact[0 if axis == 1 else 1]:
            return [(q, st) for q, _, st, _ in got]
        pts = plane.hopf_on(axis, value, lo, hi, 60)
        out, used = [(q, st) for q, _, st, _ in got], set()
        for q, w in pts:
            k = next((k for k, (c, wc, _, ok) in enumerate(got) if k not in used
                      and abs(q - c) <= (1e-6 if ok else 1e-3) * L
                      and abs(w - wc) <= (1e-6 if ok else 1e-3) * max(1.0, abs(w))), None)
            if k is not None:
                used.add(k)
                continue
            p = base.copy()
            p[ix], p[iy] = (q, value) if axis == 1 else (value, q)
            out.append((q, 2 if crossing_rate(ext, m.name, p, w, iv) > 0 else -2))
            fixes[0] += 1
        return out

    # the left edge: crossings in y, each with its step for increasing y
    edge = line(0, xlo)
    p = base.copy()
    p[ix] = xlo
    edge += zero_root_crossings(ext, m.name, p, iy, ylo, yhi)
    left = np.zeros(ny, dtype=int)
    for j, yv in enumerate(ys):
        k = int(np.argmin(np.abs(chart.gy - yv)))
        c = int(round(chart.unstable[k, 0]))
        lo_, hi_ = sorted((float(chart.gy[k]), yv))
        sign = 1 if yv >= chart.gy[k] else -1
        c += sign * sum(st for yc, st in edge if lo_ < yc <= hi_)
        left[j] = c

    counts = np.zeros((ny, nx), dtype=int)
    rows = []
    for j, yv in enumerate(ys):
        row = line(1, float(yv))
        p = base.copy()
        p[iy] = yv
        row += zero_root_crossings(ext, m.name, p, ix, xlo, xhi)   # real roots through 0: steps of 1
        row.sort()
        rows.append(row)
        c = np.full(nx, left[j])
        for x, st in row:
            c[xs >= x] += st
        counts[j] = c
    zero_cols = []   # real roots through 0 along the grid columns (a boundary no curve carries)
    for xv in chart.gx:
        p = base.copy()
        p[ix] = float(xv)
        zero_cols.append([yc for yc, _ in zero_root_crossings(ext, m.name, p, iy, ylo, yhi)])
    return ChartRaster(xs, ys, counts, left, rows, (xlo, xhi, ylo, yhi),
                       _doubtful(chart, xs, ys, counts, left, rows, zero_cols), fixes[0])


def _doubtful(chart, xs: np.ndarray, ys: np.ndarray, counts: np.ndarray, left: np.ndarray,
              rows: list, zero_cols: list) -> np.ndarray:
    """Pixels whose count is not certified by the chart's labels.

    Negative counts; pixels nearest to an unresolved label; and every region of
    the raster (4-connected pixels of one count) that holds a grid point
    whose label (a direct count) differs from the count the raster carries to
    it (along the nearest raster row, exactly at the grid point's ``x``;
    grid points with a curve between them and that row are not compared) --
    a boundary the curves do not carry makes the counts wrong beyond it.
    """
    from scipy import ndimage

    bad = counts < 0
    gx, gy = np.asarray(chart.gx), np.asarray(chart.gy)
    unres = getattr(chart, "unresolved", None)
    if unres is None:
        return bad
    unres = np.asarray(unres, dtype=bool)
    ji = np.abs(ys[:, None] - gy[None, :]).argmin(axis=1)
    ii = np.abs(xs[:, None] - gx[None, :]).argmin(axis=1)
    bad |= unres[np.ix_(ji, ii)]
    pj = np.abs(ys[None, :] - gy[:, None]).argmin(axis=1)   # the raster row nearest each grid row
    pi = np.abs(xs[None, :] - gx[:, None]).argmin(axis=1)
    span = 1e-9 * (gx[-1] - gx[0])
    wrong = np.zeros(counts.shape, dtype=bool)
    for i, xv in enumerate(gx):
        col = [yc for yc, _ in line_crossings(chart.curves, 0, float(xv))] + zero_cols[i]
        for j, yv in enumerate(gy):
            r = pj[j]
            lo, hi = sorted((float(yv), float(ys[r])))
            if unres[j, i] or any(lo <= yc <= hi for yc in col):
                continue
            if any(abs(xc - xv) <= span for xc, _ in rows[r]):
                continue   # the grid point is on a boundary
            carried = int(left[r]) + sum(st for xc, st in rows[r] if xc < xv)
            if carried != int(chart.unstable[j, i]):
                wrong[r, pi[i]] = True
    if np.any(wrong):
        for c in np.unique(counts[wrong]):
            comp, _ = ndimage.label(counts == c)
            ids = np.unique(comp[wrong & (counts == c)])
            bad |= np.isin(comp, ids[ids > 0])
    return bad
