"""The danger-zone chart: Hopf curves, fold-of-cycles curves and the regions they bound.

In a parameter plane (e.g. ``(v_b, Kc)`` at ``T = 1``): the Hopf curves and
the unstable-root counts come from :func:`stability_chart`; ``Re beta`` and
the generalised Hopf (GH) points along them from :func:`criticality_along`.
From every subcritical segment of a Hopf curve (``Re beta > 0``) a cycle
branch is started at one of its points (varying the parameter the curve is
more transverse to, within a margin around the box) and followed to its
first fold of cycles (:func:`orbit_branch`); that fold is continued in two
parameters across the box to its ends (:func:`fold_curves`: a GH point, where
it stops, or the box edge, or a reported failure).  A fold already on a
traced curve is not traced again.  Labels (:mod:`.danger_rows`, one rule for
grid, fractions and figures):

* ``"unstable"`` -- the equilibrium is unstable;
* ``"bistable"`` -- the equilibrium is stable and a stable cycle coexists:
  on the cycles' side of a fold curve, or beside a subcritical Hopf crossing
  whose segment has a fold (the danger zone);
* ``"equilibrium"`` -- the equilibrium is stable and no stable cycle was found.

What could not be computed is listed in ``DangerChart.notes`` (and
``incomplete`` is True): a segment whose branch has no fold, a fold curve
that ends in a failure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ...models import as_model as _as_model
from ...simulate.validate import check_int
from ..charfun import HopfPoint, default_axis
from ..charts import stability_chart
from ..criticality import criticality_along
from ..raster import chart_raster
from .branch import orbit_branch
from .collocation import check_mesh_size
from .danger_rows import REGIONS, DangerRule, region_fractions
from .executor import check_workers, mapper
from .fold_curves import FoldCurve, fold_curves

__all__ = ["DangerChart", "danger_zone", "region_fractions", "REGIONS"]


@dataclass
class DangerChart:
    """Hopf curves, fold curves, generalised Hopf points and region labels on a grid.

    ``regions`` has shape ``(len(gy), len(gx))`` with the codes of
    :data:`REGIONS`; ``hopf_re_beta[i]`` is ``Re beta`` at the points of
    ``hopf_curves[i]`` and ``hopf_claims[i]`` the same where the point's
    subcritical segment has a fold of cycles (nan elsewhere: see
    :func:`~.danger_rows.hopf_events`); ``segments`` describes each
    subcritical segment and what was found from it; ``notes`` says where the
    chart is incomplete.
    """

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
    hopf_re_beta: list = field(default_factory=list, repr=False)
    hopf_claims: list = field(default_factory=list, repr=False)
    segments: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    verification: object | None = None
    chart_certified: bool = False   # the stability chart's labels certified (StabilityChart.certified)

    @property
    def incomplete(self) -> bool:
        return bool(self.notes)

    def to_json(self) -> dict:
        def clean(a):
            return [None if not np.isfinite(v) else float(v) for v in np.asarray(a, float)]
        return {"x": self.x_name, "y": self.y_name, "params": self.params,
                "hopf_curves": [{"x": clean(c.x), "y": clean(c.y), "re_beta": clean(rb)}
                                for c, rb in zip(self.hopf_curves, self.hopf_re_beta or
                                                 [np.full(len(c.x), np.nan) for c in self.hopf_curves])],
                "fold_curves": [{"x": clean(f.x), "y": clean(f.y), "period": clean(f.period),
                                 "peak_to_peak": clean(f.peak_to_peak), "ends": f.ends,
                                 "end_kinds": f.end_kinds, "complete": f.complete,
                                 "dense_error": None if not math.isfinite(f.dense_error) else f.dense_error}
                                for f in self.fold_curves],
                "generalised_hopf": [{"x": g.x, "y": g.y, "omega": g.omega} for g in self.generalised_hopf],
                "subcritical_segments": self.segments,
                "grid_x": clean(self.gx), "grid_y": clean(self.gy),
                "regions": [[REGIONS[int(v)] for v in row] for row in self.regions],
                "region_fractions": self.fractions if self.fractions is not None else
                {REGIONS[k]: float(np.mean(self.regions == k)) for k in REGIONS},
                "chart_certified": bool(self.chart_certified),
                "incomplete": self.incomplete, "notes": list(self.notes),
                "verification": self.verification.to_json() if self.verification is not None else None}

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



def _segments(rb: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs ``[i, j]`` of points with ``Re beta > 0``."""
    sub = np.isfinite(rb) & (rb > 0)
    out, k = [], 0
    while k < len(sub):
        if sub[k]:
            j = k
            while j + 1 < len(sub) and sub[j + 1]:
                j += 1
            out.append((k, j))
            k = j + 1
        else:
            k += 1
    return out


