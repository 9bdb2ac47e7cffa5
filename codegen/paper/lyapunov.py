"""Step: the Lyapunov spectrum along the uncontrolled stick-slip branch, dense where it is not period 1.

The period-doubling window of the stick-slip cycle at ``Kc = 0`` is where the attractor can be
periodic of higher period or chaotic.  It is taken from the continued branches when they locate
it, and always bracketed by simulation (the largest maxima of ``x`` on a late window are all equal
on a period-1 cycle); inside it the largest exponent is sampled densely, each value with its
statistical error (and, in the full run, its change under a ten times tighter tolerance).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..simulate.equilibrium import equilibrium
from ..simulate.integrate import integrate
from ..simulate.lyapunov import lyapunov_exponents
from .report import Report, save_figure

__all__ = ["bracket_window", "compute_lyapunov_scan", "draw_lyapunov_scan", "period_doubling_window",
           "report_lyapunov_scan"]

#: a largest exponent is called positive when above this many standard errors (and above 1e-3)
SIGMAS = 4.0


def _start(m, vb: float) -> tuple[dict, np.ndarray]:
    vals = m.resolve({"Kc": 0.0, "v_b": float(vb)})
    return vals, equilibrium(m, vals) + np.array([1.0, 0.0, 0.0])


def period_one(m, vb: float, t_end: float = 1500.0, window: float = 500.0) -> bool:
    """True when the motion from ``equilibrium + (1, 0, 0)`` settles on a period-1 cycle.

    The largest maxima of ``x`` over the last ``window`` (those in the upper half of its range)
    agree to 1e-4 on a period-1 cycle; a period-k cycle or chaos spreads them (by ~1e-4 to 1e-3
    inside the window of P0).  ``rtol = 1e-7``: the maxima of a cycle then agree to ~1e-5.
    """
    vals, u0 = _start(m, vb)
    te = np.linspace(t_end - window, t_end, int(window * 100) + 1)
    r = integrate(m, vals, (0.0, t_end), u0, rtol=1e-7, t_eval=te, check_accuracy=False)
    x = r.y[0]
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    if r.status != 0 or len(i) < 4:
        return True   # no oscillation to judge (an equilibrium, or a failed run): not a window point
    pk = x[i]
    big = pk[pk > pk.max() - 0.5 * (pk.max() - x.min())]
    return bool(big.max() - big.min() < 1e-4)


def bracket_window(m, lo: float, hi: float, k: int, bisections: int = 6
                   ) -> tuple[tuple[float, float] | None, float, np.ndarray, list]:
    """Where on ``[lo, hi]`` the attractor is not period 1 (simulation on ``k`` points, ends bisected).

    The outermost grid points that are not period 1 and their period-1 neighbours bracket the
    window's ends; each bracket is bisected ``bisections`` times.  Returns the window (the
    not-period-1 side of each final bracket; None if no grid point is off period 1), the width of
    the final brackets, the grid and its flags.
    """
    grid = np.linspace(lo, hi, k)
    flags = [period_one(m, v) for v in grid]
    out = [i for i, f in enumerate(flags) if not f]
    if not out:
        return None, float(grid[1] - grid[0]), grid, flags
    ends, width = [], float(grid[1] - grid[0])
    for i, j in ((out[0], out[0] - 1), (out[-1], out[-1] + 1)):
        inside = float(grid[i])
        if 0 <= j < k:
            outside = float(grid[j])
            for _ in range(bisections):
                mid = 0.5 * (inside + outside)
                if period_one(m, mid):
                    outside = mid
                else:
                    inside = mid
            width = abs(outside - inside)
        ends.append(inside)
    return (ends[0], ends[1]), width, grid, flags


def compute_lyapunov_scan(m, rng: tuple[float, float], quick: bool, branches=()) -> dict:
    """Exponents from ``equilibrium + (1, 0, 0)`` at ``Kc = 0``: coarse over ``rng``, dense in the window.

    Two leading exponents at coarse points over ``rng``; the window where the attractor is not
    period 1 is bracketed by simulation near the period-doubling window of ``branches`` (over
    ``rng`` when they locate none); the largest exponent at dense points inside it (with
    ``check_accuracy`` when not ``quick``).  Also ``log|mu_2| / period`` of the stable
    collocation orbits of ``branches`` in ``rng``, for the figure.
    """
    branch_window = period_doubling_window(branches, rng)
    if branch_window is not None:
        lo, hi = max(rng[0], branch_window[0] - 0.004), min(rng[1], branch_window[1] + 0.006)
        k = 11 if quick else 41
    else:
        lo, hi = rng   # no window from the branches: a uniform scan (a quick one can miss it)
        k = 25 if quick else 161
    window, width, grid, flags = bracket_window(m, lo, hi, k)
    coarse_t, coarse_tr = (400.0, 100.0) if quick else (3000.0, 400.0)
    vbs = np.linspace(rng[0], rng[1], 4 if quick else 20)
    ex, err = [], []
    for vb in vbs:
        vals, u0 = _start(m, vb)
        r = lyapunov_exponents(m, vals, u0, (0.0, coarse_t), n=2, transient=coarse_tr)
        ex.append(r.exponents)
        err.append(r.stderr)
    dense = []
    dense_t, dense_tr = (1000.0, 300.0) if quick else (6000.0, 1000.0)
    if window is not None:
        inside = np.linspace(window[0], window[1], 8 if quick else 24)
        for vb in inside:
            vals, u0 = _start(m, vb)
            r = lyapunov_exponents(m, vals, u0, (0.0, dense_t), n=1, transient=dense_tr,
                                   check_accuracy=not quick)
            dense.append({"v_b": float(vb), "lambda_1": float(r.exponents[0]), "stderr": float(r.stderr[0]),
                          "status": r.status, "accuracy": r.accuracy,
                          "tolerance_change": None if r.tolerance_change is None
                          else float(r.tolerance_change[0])})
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
            "t_end": coarse_t, "transient": coarse_tr, "window": window, "branch_window": branch_window,
            "bracket_grid": grid, "bracket_period_one": flags, "bracket_width": width, "dense": dense,
            "dense_t_end": dense_t, "dense_transient": dense_tr, "checked": not quick}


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


def _chaotic(d: dict) -> bool:
    return d["lambda_1"] > SIGMAS * d["stderr"] and d["lambda_1"] > 1e-3


def draw_lyapunov_scan(scan: dict, out: Path, files: list[str]) -> None:
    import matplotlib.pyplot as plt
    fig, (ax, az) = plt.subplots(1, 2, figsize=(10.4, 3.9), gridspec_kw={"width_ratios": [1.2, 1]})
    v, e, s = scan["v_b"], scan["exponents"], scan["stderr"]
    ax.errorbar(v, e[:, 0], yerr=2 * s[:, 0], fmt="o", ms=4, label=r"$\lambda_1$ (tangent equations)")
    ax.errorbar(v, e[:, 1], yerr=2 * s[:, 1], fmt="s", ms=4, label=r"$\lambda_2$ (tangent equations)")
    if scan["floquet"]:
        fv, fl = zip(*scan["floquet"])
        ax.plot(fv, fl, "k.-", lw=0.6, ms=3, label=r"$\log|\mu_2|/P$ (collocation orbits)")
    ax.axhline(0.0, color="0.6", lw=0.8)
    for a in (ax, az):
        if scan.get("window") is not None:
            a.axvspan(*scan["window"], color="tab:orange", alpha=0.15, label="not period 1 (simulation)")
    ax.set_xlabel(r"$v_b$")
    ax.set_ylabel("Lyapunov exponent")
    ax.set_title(r"$K_c = 0$: two leading exponents ($\pm 2$ s.e.)", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    dense = scan.get("dense") or []
    if dense:
        dv = np.array([d["v_b"] for d in dense])
        dl = np.array([d["lambda_1"] for d in dense])
        ds = np.array([d["stderr"] for d in dense])
        ch = np.array([_chaotic(d) for d in dense])
        az.errorbar(dv[ch], dl[ch], yerr=2 * ds[ch], fmt="o", color="tab:red", ms=4, label="chaotic")
        az.errorbar(dv[~ch], dl[~ch], yerr=2 * ds[~ch], fmt="o", color="tab:blue", ms=4,
                    label=r"periodic ($\lambda_1 = 0$)")
        az.legend(fontsize=7, loc="upper left")
    else:
        az.text(0.5, 0.5, "no window where the attractor is not period 1", ha="center", va="center",
                transform=az.transAxes, fontsize=8)
    az.axhline(0.0, color="0.6", lw=0.8)
    az.set_xlabel(r"$v_b$")
    az.set_title(r"inside the window: $\lambda_1$ ($\pm 2$ s.e.)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out, "lyapunov_stick_slip", files)
    plt.close(fig)


def report_lyapunov_scan(rep: Report, scan: dict) -> None:
    e, s, v = scan["exponents"], scan["stderr"], scan["v_b"]
    rep.h("Lyapunov exponents along the uncontrolled stick-slip branch")
    rep.p(f"- Two leading exponents from equilibrium + (1, 0, 0) at {len(v)} values of v_b in "
          f"[{v[0]:.3f}, {v[-1]:.3f}] (t = {scan['t_end']:g}, transient {scan['transient']:g}, 10 blocks, "
          f"default tolerance rtol = 1e-8): largest exponent there in "
          f"[{np.nanmin(e[:, 0]):+.1e}, {np.nanmax(e[:, 0]):+.1e}]; lambda_2 in "
          f"[{np.nanmin(e[:, 1]):.3f}, {np.nanmax(e[:, 1]):.3f}].")
    bw, w, grid = scan.get("branch_window"), scan.get("window"), scan["bracket_grid"]
    rep.p("- Period-doubling window of the continued stick-slip cycles (a real Floquet multiplier below -1): "
          + (f"v_b in [{bw[0]:.5f}, {bw[1]:.5f}]." if bw else "not located by the branches."))
    step = grid[1] - grid[0] if len(grid) > 1 else 0.0
    rep.p(f"- Simulation ({len(grid)} points on [{grid[0]:.4f}, {grid[-1]:.4f}], step {step:.1e}, the ends "
          "bisected; period 1 when the largest maxima of x agree to 1e-4): "
          + (f"the attractor is not period 1 for v_b in [{w[0]:.5f}, {w[1]:.5f}] (ends to "
             f"{scan['bracket_width']:.1e}; points off period 1 between the grid points are not seen)."
             if w else "period 1 at every grid point (a window narrower than the step is not seen)."))
    dense = scan.get("dense") or []
    chaotic = [d for d in dense if _chaotic(d)]
    if dense:
        how = ("with check_accuracy (change under rtol/10 beside)" if scan.get("checked")
               else "without the accuracy check (quick run)")
        rep.p(f"- Largest exponent at {len(dense)} points across the window (t = {scan['dense_t_end']:g}, "
              f"transient {scan['dense_transient']:g}, {how}): "
              + "; ".join(f"v_b = {d['v_b']:.5f}: {d['lambda_1']:+.4f} +- {d['stderr']:.4f}"
                          + ("" if d["tolerance_change"] is None
                             else f" (tol. change {d['tolerance_change']:+.4f})")
                          + (": chaotic" if _chaotic(d) else "") for d in dense) + ".")
        if chaotic:
            top = max(chaotic, key=lambda d: d["lambda_1"])
            rep.p(f"- **Chaos at Kc = 0**: largest exponent {top['lambda_1']:+.4f} +- {top['stderr']:.4f} at "
                  f"v_b = {top['v_b']:.5f}; positive (> {SIGMAS:g} s.e.) at v_b = "
                  + ", ".join(f"{d['v_b']:.5f}" for d in chaotic)
                  + "; the other window points are periodic (lambda_1 = 0 within its error).")
        else:
            rep.p(f"- No largest exponent above {SIGMAS:g} standard errors at the {len(dense)} "
                  "window points.")
    rep.numbers["lyapunov_stick_slip"] = {
        "v_b": v.tolist(), "exponents": e.tolist(), "stderr": s.tolist(),
        "chaotic_at": [d["v_b"] for d in chaotic], "period_doubling_window": bw, "window_simulated": w,
        "bracket_step": step, "bracket_width": scan["bracket_width"], "dense": dense}
