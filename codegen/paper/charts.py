"""Step: (Kc, T) charts at several v_b and the (v_b, Kc) chart at T = 1, coloured by criticality."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.charts import stability_chart
from .figures import colour_criticality
from .report import Report, save_figure

__all__ = ["compute_charts", "draw_charts", "report_charts"]


def compute_charts(m, quick: bool) -> dict:
    """The charts (``StabilityChart``) of the reproduction."""
    vbs = (0.3, 0.5) if quick else (0.3, 0.4, 0.6)
    labels = 12 if quick else 30
    kc_t = {vb: stability_chart(m, {"v_b": vb}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0), labels=labels)
            for vb in vbs}
    vb_kc = stability_chart(m, {"T": 1.0}, ("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0), labels=labels)
    return {"Kc_T": kc_t, "vb_Kc": vb_kc}


def draw_charts(m, charts: dict, out: Path, files: list[str]) -> list:
    """Draw both figures; returns the generalised Hopf points of the (v_b, Kc) chart."""
    import matplotlib.pyplot as plt

    kc_t = charts["Kc_T"]
    fig, axes = plt.subplots(1, len(kc_t), figsize=(5 * len(kc_t), 4.2))
    for ax, (vb, ch) in zip(np.atleast_1d(axes), kc_t.items()):
        ch.plot(ax, title=f"(Kc, T) at v_b = {vb}")
        colour_criticality(ax, m, {"v_b": vb}, ch.curves)
    fig.tight_layout()
    save_figure(fig, out, "chart_Kc_T", files)
    plt.close(fig)
    ch = charts["vb_Kc"]
    fig, ax = plt.subplots(figsize=(6.5, 5))
    ch.plot(ax, title="(v_b, Kc) at T = 1; red: subcritical, blue: supercritical")
    ghs = colour_criticality(ax, m, {"T": 1.0}, ch.curves)
    for g in ghs:
        ax.plot(g.x, g.y, "k*", ms=10)
    fig.tight_layout()
    save_figure(fig, out, "chart_vb_Kc", files)
    plt.close(fig)
    return ghs


def report_charts(rep: Report, charts: dict, ghs: list) -> None:
    rep.h("Stability charts and generalised Hopf points")
    rep.p(f"(Kc, T) charts at v_b = {', '.join(map(str, charts['Kc_T']))}; (v_b, Kc) chart at T = 1 "
          f"({len(charts['vb_Kc'].curves)} Hopf curve(s)). Region labels are the numbers of unstable roots.")
    rep.p("Generalised Hopf points (Re beta = 0) on the (v_b, Kc) chart at T = 1: "
          + ("; ".join(f"v_b = {g.x:.8f}, Kc = {g.y:.8f}, omega = {g.omega:.6f}" for g in ghs)
             if ghs else "none found") + ".")
    rep.numbers["generalised_hopf_T1"] = [(g.x, g.y, g.omega) for g in ghs]
