"""Benchmark of the linear stability analysis against the brute-force grid of eigenvalues.

Run::

    python benchmarks/bench_stability.py [--repeats 3] [--grid 100] [--quick]

For P0 it times (median of ``--repeats`` runs): the ``(Kc, T)`` chart at
``v_b = 0.4`` with 10 delay branches (continuation, and the closed form), the
``(v_b, Kc)`` chart at ``T = 1``, a labelled ``grid x grid`` chart, and the
stability surface over ``v_b in [0.05, 1.5], Kc in [0, 3], T in [0, 10]``; then,
in the same run, the brute-force way (pseudospectral rightmost roots on every
cell of the same grid, as DDE-BIFTOOL / TRACE-DDE users do, fixed N, no
polishing), with the ratio and the agreement of the two labellings.  Targets
(reported, not asserted): each 2-D chart < 1 s, the surface < 10 s, >= 50x
faster than the brute-force grid.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

from codegen.analysis import gain_delay_curves, hopf_curves, stability_chart, stability_surface
from codegen.analysis.spectrum import rightmost_roots
from codegen.build.extension import load_extension
from codegen.models import get_model


def timed(fn, repeats: int):
    out, ts = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, statistics.median(ts)


def residual(curves, base: dict) -> float:
    """Largest |D(i w)| / (|D'(i w)| w) over the interior continuation points (boundary accuracy)."""
    ext = load_extension()
    m = get_model("friction_lugre")
    worst = 0.0
    for c in curves:
        for k in range(1, len(c.x) - 1):
            p = np.array(m.param_vector(m.resolve(dict(base, **{c.x_name: c.x[k], c.y_name: c.y[k]}))))
            D, Dl, _ = ext.char_eval(m.name, p, 1j * c.omega[k], False)
            worst = max(worst, abs(D) / (abs(Dl) * max(1.0, c.omega[k])))
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--grid", type=int, default=100)
    ap.add_argument("--N", type=int, default=20, help="pseudospectral N of the brute-force grid")
    ap.add_argument("--quick", action="store_true", help="grid 30, one repeat")
    args = ap.parse_args()
    if args.quick:
        args.grid, args.repeats = 30, 1
    warnings.simplefilter("ignore", RuntimeWarning)
    rows = []
    base_kt = {"v_b": 0.4}
    # T up to 65 holds 10 branches T_k = T_0 + 2 pi k / omega (omega ~ 1)
    curves, t = timed(lambda: hopf_curves("friction_lugre", base_kt, ("Kc", 0.0, 3.0), ("T", 0.05, 65.0),
                                          lines=12), args.repeats)
    rows.append(("(Kc,T) chart, v_b=0.4, 10 branches (continuation)", t,
                 f"{len(curves)} curves, residual {residual(curves, base_kt):.1e}"))
    closed, t = timed(lambda: gain_delay_curves("friction_lugre", base_kt, branches=10), args.repeats)
    rows.append(("(Kc,T) chart, closed form in omega, 10 branches", t, f"{len(closed)} branches x 4000 pts"))
    base_vk = {"T": 1.0}
    c2, t = timed(lambda: hopf_curves("friction_lugre", base_vk, ("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0)),
                  args.repeats)
    rows.append(("(v_b,Kc) chart, T=1 (continuation)", t,
                 f"{len(c2)} curves, residual {residual(c2, base_vk):.1e}"))
    g = args.grid
    x, y = ("Kc", 0.0, 3.0), ("T", 0.05, 10.0)
    chart, t_ours = timed(lambda: stability_chart("friction_lugre", base_kt, x, y, labels=g), args.repeats)
    rows.append((f"labelled {g}x{g} (Kc,T) chart (curves + exact counts)", t_ours,
                 f"{len(chart.curves)} curves"))
    surf, t = timed(lambda: stability_surface("friction_lugre", None, (0.05, 1.5), (0.0, 3.0), (0.0, 10.0)),
                    args.repeats)
    rows.append(("stability surface v_b x Kc x T (closed form, 60 x 400 x 10)", t,
                 f"{int(np.sum(np.isfinite(surf['Kc'])))} surface points"))

    m = get_model("friction_lugre")
    vals = m.resolve(base_kt)

    def brute():
        cnt = np.zeros((g, g))
        for j, T in enumerate(chart.gy):
            for i, Kc in enumerate(chart.gx):
                r = rightmost_roots(m, dict(vals, Kc=Kc, T=T), 4, N=args.N, polish=False)
                cnt[j, i] = np.sum(r.real > 0)
        return cnt

    t0 = time.perf_counter()
    bf = brute()
    t_bf = time.perf_counter() - t0
    agree = float(np.mean(bf == chart.unstable))
    rows.append((f"brute force: pseudospectral N={args.N} on {g}x{g} (1 run)", t_bf,
                 f"labels agree on {100 * agree:.1f}% of cells"))

    print(f"{'case':62s} {'median s':>10s}  notes")
    for name, tt, note in rows:
        print(f"{name:62s} {tt:10.3f}  {note}")
    cell = (x[2] - x[1]) / (g - 1), (y[2] - y[1]) / (g - 1)
    print(f"\nratio brute force / ours (same {g}x{g} labelled chart): {t_bf / t_ours:.1f}x")
    print(f"boundary: ours to the corrector residual above (Newton, ~1e-12 scaled); "
          f"the grid locates it to a cell ({cell[0]:.3g} in Kc, {cell[1]:.3g} in T)")
    print("targets: 2-D charts < 1 s: " + ("PASS" if max(r[1] for r in rows[:4]) < 1 else "FAIL")
          + f"; surface < 10 s: {'PASS' if rows[4][1] < 10 else 'FAIL'}"
          + f"; >= 50x brute force: {'PASS' if t_bf / t_ours >= 50 else 'FAIL'}")


if __name__ == "__main__":
    main()