def _seed_order(c, i: int, j: int, ghs, widths, offset: float) -> list[int]:
    """Points of the segment ``[i, j]`` to start a branch from: the middle first, then the quarters."""
    idx = []
    for f in (0.5, 0.25, 0.75, 0.1, 0.9):
        k = int(round(i + f * (j - i)))
        if k in idx:
            continue
        d = [math.hypot((c.x[k] - g.x) / widths[0], (c.y[k] - g.y) / widths[1]) for g in ghs]
        if all(v > offset for v in d):
            idx.append(k)
    return idx


def _search_segment(job) -> tuple:
    """Branches from the seeds of one subcritical segment until one has a fold: ``(found, tried)``
    with ``found = (k, vary, branch, fold)`` or None (a module-level function: it may run on Dask)."""
    m, vals, c, i, j, x, y, box, widths, ghs, offset, margin, intervals = job
    found, tried = None, []
    for k in _seed_order(c, i, j, ghs, widths, offset):
        kk = min(max(k, 1), len(c.x) - 2)
        dxk, dyk = (c.x[kk + 1] - c.x[kk - 1]) / widths[0], (c.y[kk + 1] - c.y[kk - 1]) / widths[1]
        steep = abs(dyk) > abs(dxk)
        ax, other = (x, y) if steep else (y, x)
        prm = dict(vals, **{other[0]: float(c.y[k] if steep else c.x[k])})
        v0 = float(c.x[k] if steep else c.y[k])
        hp = HopfPoint(ax[0], v0, float(c.omega[k]), "+", 0.0, dict(prm, **{ax[0]: v0}))
        try:
            b = orbit_branch(m, prm, ax[0], _branch_bounds(box[0 if steep else 1][0],
                                                           box[0 if steep else 1][1], margin),
                             start=hp, intervals=intervals, max_points=150, stop_at_fold=True)
        except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as e:
            tried.append(f"branch from ({c.x[k]:.6g}, {c.y[k]:.6g}) failed to start ({e})")
            continue
        if not b.folds():
            tried.append(f"branch from ({c.x[k]:.6g}, {c.y[k]:.6g}) in {ax[0]}: no fold of cycles "
                         f"({b.status}: {b.reason})")
            continue
        found = (k, ax[0], b, b.folds()[0])
        break
    return found, tried


def _branch_bounds(lo: float, hi: float, margin: float) -> tuple[float, float]:
    # beyond the box by a margin, but a positive parameter stays positive
    w = margin * (hi - lo)
    return (max(lo - w, 0.5 * lo) if lo > 0 else lo - w), hi + w


def _on_curves(xf: float, yf: float, folds: list[FoldCurve], widths, tol: float = 2e-3) -> bool:
    for f in folds:
        dx, dy = f.dense(8)
        if len(dx) and np.min(np.hypot((dx - xf) / widths[0], (dy - yf) / widths[1])) < tol:
            return True
    return False


