"""Benchmark of simulation sweeps: a two-way bifurcation diagram in v_b.

Run::

    python benchmarks/bench_sweep.py [--points 200] [--jitc-points 20] [--repeats 3]

(1) A ``--points``-point two-way (up and down) bifurcation diagram of the
uncontrolled flagship across its subcritical Hopf point, by
:func:`codegen.sweep.bifurcation_sweep`, on 1 worker (directions one
after the other) and on 2 (up and down concurrently; the extension releases
the GIL): median wall times and the scaling.  (2) In the same run, the same
kind of continuation sweep with JiTCDDE as the integrator against ours on a
subset of ``--jitc-points`` values (fixed 200 time units per point, the final
state of one point as the constant past of the next, identical for both), and
the time ratio per point.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

import codegen
from codegen.models import get_model
from codegen.simulate.equilibrium import equilibrium
from codegen.sweep import bifurcation_sweep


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
    values = np.linspace(0.6, 0.9, args.points)
    kw = dict(direction="both", t_settle=40.0, t_max=600.0, window=20.0, tol=1e-2, perturb={"x": 0.05})
    ds1, t1 = timed(lambda: bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", values,
                                              parallel=False, **kw), args.repeats)
    ds2, t2 = timed(lambda: bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", values,
                                              parallel=True, **kw), args.repeats)
    same = bool(np.array_equal(np.asarray(ds1["ptp_x"]), np.asarray(ds2["ptp_x"])))
    print(f"two-way bifurcation diagram, {args.points} points x 2 directions (median of {args.repeats})")
    print(f"  1 worker : {t1:8.3f} s  ({t1 / (2 * args.points) * 1e3:.2f} ms per point)")
    print(f"  2 workers: {t2:8.3f} s  speed-up {t1 / t2:.2f}x  (identical results: {same})")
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
