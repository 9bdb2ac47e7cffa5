"""Step: (Kc, T) charts at several v_b and the (v_b, Kc) chart at T = 1, coloured by criticality."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.charts import stability_chart
from .figures import chart_legend, draw_chart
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
    fig, axes = plt.subplots(1, len(kc_t), figsize=(4.6 * len(kc_t), 4.6), squeeze=False)
    counts, gh_any = set(), False
    for ax, (vb, ch) in zip(axes[0], kc_t.items()):
        d = draw_chart(ax, ch, m, {"v_b": vb}, legend=False, title=f"(Kc, T) at v_b = {vb}")
        counts |= {int(c) for c in np.unique(d["raster"].counts)}
        gh_any = gh_any or bool(d["generalised_hopf"])
    fig.legend(handles=chart_legend(sorted(counts), True, gh_any), loc="lower center",
               ncol=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    save_figure(fig, out, "chart_Kc_T", files)
    plt.close(fig)
    ch = charts["vb_Kc"]
    fig, ax = plt.subplots(figsize=(8.6, 4.8))
    d = draw_chart(ax, ch, m, {"T": 1.0}, title="(v_b, Kc) at T = 1")
    fig.tight_layout()
    save_figure(fig, out, "chart_vb_Kc", files)
    plt.close(fig)
    return d["generalised_hopf"]


def report_charts(rep: Report, charts: dict, ghs: list) -> None:
    rep.h("Stability charts and generalised Hopf points")
    rep.p(f"(Kc, T) charts at v_b = {', '.join(map(str, charts['Kc_T']))}; (v_b, Kc) chart at T = 1 "
          f"({len(charts['vb_Kc'].curves)} Hopf curve(s)). Region labels are the numbers of unstable roots.")
    every = [*charts["Kc_T"].values(), charts["vb_Kc"]]
    certs = [ch.certificate for ch in every if ch.certificate is not None]
    rep.p(f"Certification: {sum(c.certified for c in certs)} of {len(every)} charts certified (every label "
          "a pseudospectral count inside its region, every change of count along the grid explained by a "
          f"curve); {sum(c.counts for c in certs)} counts, {sum(c.curves_added for c in certs)} curve(s) "
          f"added by the self-check, {sum(c.unresolved for c in certs)} unresolved label(s).")
    rep.numbers["charts_unresolved"] = sum(c.unresolved for c in certs)
    rep.p("Generalised Hopf points (Re beta = 0) on the (v_b, Kc) chart at T = 1: "
          + ("; ".join(f"v_b = {g.x:.8f}, Kc = {g.y:.8f}, omega = {g.omega:.6f}" for g in ghs)
             if ghs else "none found") + ".")
    rep.numbers["generalised_hopf_T1"] = [(g.x, g.y, g.omega) for g in ghs]
