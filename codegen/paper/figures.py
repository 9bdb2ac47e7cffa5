"""Drawing shared by the reproduction and the ``chart``/``surface`` commands."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..analysis.criticality import criticality_along

__all__ = ["colour_criticality", "draw_surface"]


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
                ax.plot(c.x[k:k + 2], c.y[k:k + 2], "-", lw=2.2,
                        color="tab:red" if rb[k] > 0 else "tab:blue")
    return ghs


def draw_surface(surf: dict, title: str = "stability surface: red subcritical, blue supercritical"):
    """A 3-D figure of a criticality-coloured surface (from :func:`codegen.paper.surface.compute_surface`)."""
    import matplotlib.pyplot as plt
    from matplotlib import cm

    vbs, K, T, RB = surf["v_b"], surf["Kc"], surf["T"], surf["re_beta"]
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    V = np.repeat(vbs[:, None], K.shape[1], axis=1)
    colours = np.where(RB > 0, 0.85, 0.25)
    ax.plot_surface(V, K, T, facecolors=cm.coolwarm(np.nan_to_num(colours, nan=0.5)), linewidth=0,
                    antialiased=False, alpha=0.8, shade=False)
    cx, cy, cz = surf["criticality_curve"]
    ax.scatter(cx, cy, cz, color="k", s=6, label="criticality curve (Re beta = 0)")
    ax.set_xlabel("v_b")
    ax.set_ylabel("Kc")
    ax.set_zlabel("T")
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
