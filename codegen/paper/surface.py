"""Step: the first delay branch of the stability surface, coloured by the sign of Re beta."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.charts import stability_surface
from ..build.extension import extension_for_model
from .figures import draw_surface
from .report import Report, save_figure

__all__ = ["BOUNDS", "compute_surface", "report_surface", "subcritical_fraction", "write_surface"]

#: (v_b, Kc, T) ranges of the surface.
BOUNDS = ((0.05, 1.5), (0.0, 3.0), (0.0, 10.0))


def compute_surface(m, n_vb: int, n_w: int, bounds: tuple = BOUNDS) -> dict:
    """Surface points ``(v_b, Kc(omega), T_0(omega))``, Re beta at each, and the criticality curve.

    Returns a dict with ``v_b`` (n_vb,), ``omega`` (n_w,), ``Kc``, ``T``,
    ``re_beta`` (n_vb, n_w; NaN off the box) and ``criticality_curve`` (three
    lists: where Re beta changes sign along omega, linearly interpolated).
    """
    ext = extension_for_model(m)
    w = np.linspace(0.3, 4.0, n_w)
    surf = stability_surface(m, None, *bounds, n_vb=n_vb, branches=1, omega=w)
    vbs, K, T = surf["v_b"], surf["Kc"][0], surf["T"][0]
    RB = np.full((n_vb, n_w), np.nan)
    base = m.resolve()
    ik, it = m.param_names.index("Kc"), m.param_names.index("T")
    for i, vb in enumerate(vbs):
        p = np.array(m.param_vector(dict(base, v_b=vb)))
        for j in np.nonzero(np.isfinite(K[i]))[0]:
            p[ik], p[it] = K[i, j], T[i, j]
            RB[i, j] = ext.mms(m.name, p, w[j])[-2]
    cx, cy, cz = [], [], []
    for i in range(n_vb):
        for j in range(n_w - 1):
            a, b = RB[i, j], RB[i, j + 1]
            if np.isfinite(a) and np.isfinite(b) and a * b < 0:
                s = a / (a - b)
                cx.append(vbs[i])
                cy.append(K[i, j] + s * (K[i, j + 1] - K[i, j]))
                cz.append(T[i, j] + s * (T[i, j + 1] - T[i, j]))
    return {"v_b": vbs, "omega": w, "Kc": K, "T": T, "re_beta": RB, "criticality_curve": (cx, cy, cz)}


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