def _check_args(labels, intervals, offset, fraction_rows, verify, margin) -> None:
    check_mesh_size(intervals, 4)
    # bounded before any work: labels**2 root counts, a raster row each, a set of simulations each
    for nm, v, lo, hi in (("labels", labels, 2, 1000), ("fraction_rows", fraction_rows, 1, 10**5),
                          ("verify", verify, 0, 10**4)):
        check_int(v, nm, lo, hi)
    for nm, v, lo, hi in (("offset", offset, 0.0, 0.5), ("margin", margin, 0.0, 2.0)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and lo < v < hi):
            raise ValueError(f"{nm} must be a number in ({lo:g}, {hi:g}), got {v!r}")


def danger_zone(model, params: Mapping[str, float] | None = None, x: tuple | str | None = None,
                y: tuple | str | None = None, *, labels: int = 40, intervals: int = 30,
                offset: float = 0.04, fraction_rows: int = 400, margin: float = 0.25,
                verify: int = 0, workers: int = 1, scheduler=None) -> DangerChart:
    """Compute the danger-zone chart of ``model`` in the plane ``x`` x ``y``.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        The other parameters (e.g. ``{"T": 1}``).
    x, y : (name, lo, hi), a parameter name (its declared bounds), or None
        The plane.  Default: ``("v_b", 0.3, 1.2)`` x ``("Kc", 0, 0.5)`` for the friction
        oscillator (belt velocity against control gain, the paper's box), else the model's
        declared ``default_plane`` with its bounds (required when it declares none).
    labels : int
        Grid points per axis for the region labels.
    intervals : int
        Collocation intervals of the cycle branches and fold curves.
    offset : float
        Smallest distance (box units) from a generalised Hopf point of the
        Hopf point that starts a branch (the fold is too close to the Hopf
        point there to be found).
    fraction_rows : int
        Rows of the raster on which the region fractions are measured
        (:func:`region_fractions`: exact along each row).
    margin : float
        How far (fraction of the box) beyond the box a branch may run to find
        its fold, and a fold curve that starts outside may run to enter it.
    verify : int
        When > 0, spot-check the chart by that many simulations
        (``codegen.analysis.orbits.verify.verify_danger``) into ``verification``.
    workers : int
        Threads for the cycle branches of the subcritical segments (they are
        independent; the fold curves follow in turn, a fold already traced is
        not traced again).  The chart does not depend on it.
    scheduler : dask.distributed.Client or str, optional
        Run those branches on a Dask cluster instead (a client or an address).

    Returns
    -------
    DangerChart
    """
    m = _as_model(model)
    _check_args(labels, intervals, offset, fraction_rows, verify, margin)
    check_workers(workers, scheduler)
    vals = m.resolve(params)
    friction = {"v_b", "Kc"} <= set(m.param_names)
    x = ("v_b", 0.3, 1.2) if friction and x is None else default_axis(m, x, 0, "x")
    y = ("Kc", 0.0, 0.5) if friction and y is None else default_axis(m, y, 1, "y")
    ch = stability_chart(m, vals, x, y, labels=labels)
    notes: list[str] = []
    if not ch.certified:
        # the "unstable" code and the stable side of each crossing come from these counts
        cert = ch.certificate
        why = "; ".join(cert.notes[:3]) if cert is not None and cert.notes else "no certificate"
        n_bad = "all" if ch.unresolved is None else int(np.sum(ch.unresolved))
        notes.append(f"stability chart not certified ({n_bad} unresolved label(s)): {why}")
    box = ((float(x[1]), float(x[2])), (float(y[1]), float(y[2])))
    widths = (box[0][1] - box[0][0], box[1][1] - box[1][0])
    crit = []
    for ci, c in enumerate(ch.curves):   # a failure is a note, never a curve silently dropped
        try:
            crit.append(criticality_along(m, vals, c))
        except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as e:
            notes.append(f"criticality along Hopf curve {ci} failed ({e}): its subcritical segments, if any, "
                         "were not searched for folds of cycles")
            crit.append((np.full(len(c.x), np.nan), []))
    ghs = [g for _, gh in crit for g in gh]
    folds: list[FoldCurve] = []
    segments: list[dict] = []
    claims = []
    # the branch search of every subcritical segment is independent: in parallel when asked
    jobs = [(m, vals, c, i, j, x, y, box, widths, ghs, offset, margin, intervals)
            for c, (rb, _) in zip(ch.curves, crit) for i, j in _segments(rb)]
    searched = iter(mapper(workers, scheduler)(_search_segment, jobs))
    for ci, (c, (rb, _)) in enumerate(zip(ch.curves, crit)):
        cl = np.full(len(c.x), np.nan)
        for i, j in _segments(rb):
            seg = {"curve": ci, "from": [float(c.x[i]), float(c.y[i])], "to": [float(c.x[j]), float(c.y[j])]}
            found, tried = next(searched)
            if found is None:
                seg["fold"] = None
                notes.append(f"subcritical segment of Hopf curve {ci} from ({c.x[i]:.6g}, {c.y[i]:.6g}) to "
                             f"({c.x[j]:.6g}, {c.y[j]:.6g}): no fold of cycles found; " + "; ".join(tried))
                segments.append(seg)
                continue
            k, vary, b, f = found
            cl[i:j + 1] = rb[i:j + 1]
            xf, yf = float(f.orbit.params[x[0]]), float(f.orbit.params[y[0]])
            seg.update({"seed": [float(c.x[k]), float(c.y[k])], "vary": vary, "fold": [xf, yf]})
            segments.append(seg)
            if _on_curves(xf, yf, folds, widths):
                seg["fold_curve"] = "already traced"
                continue
            side = int(np.sign(b.points[-1].value - f.value)) or None
            try:
                new = fold_curves(m, f.orbit, x, y, generalised_hopf=ghs, margin=margin,
                                  cycles={vary: side} if side else None)
            except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as e:
                notes.append(f"fold curve from ({xf:.6g}, {yf:.6g}): {e}")
                continue
            for fc in new:
                if len(fc.x) < 2:
                    notes.append(f"fold curve from ({xf:.6g}, {yf:.6g}): {fc.ends[0]}")
                    continue
                folds.append(fc)
                for kind, why in zip(fc.end_kinds, fc.ends):
                    if kind not in ("generalised_hopf", "box_edge"):
                        notes.append(f"fold curve from ({xf:.6g}, {yf:.6g}) is incomplete: {why} "
                                     f"(at ({fc.x[-1] if why == fc.ends[-1] else fc.x[0]:.6g}, "
                                     f"{fc.y[-1] if why == fc.ends[-1] else fc.y[0]:.6g}))")
            seg["fold_curve"] = len(folds) - 1 if new else None
        claims.append(cl)
    # labels on the grid, by the rule of danger_rows
    reg = np.where(ch.unstable > 0, 2, 0)
    rule = DangerRule(box, ch.curves, claims, folds, ghs)
    for jy, yv in enumerate(ch.gy):
        for xa, xb, bi in rule.pieces(float(yv)):
            if bi:
                inside = (ch.gx >= xa) & (ch.gx <= xb) & (ch.unstable[jy] == 0)
                reg[jy, inside] = 1
    try:
        fractions = region_fractions(chart_raster(m, vals, ch, nx=8, ny=fraction_rows), folds,
                                     curves=ch.curves, claims=claims, ghs=ghs)
    except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as e:
        notes.append(f"region fractions from the raster failed ({e}): the grid's shares are given instead")
        fractions = None
    out = DangerChart(x[0], y[0], {k: v for k, v in vals.items() if k not in (x[0], y[0])}, ch.curves, folds,
                      ghs, ch.gx, ch.gy, reg, fractions, [rb for rb, _ in crit], claims, segments, notes,
                      chart_certified=ch.certified)
    if verify > 0:
        from .verify import verify_danger
        out.verification = verify_danger(m, out, verify)
    return out
