"""Step: the Lyapunov spectrum along the uncontrolled stick-slip branch (is any of it chaotic?)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..simulate.equilibrium import equilibrium
from ..simulate.lyapunov import lyapunov_exponents
from .report import Report, save_figure

__all__ = ["compute_lyapunov_scan", "draw_lyapunov_scan", "report_lyapunov_scan"]


def compute_lyapunov_scan(m, rng: tuple[float, float], quick: bool, branches=()) -> dict:
    """Two leading exponents from ``equilibrium + (1, 0, 0)`` at ``Kc = 0`` for ``v_b`` in ``rng``.

    Also ``log|mu_2| / period`` of the stable collocation orbits of ``branches``
    in the same range (their largest nontrivial Floquet multiplier), for the figure.
    """
    window = period_doubling_window(branches, rng)
    vbs = np.linspace(rng[0], rng[1], 8 if quick else 30)
    if window is not None:
        # sample inside the window where the period-1 stick-slip cycle is unstable (multiplier < -1)
        inside = np.linspace(window[0], window[1], (3 if quick else 6) + 2)[1:-1]
        vbs = np.unique(np.concatenate([vbs, inside]))
    t_end, transient = (1000.0, 200.0) if quick else (4000.0, 400.0)
    ex, err = [], []
    for vb in vbs:
        prm = {"Kc": 0.0, "v_b": float(vb)}
        vals = m.resolve(prm)
        u0 = equilibrium(m, vals) + np.array([1.0, 0.0, 0.0])
        r = lyapunov_exponents(m, vals, u0, (0.0, t_end), n=2, transient=transient)
        ex.append(r.exponents)
        err.append(r.stderr)
    floq = []
    for b in branches:
        for p in b.points:
            if p.stable and rng[0] <= p.value <= rng[1] and len(p.multipliers) > 1:
                mu = sorted(p.multipliers, key=lambda z: -abs(z))
                nontrivial = min(mu, key=lambda z: abs(z - 1))
                rest = [z for z in mu if z is not nontrivial]
                if rest:
                    floq.append((p.value, float(np.log(abs(rest[0])) / p.period)))
    return {"v_b": vbs, "exponents": np.array(ex), "stderr": np.array(err), "floquet": sorted(floq),
            "t_end": t_end, "transient": transient, "window": window}


def period_doubling_window(branches, rng: tuple[float, float]) -> tuple[float, float] | None:
    """Where the continued cycles have a real Floquet multiplier below -1 (with the located
    period-doubling points), inside ``rng``; None when there is none."""
    vals = [sp_.value for b in branches for sp_ in b.special_points
            if sp_.kind == "period_doubling" and rng[0] <= sp_.value <= rng[1]]
    vals += [p.value for b in branches for p in b.points if rng[0] <= p.value <= rng[1]
             and any(z.real < -1.0 and abs(z.imag) < 1e-9 for z in map(complex, p.multipliers))]
    if len(vals) < 2 or max(vals) - min(vals) <= 0:
        return None
    return float(min(vals)), float(max(vals))


def draw_lyapunov_scan(scan: dict, out: Path, files: list[str]) -> None:
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    v, e, s = scan["v_b"], scan["exponents"], scan["stderr"]
    ax.errorbar(v, e[:, 0], yerr=2 * s[:, 0], fmt="o", ms=4, label=r"$\lambda_1$ (tangent equations)")
    ax.errorbar(v, e[:, 1], yerr=2 * s[:, 1], fmt="s", ms=4, label=r"$\lambda_2$ (tangent equations)")
    if scan["floquet"]:
        fv, fl = zip(*scan["floquet"])
        ax.plot(fv, fl, "k.-", lw=0.6, ms=3, label=r"$\log|\mu_2|/P$ (collocation orbits)")
    ax.axhline(0.0, color="0.6", lw=0.8)
    if scan.get("window") is not None:
        ax.axvspan(*scan["window"], color="tab:orange", alpha=0.15,
                   label="period-1 cycle unstable (multiplier < -1)")
    ax.set_xlabel(r"$v_b$")
    ax.set_ylabel("Lyapunov exponent")
    ax.set_title(r"Stick-slip attractor at $K_c = 0$: leading Lyapunov exponents ($\pm 2$ s.e.)")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    save_figure(fig, out, "lyapunov_stick_slip", files)
    plt.close(fig)


def report_lyapunov_scan(rep: Report, scan: dict) -> None:
    e, s, v = scan["exponents"], scan["stderr"], scan["v_b"]
    z = np.abs(e[:, 0]) / np.maximum(s[:, 0], 1e-12)
    chaotic = [float(x) for x, a, b in zip(v, e[:, 0], s[:, 0]) if a > 4 * b and a > 1e-3]
    rep.h("Lyapunov exponents along the uncontrolled stick-slip branch")
    rep.p(f"- Two leading exponents from equilibrium + (1, 0, 0) at {len(v)} values of v_b in "
          f"[{v[0]:.3f}, {v[-1]:.3f}] (t = {scan['t_end']:g}, transient {scan['transient']:g}, 10 blocks): "
          f"largest exponent |lambda_1| <= {np.nanmax(np.abs(e[:, 0])):.2e} "
          f"(at most {np.nanmax(z):.1f} standard errors from 0); lambda_2 in "
          f"[{np.nanmin(e[:, 1]):.3f}, {np.nanmax(e[:, 1]):.3f}].")
    rep.p("- " + ("chaotic (lambda_1 > 4 s.e.) at v_b = " + ", ".join(f"{x:.3f}" for x in chaotic)
                  if chaotic else "no positive exponent: every attractor reached is a periodic cycle "
                  "(lambda_1 = 0, lambda_2 < 0), no chaos at Kc = 0 on this range."))
    w = scan.get("window")
    if w is not None:
        inw = (v >= w[0]) & (v <= w[1])
        rep.p(f"- period-doubling window of the continued stick-slip cycles: v_b in [{w[0]:.5f}, {w[1]:.5f}] "
              "(a real Floquet multiplier below -1); exponents of the attractor there: "
              + "; ".join(f"v_b = {x:.4f}: {a:.2e} +- {sa:.0e}, {b:.3f}" for x, a, sa, b
                          in zip(v[inw], e[inw, 0], s[inw, 0], e[inw, 1])) + ".")
    rep.numbers["lyapunov_stick_slip"] = {"v_b": v.tolist(), "exponents": e.tolist(), "stderr": s.tolist(),
                                          "chaotic_at": chaotic, "period_doubling_window": w}
