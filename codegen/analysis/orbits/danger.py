"""The danger-zone chart: Hopf curves, fold-of-cycles curves and the regions they bound.

In a parameter plane (e.g. ``(v_b, Kc)`` at ``T = 1``): the Hopf curves and
the unstable-root counts come from :func:`stability_chart`; the generalised
Hopf points from :func:`criticality_along`; from each of them the fold-of-
cycles curve is found by continuing the cycle branch of a nearby subcritical
Hopf point to its fold (:func:`orbit_branch`) and continuing that fold in two
parameters (:func:`fold_curve`).  Labels per grid point:

* ``"unstable"`` -- the equilibrium is unstable;
* ``"bistable"`` -- the equilibrium is stable and lies between a subcritical
  Hopf crossing and the fold crossing of the same row: a stable cycle
  coexists with it (the danger zone);
* ``"equilibrium"`` -- the equilibrium is stable and no stable cycle was found.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ...models import as_model as _as_model
from ..charfun import HopfPoint
from ..charts import stability_chart
from ..criticality import criticality_along
from ..raster import chart_raster
from .branch import orbit_branch
from .fold_curves import FoldCurve, fold_curve

__all__ = ["DangerChart", "danger_zone", "region_fractions", "REGIONS"]

REGIONS = {0: "equilibrium", 1: "bistable", 2: "unstable"}


@dataclass
class DangerChart:
    """Hopf curves, fold curves, generalised Hopf points and region labels on a grid."""

    x_name: str
    y_name: str
    params: dict
    hopf_curves: list
    fold_curves: list[FoldCurve]
    generalised_hopf: list
    gx: np.ndarray
    gy: np.ndarray
    regions: np.ndarray          # (len(gy), len(gx)) codes of REGIONS
    fractions: dict | None = None   # share of the box per region (exact along rows, see region_fractions)

    def to_json(self) -> dict:
        def clean(a):
            return [None if not np.isfinite(v) else float(v) for v in np.asarray(a, float)]
        return {"x": self.x_name, "y": self.y_name, "params": self.params,
                "hopf_curves": [{"x": clean(c.x), "y": clean(c.y)} for c in self.hopf_curves],
                "fold_curves": [{"x": clean(f.x), "y": clean(f.y), "ends": f.ends} for f in self.fold_curves],
                "generalised_hopf": [{"x": g.x, "y": g.y, "omega": g.omega} for g in self.generalised_hopf],
                "grid_x": clean(self.gx), "grid_y": clean(self.gy),
                "regions": [[REGIONS[int(v)] for v in row] for row in self.regions],
                "region_fractions": self.fractions if self.fractions is not None else
                {REGIONS[k]: float(np.mean(self.regions == k)) for k in REGIONS}}

    def plot(self, ax=None, title: str | None = None):
        import matplotlib.pyplot as plt
        from matplotlib.colors import ListedColormap
        if ax is None:
            _, ax = plt.subplots(figsize=(6.5, 4.8))
        cmap = ListedColormap(["#e8f3e8", "#f6c0b0", "#d0d8ec"])
        ax.pcolormesh(self.gx, self.gy, self.regions, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
        for k, c in enumerate(self.hopf_curves):
            ax.plot(c.x, c.y, "k-", lw=1.3, label="Hopf curve" if k == 0 else None)
        for k, f in enumerate(self.fold_curves):
            ax.plot(f.x, f.y, "r--", lw=1.5, label="fold of cycles" if k == 0 else None)
        for k, g in enumerate(self.generalised_hopf):
            ax.plot([g.x], [g.y], "k*", ms=10, label="generalised Hopf" if k == 0 else None)
        from matplotlib.patches import Patch
        handles, labels = ax.get_legend_handles_labels()
        for code, col in zip((0, 1, 2), cmap.colors):
            handles.append(Patch(color=col))
            labels.append({0: "equilibrium only", 1: "bistable (danger zone)",
                           2: "equilibrium unstable"}[code])
        ax.legend(handles, labels, fontsize=7, loc="best")
        ax.set_xlabel(self.x_name)
        ax.set_ylabel(self.y_name)
        ax.set_xlim(self.gx[0], self.gx[-1])
        ax.set_ylim(self.gy[0], self.gy[-1])
        if title:
            ax.set_title(title, fontsize=9)
        return ax


def _crossings(xs: np.ndarray, ys: np.ndarray, yv: float) -> list[float]:
    out = []
    for k in range(len(xs) - 1):
        a, b = ys[k] - yv, ys[k + 1] - yv
        if not (np.isfinite(a) and np.isfinite(b)) or a * b > 0 or a == b:
            continue
        f = a / (a - b)
        out.append(float(xs[k] + f * (xs[k + 1] - xs[k])))
    return out


def region_fractions(raster, folds: list, rows: bool = False):
    """Share of the box taken by each region, from the exact crossings along raster rows.

    Along each row of ``raster`` (:func:`~codegen.analysis.raster.chart_raster`:
    the Hopf crossings with their count steps) the fold-of-cycles crossings are
    merged in; an interval where the equilibrium is stable (count 0) and that
    runs from a Hopf crossing to a fold crossing is bistable, as in the labels
    of :func:`danger_zone`.  Interval lengths are exact in ``x`` (Newton-polished
    Hopf crossings, fold crossings on the fold polyline); rows are weighted
    equally (midpoint rule in ``y``).  Returns ``{region name: fraction}``, and
    with ``rows`` also the per-row lengths, shape ``(ny, 3)``, in units of ``x``.
    """
    xlo, xhi = raster.extent[:2]
    per_row = np.zeros((len(raster.ys), 3))
    for j, (yv, c0, row) in enumerate(zip(raster.ys, raster.left, raster.crossings)):
        ev = [(min(max(x, xlo), xhi), "H", st) for x, st in row]
        ev += [(min(max(x, xlo), xhi), "F", 0) for f in folds for x in _crossings(f.x, f.y, yv)]
        ev.sort(key=lambda e: e[0])
        pts = [(xlo, None, 0)] + ev + [(xhi, None, 0)]
        c = int(c0)
        for k in range(len(pts) - 1):
            (xa, ta, _), (xb, tb, _) = pts[k], pts[k + 1]
            code = 2 if c > 0 else (1 if {ta, tb} == {"H", "F"} else 0)
            per_row[j, code] += xb - xa
            if tb == "H":
                c += pts[k + 1][2]
    frac = {REGIONS[k]: float(np.mean(per_row[:, k]) / (xhi - xlo)) for k in REGIONS}
    return (frac, per_row) if rows else frac


def danger_zone(model, params: Mapping[str, float] | None = None, x: tuple = ("v_b", 0.3, 1.2),
                y: tuple = ("Kc", 0.0, 0.5), *, labels: int = 40, intervals: int = 30,
                offset: float = 0.04, fraction_rows: int = 400) -> DangerChart:
    """Compute the danger-zone chart of ``model`` in the plane ``x`` x ``y``.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        The other parameters (e.g. ``{"T": 1}``).
    x, y : (name, lo, hi)
    labels : int
        Grid points per axis for the region labels.
    intervals : int
        Collocation intervals of the fold-curve orbits.
    offset : float
        Distance (fraction of the ``y`` range) from a generalised Hopf point,
        on its subcritical side, of the Hopf point whose branch seeds the fold curve.
    fraction_rows : int
        Rows of the raster on which the region fractions are measured
        (:func:`region_fractions`: exact along each row).

    Returns
    -------
    DangerChart
    """
    m = _as_model(model)
    vals = m.resolve(params)
    ch = stability_chart(m, vals, x, y, labels=labels)
    ghs = []
    seeds = []
    for c in ch.curves:
        rb, gh = criticality_along(m, vals, c)
        ghs += gh
        for g in gh:
            # a Hopf point of this curve on the subcritical side, offset along y
            ok = np.isfinite(rb) & (rb > 0)
            if not np.any(ok):
                continue
            d = np.hypot((c.x - g.x) / (x[2] - x[1]), (c.y - g.y) / (y[2] - y[1]))
            cand = np.where(ok & (d > offset))[0]
            if len(cand) == 0:
                continue
            k = cand[np.argmin(d[cand])]
            seeds.append((float(c.x[k]), float(c.y[k]), float(c.omega[k])))
    folds: list[FoldCurve] = []
    for xs, ys, w in seeds:
        prm = dict(vals, **{y[0]: ys})
        hp = HopfPoint(x[0], xs, w, "+", 0.0, dict(prm, **{x[0]: xs}))
        try:
            b = orbit_branch(m, prm, x[0], (x[1], x[2]), start=hp, intervals=intervals, max_points=150)
        except ValueError:
            continue
        for f in b.folds()[:1]:
            fc = fold_curve(m, f.orbit, x, y)
            dup = any(np.min(np.hypot((g.x - fc.x[0]) / (x[2] - x[1]), (g.y - fc.y[0]) / (y[2] - y[1])))
                      < 1e-3 for g in folds)
            if len(fc.x) > 1 and not dup:
                folds.append(fc)
    # labels
    reg = np.where(ch.unstable > 0, 2, 0)
    for j, yv in enumerate(ch.gy):
        cross = [(xc, "H") for c in ch.curves for xc in _crossings(c.x, c.y, yv)]
        cross += [(xc, "F") for f in folds for xc in _crossings(f.x, f.y, yv)]
        cross.sort()
        for (xa, ta), (xb, tb) in zip(cross[:-1], cross[1:]):
            if {ta, tb} != {"H", "F"}:
                continue
            inside = (ch.gx > xa) & (ch.gx < xb) & (ch.unstable[j] == 0)
            reg[j, inside] = 1
    fractions = region_fractions(chart_raster(m, vals, ch, nx=8, ny=fraction_rows), folds)
    return DangerChart(x[0], y[0], {k: v for k, v in vals.items() if k not in (x[0], y[0])}, ch.curves, folds,
                       ghs, ch.gx, ch.gy, reg, fractions)
