"""Step: time histories and phase portraits: stick-slip, decay near the subcritical point, a small cycle."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..simulate.equilibrium import equilibrium
from ..simulate.integrate import integrate
from .hopf_tables import HopfCase
from .report import Report, save_figure

__all__ = ["compute_histories", "draw_histories", "report_histories"]


def compute_histories(m, unc: HopfCase, ctl: HopfCase) -> list[tuple[str, object]]:
    """``[(label, result)]``: integrations to t = 400 from the equilibrium plus a perturbation of x."""
    cases = []
    if unc.points:
        v = unc.points[-1].value + 0.02
        unc_p = {"Kc": 0.0, "v_b": v}
        cases.append((f"uncontrolled, v_b = {v:.3f}, large perturbation (stick-slip)", unc_p, 1.0))
        cases.append((f"uncontrolled, v_b = {v:.3f}, small perturbation (decays)", unc_p, 1e-3))
    if len(ctl.points) == 2:
        v = 0.5 * (ctl.points[0].value + ctl.points[1].value)
        cases.append((f"controlled, v_b = {v:.3f} (small cycle)", dict(ctl.params, v_b=v), 1.0))
    out = []
    for label, prm, dx in cases:
        vals = m.resolve(prm)
        u0 = equilibrium(m, vals) + np.array([dx, 0.0, 0.0])
        out.append((label, integrate(m, vals, (0, 400), u0, rtol=1e-8, atol=1e-11,
                                     t_eval=np.linspace(0, 400, 40001))))
    return out


def late_ptp(runs: list) -> dict:
    """Peak-to-peak of x over t > 300 for each run."""
    return {label: float(np.ptp(r.y[0][r.t > 300])) for label, r in runs}


def draw_histories(runs: list, out: Path, files: list[str]) -> None:
    import matplotlib.pyplot as plt

    if not runs:
        return
    fig, axes = plt.subplots(len(runs), 2, figsize=(10, 3 * len(runs)), squeeze=False)
    for (label, r), (a1, a2) in zip(runs, axes):
        a1.plot(r.t, r.y[0], lw=0.6)
        a1.set_xlabel("t (non-dimensional)")
        a1.set_ylabel("x")
        a1.set_title(label, fontsize=9)
        late = r.t > 300
        a2.plot(r.y[0][late], r.y[1][late], lw=0.8)
        a2.set_xlabel("x")
        a2.set_ylabel("v = x'")
        a2.set_title("phase portrait, t > 300", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out, "time_histories", files)
    plt.close(fig)


def report_histories(rep: Report, ptp: dict) -> None:
    rep.h("Time histories")
    for k, v in ptp.items():
        rep.p(f"- {k}: late peak-to-peak of x = {v:.4g}")
    rep.numbers["time_histories"] = ptp
