"""Step: the first delay branch of the stability surface, coloured by the sign of Re beta."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.charts import stability_surface
from ..build.extension import extension_for_model
from .figures import draw_surface
from .report import Report, save_figure

__all__ = ["BOUNDS", "compute_surface", "criticality_segments", "report_surface", "subcritical_fraction",
           "write_surface"]

#: (v_b, Kc, T) ranges of the surface.
BOUNDS = ((0.05, 1.5), (0.0, 3.0), (0.0, 10.0))


def compute_surface(m, n_vb: int, n_w: int, bounds: tuple = BOUNDS, params=None) -> dict:
    """Surface points ``(v_b, Kc(omega), T_0(omega))``, Re beta at each, and the criticality curve.

    ``params``: overrides of the other parameters (default: the model's defaults).

    Returns a dict with ``v_b`` (n_vb,), ``omega`` (n_w,), ``Kc``, ``T``,
    ``re_beta`` (n_vb, n_w; NaN off the box), ``criticality_segments`` (the
    curve Re beta = 0 on the surface as polylines, :func:`criticality_segments`)
    and ``criticality_curve`` (their points as three lists ``v_b, Kc, T``).
    """
    ext = extension_for_model(m)
    w = np.linspace(0.3, 4.0, n_w)
    surf = stability_surface(m, params, *bounds, n_vb=n_vb, branches=1, omega=w)
    vbs, K, T = surf["v_b"], surf["Kc"][0], surf["T"][0]
    RB = np.full((n_vb, n_w), np.nan)
    base = m.resolve(params)
    ik, it = m.param_names.index("Kc"), m.param_names.index("T")
    for i, vb in enumerate(vbs):
        p = np.array(m.param_vector(dict(base, v_b=vb)))
        for j in np.nonzero(np.isfinite(K[i]))[0]:
            p[ik], p[it] = K[i, j], T[i, j]
            RB[i, j] = ext.mms(m.name, p, w[j])[-2]
    segs = criticality_segments(vbs, w, K, T, RB)
    cx, cy, cz = ([float(v) for seg in segs for v in seg[k]] for k in range(3))
    return {"v_b": vbs, "omega": w, "Kc": K, "T": T, "re_beta": RB, "criticality_curve": (cx, cy, cz),
            "criticality_segments": segs}


def criticality_segments(vbs: np.ndarray, w: np.ndarray, K: np.ndarray, T: np.ndarray,
                         RB: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The criticality curve Re beta = 0 on the surface, as polylines ``(v_b, Kc, T)``.

    The zero level of ``RB`` (shape (len(vbs), len(w))) is traced on the
    ``(v_b, omega)`` parameter grid (marching squares, so the curve is found
    whichever way it runs across the grid), and each point is carried onto
    the surface by bilinear interpolation of ``K`` and ``T`` (same shape).
    Points where the surface is not defined (NaN) split the curve.
    """
    import contourpy

    if not np.isfinite(RB).any():
        return []
    gen = contourpy.contour_generator(w, vbs, np.ma.masked_invalid(RB), name="serial")
    dv = (vbs[-1] - vbs[0]) / max(1, len(vbs) - 1)
    dw = (w[-1] - w[0]) / max(1, len(w) - 1)
    out = []
    for line in gen.lines(0.0):
        fi = np.clip((line[:, 1] - vbs[0]) / dv, 0, len(vbs) - 1)
        fj = np.clip((line[:, 0] - w[0]) / dw, 0, len(w) - 1)
        i0 = np.minimum(fi.astype(int), len(vbs) - 2)
        j0 = np.minimum(fj.astype(int), len(w) - 2)
        a, b = fi - i0, fj - j0
        y, z = ((1 - a) * (1 - b) * A[i0, j0] + a * (1 - b) * A[i0 + 1, j0]
                + (1 - a) * b * A[i0, j0 + 1] + a * b * A[i0 + 1, j0 + 1] for A in (K, T))
        x = line[:, 1]
        ok = np.isfinite(y) & np.isfinite(z)
        # split at undefined points, keep pieces of two or more points
        cuts = np.split(np.arange(len(x)), np.nonzero(~ok)[0])
        for idx in cuts:
            idx = idx[ok[idx]]
            if len(idx) >= 2:
                out.append((x[idx], y[idx], z[idx]))
    return out


def subcritical_fraction(surf: dict) -> float:
    """Share of the sampled surface points with Re beta > 0."""
    RB = surf["re_beta"]
    fin = np.isfinite(RB)
    return float(np.mean(RB[fin] > 0)) if fin.any() else 0.0


def write_surface(surf: dict, out: Path, files: list[str], name: str = "stability_surface") -> None:
    import matplotlib.pyplot as plt

    fig = draw_surface(surf)
    save_figure(fig, out, name, files)
    plt.close(fig)


def report_surface(rep: Report, sub_frac: float) -> None:
    rep.h("Stability surface")
    rep.p(f"Surface (v_b, Kc(omega), T_0(omega)) of the first delay branch, coloured by the sign of "
          f"Re beta: {100 * sub_frac:.1f}% of its sampled points are subcritical, "
          f"{100 * (1 - sub_frac):.1f}% supercritical; the criticality curve (Re beta = 0) separates them.")
