"""Benchmark of periodic-orbit continuation: branches, Floquet, fold curves, counts, danger chart.

Run::

    python benchmarks/bench_orbits.py [--intervals 20] [--repeats 3] [--quick]

Part A (as before): the P0 branch at ``Kc = 0`` from the subcritical Hopf
point through the fold of cycles to ``v_b = 0.55`` (``--intervals`` adapted
intervals) against :func:`codegen.bifurcation_sweep` at the same spacing, and
the fold-of-cycles curve at ``T = 1``.

Part B, *before / after in one run*: "before" is the old solver path, still
callable (``linsolve.OLD``: the dense monodromy matrix on the whole history,
COLAMD, full Newton; ``count_unstable(method="pseudospectral")``), "after"
the defaults.  Rows: the P0 branch at ``Kc = 0.1, T = 1`` over ``v_b in
[0.5, 0.95]`` beside ``Kc = 0`` (default 60 intervals, per-point times and
the share of the Floquet solves; below them the LU factorisations per
point, a count that the load of a shared machine does not change), the fold
curve per point, a regenerative
(chatter) model's branch in ``w`` at ``tau = 10`` (delay beyond the period),
``count_unstable`` at ``tau = 60``, and the flagship danger chart
(``v_b in [0.05, 1.5], Kc in [0, 0.5]``, after only: its old path takes
minutes).  Wall times on a shared machine are noisy; CPU time of the process
is printed beside them (the code is single-threaded, so on a quiet machine
wall ~ CPU).  Targets are PASS/FAIL on the after wall time, and beside it on
the CPU time; DDE-BIFTOOL's figures from the issue are printed for scale.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import codegen
from codegen.analysis.orbits import branch_locate, branch_steps, collocation, floquet, linsolve
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol
from codegen.paper.diagrams import hysteresis

BIFTOOL = ("DDE-BIFTOOL (issue 21): P0 branch Kc = 0.1 22 points in 14.4 s (655 ms/point); "
           "fold curve 3.4 s/point")


def timed(fn, repeats):
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, statistics.median(ts)


class FactorCount:
    """Sparse LU factorisations during a block (the ``factorize`` the orbit modules call)."""

    def __init__(self):
        self.n = 0

    def __enter__(self):
        self.saved = [(mod, mod.factorize) for mod in (collocation, floquet, linsolve)]
        for mod, fn in self.saved:
            mod.factorize = self._wrap(fn)
        return self

    def _wrap(self, fn):
        def f(*a, **k):
            self.n += 1
            return fn(*a, **k)
        return f

    def __exit__(self, *exc):
        for mod, fn in self.saved:
            mod.factorize = fn


class FloquetClock:
    """Time spent in ``multipliers`` during a block (wraps the names the branch code calls)."""

    def __init__(self):
        self.t = 0.0

    def __enter__(self):
        self.saved = [(mod, mod.multipliers) for mod in (branch_steps, branch_locate)]
        for mod, fn in self.saved:
            mod.multipliers = self._wrap(fn)
        return self

    def _wrap(self, fn):
        def f(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t += time.perf_counter() - t0
        return f

    def __exit__(self, *exc):
        for mod, fn in self.saved:
            mod.multipliers = fn


def run(fn, factorisations: list | None = None):
    """(result, wall s, cpu s, Floquet s); the number of LU factorisations appended to ``factorisations``."""
    with FloquetClock() as fc, FactorCount() as lu:
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        res = out, time.perf_counter() - t0, time.process_time() - c0, fc.t
    if factorisations is not None:
        factorisations.append(lu.n)
    return res


def chatter() -> DDEModel:
    """Regenerative (machine-tool chatter) oscillator: x'' + 2 zeta x' + x = -w (x - x(t - tau)) - x^3."""
    x, v = state_symbol("x"), state_symbol("v")
    zeta, w = param_symbol("zeta"), param_symbol("w")
    return DDEModel("bench_chatter", states=["x", "v"],
                    params=[Param("zeta", 0.05), Param("w", 0.1), Param("tau", 10.0)], delays=["tau"],
                    rhs=[v, -2 * zeta * v - x - w * (x - delayed_symbol("x", "tau")) - x ** 3])


