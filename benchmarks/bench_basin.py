"""Benchmark of basin stability: samples per second at P0 inside the bistable interval.

Run::

    python benchmarks/bench_basin.py [--samples 800] [--map-n 4] [--map-samples 50] [--full-map]

Uncontrolled flagship (``Kc = 0``) at ``v_b = 0.76`` (between the subcritical
Hopf point and the fold of cycles), perturbations of ``x`` and ``v`` uniform
in ``[-1, 1]`` (seed 0), classification only (``margin_rays=0``): samples per
second on 1 and 2 local threads and on a local Dask cluster of 2 worker
processes (1 thread each), with early stops on (the default) and off (every
sample to ``t_max``, classified by its last window; fewer samples).  The
machine's own two-worker ceiling is timed beside it: two 1-thread runs at once
(on a shared or throttled box the 2-worker speed-up cannot exceed it), and the CPU seconds the
process got per wall second (below 1 per thread: the box gives the process less than the cores).  Then a
map in ``(v_b, Kc)`` over ``(0.3, 1.2) x (0, 0.5)`` at ``T = 1`` of
``--map-n`` x ``--map-n`` points, ``--map-samples`` samples each, on 2
threads, extrapolated to 20 x 20 points x 200 samples by its samples per
second (``--full-map`` runs the 20 x 20 x 200 map itself).

Targets: >= 10 000 samples per minute on 2 workers (early stops on), >= 1.8x
from 1 to 2 workers, a 20 x 20 x 200 map in < 10 min.  PASS/FAIL printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import codegen

P = {"Kc": 0.0, "v_b": 0.76}
AMP = {"x": 1.0, "v": 1.0}


CPU: dict = {}


def rate(n: int, early_stop: bool = True, **kw) -> tuple[float, object]:
    """Samples per wall second; ``CPU[key]`` the process's CPU seconds per wall second meanwhile."""
    t0, c0 = time.perf_counter(), time.process_time()
    r = codegen.basin_stability("friction_lugre", P, samples=n, amplitude=AMP, margin_rays=0,
                                early_stop=early_stop, **kw)
    dt = time.perf_counter() - t0
    CPU[(early_stop, kw.get("workers"))] = (time.process_time() - c0) / dt
    return n / dt, r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=800)
    ap.add_argument("--map-n", type=int, default=4)
    ap.add_argument("--map-samples", type=int, default=50)
    ap.add_argument("--full-map", action="store_true")
    a = ap.parse_args(argv)
    print(f"basin stability at P0 {P}, box x, v in [-1, 1]; {os.cpu_count()} cores")
    rate(40, workers=1)                                        # load the extension, warm the caches
    res = {}
    for w in (1, 2):
        res[("on", w)], r = rate(a.samples, workers=w)
        print(f"  early stops on,  {w} thread(s): {res[('on', w)]:8.1f} samples/s "
              f"({60 * res[('on', w)]:.0f}/min; CPU {CPU[(True, w)]:.2f} s per s, "
              f"{res[('on', w)] / CPU[(True, w)]:.0f} samples per CPU second); fractions {r.fractions}; "
              f"mean t_used {r.t_used.mean():.0f}")
    n_off = max(20, a.samples // 10)
    for w in (1, 2):
        res[("off", w)], r = rate(n_off, early_stop=False, workers=w)
        print(f"  early stops off, {w} thread(s): {res[('off', w)]:8.1f} samples/s; "
              f"t_used {r.t_used.mean():.0f} per sample ({n_off} samples)")
    with ThreadPoolExecutor(2) as ex:                       # the box's ceiling: two 1-thread runs at once
        t0 = time.perf_counter()
        list(ex.map(lambda s: codegen.basin_stability("friction_lugre", P, samples=a.samples // 2,
                                                      amplitude=AMP, margin_rays=0, seed=s, workers=1),
                    (1, 2)))
        ceiling = (2 * (a.samples // 2) / (time.perf_counter() - t0)) / res[("on", 1)]
    print(f"  two 1-thread runs at once: {ceiling:.2f}x one run (the box's two-worker ceiling)")
    try:
        from dask.distributed import Client, LocalCluster
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                Client(cl) as client:
            rate(40, scheduler=client)                          # warm the workers (imports, extension)
            res[("dask", 2)], r = rate(a.samples, scheduler=client)
        print(f"  Dask LocalCluster, 2 worker processes: {res[('dask', 2)]:8.1f} samples/s; "
              f"fractions {r.fractions}")
    except ImportError:
        print("  Dask: dask.distributed not installed (skipped)")

    n = 20 if a.full_map else a.map_n
    ns = 200 if a.full_map else a.map_samples
    t0 = time.perf_counter()
    ds = codegen.basin_map("friction_lugre", {"T": 1.0}, x=("v_b", 0.3, 1.2, n), y=("Kc", 0.0, 0.5, n),
                           samples=ns, amplitude=AMP, workers=2, margin_rays=1)
    dt = time.perf_counter() - t0
    full = dt if a.full_map else dt * (20 * 20 * 200) / (n * n * ns)
    print(f"  map {n} x {n} x {ns} samples on 2 threads: {dt:.1f} s ({n * n * ns / dt:.0f} samples/s, "
          f"with one margin ray per point); 20 x 20 x 200: {full / 60:.1f} min"
          + ("" if a.full_map else " (extrapolated)"))
    print(f"  fraction over the map: {float(ds.fraction.min()):.3f} to {float(ds.fraction.max()):.3f}")

    speedup = res[("on", 2)] / res[("on", 1)]
    per_min = 60 * res[("on", 2)]
    checks = [(">= 10 000 samples/min on 2 workers", per_min >= 10_000, f"{per_min:.0f}/min"),
              (">= 1.8x from 1 to 2 workers", speedup >= 1.8, f"{speedup:.2f}x (box ceiling {ceiling:.2f}x)"),
              ("20 x 20 x 200 map < 10 min", full < 600, f"{full / 60:.1f} min")]
    for name, ok, val in checks:
        print(f"{'PASS' if ok else 'FAIL'}: {name}: {val}")
    return 0 if all(ok for _, ok, _ in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
