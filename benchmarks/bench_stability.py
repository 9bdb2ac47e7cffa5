"""Benchmark of the linear stability analysis against the brute-force grid of eigenvalues.

Run::

    python benchmarks/bench_stability.py [--repeats 5] [--grid 100] [--quick]

For P0 it times (median of ``--repeats`` runs), each with the compiled chart
core (``engine="compiled"``: seeding, deduplication and continuation in one C
call, labels in one more) and, in the same run, the Python reference path
(``engine="python"``: seeds by NumPy sampling, one C call per Newton and per
half curve, a reference count per row): the ``(v_b, Kc)`` Hopf curve at
``T = 1``, the ``(Kc, T)`` chart at ``v_b = 0.4`` with 10 delay branches (and
its closed form), a labelled ``grid x grid`` chart and the stability surface;
then the brute-force way (pseudospectral rightmost roots on every cell of the
same grid, as DDE-BIFTOOL / TRACE-DDE users do, fixed N, no polishing), with
the ratio and the agreement of the labellings.  Both paths must give the same
curves (largest point difference printed) and the same labels.

Targets (printed as PASS/FAIL): (v_b, Kc) curve <= 10 ms; (Kc, T) chart with
10 branches <= 20 ms; labelled 100 x 100 chart (propagated counts,
``certify=False``) <= 50 ms and >= 300x the brute-force grid measured in the
same run; surface < 10 s.  The certified chart (the default of
``stability_chart``) is timed beside it, without a target.  Timings are wall
clock on a possibly shared machine: medians, and ratios from the same run.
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


def curve_diff(new, old) -> float:
    """Largest point difference between two lists of curves (inf if their shapes differ)."""
    if len(new) != len(old) or any(len(a.x) != len(b.x) for a, b in zip(new, old)):
        return float("inf")
    return max((float(np.max(np.abs(np.concatenate([a.x - b.x, a.y - b.y, a.omega - b.omega]))))
                for a, b in zip(new, old)), default=0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--grid", type=int, default=100)
    ap.add_argument("--N", type=int, default=20, help="pseudospectral N of the brute-force grid")
    ap.add_argument("--quick", action="store_true", help="grid 30, three repeats, the reference path once")
    args = ap.parse_args()
    if args.quick:
        args.grid, args.repeats = 30, 3
    ref_repeats = 1 if args.quick else max(1, min(args.repeats, 3))
    warnings.simplefilter("ignore", RuntimeWarning)
    lugre = "friction_lugre"
    base_kt, base_vk = {"v_b": 0.4}, {"T": 1.0}
    # T up to 65 holds 10 branches T_k = T_0 + 2 pi k / omega (omega ~ 1)
    kt = (("Kc", 0.0, 3.0), ("T", 0.05, 65.0))
    vk = (("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0))
    g = args.grid
    lab = (("Kc", 0.0, 3.0), ("T", 0.05, 10.0))
    cases = [
        ("(v_b,Kc) Hopf curve, T=1", 0.010,
         lambda e: hopf_curves(lugre, base_vk, *vk, engine=e), base_vk),
        ("(Kc,T) chart, v_b=0.4, 10 branches", 0.020,
         lambda e: hopf_curves(lugre, base_kt, *kt, lines=12, engine=e), base_kt),
        (f"labelled {g}x{g} (Kc,T) chart (curves + propagated counts)", 0.050 if g == 100 else None,
         lambda e: stability_chart(lugre, base_kt, *lab, labels=g, engine=e, certify=False), base_kt),
        # the default: the chart certifies itself (scans, a count per region, every edge explained)
        (f"labelled {g}x{g} (Kc,T) chart, certified (the default)", None,
         lambda e: stability_chart(lugre, base_kt, *lab, labels=g, engine=e), base_kt),
    ]
    rows, results = [], {}
    for name, target, fn, base in cases:
        new, t_new = timed(lambda f=fn: f("compiled"), args.repeats)
        old, t_old = timed(lambda f=fn: f("python"), ref_repeats)
        if hasattr(new, "unstable"):
            same = f"labels equal: {bool(np.array_equal(new.unstable, old.unstable))}; " \
                   f"curves differ by {curve_diff(new.curves, old.curves):.1e}"
            curves = new.curves
        else:
            same = f"curves differ by {curve_diff(new, old):.1e}"
            curves = new
        results[name] = (new, t_new)
        rows.append((name, t_old, t_new, target,
                     f"{len(curves)} curves, residual {residual(curves, base):.1e}; {same}"))
    closed, t_closed = timed(lambda: gain_delay_curves(lugre, base_kt, branches=10), args.repeats)
    surf, t_surf = timed(lambda: stability_surface(lugre, None, (0.05, 1.5), (0.0, 3.0), (0.0, 10.0)),
                         args.repeats)

    chart, t_ours = results[cases[2][0]]
    m = get_model(lugre)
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

    print(f"{'case':56s} {'before s':>10s} {'after s':>10s} {'speed-up':>9s}  notes")
    for name, t_old, t_new, _, note in rows:
        print(f"{name:56s} {t_old:10.4f} {t_new:10.4f} {t_old / t_new:8.1f}x  {note}")
    print(f"{'(Kc,T) closed form in omega, 10 branches x 4000 pts':56s} {'':10s} {t_closed:10.4f}")
    print(f"{'stability surface v_b x Kc x T (closed form, 60x400x10)':56s} {'':10s} {t_surf:10.4f}  "
          f"{int(np.sum(np.isfinite(surf['Kc'])))} surface points")
    print(f"{f'brute force: pseudospectral N={args.N} on {g}x{g} (1 run)':56s} {'':10s} {t_bf:10.4f}  "
          f"labels agree on {100 * agree:.1f}% of cells")
    ratio = t_bf / t_ours
    cell = (lab[0][2] - lab[0][1]) / (g - 1), (lab[1][2] - lab[1][1]) / (g - 1)
    print(f"\nbefore = engine='python' (reference path, median of {ref_repeats}), after = engine='compiled' "
          f"(median of {args.repeats}), same run")
    print(f"ratio brute force / ours (same {g}x{g} labelled chart): {ratio:.0f}x; "
          f"brute force / the certified chart: {t_bf / results[cases[3][0]][1]:.0f}x")
    print(f"boundary: ours to the corrector residual above (Newton, ~1e-12 scaled); "
          f"the grid locates it to a cell ({cell[0]:.3g} in Kc, {cell[1]:.3g} in T)")
    print("\ntargets:")
    for name, _, t_new, target, _ in rows:
        if target is not None:
            print(f"  {name} <= {1e3 * target:.0f} ms: {1e3 * t_new:.2f} ms "
                  f"{'PASS' if t_new <= target else 'FAIL'}")
    if g == 100:
        verdict = "PASS" if ratio >= 300 else "FAIL"
        print(f"  labelled 100x100 chart >= 300x brute force: {ratio:.0f}x {verdict}")
    else:
        print(f"  (labelled-chart targets are for --grid 100; this run used {g})")
    print(f"  surface < 10 s: {t_surf:.3f} s {'PASS' if t_surf < 10 else 'FAIL'}")


if __name__ == "__main__":
    main()
