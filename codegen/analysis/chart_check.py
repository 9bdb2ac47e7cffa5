"""Certified stability charts: every Hopf curve found, every region label a direct count.

A chart is correct only if every change of the unstable-root count inside the
box is explained by a traced Hopf curve.  :func:`certify_chart` makes a chart
check itself:

1. **Edges exact.**  A curve that leaves the box ends on the edge by a Newton
   point (``D(i w) = 0`` with the edge coordinate fixed), not on the
   interpolated secant of the continuation.
2. **Line scans.**  Along every grid row and column on which the Hopf points
   are cheap and complete (one delay: the crossing-polynomial phase scan in C;
   several delays: along a delay entering linearly, the exact
   ``|A(iw)| = |B(iw)|`` reduction), every Hopf point must be a crossing of a
   traced curve.  A Hopf point without one seeds a new curve, continued both
   ways (:func:`hopf_continuation`).
3. **Regions counted.**  Grid points joined by a grid edge that no traced
   curve crosses form a region.  Each region is labelled by the number of
   unstable roots counted *at a point inside it* by the pseudospectral
   discretisation (:func:`count_unstable`), and cross-checked at a second
   interior point (another grid point of the region, or, for a region of one
   grid point, a point on a crossing-free part of one of its edges).
4. **Edges explained.**  Across every grid edge the two region counts must
   differ by the sum of the crossing steps of the curves that cross it (``±2``
   per crossing, the sign of ``Re dlam/dq``; curves meeting at an
   intersection are each counted).  A disagreement (inside a region or across
   an edge) is located on one grid edge, that edge is scanned for Hopf points
   (finer scan, or the counting scan of :func:`hopf_points` when no exact scan
   applies) and the new points are continued; the whole check is repeated.
   What still disagrees after ``rounds`` rounds is returned as *unresolved*,
   never silently labelled.

Counts are therefore never inferred: negative or non-integer labels cannot
occur.  Real roots crossing at ``lam = 0`` have no Hopf curve: they are
located on the grid lines where ``D(0)`` changes sign and step the count by
``±1`` (the sign of ``dlam/dq = -D_q(0)/D_lam(0)``).

References
----------
D. Breda, S. Maset, R. Vermiglio, SIAM J. Sci. Comput. 27 (2005) 482-495
(the pseudospectral count); K. L. Cooke, P. van den Driessche, Funkcialaj
Ekvacioj 29 (1986) 77-90 (crossings along a delay).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import DDEModel
from .charfun import HopfCurve
from .chart_curves import (
    EXTEND_FACTOR,
    ChartPlane,
    dedupe_curves,
    extend_curve,
    hopf_continuation,
    polish_edges,
    repair_curve,
)
from .raster import line_crossings, polish_crossing, zero_root_crossings

__all__ = ["ChartCertificate", "certify_chart"]

#: relative distance (box units) and frequency under which a Hopf point is a traced crossing
_MATCH = 1e-6
#: looser match for a crossing whose Newton polish failed (interpolated on a secant)
_LOOSE = 1e-3


@dataclass
class ChartCertificate:
    """What :func:`certify_chart` checked and found.

    Attributes
    ----------
    counts : int
        Pseudospectral counts computed (every label comes from one of them).
    regions : int
        Regions of the label grid (components of grid points joined by edges
        no traced curve crosses).
    lines_scanned : int
        Grid lines scanned for Hopf points (each point must be a traced crossing).
    edges_checked : int
        Grid edges crossed by a curve on which the count difference was checked.
    curves_traced, curves_added, curves_dropped : int
        Curves of the first trace, curves added from Hopf points no traced
        curve explained, and traced curves dropped as copies of another (a
        copy would count its crossings twice).
    zero_root_crossings : int
        Crossings of the grid lines by a real root through ``lam = 0`` (where
        ``D(0)`` changes sign; a step of ``±1``, no Hopf curve).
    disagreements_found : int
        Disagreements found in the first round (a Hopf point on a scanned line
        with no traced crossing, two counts of a region that differ, an edge
        whose count difference is not the sum of its crossing steps).
    disagreements_left : int
        Disagreements of the last round (0 when the chart is certified).
    unresolved : int
        Grid points labelled by a count at the point itself but not explained
        by the curves (see ``StabilityChart.unresolved``).
    rounds : int
        Rounds of check and reseed.
    curves_truncated : int
        Curves still cut at ``maxpts`` after their extension
        (:func:`~codegen.analysis.chart_curves.extend_curve`): they end inside
        the box, so the chart is not certified.
    notes : list of str
        One line per disagreement of the last round, and per failure.
    repairs : list of str
        One line per traced curve that jumped between branches (a continuation
        step landing on a nearby branch) and was traced again.
    """

    counts: int = 0
    regions: int = 0
    lines_scanned: int = 0
    edges_checked: int = 0
    curves_traced: int = 0
    curves_added: int = 0
    curves_dropped: int = 0
    zero_root_crossings: int = 0
    disagreements_found: int = 0
    disagreements_left: int = 0
    unresolved: int = 0
    rounds: int = 0
    curves_truncated: int = 0
    notes: list = field(default_factory=list)
    repairs: list = field(default_factory=list)

    @property
    def certified(self) -> bool:
        """Every label a direct count and every change of count explained by a curve."""
        return self.unresolved == 0 and self.disagreements_left == 0 and self.curves_truncated == 0

    def to_json(self) -> dict:
        d = {k: getattr(self, k) for k in ("counts", "regions", "lines_scanned", "edges_checked",
                                          "curves_traced", "curves_added", "curves_dropped",
                                          "zero_root_crossings", "disagreements_found",
                                          "disagreements_left", "unresolved", "rounds",
                                          "curves_truncated")}
        d["certified"] = self.certified
        d["notes"] = list(self.notes)
        d["repairs"] = list(self.repairs)
        return d


def _crossings(plane: ChartPlane, curves: list[HopfCurve], axis: int, value: float
               ) -> list[tuple[float, float, int, bool]]:
    """Traced crossings of a grid line: ``(position, omega, step, polished)``, sorted."""
    iv, L = (plane.ix, plane.L[0]) if axis == 1 else (plane.iy, plane.L[1])
    out = []
    for pos, w in line_crossings(curves, axis, value, tol=1e-9 * plane.L[1 - axis]):
        p = plane.p(pos, value) if axis == 1 else plane.p(value, pos)
        q, wq, st, ok = polish_crossing(plane.ext, plane.m.name, p, iv, w, 0.01 * L)
        out.append((q, wq, st, ok))
    return sorted(out)


def _unexplained(pts, cross, L: float) -> list[tuple[float, float]]:
    """Hopf points ``(position, omega)`` that match no traced crossing."""
    out = []
    for q, w in pts:
        hit = False
        for c, wc, _, ok in cross:
            tol = _MATCH if ok else _LOOSE
            if abs(q - c) <= tol * L and abs(w - wc) <= tol * max(1.0, abs(w)):
                hit = True
                break
        if not hit:
            out.append((q, w))
    return out


class _Grid:
    """Crossings of every grid edge, regions and their counts for one set of curves."""

    def __init__(self, plane: ChartPlane, curves: list[HopfCurve]):
        self.plane = plane
        gx, gy = plane.gx, plane.gy
        self.rows = [_crossings(plane, curves, 1, float(v)) for v in gy]
        self.cols = [_crossings(plane, curves, 0, float(v)) for v in gx]
        nx, ny = len(gx), len(gy)
        parent = list(range(nx * ny))

        def find(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        self.hsteps = np.zeros((ny, nx - 1), dtype=int)   # sum of steps on edge (i, j)-(i+1, j)
        self.hn = np.zeros((ny, nx - 1), dtype=int)       # number of crossings on it
        self.vsteps = np.zeros((ny - 1, nx), dtype=int)
        self.vn = np.zeros((ny - 1, nx), dtype=int)
        for j, row in enumerate(self.rows):
            for q, _, st, _ in row:
                i = int(np.searchsorted(gx, q, side="right")) - 1
                if 0 <= i < nx - 1:
                    self.hsteps[j, i] += st
                    self.hn[j, i] += 1
        for i, col in enumerate(self.cols):
            for q, _, st, _ in col:
                j = int(np.searchsorted(gy, q, side="right")) - 1
                if 0 <= j < ny - 1:
                    self.vsteps[j, i] += st
                    self.vn[j, i] += 1
        # real roots cross at lam = 0 where D(0) changes sign: no Hopf curve, but a boundary with
        # a step of +-1 (the sign of dlam/dq there)
        self.folds = 0
        for j, v in enumerate(gy):
            for q, st in zero_root_crossings(plane.ext, plane.m.name, plane.p(gx[0], v), plane.ix,
                                             plane.box[0], plane.box[1], 64):
                i = min(int(np.searchsorted(gx, q, side="right")) - 1, nx - 2)
                self.hsteps[j, i] += st
                self.hn[j, i] += 1
                self.folds += 1
        for i, v in enumerate(gx):
            for q, st in zero_root_crossings(plane.ext, plane.m.name, plane.p(v, gy[0]), plane.iy,
                                             plane.box[2], plane.box[3], 64):
                j = min(int(np.searchsorted(gy, q, side="right")) - 1, ny - 2)
                self.vsteps[j, i] += st
                self.vn[j, i] += 1
                self.folds += 1
        for j in range(ny):
            for i in range(nx):
                if i + 1 < nx and self.hn[j, i] == 0:
                    parent[find(j * nx + i)] = find(j * nx + i + 1)
                if j + 1 < ny and self.vn[j, i] == 0:
                    parent[find(j * nx + i)] = find((j + 1) * nx + i)
        roots = np.array([find(a) for a in range(nx * ny)])
        _, self.region = np.unique(roots, return_inverse=True)
        self.region = self.region.reshape(ny, nx)
        self.nregions = int(self.region.max()) + 1

    def neighbours(self, j: int, i: int):
        """Grid neighbours joined to ``(j, i)`` by a crossing-free edge."""
        ny, nx = self.region.shape
        if i + 1 < nx and self.hn[j, i] == 0:
            yield j, i + 1
        if i > 0 and self.hn[j, i - 1] == 0:
            yield j, i - 1
        if j + 1 < ny and self.vn[j, i] == 0:
            yield j + 1, i
        if j > 0 and self.vn[j - 1, i] == 0:
            yield j - 1, i

    def path(self, a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
        """A crossing-free path of grid points from ``a`` to ``b`` (breadth first)."""
        prev = {a: None}
        todo = [a]
        for cur in todo:
            if cur == b:
                break
            for nb in self.neighbours(*cur):
                if nb not in prev:
                    prev[nb] = cur
                    todo.append(nb)
        out, cur = [], b
        while cur is not None:
            out.append(cur)
            cur = prev[cur]
        return out[::-1]

    def second_point(self, j: int, i: int) -> tuple[float, float]:
        """A point off the grid inside the region of ``(j, i)``: half-way to the first crossing of an edge."""
        gx, gy = self.plane.gx, self.plane.gy
        best, pt = -1.0, (float(gx[i]), float(gy[j]))
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            ii, jj = i + di, j + dj
            if not (0 <= ii < len(gx) and 0 <= jj < len(gy)):
                continue
            if dj == 0:
                line, a, b, L = self.rows[j], gx[i], gx[ii], self.plane.L[0]
            else:
                line, a, b, L = self.cols[i], gy[j], gy[jj], self.plane.L[1]
            lo, hi = min(a, b), max(a, b)
            inner = [q for q, *_ in line if lo <= q <= hi]
            first = (min(inner, key=lambda q: abs(q - a)) if inner else b)
            frac = abs(first - a) / L
            if frac > best:
                best = frac
                mid = a + 0.5 * (first - a) if inner else a + 0.5 * (b - a)
                pt = (float(mid), float(gy[j])) if dj == 0 else (float(gx[i]), float(mid))
        return pt


def certify_chart(m: DDEModel, ext, vals: dict, ix: int, iy: int, curves: list[HopfCurve],
                  gx: np.ndarray, gy: np.ndarray, *, cont: tuple = (0.01, 0.03, 1e-12, 20000),
                  rounds: int = 4, scan_grid: int = 60, extra_counts: int | None = None
                  ) -> tuple[list[HopfCurve], np.ndarray, np.ndarray, ChartCertificate]:
    """Check a chart against direct counts, reseed missing curves, label every region by a count.

    Parameters
    ----------
    m : DDEModel
        The model (compiled, characteristic kernels available).
    ext : module
        Its extension.
    vals : dict
        All parameter values (resolved); the chart's two are overwritten.
    ix, iy : int
        Indices of the chart's parameters.
    curves : list of HopfCurve
        The traced curves (not modified).
    gx, gy : ndarray
        The label grid; the box is ``gx[0]..gx[-1]`` by ``gy[0]..gy[-1]``.
    cont : (h, hmax, tol, maxpts)
        Continuation options for reseeded curves (see :func:`hopf_curves`).
    rounds : int
        Rounds of check and reseed (>= 1).
    scan_grid : int
        Initial grid of each line scan (:func:`hopf_points`; its bisection
        refines it where the phase moves fast).
    extra_counts : int, optional
        Extra count points per region of ``n`` grid points: ``n // extra_counts``
        (default 8) when a direction of the plane has no exact line scan,
        none otherwise.

    Returns
    -------
    (curves, unstable, unresolved, certificate)
        ``curves`` (edges Newton-exact, reseeded curves appended); ``unstable``
        (int, shape ``(len(gy), len(gx))``): the count of each grid point's
        region, or, where unresolved, the count at the point itself;
        ``unresolved`` (bool, same shape); a :class:`ChartCertificate`.
        Never raises for numerical reasons: a failing step is a note.
    """
    plane = ChartPlane(m, ext, vals, ix, iy, np.asarray(gx, dtype=float), np.asarray(gy, dtype=float), cont)
    cert = ChartCertificate(curves_traced=len(curves))
    repaired: list[HopfCurve] = []
    for c in curves:
        got, note = repair_curve(plane, polish_edges(plane, extend_curve(plane, c)))
        repaired += got
        if note:
            cert.repairs.append(note)
    curves, dropped = dedupe_curves(plane, repaired)
    cert.curves_dropped = dropped
    per = extra_counts if extra_counts is not None else (None if all(plane.exact) else 8)
    ny, nx = len(gy), len(gx)
    unresolved = np.zeros((ny, nx), dtype=bool)
    counts = np.zeros((ny, nx), dtype=int)
    rounds = max(1, int(rounds))
    counted_once = False
    for rnd in range(rounds + 1):
        cert.rounds = rnd + 1
        grid = _Grid(plane, curves)
        seeds: list[tuple[float, float, float]] = []
        notes: list[str] = []
        # 1. complete line scans where they are exact
        lines = 0
        for axis, exact, fixed, other, lo, hi, L in (
                (1, plane.exact[0], plane.gy, grid.rows, *plane.box[:2], plane.L[0]),
                (0, plane.exact[1], plane.gx, grid.cols, *plane.box[2:], plane.L[1])):
            if not exact:
                continue
            for v, cross in zip(fixed, other):
                lines += 1
                for q, w in _unexplained(plane.hopf_on(axis, float(v), lo, hi, scan_grid), cross, L):
                    seeds.append((q, float(v), w) if axis == 1 else (float(v), q, w))
                    notes.append(f"Hopf point at ({seeds[-1][0]:.6g}, {seeds[-1][1]:.6g}), omega={w:.6g}, "
                                 "on no traced curve")
        cert.lines_scanned = max(cert.lines_scanned, lines)
        if rnd == 0:
            cert.disagreements_found = len(notes)
        if seeds and rnd < rounds:
            # complete the curves first: counting regions of an incomplete chart would be wasted
            added = _add_curves(plane, curves, seeds, cert)
            cert.curves_added += added
            if added:
                continue
        # 2. one count (two for the cross-check) per region
        reg_count: dict[int, int] = {}
        bad_edges: list[tuple[tuple[int, int], tuple[int, int]]] = []
        unresolved[:] = False
        bad_regions: set[int] = set()
        for r in range(grid.nregions):
            members = np.argwhere(grid.region == r)
            cj, ci = members.mean(axis=0)
            # a member already counted (an earlier round) if any, else the one nearest the centroid
            done = np.array([plane.counted(gx[i], gy[j]) for j, i in members])
            k0 = int(np.argmin((members[:, 0] - cj) ** 2 + (members[:, 1] - ci) ** 2 + 1e9 * ~done))
            j0, i0 = (int(v) for v in members[k0])
            c0 = plane.count(gx[i0], gy[j0])
            reg_count[r] = c0
            checks: list[tuple[int, int] | None] = []
            if len(members) > 1:
                far = np.argsort(-((members[:, 0] - j0) ** 2 + (members[:, 1] - i0) ** 2), kind="stable")
                checks.append(tuple(int(v) for v in members[far[0]]))
                if per and len(members) >= per:   # no exact line scans: more points of large regions
                    checks += [tuple(int(v) for v in members[k]) for k in range(0, len(members), per)]
            else:
                checks.append(None)
            for pt in checks:
                if pt is None:
                    xs, ys = grid.second_point(j0, i0)
                    if plane.count(xs, ys) != c0:
                        unresolved[j0, i0] = True
                        bad_regions.add(r)
                        notes.append(f"two counts: {c0} at ({gx[i0]:.6g}, {gy[j0]:.6g}) and "
                                     f"{plane.count(xs, ys)} at ({xs:.6g}, {ys:.6g}) with no curve between")
                    continue
                if pt == (j0, i0) or plane.count(gx[pt[1]], gy[pt[0]]) == c0:
                    continue
                # a change of count inside a region: find the grid edge where it happens
                path = grid.path((j0, i0), pt)
                a, b = 0, len(path) - 1
                while b - a > 1:
                    mid = (a + b) // 2
                    cm = plane.count(gx[path[mid][1]], gy[path[mid][0]])
                    if cm != c0:
                        b = mid
                    else:
                        a = mid
                bad_edges.append((path[a], path[b]))
                bad_regions.add(r)
                notes.append(f"count {c0} at ({gx[path[a][1]]:.6g}, {gy[path[a][0]]:.6g}) but "
                             f"{plane.count(gx[path[b][1]], gy[path[b][0]])} at ({gx[path[b][1]]:.6g}, "
                             f"{gy[path[b][0]]:.6g}) with no curve between")
        # 3. every crossed edge: the counts differ by the steps of its crossings
        edges = 0
        for j in range(ny):
            for i in range(nx):
                for (jj, ii, st, n) in ((j, i + 1, grid.hsteps[j, i] if i + 1 < nx else 0,
                                         grid.hn[j, i] if i + 1 < nx else 0),
                                        (j + 1, i, grid.vsteps[j, i] if j + 1 < ny else 0,
                                         grid.vn[j, i] if j + 1 < ny else 0)):
                    if n == 0:
                        continue
                    edges += 1
                    ca, cb = reg_count[grid.region[j, i]], reg_count[grid.region[jj, ii]]
                    if cb - ca != st:
                        bad_edges.append(((j, i), (jj, ii)))
                        notes.append(f"count {ca} at ({gx[i]:.6g}, {gy[j]:.6g}), {cb} at ({gx[ii]:.6g}, "
                                     f"{gy[jj]:.6g}), but the curves crossing between step by {st:+d}")
        cert.edges_checked = max(cert.edges_checked, edges)
        # 4. scan each bad edge for the Hopf points that explain it
        for (j, i), (jj, ii) in bad_edges:
            if j == jj:
                axis, v, lo, hi = 1, float(gy[j]), float(gx[i]), float(gx[ii])
                cross, L = grid.rows[j], plane.L[0]
            else:
                axis, v, lo, hi = 0, float(gx[i]), float(gy[j]), float(gy[jj])
                cross, L = grid.cols[i], plane.L[1]
            lo, hi = min(lo, hi), max(lo, hi)
            grid_n = scan_grid if plane.exact[0 if axis == 1 else 1] else 8
            new = _unexplained(plane.hopf_on(axis, v, lo, hi, grid_n), cross, L)
            for q, w in new:
                seeds.append((q, v, w) if axis == 1 else (v, q, w))
        if not counted_once:
            cert.disagreements_found += len(notes) - (cert.disagreements_found if rnd == 0 else 0)
            counted_once = True
        cert.disagreements_left = len(notes)
        cert.notes = notes
        for (jj, ii) in np.argwhere(grid.region >= 0):
            counts[jj, ii] = reg_count[grid.region[jj, ii]]
        cert.regions = grid.nregions
        if not seeds:
            break
        if rnd == rounds:
            cert.notes.append(f"{len(seeds)} Hopf point(s) left unexplained after {rounds} rounds")
            break
        added = _add_curves(plane, curves, seeds, cert)
        cert.curves_added += added
        if not added:
            cert.notes.append("no curve could be continued from the unexplained Hopf points")
            break
    # Hopf points still on no curve: the grid edges they lie on, and the regions at their ends, are
    # not explained; those regions are counted point by point
    for xs, ys, _ in seeds:
        for j, i in _edge_ends(plane.gx, plane.gy, xs, ys):
            unresolved[j, i] = True
            bad_regions.add(int(grid.region[j, i]))
    # a region whose counts differ inside is not one region: every member gets its own count
    for r in sorted(bad_regions):
        for j, i in np.argwhere(grid.region == r):
            counts[j, i] = plane.count(gx[i], gy[j])
    # the final labels against the final curves: an edge whose counts differ by other than its
    # crossing steps is not explained; both ends are unresolved (labelled by their own counts)
    left = []
    for j in range(ny):
        for i in range(nx):
            for jj, ii, st in ((j, i + 1, grid.hsteps[j, i] if i + 1 < nx else 0),
                               (j + 1, i, grid.vsteps[j, i] if j + 1 < ny else 0)):
                if jj < ny and ii < nx and counts[jj, ii] - counts[j, i] != st:
                    unresolved[j, i] = unresolved[jj, ii] = True
                    left.append(f"counts {counts[j, i]} at ({gx[i]:.6g}, {gy[j]:.6g}) and {counts[jj, ii]} "
                                f"at ({gx[ii]:.6g}, {gy[jj]:.6g}) not explained by the curves ({st:+d})")
    for j, i in np.argwhere(unresolved):
        counts[j, i] = plane.count(gx[i], gy[j])   # the point's own count, flagged
    cert.zero_root_crossings = grid.folds
    # the notes of the last round on counts are superseded by this final check
    cert.notes = [n for n in cert.notes if not n.startswith("count ")] + left
    kinds = ("two counts", "Hopf point", "counts ")
    cert.disagreements_left = sum(1 for n in cert.notes if n.startswith(kinds))
    cert.unresolved = int(unresolved.sum())
    cert.counts = plane.ncount
    cert.curves_truncated = sum(1 for c in curves if c.truncated)
    if cert.curves_truncated:
        cert.notes.append(f"{cert.curves_truncated} curve(s) truncated: cut at maxpts={plane.cont[3]} points "
                          f"per direction even when extended to {EXTEND_FACTOR} x maxpts"
                          "; raise maxpts or hmax")
    return curves, counts, unresolved, cert


def _edge_ends(gx: np.ndarray, gy: np.ndarray, xs: float, ys: float) -> list[tuple[int, int]]:
    """The grid points ``(j, i)`` at the ends of the grid edge through ``(xs, ys)`` (on a grid line)."""
    jr = np.flatnonzero(gy == ys)
    if len(jr):
        i = int(np.clip(np.searchsorted(gx, xs) - 1, 0, len(gx) - 2))
        return [(int(jr[0]), i), (int(jr[0]), i + 1)]
    ic = np.flatnonzero(gx == xs)
    if len(ic):
        j = int(np.clip(np.searchsorted(gy, ys) - 1, 0, len(gy) - 2))
        return [(j, int(ic[0])), (j + 1, int(ic[0]))]
    return []


def _add_curves(plane: ChartPlane, curves: list[HopfCurve], seeds: list[tuple[float, float, float]],
                cert: ChartCertificate) -> int:
    """Continue every seed no curve (old or just added) passes through; returns the curves added."""
    added = 0
    for xs, ys, ws in seeds:
        new = curves[len(curves) - added:]
        if new and _on_curves(plane, new, xs, ys, ws):
            continue
        got, note = hopf_continuation(plane, xs, ys, ws)
        if note:
            cert.repairs.append(note)
        curves += got
        added += len(got)
    return added


def _on_curves(plane: ChartPlane, curves: list[HopfCurve], xs: float, ys: float, ws: float) -> bool:
    """Whether one of ``curves`` crosses the row through the seed at the seed (polished)."""
    cross = _crossings(plane, curves, 1, ys)
    if not _unexplained([(xs, ws)], cross, plane.L[0]):
        return True
    cross = _crossings(plane, curves, 0, xs)
    return not _unexplained([(ys, ws)], cross, plane.L[1])