def part_a(m, args):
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
    rows = [
        ("orbit branch (collocation)", f"{t_br:.3f} s", f"{npts} points, {npts / t_br:.1f} points/s",
         f"fold v_b = {fold:.10f}, error {abs(fold - ref):.1e}"),
        ("bifurcation_sweep (simulation)", f"{t_sw:.3f} s", f"{len(values)} values x 2 directions",
         f"fold v_b ~ {sweep_fold:.4f}, error {abs(sweep_fold - ref):.1e} (grid step {spacing:.4f})"),
        ("ratio sweep / branch", f"{t_sw / t_br:.1f}", "", ""),
    ]
    print(f"## A. P0, Kc = 0, degree 4, {args.intervals} adapted intervals; reference fold (100 intervals) "
          f"v_b = {ref:.12f}")
    print("| what | time | size | fold |\n|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    return br


def part_b(m, args, br0):
    results = []          # (what, after wall, after cpu, required, limit)

    nlu: dict = {}        # label -> [before, after] LU factorisations

    def both(label, fn, per=None):
        out = {}
        for tag, st in (("before", linsolve.OLD), ("after", linsolve.SolverSettings())):
            with linsolve.solver_settings(st):
                out[tag] = run(fn, nlu.setdefault(label, []))
        return out

    bounds = (0.5, 0.95)
    b0 = both("Kc = 0", lambda: codegen.orbit_branch(m, {"Kc": 0.0, "T": 1.0}, "v_b", bounds))
    b1 = both("Kc = 0.1", lambda: codegen.orbit_branch(m, {"Kc": 0.1, "T": 1.0}, "v_b", bounds))
    print("\n## B. before (old path) / after (defaults), one run\n")
    print(BIFTOOL + "\n")
    print("| what | before: wall (cpu) | after: wall (cpu) | points | per point before / after | "
          "Floquet share before / after |\n|---|---|---|---|---|---|")
    for lab, r in (("P0 branch Kc = 0, T = 1, v_b in [0.5, 0.95], 60 intervals", b0),
                   ("P0 branch Kc = 0.1, T = 1, v_b in [0.5, 0.95], 60 intervals", b1)):
        (ob, wb, cb, fb), (oa, wa, ca, fa) = r["before"], r["after"]
        print(f"| {lab} | {wb:.2f} s ({cb:.2f}) | {wa:.2f} s ({ca:.2f}) | "
              f"{len(ob.points)} / {len(oa.points)} | {wb / len(ob.points) * 1e3:.1f} / "
              f"{wa / len(oa.points) * 1e3:.1f} ms | "
              f"{fb / wb:.0%} / {fa / wa:.0%} |")
    for lab, r in (("Kc = 0", b0), ("Kc = 0.1", b1)):
        nb, na = (len(r[tag][0].points) for tag in ("before", "after"))
        print(f"\nLU factorisations per point, {lab}: before {nlu[lab][0] / nb:.1f}, "
              f"after {nlu[lab][1] / na:.1f}")
    # the same branch both ways: folds and multipliers agree
    fb_, fa_ = b1["before"][0].folds(), b1["after"][0].folds()
    if fb_ and fa_:
        print(f"\nKc = 0.1 fold before / after: v_b = {fb_[0].value:.12f} / {fa_[0].value:.12f}")
    n1, n0 = len(b1["after"][0].points), len(b0["after"][0].points)
    pp1, pp0 = b1["after"][1] / n1, b0["after"][1] / n0
    cp1, cp0 = b1["after"][2] / n1, b0["after"][2] / n0
    results.append(("Kc = 0.1 branch per point (ms)", pp1 * 1e3, cp1 * 1e3, "<= 20", 20.0))
    results.append(("Kc = 0.1 / Kc = 0 per-point cost", pp1 / pp0, cp1 / cp0, "<= 3", 3.0))

    # fold curve from the Kc = 0 fold (Part A's branch)
    fold_orb = br0.folds()[0].orbit
    fc = both("fold", lambda: codegen.fold_curve(m, fold_orb, ("v_b", 0.3, 1.2), ("Kc", -0.05, 0.5),
                                                 direction=1))
    (ob, wb, cb, _), (oa, wa, ca, _) = fc["before"], fc["after"]
    print(f"\n| fold curve (v_b, Kc), T = 1 | {wb:.2f} s ({cb:.2f}) | {wa:.2f} s ({ca:.2f}) | "
          f"{len(ob.x)} / {len(oa.x)} | {wb / len(ob.x) * 1e3:.1f} / {wa / len(oa.x) * 1e3:.1f} ms | |")
    print(f"ends before: ({ob.x[-1]:.8f}, {ob.y[-1]:.8f}); after: ({oa.x[-1]:.8f}, {oa.y[-1]:.8f})")
    results.append(("fold curve per point (ms)", wa / len(oa.x) * 1e3, ca / len(oa.x) * 1e3, "<= 30", 30.0))

    # regenerative model: branch in w at tau = 10 (the delay is longer than the period)
    mc = chatter()
    codegen.count_unstable(mc, {})                       # build / load outside the clock
    hp = codegen.hopf_points(mc, {"tau": 10.0}, "w", (0.01, 0.5))
    if hp:
        w0 = float(hp[0].value)
        rc = both("chatter", lambda: codegen.orbit_branch(mc, {"tau": 10.0}, "w", (0.01, 0.5), start=w0,
                                                          max_points=40))
        (ob, wb, cb, fb), (oa, wa, ca, fa) = rc["before"], rc["after"]
        print(f"| chatter branch in w, tau = 10 (Hopf w = {w0:.6f}) | {wb:.2f} s ({cb:.2f}) | {wa:.2f} s "
              f"({ca:.2f}) | {len(ob.points)} / {len(oa.points)} | {wb / len(ob.points) * 1e3:.1f} / "
              f"{wa / len(oa.points) * 1e3:.1f} ms | {fb / wb:.0%} / {fa / wa:.0%} |")
        results.append(("regenerative branch (s)", wa, ca, "< 2", 2.0))
    else:
        print("| chatter branch | no Hopf point in w in [0.01, 0.5] at tau = 10 | | | | |")
        results.append(("regenerative branch (s)", float("nan"), float("nan"), "< 2", 2.0))

    # count_unstable at a long delay
    prm = {"tau": 60.0, "w": 0.3}
    cb_, tb = timed(lambda: codegen.count_unstable(mc, prm, method="pseudospectral"), args.repeats)
    info: dict = {}
    c0 = time.process_time()
    ca_, ta = timed(lambda: codegen.count_unstable(mc, prm, info=info), args.repeats)
    tca = (time.process_time() - c0) / args.repeats
    print(f"| count_unstable chatter tau = 60, w = 0.3 | {tb * 1e3:.1f} ms | {ta * 1e3:.1f} ms | "
          f"counts {cb_} / {ca_} | {info.get('method')}, {info.get('samples')} samples | |")
    results.append(("count_unstable at tau = 60 (ms)", ta * 1e3 if cb_ == ca_ else float("nan"), tca * 1e3,
                    "< 50", 50.0))

    if not args.quick:
        dz, wd, cd, _ = run(lambda: codegen.danger_zone(m, {"T": 1.0}, ("v_b", 0.05, 1.5), ("Kc", 0.0, 0.5)))
        print(f"| danger chart P0, T = 1, v_b in [0.05, 1.5], Kc in [0, 0.5] (after) | | "
              f"{wd:.2f} s ({cd:.2f}) | {len(dz.fold_curves)} fold curves | | |")
        results.append(("flagship danger chart (s)", wd, cd, "< 5", 5.0))

    # the verdict is on wall time; CPU time of the process beside it (a shared machine inflates wall)
    print("\n| target | after: wall | after: cpu | required | verdict (wall) | verdict (cpu) |\n"
          "|---|---|---|---|---|---|")
    for what, val, cpu, req, lim in results:
        print(f"| {what} | {val:.3g} | {cpu:.3g} | {req} | {'PASS' if val <= lim else 'FAIL'} | "
              f"{'PASS' if cpu <= lim else 'FAIL'} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--intervals", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="skip the danger chart")
    args = ap.parse_args(argv)
    m = codegen.get_model("friction_lugre")
    br0 = part_a(m, args)
    part_b(m, args, br0)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    raise SystemExit(main())
