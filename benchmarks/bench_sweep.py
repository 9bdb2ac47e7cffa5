"""Benchmark of simulation sweeps: a two-way bifurcation diagram in v_b.

Run::

    python benchmarks/bench_sweep.py [--points 200] [--jitc-points 20] [--repeats 3]

(1) A ``--points``-point two-way (up and down) bifurcation diagram of the
uncontrolled flagship across its subcritical Hopf point, by
:func:`codegen.sweep.bifurcation_sweep`.  Before: each point a Python loop of
``integrate`` calls (:func:`codegen.simulate.settle.settle_python`), sequential
and as up and down chains on 2 workers.  After: each point one compiled call
without the GIL (:func:`codegen.simulate.settle.settle`), sequential, as the
two chains (the default, identical to sequential), and with each direction
split into segments started from a coarse continuation pass: median wall
times, the speed-up against the sequential sweep of the same kind, the
agreement (converged points within ``2 tol``, the same hysteresis), and the
box's own two-worker ceiling (two sequential sweeps at once).  Target: >= 1.8x
on 2 workers.  (2) In the same run, the same kind of continuation sweep with
JiTCDDE as the integrator against ours on a subset of ``--jitc-points`` values
(fixed 200 time units per point, the final state of one point as the constant
past of the next, identical for both), and the time ratio per point.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import codegen
from codegen.models import get_model
from codegen.simulate.equilibrium import equilibrium
from codegen.simulate.settle import settle, settle_python
from codegen.sweep import bifurcation, bifurcation_sweep


def timed(fn, repeats):
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, statistics.median(ts)


def jitcdde_sweep(values, t_point):
    import jitcdde
    from peers import jitcdde_friction_rhs

    m = get_model("friction_lugre")
    P = m.resolve({"Kc": 0.0})
    rhs, (vb,) = jitcdde_friction_rhs(P, control=("v_b",))
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)  # JiTCDDE compiles in the working directory
        try:
            dde = jitcdde.jitcdde(rhs, max_delay=P["T"], control_pars=[vb], verbose=False)
            t0 = time.perf_counter()
            dde.compile_C(simplify=False, do_cse=False, verbose=False)
            t_compile = time.perf_counter() - t0
            state = equilibrium(m, dict(P, v_b=values[0])) + np.array([0.05, 0, 0])
            ptp = []
            t0 = time.perf_counter()
            for v in values:
                dde.purge_past()
                dde.constant_past(state, time=0.0)
                dde.set_parameters(v)
                dde.set_integration_parameters(rtol=1e-6, atol=1e-9)
                dde.adjust_diff()
                ts = np.linspace(t_point - 50, t_point, 501)
                ys = np.array([dde.integrate(ti) for ti in ts])
                ptp.append(ys[:, 0].max() - ys[:, 0].min())
                state = ys[-1]
            t_run = time.perf_counter() - t0
        finally:
            os.chdir(cwd)
    return np.array(ptp), t_run, t_compile


def ours_sweep(values, t_point):
    m = get_model("friction_lugre")
    P = m.resolve({"Kc": 0.0})
    state = equilibrium(m, dict(P, v_b=values[0])) + np.array([0.05, 0, 0])
    ptp = []
    t0 = time.perf_counter()
    for v in values:
        r = codegen.integrate(m, dict(P, v_b=v), (0, t_point), state, rtol=1e-6, atol=1e-9,
                              t_eval=np.linspace(t_point - 50, t_point, 501))
        ptp.append(r.y[0].max() - r.y[0].min())
        state = r.y[:, -1]
    return np.array(ptp), time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--jitc-points", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    values = np.linspace(0.6, 0.9, args.points)
    kw_amp = 1e-6  # the default amp_tol
    kw = dict(direction="both", t_settle=40.0, t_max=600.0, window=20.0, tol=1e-2, perturb={"x": 0.05})

    def run(**extra):
        return bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", values, **kw, **extra)

    # before: each point a Python loop over integrate() calls (the reference, settle_python)
    bifurcation.settle = settle_python
    try:
        ds_py, t_py1 = timed(lambda: run(parallel=False), args.repeats)
        _, t_py2 = timed(lambda: run(parallel=True, segments=1), args.repeats)
    finally:
        bifurcation.settle = settle
    # after: each point one compiled call without the GIL
    ds1, t1 = timed(lambda: run(parallel=False), args.repeats)                 # sequential, 1 worker
    ds_dir, t_dir = timed(lambda: run(parallel=True, segments=1), args.repeats)  # the two chains
    nseg = max(4, round(args.points / 25))
    ds2, t2 = timed(lambda: run(parallel=True, segments=nseg), args.repeats)   # segments, 2 workers
    ds_s1 = run(parallel=False, segments=nseg)                                  # segments, 1 worker

    def twice():  # the same sequential sweep on both workers at once: the box's own ceiling
        with ThreadPoolExecutor(2) as pool:
            for f in [pool.submit(run, parallel=False) for _ in range(2)]:
                f.result()
    _, t_twice = timed(twice, args.repeats)
    ceiling = 2 * t1 / t_twice
    a, b = np.asarray(ds1["ptp_x"]), np.asarray(ds2["ptp_x"])
    conv = ~np.asarray(ds1["capped"]) & ~np.asarray(ds2["capped"])
    rel = np.abs(a - b) / np.maximum(np.maximum(a, b), 1e-300)
    close = (np.maximum(a, b) <= kw_amp) | (rel <= 2 * kw["tol"])
    osc1, osc2 = a > 1e-3, b > 1e-3
    hyst1 = osc1[0] != osc1[1]
    hyst2 = osc2[0] != osc2[1]
    print(f"two-way bifurcation diagram, {args.points} points x 2 directions (median of {args.repeats})")
    print(f"  {'run':62s} {'wall s':>8s} {'speed-up':>9s}")
    print(f"  {'before (Python loop per point): sequential, 1 worker':62s} {t_py1:8.3f} {1.0:8.2f}x")
    print(f"  {'before: up and down chains on 2 workers':62s} {t_py2:8.3f} {t_py1 / t_py2:8.2f}x")
    print(f"  {'after (one compiled call per point): sequential, 1 worker':62s} {t1:8.3f} {1.0:8.2f}x"
          f"  ({t_py1 / t1:.2f}x faster than before)")
    print(f"  {'after: up and down chains on 2 workers (the default)':62s} {t_dir:8.3f} {t1 / t_dir:8.2f}x"
          f"  identical to sequential: {ds_dir.identical(ds1)}")
    print(f"  {f'after: {nseg} segments per direction on 2 workers':62s} {t2:8.3f} {t1 / t2:8.2f}x")
    print(f"  before and after give the same numbers: {ds_py.identical(ds1)}")
    print(f"  segmented on 1 worker gives the same numbers as on 2: "
          f"{bool(np.array_equal(np.asarray(ds_s1['ptp_x']), b))}")
    print(f"  segmented vs sequential: converged points agree within 2 tol: {int(np.sum(close & conv))}/"
          f"{int(np.sum(conv))}; largest relative difference {float(np.max(np.where(conv, rel, 0))):.1e}; "
          f"same oscillating/equilibrium set: {bool(np.array_equal(osc1, osc2))}; same hysteresis "
          f"(up != down at {int(np.sum(hyst1))} values): {bool(np.array_equal(hyst1, hyst2))}")
    print(f"  ceiling of this box: two sequential sweeps at once on 2 workers do {ceiling:.2f}x "
          f"the work of one in the same time")
    best = max(t1 / t_dir, t1 / t2)
    print(f"  target: speed-up >= 1.8x on 2 workers: {best:.2f}x {'PASS' if best >= 1.8 else 'FAIL'}"
          f"  ({os.cpu_count()} CPUs; the load average at the start was {load:.1f})")
    sub = np.linspace(0.6, 0.9, args.jitc_points)
    (p_ours, t_ours) = ours_sweep(sub, 200.0)
    try:
        p_j, t_j, t_c = jitcdde_sweep(sub, 200.0)
    except ImportError:
        print("JiTCDDE not installed (pip install -e '.[bench]'): peer comparison skipped")
        return
    agree = np.max(np.abs(p_j - p_ours))
    print(f"continuation sweep, {args.jitc_points} points x 200 time units, rtol 1e-6:")
    print(f"  ours   : {t_ours:8.3f} s  ({t_ours / len(sub) * 1e3:.2f} ms per point)")
    print(f"  JiTCDDE: {t_j:8.3f} s  ({t_j / len(sub) * 1e3:.2f} ms per point; compile {t_c:.1f} s extra)")
    print(f"  ratio JiTCDDE / ours: {t_j / t_ours:.0f}x; largest peak-to-peak difference {agree:.2e}")


if __name__ == "__main__":
    main()
