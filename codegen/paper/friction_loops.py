"""Step: LuGre friction against v_r for prescribed oscillating sliding, beside the static curve."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .report import Report, save_figure

__all__ = ["compute_friction_loops", "draw_friction_loops", "report_friction_loops"]


def _stribeck(P: dict, v):
    return P["mu_k"] + (P["mu_s"] - P["mu_k"]) * np.exp(-(v / P["v_s"]) ** 2)


def compute_friction_loops(P: dict, frequencies=(0.5, 2.0, 8.0)) -> dict:
    """Friction loops ``{W: (v_r, f)}`` for ``v_r = 0.5 + 0.45 sin(W t)`` (SciPy Radau, tight tolerances)."""
    from scipy.integrate import solve_ivp

    loops = {}
    for Om in frequencies:
        def vr(t, Om=Om):
            return 0.5 + 0.45 * np.sin(Om * t)

        def rhs(t, z, vr=vr):
            v = vr(t)
            return [v - P["sigma0"] * abs(v) * z[0] / _stribeck(P, v)]
        t_end = 6 * 2 * math.pi / Om
        te = np.linspace(4 * 2 * math.pi / Om, t_end, 2000)
        s = solve_ivp(rhs, (0, t_end), [_stribeck(P, 0.5) / P["sigma0"]], method="Radau", t_eval=te,
                      rtol=1e-9, atol=1e-13)
        v = vr(s.t)
        z = s.y[0]
        dz = v - P["sigma0"] * np.abs(v) * z / _stribeck(P, v)
        loops[Om] = (v, P["sigma0"] * z + P["sigma1"] * dz + P["sigma2"] * v)
    return loops


def loop_widths(loops: dict) -> dict:
    """Width of each loop at ``v_r = 0.5``: the difference between its two branches."""
    out = {}
    for Om, (v, f) in loops.items():
        near = np.abs(v - 0.5) < 0.01
        out[Om] = float(f[near].max() - f[near].min())
    return out


def draw_friction_loops(P: dict, loops: dict, out: Path, files: list[str]) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    vv = np.linspace(-1.2, 1.2, 600)
    ax.plot(vv, np.sign(vv) * _stribeck(P, vv), "k--", lw=1, label="static Stribeck sign(v) g(v)")
    for Om, (v, f) in loops.items():
        ax.plot(v, f, lw=1.1, label=f"LuGre, forcing frequency {Om:g}")
    ax.set_xlabel("relative velocity v_r (non-dimensional)")
    ax.set_ylabel("friction per unit normal load f")
    ax.set_title("LuGre friction hysteresis (v_r = 0.5 + 0.45 sin(W t))")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out, "friction_hysteresis", files)
    plt.close(fig)


def report_friction_loops(rep: Report, widths: dict) -> None:
    rep.h("LuGre friction hysteresis")
    rep.p("Width of the friction loop at v_r = 0.5 for forcing frequencies "
          + ", ".join(f"{k:g}: {v:.4g}" for k, v in widths.items())
          + " (the loop widens with frequency: dynamic friction, absent from the static law).")
