"""Step: bifurcation diagrams in v_b by simulation (up and down sweeps) against the MMS branches."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sweep.bifurcation import bifurcation_sweep
from .hopf_tables import HopfCase
from .report import Report, save_figure

__all__ = ["compute_diagram", "draw_diagram", "hysteresis", "report_diagram"]


def compute_diagram(m, case: HopfCase, rng: tuple, quick: bool, progress: bool = False):
    """The two-way simulation sweep (an xarray Dataset) over ``rng`` at the case's control parameters.

    ``progress`` shows the sweep's own bar (removed when done) below the reproduction's."""
    n = 13 if quick else 41
    values = np.linspace(rng[0], rng[1], n)
    t_max = 2000.0 if quick else 5000.0
    return bifurcation_sweep(m, case.params, "v_b", values, direction="both", t_settle=40.0, t_max=t_max,
                             window=20.0, tol=1e-2, perturb={"x": 0.05}, progress=progress,
                             progress_leave=False)


def hysteresis(ds) -> dict:
    """Coexisting attractors, not the lag of a slow transient near a boundary.

    At a v_b where both sweeps converged, one sits on a large cycle (at least half
    the largest amplitude) and the other at most a tenth of it.
    """
    values = np.asarray(ds["v_b"])
    up = np.asarray(ds["ptp_x"].sel(direction="up"))
    down = np.asarray(ds["ptp_x"].sel(direction="down"))
    capped = np.asarray(ds["capped"]).astype(bool)
    scale = max(1e-12, float(np.nanmax(np.concatenate([up, down]))))
    settled = ~capped.any(axis=0)
    hi_, lo_ = np.maximum(up, down), np.minimum(up, down)
    differ = (hi_ >= 0.5 * scale) & (lo_ <= 0.1 * hi_) & settled
    where = values[differ]
    return {"hysteresis": bool(differ.any()), "max_ptp": scale, "capped": int(capped.sum()),
            "values": values.tolist(), "up": up.tolist(), "down": down.tolist(),
            "where": (float(where.min()), float(where.max())) if differ.any() else None}


def draw_diagram(ds, case: HopfCase, title: str, name: str, rng: tuple, out: Path,
                 files: list[str], branches: list | None = None) -> None:
    import matplotlib.pyplot as plt

    values = np.asarray(ds["v_b"])
    up = np.asarray(ds["ptp_x"].sel(direction="up"))
    down = np.asarray(ds["ptp_x"].sel(direction="down"))
    fig, ax = plt.subplots(figsize=(6.5, 5.6))
    # simulation as markers only: a line between sweep points would invent amplitudes across a jump
    ax.plot(values, up, "o", ms=5, color="tab:orange", alpha=0.8, label="simulation, v_b increasing")
    ax.plot(values, down, "s", ms=7, mfc="none", color="tab:green", label="simulation, v_b decreasing")
    for k, b in enumerate(branches or []):
        b.plot(ax, state="x", color="tab:blue",
               label="periodic orbits (collocation; solid stable, dashed unstable)" if k == 0 else None)
    for h, c in zip(case.points, case.crit):
        if not rng[0] <= h.value <= rng[1]:
            continue
        ax.axvline(h.value, color="grey", lw=0.8, ls=":")
        d = np.linspace(0, 0.03, 200)   # MMS is a local (small-amplitude) result
        v = h.value + c.side * d
        inside = (v >= rng[0]) & (v <= rng[1])
        amp = 2 * c.amplitude_coefficient * np.sqrt(d)   # peak-to-peak = 2 x amplitude
        keep = inside & (amp < 2.5)
        ax.plot(v[keep], amp[keep], "k-" if c.kind == "supercritical" else "k--", lw=1.2,
                label=f"MMS branch at v_b = {h.value:.4f} ({c.kind})")
    ax.set_xlabel("belt velocity v_b (non-dimensional)")
    ax.set_ylabel("peak-to-peak of x (non-dimensional)")
    ax.set_title(f"bifurcation diagram, {title}", fontsize=10)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    fig.tight_layout()
    save_figure(fig, out, name, files)
    plt.close(fig)


def report_diagram(rep: Report, title: str, rng: tuple, h: dict) -> None:
    n = len(h["values"])
    rep.p(f"- {title}: {n} points in [{rng[0]:.3g}, {rng[1]:.3g}], up/down sweeps "
          + (f"differ (hysteresis) for v_b in [{h['where'][0]:.3f}, {h['where'][1]:.3f}]" if h["hysteresis"]
             else "agree (no hysteresis)")
          + f"; largest peak-to-peak {h['max_ptp']:.3g}; {h['capped']} point(s) hit the time cap.")
