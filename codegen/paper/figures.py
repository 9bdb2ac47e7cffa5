"""Drawing shared by the reproduction and the ``chart``/``surface`` commands.

:func:`draw_chart` draws a stability chart for print: regions shaded by their
number of unstable roots on a fine raster bounded by the exact Hopf curves
(:func:`codegen.analysis.raster.chart_raster`), one label per region at its
most interior point, the curves coloured by criticality, the generalised Hopf
points marked, and a legend for both.  :func:`draw_surface` draws the
stability surface coloured by the sign of Re beta with the criticality curve
on it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..analysis.criticality import criticality_along
from ..analysis.raster import ChartRaster, chart_raster

__all__ = ["CRITICALITY_COLOURS", "DANGER_COLOURS", "SHADES", "UNRESOLVED_HATCH", "chart_legend",
           "colour_criticality", "danger_raster", "draw_chart", "draw_danger_chart", "draw_surface",
           "region_labels", "shade_of"]

#: grey levels of the regions with 0, 2, 4, 6 and 8 or more unstable roots (print-safe)
SHADES = ("#ffffff", "#d4d4d4", "#a3a3a3", "#737373", "#4d4d4d")
#: curve colours: subcritical (Re beta > 0), supercritical (Re beta < 0)
CRITICALITY_COLOURS = {"subcritical": "tab:red", "supercritical": "tab:blue"}


#: shades of the danger-zone regions: equilibrium only, bistable (danger zone), equilibrium unstable
DANGER_COLOURS = {0: "#e8f3e8", 1: "#f6c0b0", 2: "#d0d8ec"}
DANGER_NAMES = {0: "equilibrium only", 1: "bistable (danger zone)", 2: "equilibrium unstable"}


def shade_of(count: int) -> str:
    """The grey of a region with ``count`` unstable roots (see :data:`SHADES`)."""
    return SHADES[int(np.clip(count // 2, 0, len(SHADES) - 1))]


def colour_criticality(ax, m, params: Mapping[str, float] | None, curves) -> list:
    """Redraw each Hopf curve red where subcritical (Re beta > 0), blue where supercritical.

    Returns the generalised Hopf points found along the curves.
    """
    ghs = []
    for c in curves:
        rb, g = criticality_along(m, params, c)
        ghs += g
        for k in range(len(c.x) - 1):
            if np.isfinite(rb[k]):
                ax.plot(c.x[k:k + 2], c.y[k:k + 2], "-", lw=2.2, zorder=3, solid_capstyle="butt",
                        color=CRITICALITY_COLOURS["subcritical" if rb[k] > 0 else "supercritical"])
    return ghs


def region_labels(raster: ChartRaster, min_share: float = 0.002,
                  min_depth: float = 0.0) -> list[tuple[float, float, int]]:
    """One label per region of the raster: ``(x, y, count)`` at the region's most interior pixel.

    Regions are the connected sets of pixels of equal count (4-connected);
    those smaller than ``min_share`` of the box get no label.  The interior
    point maximises the distance to the region's boundary (the box edges
    included), so it lies inside the region even when the region is not
    convex.  Regions whose most interior pixel lies closer than ``min_depth``
    pixels to their boundary (too thin for a label) get none either.
    """
    from scipy import ndimage

    out = []
    total = raster.counts.size
    for c in np.unique(raster.counts):
        comp, n = ndimage.label(raster.counts == c)
        for k in range(1, n + 1):
            mask = comp == k
            if mask.sum() < min_share * total:
                continue
            dist = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
            j, i = np.unravel_index(int(np.argmax(dist)), dist.shape)
            if dist[j, i] < min_depth:
                continue
            out.append((float(raster.xs[i]), float(raster.ys[j]), int(c)))
    return sorted(out, key=lambda t: (t[2], t[0], t[1]))


#: hatching of chart regions whose count the Hopf curves do not explain
UNRESOLVED_HATCH = "////"


def chart_legend(counts, criticality: bool, generalised_hopf: bool, unresolved: bool = False) -> list:
    """Legend handles: one shade per count present, the curve colours and the generalised Hopf mark.

    Negative counts (impossible for a count of roots) get no shade; ``unresolved``
    adds the hatching of the regions the curves do not explain.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=shade_of(c), edgecolor="0.3", lw=0.6,
                     label=f"{c} unstable roots" + (" (stable)" if c == 0 else ""))
               for c in sorted({int(c) for c in counts}) if c >= 0]
    if unresolved:
        handles.append(Patch(facecolor="w", edgecolor="0.2", lw=0.6, hatch=UNRESOLVED_HATCH,
                             label="unresolved (count not explained by the curves)"))
    if criticality:
        handles += [Line2D([], [], color=CRITICALITY_COLOURS["subcritical"], lw=2.2,
                           label="subcritical Hopf (Re β > 0)"),
                    Line2D([], [], color=CRITICALITY_COLOURS["supercritical"], lw=2.2,
                           label="supercritical Hopf (Re β < 0)")]
    else:
        handles.append(Line2D([], [], color="k", lw=1.2, label="Hopf curve"))
    if generalised_hopf:
        handles.append(Line2D([], [], color="k", marker="*", ms=10, ls="none",
                              label="generalised Hopf (Re β = 0)"))
    return handles


