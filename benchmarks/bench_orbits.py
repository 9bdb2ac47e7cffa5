"""Benchmark of periodic-orbit continuation against the two-way simulation sweep.

Run::

    python benchmarks/bench_orbits.py [--intervals 20] [--repeats 3]

(1) The P0 branch at ``Kc = 0`` from the subcritical Hopf point through the
fold of cycles and down the stable stick-slip branch to ``v_b = 0.55``
(:func:`codegen.orbit_branch`, degree 4, ``--intervals`` adapted intervals):
median wall time and points per second.  The fold location error is measured
against a reference branch on 100 intervals (the mesh study shows the value
converged to 1e-10 already at 20).  (2) In the same run, the same diagram by
:func:`codegen.bifurcation_sweep` at the mean ``v_b`` spacing of the branch:
its time, the ratio, and the fold location it gives (the upper end of the
hysteresis interval, known to the grid step).  (3) The fold-of-cycles curve
in ``(v_b, Kc)`` at ``T = 1`` from the ``Kc = 0`` fold to the generalised
Hopf point (:func:`codegen.fold_curve`).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import codegen
from codegen.paper.diagrams import hysteresis


def timed(fn, repeats):
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, statistics.median(ts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--intervals", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    m = codegen.get_model("friction_lugre")
    prm = {"Kc": 0.0}
    ref = codegen.orbit_branch(m, prm, "v_b", (0.55, 0.95), intervals=100).folds()[0].value
    br, t_br = timed(lambda: codegen.orbit_branch(m, prm, "v_b", (0.55, 0.95), intervals=args.intervals),
                     args.repeats)
    fold = br.folds()[0].value
    npts = len(br.points)
    spacing = float(np.mean(np.abs(np.diff(br.values))))
    values = np.arange(0.55, 0.95 + 1e-12, spacing)
    ds, t_sw = timed(lambda: codegen.bifurcation_sweep(m, prm, "v_b", values), 1)
    h = hysteresis(ds)
    sweep_fold = h["where"][1] if h["hysteresis"] else float("nan")
    fc, t_fc = timed(lambda: codegen.fold_curve(m, br.folds()[0].orbit, ("v_b", 0.3, 1.2), ("Kc", -0.05, 0.5),
                                                direction=1), args.repeats)
    rows = [
        ("orbit branch (collocation)", f"{t_br:.3f} s", f"{npts} points, {npts / t_br:.1f} points/s",
         f"fold v_b = {fold:.10f}, error {abs(fold - ref):.1e}"),
        ("bifurcation_sweep (simulation)", f"{t_sw:.3f} s", f"{len(values)} values x 2 directions",
         f"fold v_b ~ {sweep_fold:.4f}, error {abs(sweep_fold - ref):.1e} (grid step {spacing:.4f})"),
        ("ratio sweep / branch", f"{t_sw / t_br:.1f}", "", ""),
        ("fold-of-cycles curve (v_b, Kc), T = 1", f"{t_fc:.3f} s", f"{len(fc.x)} points",
         f"ends at v_b = {fc.x[-1]:.6f}, Kc = {fc.y[-1]:.6f} ({'; '.join(fc.ends)})"),
    ]
    print(f"P0, Kc = 0, degree 4, {args.intervals} adapted intervals; reference fold (100 intervals) "
          f"v_b = {ref:.12f}")
    print("| what | time | size | fold |\n|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