def draw_chart(ax, chart, model, params: Mapping[str, float] | None = None, *, criticality: bool = True,
               raster: tuple[int, int] = (600, 400), labels: bool = True, legend: bool = True,
               title: str | None = None) -> dict:
    """Draw a stability chart for print on ``ax``.

    Parameters
    ----------
    ax : matplotlib Axes
    chart : StabilityChart
        From :func:`codegen.stability_chart`.
    model : str or DDEModel
        The chart's model.
    params : mapping, optional
        The fixed parameters the chart was computed with.
    criticality : bool
        Colour the curves by the sign of Re beta (MMS; needs the model's
        ``mms`` kernel) and mark the generalised Hopf points; else black curves.
    raster : (int, int)
        Columns and rows of the shading (:func:`codegen.analysis.raster.chart_raster`).
    labels : bool
        Write the count of each region at its most interior point.
    legend : bool
        Put the legend beside the axes (else only return its handles).
    title : str, optional

    Returns
    -------
    dict
        ``raster`` (:class:`~codegen.analysis.raster.ChartRaster`),
        ``generalised_hopf`` (list of points), ``labels`` (list of
        ``(x, y, count)``) and ``handles`` (legend handles).

    Notes
    -----
    The shading is exact along each raster row: a pixel's count changes
    exactly where the row meets a Hopf curve, so region boundaries follow the
    curves drawn on top to within half a pixel.  Pixels the certification of
    the chart leaves unresolved (``ChartRaster.unresolved``) are white and
    hatched, carry no label and get a legend entry of their own.
    """
    r = chart_raster(model, params, chart, *raster)
    rgb = np.array([[int(s[k:k + 2], 16) / 255 for k in (1, 3, 5)] for s in SHADES])
    img = rgb[np.clip(r.counts // 2, 0, len(SHADES) - 1)]
    if r.unresolved is not None:
        img[r.unresolved] = 1.0   # white under the hatching
    ax.imshow(img, origin="lower", extent=r.extent, aspect="auto", interpolation="nearest", zorder=0)
    for c in chart.curves:
        ax.plot(c.x, c.y, "-", color="k", lw=1.2, zorder=2)
    zero = np.array([(x, y) for y, row in zip(r.ys, r.crossings) for x, st in row if abs(st) == 1])
    if len(zero):   # a real root through 0 (D(0) = 0): located on every raster row, drawn as dots
        ax.plot(zero[:, 0], zero[:, 1], ".", color="k", ms=1.5, zorder=2)
    ghs = colour_criticality(ax, model, params, chart.curves) if criticality else []
    for g in ghs:
        ax.plot(g.x, g.y, "k*", ms=11, zorder=5, markeredgecolor="w", markeredgewidth=0.6)
    unres = r.unresolved if r.unresolved is not None else np.zeros(r.counts.shape, dtype=bool)
    if np.any(unres):   # hatched, never silently shaded as a count
        ax.contourf(r.xs, r.ys, unres.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=[UNRESOLVED_HATCH], zorder=1)
    placed = region_labels(r) if labels else []
    if np.any(unres):   # a label only where its pixel is resolved
        placed = [(x, y, c) for x, y, c in placed
                  if not unres[int(np.argmin(np.abs(r.ys - y))), int(np.argmin(np.abs(r.xs - x)))]]
    for x, y, c in placed:
        ax.text(x, y, str(c), ha="center", va="center", fontsize=9, zorder=4,
                bbox=dict(boxstyle="round,pad=0.2", fc="w", ec="0.4", lw=0.5, alpha=0.9))
    ax.set_xlim(r.extent[0], r.extent[1])
    ax.set_ylim(r.extent[2], r.extent[3])
    ax.set_xlabel(f"{chart.x_name} (non-dimensional)")
    ax.set_ylabel(f"{chart.y_name} (non-dimensional)")
    if title:
        ax.set_title(title)
    handles = chart_legend(np.unique(r.counts[~unres]), criticality, bool(ghs), bool(np.any(unres)))
    if len(zero):
        from matplotlib.lines import Line2D
        handles.append(Line2D([], [], color="k", ls=":", lw=1.5, label="real root through 0 (D(0) = 0)"))
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False,
                  borderaxespad=0.0)
    return {"raster": r, "generalised_hopf": ghs, "labels": placed, "handles": handles}


def _polyline_crossings(xs: np.ndarray, ys: np.ndarray, yv: float) -> list[float]:
    """``x`` where the polyline ``(xs, ys)`` crosses ``y = yv`` (a vertex on the line counts once)."""
    out = []
    d = np.asarray(ys, dtype=float) - yv
    for k in range(len(d) - 1):
        a, b = d[k], d[k + 1]
        if not (np.isfinite(a) and np.isfinite(b)) or a == b or a * b > 0 or (b == 0 and k < len(d) - 2):
            continue
        out.append(float(xs[k] + a / (a - b) * (xs[k + 1] - xs[k])))
    return out


def danger_raster(danger, model, raster: tuple[int, int] = (600, 400)) -> tuple[ChartRaster, np.ndarray]:
    """Region codes of a danger-zone chart on a fine raster, bounded by the exact curves.

    The unstable-root counts come from :func:`~codegen.analysis.raster.chart_raster`
    on the stability chart of the same plane (computed again, exactly as
    :func:`codegen.danger_zone` computes it).  The stable pixels are labelled
    bistable or not by the rule of :func:`codegen.danger_zone`
    (:func:`codegen.analysis.orbits.danger_rows.danger_codes`: the claims of
    the subcritical Hopf crossings and of the dense fold curves along each
    row), applied at every pixel instead of a coarse grid.

    Returns
    -------
    (ChartRaster, ndarray of int, shape (ny, nx))
        The count raster and the codes (0 equilibrium only, 1 bistable,
        2 equilibrium unstable).
    """
    from ..analysis.charts import stability_chart
    from ..analysis.orbits.danger_rows import danger_codes

    gx, gy = danger.gx, danger.gy
    chart = stability_chart(model, danger.params, (danger.x_name, float(gx[0]), float(gx[-1])),
                            (danger.y_name, float(gy[0]), float(gy[-1])), labels=len(gx))
    r = chart_raster(model, danger.params, chart, *raster)
    claims = getattr(danger, "hopf_claims", None) or None
    return r, danger_codes(r, danger.fold_curves, danger.hopf_curves if claims else None, claims,
                           danger.generalised_hopf)


def draw_danger_chart(ax, danger, model, *, raster: tuple[int, int] = (600, 400), labels: bool = True,
                      legend: bool = True, title: str | None = None) -> dict:
    """Draw a danger-zone chart (:class:`codegen.DangerChart`) for print on ``ax``.

    Parameters
    ----------
    ax : matplotlib Axes
    danger : DangerChart
        From :func:`codegen.danger_zone`.
    model : str or DDEModel
        Its model.
    raster : (int, int)
        Columns and rows of the shading (:func:`danger_raster`).
    labels : bool
        Name each region at its most interior point (where it is wide enough).
    legend : bool
        Put the legend beside the axes.
    title : str, optional

    Returns
    -------
    dict
        ``raster`` (the count raster), ``codes`` (ny, nx), ``labels`` and ``handles``.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    r, codes = danger_raster(danger, model, raster)
    rgb = np.array([[int(DANGER_COLOURS[k][i:i + 2], 16) / 255 for i in (1, 3, 5)] for k in (0, 1, 2)])
    ax.imshow(rgb[codes], origin="lower", extent=r.extent, aspect="auto", interpolation="nearest", zorder=0)
    for c in danger.hopf_curves:
        ax.plot(c.x, c.y, "-", color="k", lw=1.2, zorder=2)
    colour_criticality(ax, model, danger.params, danger.hopf_curves)
    for f in danger.fold_curves:
        fx, fy = f.dense(8)                # the Hermite interpolant through the Newton points
        ax.plot(fx, fy, "--", color="k", lw=1.6, zorder=3)
    for g in danger.generalised_hopf:
        ax.plot(g.x, g.y, "k*", ms=11, zorder=5, markeredgecolor="w", markeredgewidth=0.6)
    coded = ChartRaster(r.xs, r.ys, codes, r.left, r.crossings, r.extent)
    placed = region_labels(coded) if labels else []
    wide = region_labels(coded, min_depth=25) if labels else []
    box = dict(boxstyle="round,pad=0.2", fc="w", ec="0.4", lw=0.5, alpha=0.9)
    for x, y, c in placed:
        if (x, y, c) in wide:
            ax.text(x, y, DANGER_NAMES[c], ha="center", va="center", fontsize=8, zorder=4, bbox=box)
        else:   # too thin for its name: the name beside it, an arrow to its most interior point
            ax.annotate(DANGER_NAMES[c], (x, y), xytext=(45, 30), textcoords="offset points", fontsize=8,
                        zorder=4, bbox=box, arrowprops=dict(arrowstyle="->", lw=0.8, color="0.2"))
    ax.set_xlim(r.extent[0], r.extent[1])
    ax.set_ylim(r.extent[2], r.extent[3])
    ax.set_xlabel(f"{danger.x_name} (non-dimensional)")
    ax.set_ylabel(f"{danger.y_name} (non-dimensional)")
    if title:
        ax.set_title(title)
    handles = [Patch(facecolor=DANGER_COLOURS[k], edgecolor="0.3", lw=0.6, label=DANGER_NAMES[k])
               for k in (0, 1, 2) if np.any(codes == k)]
    handles += chart_legend([], True, bool(danger.generalised_hopf))[:2]
    if danger.fold_curves:
        handles.append(Line2D([], [], color="k", ls="--", lw=1.6, label="fold of cycles"))
    handles += chart_legend([], True, bool(danger.generalised_hopf))[2:]
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False,
                  borderaxespad=0.0)
    return {"raster": r, "codes": codes, "labels": placed, "handles": handles}


def draw_surface(surf: dict, title: str = "stability surface, coloured by criticality"):
    """A 3-D figure of the criticality-coloured surface with the criticality curve on it.

    Parameters
    ----------
    surf : dict
        From :func:`codegen.paper.surface.compute_surface`: ``v_b`` (n,),
        ``Kc``, ``T``, ``re_beta`` (n, m) and ``criticality_segments``.
    title : str

    Returns
    -------
    matplotlib Figure
        Faces red where Re beta > 0 (subcritical), blue where Re beta < 0
        (supercritical); the curve Re beta = 0 as a thick black line drawn in
        front of the faces, and a legend for all three.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgba
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    vbs, K, T, RB = surf["v_b"], surf["Kc"], surf["T"], surf["re_beta"]
    fig = plt.figure(figsize=(7.5, 5.8))
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    V = np.repeat(vbs[:, None], K.shape[1], axis=1)
    sub, sup = to_rgba("#e8836f"), to_rgba("#7fa6e0")
    faces = np.where((RB > 0)[..., None], sub, sup)
    ax.plot_surface(V, K, T, facecolors=faces, linewidth=0, antialiased=False, shade=False, zorder=1)
    segs = surf.get("criticality_segments")
    if segs is None:   # a surface dict from before the segments existed: the points alone
        segs = [tuple(np.asarray(a) for a in surf["criticality_curve"])]
    for x, y, z in segs:
        ax.plot(x, y, z, color="k", lw=3.0, zorder=10, solid_capstyle="round")
    ax.view_init(elev=28, azim=-120)     # the side where the sub/supercritical border is in view
    ax.set_xlabel("v_b")
    ax.set_ylabel("Kc")
    ax.set_zlabel("T")
    ax.set_title(title)
    ax.legend(handles=[Patch(facecolor=sub, label="subcritical (Re β > 0)"),
                       Patch(facecolor=sup, label="supercritical (Re β < 0)"),
                       Line2D([], [], color="k", lw=3.0, label="criticality curve (Re β = 0)")],
              fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig
